"""out/index.html: the contact sheet, as HTML and in a real headless Chromium.

The page under test is built from a real gathered run: the lecture's four spheres rendered
correctly at two sizes, plus one matrix job whose projection keeps the course template's
fixed 4:3 aspect (monkeypatched), plus a scene that does not load. So the page must show a
passing row, a row with failed checks marked on the thumbnail of the wrong size, and an
error row.
"""

from __future__ import annotations

import functools
import json
import re
import shutil
from collections.abc import Iterator
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from browser import chromium_or_skip, dump_dom, screenshot
from conftest import SCENES, minimal_scene

from batchrender import batch, cli
from batchrender import transforms as tf
from batchrender.check import check_scenes, gather
from batchrender.contact_sheet import render_index

GOOD = ["160x120", "200x200"]
WRONG = "320x180"


@pytest.fixture(scope="module")
def out(_gpu_session: Any, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    tmp = tmp_path_factory.mktemp("sheet")
    scenes = [SCENES / "lecture_1_four_spheres.json", SCENES / "lecture_2_wrong_side.json"]
    broken = tmp / "broken.json"
    broken.write_text(json.dumps(minimal_scene(camera={"eye": [0, 0, 0], "target": [0, 0, 0]})))
    merged = tmp / "out"
    sizes = [a for z in GOOD for a in ("--size", z)]
    with pytest.MonkeyPatch.context() as mp:
        # render on the session's context (see tests/test_matrix.py: cli_gpu)
        mp.setattr(batch, "run_batch", functools.partial(batch.run_batch, gpu=_gpu_session))
        assert cli.main(["-q", "--out", str(tmp / "job1"), *sizes, *map(str, scenes),
                         str(broken)]) == 1
        real = tf.perspective
        mp.setattr(tf, "perspective", lambda fov, _a, n, f: real(fov, 4 / 3, n, f))
        cli.main(["-q", "--out", str(tmp / "job2"), "--size", WRONG, str(scenes[0])])
    for job in ("job1", "job2"):
        shutil.copytree(tmp / job, merged, dirs_exist_ok=True)
    assert cli.main(["check", "-q", str(merged)]) == 1
    yield merged


class Page(HTMLParser):
    """The elements the tests look at, with their attributes and text."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str]]] = []
        self.sections: list[dict[str, str]] = []
        self.text: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = {k: v or "" for k, v in attrs}
        self.tags.append((tag, a))
        if tag == "section":
            self.sections.append(a)

    def handle_data(self, data: str) -> None:
        self.text.append(data)


def parse(html: str) -> Page:
    p = Page()
    p.feed(html)
    return p


def classes(a: dict[str, str]) -> set[str]:
    return set(a.get("class", "").split())


def check_page(html: str, out: Path) -> None:
    """What the page must hold, whoever serialised it (our writer or Chromium's DOM)."""
    page = parse(html)
    assert [s["data-scene"] for s in page.sections] == [
        "broken", "lecture_1_four_spheres", "lecture_2_wrong_side"]
    status = {s["data-scene"]: s["data-status"] for s in page.sections}
    assert status == {"broken": "load-failed", "lecture_1_four_spheres": "failed",
                      "lecture_2_wrong_side": "passed"}
    imgs = [a for t, a in page.tags if t == "img"]
    assert len(imgs) == 3 + 2  # one thumbnail per size: lecture 1 at 3 sizes, lecture 2 at 2
    for a in imgs:
        src = a["src"]
        assert not re.match(r"^[a-z]+:|^/", src), src  # relative: opens from disk
        assert (out / src).is_file(), src
    figures = [a for t, a in page.tags if t == "figure"]
    failing = {f["data-size"]: int(f["data-failures"]) for f in figures
               if f["data-failures"] != "0"}
    assert set(failing) == {WRONG, *GOOD}  # the wrong size disagrees with both good ones
    # one numbered box per failing object and thumbnail: all four spheres are stretched
    marks = [a for t, a in page.tags if t == "div" and "mark" in classes(a)]
    assert len(marks) == 4 * 3
    assert {m["data-object"] for m in marks} == {"east", "west", "north", "south"}
    assert all("tolerance" in m["title"] and "lecture_1_four_spheres" in m["title"]
               for m in marks)
    numbers = [a.get("value") for t, a in page.tags if t == "li"]
    assert sorted(set(numbers)) == ["1", "2", "3", "4"] and len(numbers) == 4 * 3
    text = " ".join(page.text)
    assert "eye and target must differ" in text
    # nothing from a network, no script
    assert not any(t in ("script", "link", "iframe") for t, _ in page.tags)
    assert "http://" not in html and "https://" not in html and "url(" not in html


def test_index_is_self_contained_and_marks_failures(out: Path) -> None:
    html = (out / "index.html").read_text()
    check_page(html, out)
    scenes = gather(out)
    check_scenes(scenes)
    assert html == render_index(scenes)  # `check` wrote it from the gathered records


@pytest.mark.slow
def test_index_in_headless_chromium(out: Path, tmp_path: Path) -> None:
    chromium_or_skip()
    dom = dump_dom(out / "index.html")
    check_page(dom, out)  # the DOM after load: what a person's browser builds from the file
    png = tmp_path / "contact_sheet.png"
    screenshot(out / "index.html", png, 1280, 900)
    from PIL import Image

    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    assert img.shape == (900, 1280, 3)
    # the thumbnails were loaded and drawn: the lecture's blue spheres (0.2, 0.6, 1.0 lit)
    blue = (img[..., 2] > 150) & (img[..., 2] > img[..., 0] + 60)
    assert blue.sum() > 200
    # and the failure marks are drawn in their red (#ff2d2d)
    red = (np.abs(img - (255, 45, 45)).max(axis=2) <= 12)
    assert red.sum() > 50
    keep = Path("/tmp/batchrender-contact-sheet.png")  # for a person to look at
    shutil.copy(png, keep)
