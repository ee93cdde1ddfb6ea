"""Grading: the synthetic class gets exactly its expected findings, twice identically; the
sandbox, the limits, the rubric's validation and the image measures.

The class (tests/submissions/): ``correct`` (full marks), ``model_normals`` (normals through
the model matrix), ``leak`` (no wrong-side test), ``aspect43`` (its own projection, aspect
fixed at 4:3), ``broken`` (a syntax error), ``secret`` (a mesh at ../../secret), ``endless``
(a fragment shader loop that never ends). Each runs in its own worker process; the endless
one hits a short time limit.
"""

from __future__ import annotations

import json
import shutil
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import ROOT

from batchrender.grade import report
from batchrender.grade.probes import Shot, compare, erode, region
from batchrender.grade.results import CODES, SubmissionResult
from batchrender.grade.rubric import (
    Rubric,
    RubricError,
    Tolerance,
    default_rubric_path,
    load_rubric,
    validate_rubric,
    with_limits,
)

CLASS = ROOT / "tests" / "submissions"
SECRET = "TOP-SECRET-7f3a: the exam answers"
# seconds: a normal submission needs 2–6 s here on idle cores, up to 15 s on 2 cores shared
# by a dozen processes; the endless loop needs minutes
TIME_LIMIT = 30.0

#: student → {item: (status, {finding codes})}; submission-level findings under None
EXPECTED: dict[str, dict[str | None, tuple[str, set[str]]]] = {
    "correct": {},
    "model_normals": {"phong_diffuse": ("fail", {"mismatch"}),
                      "phong_specular": ("fail", {"mismatch"})},
    "leak": {"wrong_side": ("fail", {"leak"})},
    "aspect43": {"no_deform": ("fail", {"missing_input", "deform"})},
    # a shader that does not compile draws nothing: it does not count for its role
    "broken": {None: ("", {"compile_error"}), "models": ("fail", {"missing_role"}),
               **{i: ("not_run", set()) for i in ("phong_ambient", "phong_diffuse",
                                                  "phong_specular", "wrong_side",
                                                  "no_deform")}},
    "secret": {None: ("", {"unsafe_path"}),
               **{i: ("not_run", set()) for i in ("phong_ambient", "phong_diffuse",
                                                  "phong_specular", "wrong_side", "models",
                                                  "no_deform")}},
    "endless": {"phong_ambient": ("not_run", {"time_limit"}),
                **{i: ("not_run", set()) for i in ("phong_diffuse", "phong_specular",
                                                   "wrong_side", "no_deform")}},
}
SCORES = {"correct": 10, "model_normals": 6, "leak": 8, "aspect43": 8, "broken": 0,
          "secret": 0, "endless": 1}


def _copy_class(dst: Path) -> Path:
    """The class next to a secret two levels above each submission (``../../secret``)."""
    (dst / "secret").write_text(SECRET)
    shutil.copytree(CLASS, dst / "class")
    return dst / "class"


def _grade(subs_dir: Path, out: Path, rubric: Rubric, workers: int = 2) -> list[Any]:
    from batchrender.grade.runner import discover, grade_class

    results, _ = grade_class(discover(subs_dir), rubric, out, workers=workers,
                             rubric_name="lecture6.json")
    return results


@pytest.fixture(scope="module")
def graded(tmp_path_factory: pytest.TempPathFactory, _gpu_session: Any) -> dict[str, Any]:
    """The class graded twice (into two folders) with the default rubric."""
    base = tmp_path_factory.mktemp("grade")
    subs = _copy_class(base)
    rubric = with_limits(load_rubric(default_rubric_path()), seconds=TIME_LIMIT)
    out_a, out_b = base / "out_a", base / "out_b"
    results = _grade(subs, out_a, rubric)
    _grade(subs, out_b, rubric)
    return {"base": base, "out": out_a, "out_b": out_b, "results": results}


def _report(out: Path, student: str) -> dict[str, Any]:
    data: dict[str, Any] = json.loads((out / student / "report.json").read_text())
    return data


@pytest.mark.gl
@pytest.mark.parametrize("student", sorted(EXPECTED))
def test_each_submission_gets_exactly_its_findings(graded: dict[str, Any],
                                                   student: str) -> None:
    rep = _report(graded["out"], student)
    expected = EXPECTED[student]
    found = {None: {f["code"] for f in rep["findings"]}}
    for item in rep["items"]:
        found[item["id"]] = {f["code"] for f in item["findings"]}
        status, codes = expected.get(item["id"], ("pass", set()))
        assert item["status"] == status, (student, item)
        assert found[item["id"]] == codes, (student, item["id"], item["findings"])
        assert item["score"] == (item["points"] if status == "pass" else 0)
        assert {f["code"] for f in item["findings"]} <= set(CODES)
    assert found[None] == expected.get(None, ("", set()))[1], rep["findings"]
    assert rep["score"] == SCORES[student]
    assert rep["max"] == 10


