"""A class of git repositories graded at a deadline, end to end (``batchrender grade CLASS
--at … --history``): repositories made here (commits with set dates, the class's own
shaders from tests/submissions, C++ that pairs them in the styles students write), each with
the teacher's verdict.

- ana: a clone; res/shaders/, make_shared<ShaderProgram>(…) from ../; a broken commit after
  the deadline. Verdict: 10, the commit before the deadline.
- ben.git: a bare mirror; Shaders/model.vert + model.frag is the Phong (the C++ calls it
  phongShader); a stale, leaking phong.frag the C++ never loads. 10: the stale file is unused.
- cem: a shallow clone whose one commit is after the deadline. no_commit, naming the cut.
- dana: a commit object missing. repo_error.
- emil: the first commit after the deadline. no_commit.
- fay: shaders only as C++ string literals. cpp_shader.
- gus: ShaderSource/*.vs, *.fs loaded stage by stage; correct, then a Phong without the
  wrong-side guard, before the deadline. 8: wrong_side broke at the second commit.
- hana: *_vertex.glsl / *_fragment.glsl named by constants in a header; the normals through
  the model matrix. 6: diffuse and specular fail.
"""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path
from typing import Any

import pytest
from conftest import ROOT
from gitrepos import HAS_GIT, LEAK, commit, course_shaders, git, shader, snapshot

from batchrender import cli

pytestmark = [pytest.mark.skipif(not HAS_GIT, reason="git is not installed"), pytest.mark.gl]
DEADLINE = "2024-11-05 23:59+01:00"
BEFORE, AFTER = "2024-11-05T20:00:00+01:00", "2024-11-06T08:00:00+01:00"
NORMALS = ROOT / "tests" / "submissions" / "model_normals"

#: student → (score, {item: status} for the items that are not passed, submission codes)
VERDICTS: dict[str, tuple[float, dict[str, str], set[str]]] = {
    "ana": (10, {}, set()),
    "ben.git": (10, {}, set()),
    "cem": (0, {}, {"no_commit"}),
    "dana": (0, {}, {"repo_error"}),
    "emil": (0, {}, {"no_commit"}),
    "fay": (0, {}, {"cpp_shader"}),
    "gus": (8, {"wrong_side": "fail"}, set()),
    "hana": (6, {"phong_diffuse": "fail", "phong_specular": "fail"}, set()),
}

ANA_CPP = """#include "Scene.h"
void Scene::load() {
    programs["constant"] = std::make_shared<ShaderProgram>("../res/shaders/constant.vert",
                                                         "../res/shaders/constant.frag");
    programs["lambert"] = std::make_shared<ShaderProgram>(
        "../res/shaders/lit.vert", "../res/shaders/lambert.frag");
    programs["phong"] = std::make_shared<ShaderProgram>(
        "../res/shaders/lit.vert", "../res/shaders/phong.frag");
    programs["blinn"] = std::make_shared<ShaderProgram>(
        "../res/shaders/lit.vert", "../res/shaders/blinn.frag");
}
"""
BEN_CPP = """// the lighting exercise
ShaderProgram* flatShader = new ShaderProgram("Shaders/constant.vert", "Shaders/constant.frag");
ShaderProgram* lambertShader = new ShaderProgram("Shaders/lit.vert", "Shaders/lambert.frag");
ShaderProgram* phongShader = new ShaderProgram("Shaders/model.vert", "Shaders/model.frag");
ShaderProgram* blinnShader = new ShaderProgram("Shaders/lit.vert", "Shaders/blinn.frag");
"""
GUS_CPP = "".join(
    f"""    Shader* {role}V = new Shader();
    {role}V->createShaderFromFile(GL_VERTEX_SHADER, "ShaderSource/{vs}.vs");
    Shader* {role}F = new Shader();
    {role}F->createShaderFromFile(GL_FRAGMENT_SHADER, "ShaderSource/{role}.fs");
    programs.push_back(new ShaderProgram({role}V, {role}F));
""" for role, vs in (("constant", "constant"), ("lambert", "lit"), ("phong", "lit"),
                     ("blinn", "lit")))
HANA_H = "".join(f'constexpr const char* {n.upper()} = "shaders/{n}.glsl";\n' for n in (
    "constant_vertex", "lit_vertex", "constant_fragment", "lambert_fragment",
    "phong_fragment", "blinn_fragment"))
HANA_CPP = """#include "Shaders.h"
void App::shaders() {
    add(new ShaderProgram(CONSTANT_VERTEX, CONSTANT_FRAGMENT, camera));
    add(new ShaderProgram(LIT_VERTEX, LAMBERT_FRAGMENT, camera));
    add(new ShaderProgram(LIT_VERTEX, PHONG_FRAGMENT, camera));
    add(new ShaderProgram(LIT_VERTEX, BLINN_FRAGMENT, camera));
}
"""
FAY_CPP = '''const char* vertex_shader =
    "#version 330\\n"
    "layout(location=0) in vec3 vp;\\n"
    "void main () { gl_Position = vec4(vp, 1.0); }";
const char* fragment_shader = R"(#version 330
out vec4 frag_colour;
void main () { frag_colour = vec4(0.5, 0.0, 0.5, 1.0); })";
'''


