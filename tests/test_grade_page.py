"""The grades page in headless Chromium: it loads from disk, shows every student with a
thumbnail, and sorts by a column when its head is clicked (tests/browser.py)."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path
from typing import Any

import pytest
from browser import chromium_or_skip, dump_dom, screenshot
from conftest import GRADE_SECONDS, ROOT

from batchrender.grade.rubric import default_rubric_path, load_rubric, with_limits
from batchrender.grade.runner import discover, grade_class

CLASS = ROOT / "tests" / "submissions"

#: after load: every image's natural width, then the student order after clicking the
#: score column's head once (ascending) and twice (descending)
PROBE = """
<script>
window.addEventListener('load', function () {
  var names = function () {
    return Array.prototype.map.call(document.querySelectorAll('#grades tbody tr'),
                                    function (r) { return r.cells[1].textContent; });
  };
  var imgs = Array.prototype.map.call(document.images, function (i) {
    return [i.getAttribute('src'), i.naturalWidth]; });
  var score = document.querySelectorAll('#grades thead th')[2];
  score.click(); var up = names();
  score.click(); var down = names();
  var pre = document.createElement('pre'); pre.id = 'probe';
  pre.textContent = JSON.stringify({imgs: imgs, up: up, down: down, initial: null});
  document.body.appendChild(pre);
});
</script>
"""


@pytest.fixture(scope="module")
def page(tmp_path_factory: pytest.TempPathFactory, _gpu_session: Any) -> Path:
    base = tmp_path_factory.mktemp("page")
    subs = base / "class"
    for name in ("correct", "leak", "broken", "model_normals"):
        shutil.copytree(CLASS / name, subs / name)
    out = base / "grades"
    rubric = with_limits(load_rubric(default_rubric_path()), seconds=GRADE_SECONDS)
    grade_class(discover(subs), rubric, out, workers=2)
    return out


@pytest.mark.gl
@pytest.mark.slow
def test_grades_page_sorts_and_shows_thumbnails(page: Path) -> None:
    chromium_or_skip()
    html = (page / "index.html").read_text()
    assert not re.search(r"(src|href)=\"(https?:)?//", html), "nothing may come from a network"
    harness = page / "probe.html"
    harness.write_text(html.replace("</body>", PROBE + "</body>"))
    dom = dump_dom(harness)
    m = re.search(r'<pre id="probe">(.*?)</pre>', dom, re.S)
    assert m, dom[-2000:]
    probe = json.loads(m.group(1).replace("&quot;", '"'))
    # thumbnails: the three that rendered their scene; broken has none (a dash instead)
    assert sorted(src for src, _ in probe["imgs"]) == [
        "correct/thumb.png", "leak/thumb.png", "model_normals/thumb.png"]
    assert all(width == 240 for _, width in probe["imgs"]), probe["imgs"]
    # scores: broken 1, model_normals 6, leak 8, correct 10
    assert probe["up"] == ["broken", "model_normals", "leak", "correct"]
    assert probe["down"] == ["correct", "leak", "model_normals", "broken"]

    shot = page / "index.png"
    screenshot(page / "index.html", shot, width=1400, height=700)
    assert shot.stat().st_size > 10_000
    student = page / "model_normals.png"
    screenshot(page / "model_normals" / "index.html", student, width=1400, height=1600)
    assert student.stat().st_size > 10_000


@pytest.mark.gl
@pytest.mark.slow
def test_student_page_shows_findings_and_evidence(page: Path) -> None:
    chromium_or_skip()
    dom = dump_dom(page / "model_normals" / "index.html")
    assert "model_normals: 6 / 10" in dom
    assert dom.count('class="finding"') == 2  # diffuse and specular
    for label in ("submission", "reference", "difference"):
        assert f'src="phong_diffuse.{label}.png"' in dom
        assert (page / "model_normals" / f"phong_diffuse.{label}.png").is_file()
    assert "the diffuse term differs" in dom