@pytest.mark.gl
def test_evidence_numbers_and_images(graded: dict[str, Any]) -> None:
    out = graded["out"]
    correct = _report(out, "correct")
    assert correct["score"] == correct["max"] == 10
    for item in correct["items"][:3]:  # the three terms: agree within the tolerance
        m = item["measures"]
        assert m["signal_pixels"] > 0 and m["failing_fraction"] <= m["tolerance"]["budget"]
        assert m["flip_mean"] <= m["tolerance"]["flip_mean"]
        assert set(item["images"]) == {"submission", "reference", "difference",
                                       "side_by_side"}
        for f in item["images"].values():
            assert (out / "correct" / f).is_file()

    # model matrix for normals: the ambient term is right, diffuse and specular are not
    mn = {i["id"]: i for i in _report(out, "model_normals")["items"]}
    assert mn["phong_ambient"]["status"] == "pass"
    diffuse = mn["phong_diffuse"]["findings"][0]
    assert "the diffuse term differs" in diffuse["message"]
    assert diffuse["evidence"]["failing_fraction"] > 0.2
    assert diffuse["evidence"]["where"]["pixels"] == diffuse["evidence"]["failing_pixels"]
    assert "the specular term differs" in mn["phong_specular"]["findings"][0]["message"]
    # … and why: with the probe's scale made uniform the same shader agrees
    for item in ("phong_diffuse", "phong_specular"):
        f = mn[item]["findings"][0]
        assert f["evidence"]["agrees_with_uniform_scale"] is True
        assert "use the normal matrix, transpose(inverse(mat3(modelMatrix)))" in f["message"]
    strip = out / "model_normals" / mn["phong_diffuse"]["images"]["side_by_side"]
    from PIL import Image

    w, h = Image.open(strip).size
    assert (w, h) == (3 * 640 + 2 * report.GAP, 480)  # submission | reference | difference

    # the leak: how many pixels, where, how bright
    leak = next(i for i in _report(out, "leak")["items"] if i["id"] == "wrong_side")
    ev = leak["findings"][0]["evidence"]
    assert ev["leaking_pixels"] > 100 and ev["brightest"] > 100
    x0, y0, x1, y1 = ev["where"]["bbox"]
    assert 0 <= x0 < x1 < 320 and 0 <= y0 < y1 < 240
    assert "unlit" in leak["findings"][0]["message"]
    assert set(leak["images"]) == {"submission", "reference", "where", "side_by_side"}

    # 4:3: the vertex shaders that build their own projection, and the stretched bodies
    nd = next(i for i in _report(out, "aspect43")["items"] if i["id"] == "no_deform")
    missing = [f for f in nd["findings"] if f["code"] == "missing_input"]
    assert sorted(f["evidence"]["shader"] for f in missing) == ["constant.vert", "lit.vert"]
    assert all(f["evidence"]["missing"] == ["projectionMatrix"] for f in missing)
    assert "projectMatrix" in missing[0]["message"]  # the accepted names are listed
    deform = [f for f in nd["findings"] if f["code"] == "deform"]
    assert {f["evidence"]["object"] for f in deform} == {
        "constant-cube", "lambert-sphere", "phong-sphere", "blinn-sphere"}
    assert "1920x1080" in deform[0]["message"]
    assert set(nd["images"]) >= {"640x480", "1920x1080", "1080x1920", "800x800"}

    # the compile error names the student's file and line
    broken = _report(out, "broken")
    (ce,) = broken["findings"]
    assert ce["message"].startswith("phong.frag:22: error:"), ce  # the ';' missing on 21
    assert "/" not in ce["message"].split(":")[0]  # relative to the submission
    # the endless loop: stopped by the time limit while the first term was graded
    (tl,) = [f for i in _report(out, "endless")["items"] for f in i["findings"]]
    assert tl["item"] == "phong_ambient" and tl["evidence"]["seconds"] == TIME_LIMIT
    models = next(i for i in _report(out, "endless")["items"] if i["id"] == "models")
    assert models["status"] == "pass"  # graded before anything was rendered