def _make_class(root: Path) -> Path:
    klass = root / "class"
    ana = klass / "ana"
    commit(ana, {**course_shaders("res/shaders/"), "src/Scene.cpp": ANA_CPP}, "cviko 6",
           BEFORE)
    commit(ana, {"res/shaders/phong.frag": "#version 330\nthis does not compile\n"},
           "late: blinn instead", AFTER)

    ben = root / "ben-work"
    commit(ben, {**course_shaders("Shaders/", rename={"phong.frag": "model.frag"}),
                 "Shaders/model.vert": shader("lit.vert"),
                 "Shaders/phong.frag": shader("phong.frag", LEAK), "App.cpp": BEN_CPP},
           "fix: phong shader", BEFORE)
    git(root, "clone", "-q", "--mirror", str(ben), str(klass / "ben.git"))

    cem = root / "cem-work"
    commit(cem, course_shaders(""), "everything", AFTER)
    git(root, "clone", "-q", "--depth", "1", f"file://{cem}", str(klass / "cem"))

    dana = klass / "dana"
    sha = commit(dana, {**course_shaders(""), "main.cpp": BEN_CPP}, "cviko", BEFORE)
    (dana / ".git" / "objects" / sha[:2] / sha[2:]).unlink()

    commit(klass / "emil", course_shaders(""), "too late", AFTER)
    commit(klass / "fay", {"main.cpp": FAY_CPP}, "triangle", BEFORE)

    gus = klass / "gus"
    files = {f"ShaderSource/{n.replace('.vert', '.vs').replace('.frag', '.fs')}": t
             for n, t in course_shaders("").items()}
    commit(gus, {**files, "Scene.cpp": GUS_CPP}, "cv6: phong works",
           "2024-11-04T18:00:00+01:00")
    commit(gus, {"ShaderSource/phong.fs": shader("phong.frag", LEAK)}, "simplify specular",
           "2024-11-05T22:30:00+01:00")

    hana = klass / "hana"
    hana_files = {f"shaders/{n.split('.')[0]}_{'vertex' if n.endswith('.vert') else 'fragment'}"
                  ".glsl": shader(n, NORMALS) for n in (
                      "constant.vert", "lit.vert", "constant.frag", "lambert.frag",
                      "phong.frag", "blinn.frag")}
    commit(hana, {**hana_files, "Shaders.h": HANA_H, "App.cpp": HANA_CPP}, "lights",
           BEFORE, author_date="2024-11-04T12:00:00+01:00")
    return klass


@pytest.fixture(scope="module")
def graded(tmp_path_factory: pytest.TempPathFactory, _gpu_session: Any) -> dict[str, Any]:
    base = tmp_path_factory.mktemp("repos-class")
    klass = _make_class(base)
    before = {p.name: snapshot(p) for p in klass.iterdir()}
    out = base / "out"
    code = cli.main(["grade", str(klass), "--at", DEADLINE, "--out", str(out), "--history",
                     "--workers", "2", "-q"])
    return {"klass": klass, "out": out, "code": code, "before": before}


def _report(out: Path, student: str) -> dict[str, Any]:
    data: dict[str, Any] = json.loads((out / student / "report.json").read_text())
    return data


@pytest.mark.parametrize("student", sorted(VERDICTS))
def test_each_student_gets_the_teachers_verdict(graded: dict[str, Any], student: str) -> None:
    score, failing, codes = VERDICTS[student]
    rep = _report(graded["out"], student)
    assert rep["score"] == score, (student, rep["findings"],
                                   [(i["id"], i["status"]) for i in rep["items"]])
    assert {f["code"] for f in rep["findings"]} == codes, rep["findings"]
    for item in rep["items"]:
        want = failing.get(item["id"], "pass" if score else "not_run")
        assert item["status"] == want, (student, item["id"], item["findings"])


def test_the_commit_graded_is_named_on_the_page_and_in_the_summary(graded: dict[str, Any]
                                                                   ) -> None:
    out = graded["out"]
    assert graded["code"] == 0  # every repository was read or reported: none hit a limit
    rows = {r["student"]: r for r in csv.DictReader((out / "summary.csv").open())}
    assert rows["ana"]["message"] == "cviko 6" and rows["ana"]["committed"] == BEFORE
    assert rows["hana"]["authored"] == "2024-11-04T12:00:00+01:00"  # differs: shown
    assert rows["ana"]["authored"] == ""  # the same as the committer's: not repeated
    assert rows["gus"]["message"] == "simplify specular"
    assert rows["cem"]["commit"] == "" and "no_commit" in rows["cem"]["findings"]
    klass = (out / "index.html").read_text()
    assert f"<code>{rows['ana']['commit'][:10]}</code> {BEFORE}" in klass
    page = (out / "ana" / "index.html").read_text()
    assert "the last at or before the deadline 2024-11-05T23:59:00+01:00" in page
    assert "src/Scene.cpp:3" in page and "<q>cviko 6</q>" in page
    ana = _report(out, "ana")["origin"]
    assert {p["role"]: p["from"] for p in ana["programs"]} == {
        "constant": "src/Scene.cpp:3", "lambert": "src/Scene.cpp:6",
        "phong": "src/Scene.cpp:8", "blinn": "src/Scene.cpp:10"}
    assert "src/Scene.cpp:8: lit.vert + phong.frag (phong)" in ana["cpp_pairs"]