@pytest.mark.gl
def test_the_secret_is_never_read(graded: dict[str, Any]) -> None:
    rep = _report(graded["out"], "secret")
    (f,) = rep["findings"]
    assert "meshes.loot.file" in f["message"] and "'../../secret'" in f["message"]
    for p in graded["out"].rglob("*"):
        if p.is_file():
            assert SECRET.encode() not in p.read_bytes(), p
    # nothing was written outside the output folders
    written = {p.relative_to(graded["base"]).parts[0] for p in graded["base"].iterdir()}
    assert written == {"secret", "class", "out_a", "out_b"}
    class_files = sorted(str(p.relative_to(graded["base"])) for p in
                         (graded["base"] / "class").rglob("*"))
    assert class_files == sorted("class/" + str(p.relative_to(CLASS))
                                 for p in CLASS.rglob("*"))


@pytest.mark.gl
def test_grading_twice_gives_identical_outputs(graded: dict[str, Any]) -> None:
    a, b = graded["out"], graded["out_b"]
    files_a = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    files_b = sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
    assert files_a == files_b
    for rel in files_a:
        if rel.name == "timing.json":
            continue  # the only file with timings
        assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel


@pytest.mark.gl
def test_summary_csv_and_timings(graded: dict[str, Any]) -> None:
    out = graded["out"]
    lines = (out / "summary.csv").read_text().splitlines()
    assert lines[0] == ("student,score,max,phong_ambient,phong_diffuse,phong_specular,"
                        "wrong_side,models,no_deform,findings")
    rows = {ln.split(",")[0]: ln.split(",") for ln in lines[1:]}
    assert sorted(rows) == sorted(EXPECTED)
    assert rows["correct"][1:9] == ["10", "10", "1", "2", "2", "2", "1", "2"]
    assert rows["leak"][6] == "0" and rows["leak"][-1] == "leak"
    timing = json.loads((out / "timing.json").read_text())
    by = {t["student"]: t for t in timing["submissions"]}
    assert by["endless"]["outcome"] == "time_limit"
    assert TIME_LIMIT <= by["endless"]["grading_s"] < TIME_LIMIT + 5
    assert by["correct"]["outcome"] == "graded"
    assert by["correct"]["peak_mib"] < load_rubric(default_rubric_path()).limits.memory_mb


# ---- the sandbox and the limits, each in its own small class ------------------------------------
def _variant(dst: Path, name: str, edit: Any = None) -> Path:
    d = dst / name
    shutil.copytree(CLASS / "correct", d)
    if edit:
        edit(d)
    return d


@pytest.mark.gl
def test_links_out_and_missing_inputs(tmp_path: Path, _gpu_session: Any) -> None:
    (tmp_path / "outside.frag").write_text((CLASS / "correct" / "phong.frag").read_text())
    subs = tmp_path / "class"
    subs.mkdir()

    def link_shader(d: Path) -> None:  # a shader that is a link out of the folder
        (d / "phong.frag").unlink()
        (d / "phong.frag").symlink_to("../../outside.frag")

    def include_out(d: Path) -> None:  # an #include that climbs out
        text = (d / "lambert.frag").read_text().replace(
            "out vec4 fragColor;", '#include "../../outside.frag"\nout vec4 fragColor;')
        (d / "lambert.frag").write_text(text)

    def hard_coded(d: Path) -> None:  # h = 40 in the shader instead of the uniform
        text = (d / "phong.frag").read_text().replace(
            "materialShininess)", "40.0)").replace("uniform float materialShininess;\n", "")
        (d / "phong.frag").write_text(text)

    def blinn_in_phong(d: Path) -> None:  # Blinn's half vector in the Phong shader
        text = (d / "phong.frag").read_text().replace("dot(R, V)", "dot(N, normalize(L + V))")
        (d / "phong.frag").write_text(text)

    _variant(subs, "link_shader", link_shader)
    _variant(subs, "include_out", include_out)
    _variant(subs, "hard_coded", hard_coded)
    _variant(subs, "blinn_in_phong", blinn_in_phong)
    (subs / "linked_folder").symlink_to(tmp_path / "class" / "hard_coded")
    out = tmp_path / "out"
    rubric = with_limits(load_rubric(default_rubric_path()), seconds=30)
    _grade(subs, out, rubric)

    rep = _report(out, "link_shader")
    assert [f["code"] for f in rep["findings"]] == ["unsafe_path"]
    assert "materials.shiny.shader.fragment" in rep["findings"][0]["message"]
    assert "through a link" in rep["findings"][0]["message"]
    rep = _report(out, "include_out")
    assert [f["code"] for f in rep["findings"]] == ["unsafe_path"]
    assert "lambert.frag" in rep["findings"][0]["message"]
    assert "#include" in rep["findings"][0]["message"]
    assert [f["code"] for f in _report(out, "linked_folder")["findings"]] == ["unsafe_path"]

    # a shininess written into the shader (40, as the lecture asks) is graded as written:
    # its image is fitted, and the fit finds the lecture's h
    rep = _report(out, "hard_coded")
    by = {i["id"]: i for i in rep["items"]}
    assert all(by[i]["status"] == "pass" and not by[i]["findings"] for i in by), by
    model = by["phong_specular"]["measures"]["fitted"]
    assert abs(model["shininess"] - 40) <= 2 and model["specular"] == pytest.approx(
        [1, 1, 1], abs=0.02)
    assert by["phong_specular"]["measures"]["unexplained_pixels"] == 0

    # a wrong specular that is not about the normals gets no hint about the normal matrix
    by = {i["id"]: i for i in _report(out, "blinn_in_phong")["items"]}
    (f,) = by["phong_specular"]["findings"]
    assert f["code"] == "mismatch" and f["evidence"]["agrees_with_uniform_scale"] is False
    assert "normal matrix" not in f["message"]
    assert by["phong_diffuse"]["status"] == by["phong_ambient"]["status"] == "pass"


@pytest.mark.gl
def test_memory_and_triangle_limits(tmp_path: Path, _gpu_session: Any) -> None:
    subs = tmp_path / "class"
    subs.mkdir()

    def mesh(bands: int, segments: int) -> Any:
        def edit(d: Path) -> None:
            scene = json.loads((d / "scene.json").read_text())
            scene["meshes"]["ball"] = {"builtin": "sphere", "bands": bands,
                                       "segments": segments}
            (d / "scene.json").write_text(json.dumps(scene))
        return edit

    _variant(subs, "huge", mesh(1024, 2048))  # 3 × 4.19 M triangles: over the 12 M limit
    _variant(subs, "greedy", mesh(800, 1600))  # 3 × 2.56 M triangles: allowed, beyond 1000 MiB
    _variant(subs, "fine")
    rubric = load_rubric(default_rubric_path())
    rubric = rubric.model_copy(update={"limits": rubric.limits.model_copy(
        update={"triangles": 12_000_000, "memory_mb": 1000, "seconds": 60})})
    out = tmp_path / "out"
    _grade(subs, out, rubric)
    huge = _report(out, "huge")
    assert [f["code"] for f in huge["findings"]] == ["limit_triangles"]
    assert huge["findings"][0]["evidence"]["triangles"] == 3 * 2 * 2048 * 1023 + 12  # + cube
    greedy = _report(out, "greedy")
    codes = [f["code"] for f in greedy["findings"]]
    assert codes == ["memory_limit"], greedy["findings"]
    assert all(i["status"] == "not_run" or i["id"] == "models" for i in greedy["items"])
    assert _report(out, "fine")["score"] == 10  # the rest go on