def test_pairing_from_the_cpp_and_the_unused_files(graded: dict[str, Any]) -> None:
    ben = _report(graded["out"], "ben.git")["origin"]
    phong = next(p for p in ben["programs"] if p["role"] == "phong")
    assert (phong["vertex"], phong["fragment"], phong["from"]) == (
        "Shaders/model.vert", "Shaders/model.frag", "App.cpp:4")
    assert ben["unused"] == ["Shaders/phong.frag"]
    assert "Shaders/phong.frag" in (graded["out"] / "ben.git" / "index.html").read_text()
    gus = _report(graded["out"], "gus")["origin"]
    assert {p["role"]: (p["vertex"], p["from"]) for p in gus["programs"]}["phong"] == (
        "ShaderSource/lit.vs", "Scene.cpp:12")
    hana = _report(graded["out"], "hana")["origin"]
    assert {p["role"]: p["fragment"] for p in hana["programs"]}["phong"] == \
        "shaders/phong_fragment.glsl"


def test_unreadable_repositories_say_why_in_one_finding(graded: dict[str, Any]) -> None:
    out = graded["out"]
    cem = _report(out, "cem")["findings"]
    assert len(cem) == 1 and "shallow clone" in cem[0]["message"]
    emil = _report(out, "emil")["findings"]
    assert emil[0]["message"].startswith("emil: no commit on main at or before the deadline")
    fay = _report(out, "fay")["findings"]
    assert "main.cpp:2" in fay[0]["message"] and "main.cpp:5" in fay[0]["message"]
    dana = _report(out, "dana")["findings"]
    assert len(dana) == 1 and dana[0]["code"] == "repo_error"


def test_history_shows_when_a_check_broke(graded: dict[str, Any]) -> None:
    out = graded["out"]
    hist = _report(out, "gus")["origin"]["history"]
    assert [c["subject"] for c in hist["commits"]] == ["cv6: phong works", "simplify specular"]
    assert [c["status"]["wrong_side"] for c in hist["commits"]] == ["pass", "fail"]
    assert any(e.startswith("wrong_side first passed at ") and "cv6: phong works" in e
               for e in hist["events"])
    assert any(e.startswith("wrong_side broke at ") and "simplify specular" in e
               for e in hist["events"])
    assert "History" in (out / "gus" / "index.html").read_text()
    ana = _report(out, "ana")["origin"]["history"]  # the late commit is not in it
    assert [c["subject"] for c in ana["commits"]] == ["cviko 6"]
    assert (out / "history" / "index.html").is_file()


def test_nothing_in_the_students_repositories_changed(graded: dict[str, Any]) -> None:
    klass = graded["klass"]
    assert {p.name: snapshot(p) for p in klass.iterdir()} == graded["before"]
    assert not (graded["out"] / ".trees").exists()  # the extracted trees are gone
    shutil.rmtree(graded["out"] / "history")
    assert sorted(p.name for p in graded["out"].iterdir()) == sorted(
        [*VERDICTS, "index.html", "summary.csv", "timing.json"])


def test_the_parent_keeps_no_pixels_of_a_graded_student(tmp_path: Path,
                                                        _gpu_session: Any) -> None:
    """Once a student's images are on disk the parent holds none of their pixels (a
    zero-length view would keep every image of the class alive)."""
    from datetime import datetime, timedelta, timezone

    from batchrender.grade.rubric import default_rubric_path, load_rubric
    from batchrender.grade.runner import grade_class
    from batchrender.grade.trees import at_deadline

    klass = tmp_path / "class"
    commit(klass / "ana", {**course_shaders("res/shaders/"), "src/Scene.cpp": ANA_CPP},
           "cviko 6", BEFORE)
    rubric = load_rubric(default_rubric_path())
    deadline = datetime(2024, 11, 5, 23, 59, tzinfo=timezone(timedelta(hours=1)))
    out = tmp_path / "out"
    ready, origins = at_deadline([("ana", klass / "ana")], deadline, rubric, out)
    results, _ = grade_class(ready, rubric, out, workers=1, origins=origins)
    images = [v for it in results[0].items for v in it.images.values()]
    assert images and results[0].score == 10
    assert all(v.size == 0 and v.base is None for v in images)