# ---- the command line ---------------------------------------------------------------------------
@pytest.mark.gl
def test_cli_grade(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                   _gpu_session: Any) -> None:
    from batchrender import cli

    subs = tmp_path / "class"
    subs.mkdir()
    shutil.copytree(CLASS / "correct", subs / "alice")
    out = tmp_path / "grades"
    assert cli.main(["grade", str(subs), "--out", str(out), "--workers", "1"]) == 0
    printed = capsys.readouterr().out
    assert "alice: 10/10" in printed and "summary.csv" in printed
    assert (out / "alice" / "report.json").is_file() and (out / "index.html").is_file()
    assert cli.main(["grade", str(tmp_path / "nope")]) == 2
    bad = tmp_path / "bad.json"
    bad.write_text('{"rubric": 1, "title": "x", "itmes": []}')
    assert cli.main(["grade", str(subs), "--rubric", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.json" in err and "'itmes'" in err and "did you mean 'items'" in err
    assert cli.main(["grade", str(subs), "--time-limit", "-1"]) == 2
    assert "--time-limit" in capsys.readouterr().err


# ---- rubrics ----------------------------------------------------------------------------------
def _default_data() -> dict[str, Any]:
    data: dict[str, Any] = json.loads(default_rubric_path().read_text())
    return data


def test_default_rubric_encodes_the_three_checks() -> None:
    r = load_rubric(default_rubric_path())
    assert default_rubric_path() == ROOT / "rubrics" / "lecture6.json"
    assert [i.check for i in r.items] == ["match", "match", "match", "no_leak",
                                          "scene_shaders", "no_deform"]
    assert r.max_points == 10
    four = r.probe_scene("four_spheres")
    assert four.materials["probe"].shininess == 40 and len(four.objects) == 4
    assert all(li.position == (0.0, 0.0, 0.0) for li in four.lights)
    assert r.probe_scene("wrong_side").materials["probe"].shininess == 1
    assert "projectMatrix" in r.alias_table()["projectionMatrix"]
    assert r.alias_table()["objectId"] == ("objectId",)  # the id pass keeps its uniform


@pytest.mark.parametrize(("edit", "expected"), [
    (lambda d: d["items"][0].update(probe="four_sphere"),
     "items[0]: unknown probe 'four_sphere'"),
    (lambda d: d["items"][1]["tolerance"].update(pixels=3),
     "items[1].tolerance: unknown key 'pixels' (did you mean 'pixel'?)"),
    (lambda d: d["items"][3].update(check="no_leaks"), "items[3]: expected \"check\""),
    (lambda d: d["probes"]["wrong_side"]["camera"].update(fov_y=190),
     "probes.wrong_side.camera.fov_y: must be < 180"),
    (lambda d: d["probes"]["wrong_side"]["materials"]["probe"].update(
        shader={"vertex": "a.vert", "fragment": "a.frag"}),
     "probes.wrong_side.materials.probe.shader: a probe names a built-in shader"),
    (lambda d: d["items"][5].update(requires=["projektionMatrix"]),
     "items[5].requires[0]: expected"),
    (lambda d: d["submission"].update(scene="../scene.json"),
     "submission.scene: must stay inside"),
    (lambda d: d["items"].append(dict(d["items"][0])), "items[6].id: item ids must be unique"),
])
def test_rubric_errors_name_file_and_path(edit: Any, expected: str) -> None:
    data = _default_data()
    edit(data)
    with pytest.raises(RubricError) as e:
        validate_rubric(data, "mine.json")
    assert f"mine.json: {expected}" in str(e.value)


def test_rubric_in_toml(tmp_path: Path) -> None:
    toml = tmp_path / "small.toml"
    toml.write_text(textwrap.dedent("""
        rubric = 1
        title = "Only the scene"
        [limits]
        seconds = 20
        [[items]]
        id = "models"
        check = "scene_shaders"
        title = "Four bodies, four shaders"
        points = 3
        own_shaders = false
    """))
    r = load_rubric(toml)
    assert r.limits.seconds == 20 and r.items[0].points == 3
    assert r.items[0].own_shaders is False  # type: ignore[union-attr]
    (tmp_path / "bad.toml").write_text("rubric = 1\ntitle = 'x'\n[[items]]\nid = 'A'\n")
    with pytest.raises(RubricError, match=r"bad.toml: items\[0\]"):
        load_rubric(tmp_path / "bad.toml")
    (tmp_path / "broken.json").write_text('{"rubric": 1, "rubric": 1}')
    with pytest.raises(RubricError, match="duplicate key"):
        load_rubric(tmp_path / "broken.json")
    # non-finite numbers are refused with their JSON path, whichever format carries them
    shipped = json.loads((ROOT / "rubrics" / "lecture6.json").read_text())
    text = json.dumps(shipped).replace('"points": 2', '"points": NaN', 1)
    (tmp_path / "nan.json").write_text(text)
    with pytest.raises(RubricError, match=r"nan.json: items\[\d\]\.points: NaN is not valid"):
        load_rubric(tmp_path / "nan.json")
    (tmp_path / "big.json").write_text(text.replace("NaN", "1e400"))
    with pytest.raises(RubricError, match=r"big.json: items\[\d\]\.points: number 1e400"):
        load_rubric(tmp_path / "big.json")
    (tmp_path / "inf.toml").write_text(toml.read_text().replace("points = 3", "points = inf"))
    with pytest.raises(RubricError, match=r"inf.toml: items\[0\]\.points"):
        load_rubric(tmp_path / "inf.toml")


# ---- the image measures, on hand-made images ------------------------------------------------
def _shot(rgb: np.ndarray, covered: np.ndarray | None = None) -> Shot:
    return Shot(rgb.astype(np.uint8), covered if covered is not None
                else np.ones(rgb.shape[:2], bool))


def test_a_missing_highlight_fails_although_it_is_small() -> None:
    """The budget counts the pixels where the term shows, not every covered pixel: a
    specular-only probe's highlight of 40 pixels among 10 000 must not pass when absent."""
    ref = np.zeros((100, 100, 3))
    ref[10:14, 10:20] = 200  # the highlight: 40 pixels
    tol = Tolerance()  # 16 levels, 2 % of the signal, FLIP 0.13
    missing = compare(_shot(np.zeros_like(ref)), _shot(ref), tol)
    assert missing.covered == 10_000 and missing.signal == 40 and missing.failing == 40
    assert not missing.shading_ok  # 40 of 10 000 covered pixels would be within 2 %
    same = compare(_shot(ref), _shot(ref), tol)
    assert same.ok and same.failing == 0 and same.flip_mean == 0.0
    near = compare(_shot(ref + 2), _shot(ref), tol)  # 2 levels everywhere: a rounding
    assert near.failing == 0 and near.signal == 40 and near.shading_ok
    dim = ref.copy()
    dim[10:14, 10:20] = 170  # the highlight 30 levels too dark
    off = compare(_shot(dim), _shot(ref), tol)
    assert off.failing == 40 and off.max_difference == 30 and not off.shading_ok


def test_geometry_is_judged_on_the_silhouettes() -> None:
    rgb = np.full((50, 50, 3), 100)
    a = np.zeros((50, 50), bool)
    a[10:30, 10:30] = True  # 400 pixels
    b = np.zeros_like(a)
    b[10:30, 11:31] = True  # moved by one column: 20 + 20 pixels differ
    c = compare(_shot(rgb, b), _shot(rgb, a), Tolerance(coverage=0.02))
    assert c.coverage_diff == 40 and c.coverage_fraction == pytest.approx(40 / 420)
    assert not c.geometry_ok and c.shading_ok
    assert compare(_shot(rgb, b), _shot(rgb, a), Tolerance(coverage=0.1)).geometry_ok


def test_uniform_scales_keep_the_volume_and_the_rest() -> None:
    from batchrender.grade.probes import uniform_scales

    data = {"objects": [
        {"transform": [{"translate": [1, 2, 3]}, {"scale": [1, 0.6, 1]}],
         "children": [{"transform": [{"scale": [-2, 4, 1]}, {"scale": 3}]}]},
        {"transform": [{"scale": [2, 2, 2]}]}]}
    u = uniform_scales(data)
    assert u is not None and data["objects"][0]["transform"][1]["scale"] == [1, 0.6, 1]
    assert u["objects"][0]["transform"][0] == {"translate": [1, 2, 3]}
    assert u["objects"][0]["transform"][1]["scale"] == pytest.approx(0.6 ** (1 / 3))
    assert u["objects"][0]["children"][0]["transform"] == [{"scale": pytest.approx(-2.0)},
                                                          {"scale": 3}]  # mirrored stays so
    assert u["objects"][1] == data["objects"][1]  # already uniform
    assert uniform_scales({"objects": [{"transform": [{"scale": 2}]}]}) is None


def test_erode_and_region() -> None:
    m = np.zeros((7, 9), bool)
    m[1:6, 2:8] = True
    e = erode(m, 1)
    assert e.sum() == 3 * 4 and e[2:5, 3:7].all()
    assert erode(np.ones((3, 3), bool), 1).sum() == 1  # the border touches the unset outside
    assert region(e) == {"pixels": 12, "bbox": [3, 2, 6, 4], "centroid": [4.5, 3.0]}
    assert region(np.zeros((2, 2), bool)) == {"pixels": 0}


def test_strip_and_class_page_without_gl(tmp_path: Path) -> None:
    imgs = [np.full((4, 5, 3), 10, np.uint8), np.full((6, 3, 3), 200, np.uint8)]
    s = report.strip(imgs)
    assert s.shape == (6, 5 + report.GAP + 3, 3)
    assert (s[:4, :5] == 10).all() and (s[:, 5 + report.GAP:] == 200).all()
    assert (s[4:, :5] == 64).all()  # the ground under the shorter image
    rubric = load_rubric(default_rubric_path())
    page = report.class_page([SubmissionResult("o'neil <b>", "o'neil <b>")], rubric, "r.json")
    assert "o&#x27;neil &lt;b&gt;" in page and "<b>" not in page.split("<tbody>")[1]
    assert "http" not in page  # nothing is fetched
