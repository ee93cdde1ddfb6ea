"""Files as students have them (issue 12): the extensions they use, one file with ``#type``
sections split into its stages (errors at the file's own lines), bytes that are not UTF-8,
role words matched loosely, a folder without ``scene.json`` paired by role and graded in the
rubric's scene; and the defects: messages the same from a relative and an absolute
SUBMISSIONS_DIR, Mesa's preprocessor errors at file:line, a not_run reason naming the stage
and file that failed, folders starting with '.' said to be skipped.

Every expected value below is worked out by hand from the files written here (line numbers
counted in the literal texts), not taken from a run.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import HANG_S, ROOT

from batchrender import api
from batchrender.errors import ShaderError
from batchrender.glsl import CompileError, ProgramSpec, expand, map_log
from batchrender.grade import files
from batchrender.grade.files import ShaderFile, pair, role_of, stage_of
from batchrender.grade.graders import Context, material_role
from batchrender.grade.rubric import default_rubric_path, load_rubric
from batchrender.scene import Material

CORRECT = ROOT / "tests" / "submissions" / "correct"
RUBRIC = load_rubric(default_rubric_path())

#: a one-file program in an engine's convention; the line numbers below count these lines
SECTIONED = """\
// one file, two stages (an engine's convention)
#type vertex
#version 330 core
layout(location = 0) in vec3 position;
uniform mat4 modelMatrix;
uniform mat4 viewMatrix;
uniform mat4 projectionMatrix;
void main() {
    gl_Position = projectionMatrix * viewMatrix * modelMatrix * vec4(position, 1.0);
}

#type fragment
#version 330 core
uniform vec3 materialColor;
out vec4 fragColor;
void main() {
    fragColor = vec4(materialColor, 1.0);
}
"""
LINE_OF_GL_POSITION = 9  # the vertex section's statement
LINE_OF_FRAG_COLOR = 17  # the fragment section's statement


def write(d: Path, name: str, text: str | bytes) -> Path:
    p = d / name
    p.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text)
    return p


# ---- #type sections (no GL) ----------------------------------------------------------------
def test_type_sections_split_into_stages_keeping_line_numbers(tmp_path: Path) -> None:
    f = write(tmp_path, "unlit.shader", SECTIONED)
    vs = expand(f, (("LIGHTS", 1),), tmp_path, stage="vertex")
    fs = expand(f, (("LIGHTS", 1),), tmp_path, stage="fragment")
    # the vertex section: lines 1-2 empty, #version on line 3, the defines, "#line 4 0",
    # lines 4-10 as they are, and lines 11-18 (the rest) empty
    assert vs.text.split("\n") == [
        "", "", "#version 330 core", "#define LIGHTS 1", "#line 4 0",
        "layout(location = 0) in vec3 position;", "uniform mat4 modelMatrix;",
        "uniform mat4 viewMatrix;", "uniform mat4 projectionMatrix;", "void main() {",
        "    gl_Position = projectionMatrix * viewMatrix * modelMatrix * vec4(position, 1.0);",
        "}", "", "", "", "", "", "", "", "", ""]
    # the fragment section: lines 1-12 empty, #version on line 13, "#line 14 0", 14-18
    assert fs.text.split("\n") == [""] * 12 + [
        "#version 330 core", "#define LIGHTS 1", "#line 14 0",
        "uniform vec3 materialColor;", "out vec4 fragColor;", "void main() {",
        "    fragColor = vec4(materialColor, 1.0);", "}", ""]
    assert (vs.stage, fs.stage, vs.files, fs.files) == ("vertex", "fragment", (f,), (f,))


def test_shader_markers_and_what_is_refused(tmp_path: Path) -> None:
    cherno = write(tmp_path, "basic.glsl", SECTIONED.replace("#type vertex", "#shader vertex")
                   .replace("#type fragment", "#shader fragment"))
    assert expand(cherno, (), tmp_path, stage="fragment").text.split("\n")[12] == \
        "#version 330 core"
    geometry = write(tmp_path, "g.glsl", SECTIONED.replace("#type fragment", "#type geometry"))
    with pytest.raises(ShaderError) as e:
        expand(geometry, (), tmp_path, stage="vertex")
    assert str(e.value).startswith(f"{geometry}:12: section '#type geometry': only vertex "
                                   "and fragment")
    only_vertex = write(tmp_path, "v.glsl", SECTIONED.split("#type fragment")[0])
    with pytest.raises(ShaderError) as e:
        expand(only_vertex, (), tmp_path, stage="fragment")
    assert str(e.value) == (f"{only_vertex}: a one-file program with '#type vertex'; it needs "
                            "a '#type fragment' section")
    no_version = write(tmp_path, "n.glsl", SECTIONED.replace("#version 330 core\nuniform vec3",
                                                             "uniform vec3"))
    with pytest.raises(ShaderError) as e:
        expand(no_version, (), tmp_path, stage="fragment")
    assert str(e.value).startswith(f"{no_version}:12: no #version line in its fragment "
                                   "section")


# ---- #type sections and bytes (GL) ---------------------------------------------------------
@pytest.mark.gl
@pytest.mark.parametrize(("stage", "line", "old", "new"), [
    ("vertex", LINE_OF_GL_POSITION, "projectionMatrix * view", "projectionMatrx * view"),
    ("fragment", LINE_OF_FRAG_COLOR, "vec4(materialColor, 1.0)", "vec4(materalColor, 1.0)"),
])
def test_an_error_on_line_n_of_a_sectioned_file_is_file_n(gpu: Any, tmp_path: Path, stage: str,
                                                          line: int, old: str,
                                                          new: str) -> None:
    text = SECTIONED.replace(old, new)
    assert new in text.splitlines()[line - 1]  # the deliberate error is on that line
    f = write(tmp_path, "unlit.shader", text)
    with pytest.raises(CompileError) as e:
        gpu.program(ProgramSpec(f, f, (), tmp_path))
    msg = str(e.value)
    assert msg.startswith(f"{f}:{line}: error: "), msg
    assert "undeclared" in msg
    assert (e.value.stage, e.value.file) == (stage, f)


def _one_sphere(vertex: str, fragment: str) -> dict[str, Any]:
    return {"version": 1,
            "camera": {"eye": [0, 0, 4], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 60,
                       "near": 0.1, "far": 100},
            "lights": [{"type": "point", "position": [2, 3, 4]}],
            "meshes": {"ball": {"builtin": "sphere"}},
            "materials": {"m": {"shader": {"vertex": vertex, "fragment": fragment},
                                "color": [0.2, 0.6, 1.0], "ambient": 0.1, "diffuse": 1.0,
                                "specular": 1.0, "shininess": 40}},
            "objects": [{"name": "ball", "mesh": "ball", "material": "m"}],
            "render": {"sizes": ["96x72"]}}


@pytest.mark.gl
def test_cp1252_comments_compile_and_render_like_the_utf8_twin(gpu: Any,
                                                               tmp_path: Path) -> None:
    shutil.copy(CORRECT / "lit.vert", tmp_path / "lit.vert")
    utf8 = (CORRECT / "phong.frag").read_text(encoding="utf-8")
    comment = "// svetlo – tady… (Czech: the light is here)\n"
    lines = utf8.splitlines(keepends=True)
    twin = "".join([lines[0], comment, *lines[1:]])  # after #version: it must be read there
    write(tmp_path, "utf8.frag", twin.encode("utf-8"))
    cp1252 = twin.encode("cp1252")  # "–" is 0x96, "…" 0x85 (latin-1's NEL), "·" 0xB7
    assert b"\x96" in cp1252 and b"\x85" in cp1252 and b"\xb7" in cp1252
    with pytest.raises(UnicodeDecodeError):
        cp1252.decode("utf-8")
    write(tmp_path, "cp1252.frag", cp1252)
    a, b = (api.render(_one_sphere("lit.vert", name), [(96, 72)], gpu=gpu,
                       base_dir=tmp_path)[0] for name in ("utf8.frag", "cp1252.frag"))
    assert a.rgb.max() > 100  # the sphere is lit
    assert np.array_equal(a.rgb, b.rgb)
    # and the one-file program renders as its two files do
    sectioned = "#type vertex\n" + (CORRECT / "lit.vert").read_text() + "#type fragment\n" \
        + utf8
    write(tmp_path, "phong.shader", sectioned)
    c = api.render(_one_sphere("phong.shader", "phong.shader"), [(96, 72)], gpu=gpu,
                   base_dir=tmp_path)[0]
    assert np.array_equal(a.rgb, c.rgb)


@pytest.mark.gl
def test_a_byte_order_mark_is_dropped(gpu: Any, tmp_path: Path) -> None:
    write(tmp_path, "lit.vert", b"\xef\xbb\xbf" + (CORRECT / "lit.vert").read_bytes())
    write(tmp_path, "phong.frag", (CORRECT / "phong.frag").read_text().encode("utf-16"))
    gpu.program(ProgramSpec(tmp_path / "lit.vert", tmp_path / "phong.frag", (), tmp_path))


# ---- preprocessor errors ---------------------------------------------------------------------
def test_map_log_maps_mesa_preprocessor_errors() -> None:
    a, b = Path("phong.frag"), Path("lib/light.glsl")
    log = ("GLSL Compiler failed\n\nfragment_shader\n===============\n"
           "0:2(1): preprocessor error: #version must appear on the first line\n"
           "1:10000003(1): preprocessor error: #error boom\n\n")
    assert map_log(log, (a, b)) == [
        "phong.frag:2: preprocessor error: #version must appear on the first line",
        "lib/light.glsl:3: preprocessor error: #error boom"]


@pytest.mark.gl
def test_version_twice_is_a_preprocessor_error_at_its_line(gpu: Any, tmp_path: Path) -> None:
    vs = write(tmp_path, "lit.vert", (CORRECT / "lit.vert").read_text())
    fs = write(tmp_path, "twice.frag", "#version 330 core\n#version 330 core\n"
               "out vec4 fragColor;\nvoid main() { fragColor = vec4(1.0); }\n")
    with pytest.raises(CompileError) as e:
        gpu.program(ProgramSpec(vs, fs, (("LIGHTS", 1),), tmp_path))
    assert str(e.value).startswith(f"{fs}:2: preprocessor error: "), str(e.value)
    assert e.value.stage == "fragment"


# ---- stages and roles (no GL) ----------------------------------------------------------------
@pytest.mark.parametrize(("rel", "text", "stage"), [
    ("lit.vs", "", "vertex"), ("a.vsh", "", "vertex"), ("phong.fs", "", "fragment"),
    ("x.fsh", "", "fragment"), ("x.frag", "", "fragment"),
    ("phong.shader", SECTIONED, "both"), ("lamb.txt", SECTIONED, "both"),
    ("phong_vs.glsl", "#version 330 core\nvoid main() {}\n", "vertex"),
    ("phong.frag.glsl", "#version 330 core\nvoid main() {}\n", "fragment"),
    ("phongVert.txt", "#version 330 core\nvoid main() {}\n", "vertex"),
    ("common.glsl", "#version 330 core\nvoid main() { gl_Position = vec4(0.0); }\n", "vertex"),
    ("common.glsl", "#version 330 core\n// gl_Position = x;\nout vec4 c;\nvoid main() {}\n",
     "fragment"),
    ("notes.txt", "remember: gl_Position = P V M p\n", None),  # no #version: not a shader
    ("light.glsl", "#version 330 core\nfloat f() { return 1.0; }\n", None),  # an #include
])
def test_stage_of_a_file(rel: str, text: str, stage: str | None) -> None:
    assert stage_of(rel, text) == stage


@pytest.mark.parametrize(("name", "role"), [
    ("lamb", "lambert"), ("Lambertian", "lambert"), ("diffuse", "lambert"),
    ("lambert", "lambert"), ("bling", "blinn"), ("blin", "blinn"), ("BlinnPhong", "blinn"),
    ("blinn_phong", "blinn"), ("blinn-phong", "blinn"), ("basic", "constant"),
    ("flat", "constant"), ("unlit", "constant"), ("color", "constant"),
    ("Colour", "constant"), ("const", "constant"), ("phong", "phong"), ("specular", "phong"),
    # a role's own name beats a word that only describes one
    ("phong_color", "phong"), ("basic_lambert", "lambert"), ("diffuse_blinn", "blinn"),
    ("lit", None), ("shader", None), ("main", None),
])
def test_role_words(name: str, role: str | None) -> None:
    assert role_of([name], RUBRIC) == role


def test_material_role_reads_fragment_then_vertex_then_material_name() -> None:
    def role(vertex: str, fragment: str, material: str) -> str | None:
        m = Material.model_validate({"shader": {"vertex": vertex, "fragment": fragment}})
        return material_role(material, m, RUBRIC)[0]

    assert role("phong.vert", "basic.frag", "shiny") == "constant"  # the fragment decides
    assert role("bling.vs", "shader.fs", "x") == "blinn"
    assert role("lit.vs", "shader.fs", "lamb_material") == "lambert"
    assert role("lit.vs", "shader.fs", "m1") is None


def test_pairing_by_role() -> None:
    def f(rel: str, stage: str) -> ShaderFile:
        return ShaderFile(rel, stage, role_of([files._stem(rel)], RUBRIC))

    # a lone vertex shader serves every role; a one-file program is a program of its own
    got = pair([f("basic.fs", "fragment"), f("bling.fs", "fragment"), f("extra.fs", "fragment"),
                f("lit.vs", "vertex"), f("phong.shader", "both"), f("phong2.fs", "fragment")],
               RUBRIC)
    assert got.programs == {"constant": ("lit.vs", "basic.fs"), "blinn": ("lit.vs", "bling.fs"),
                            "phong": ("phong.shader", "phong.shader")}  # "." sorts before "2"
    assert got.extra == {"phong": ["phong2.fs"]} and got.unnamed == ["extra.fs"]
    # several vertex shaders: the one of the same name, of the same role, the one without
    got = pair([f("constant.vert", "vertex"), f("constant.frag", "fragment"),
                f("lit.vert", "vertex"), f("phong.frag", "fragment"),
                f("lamb.frag", "fragment"), f("blinn_vs.glsl", "vertex"),
                f("blinn_fs.glsl", "fragment")], RUBRIC)
    assert got.programs == {"constant": ("constant.vert", "constant.frag"),
                            "lambert": ("lit.vert", "lamb.frag"),
                            "blinn": ("blinn_vs.glsl", "blinn_fs.glsl"),
                            "phong": ("lit.vert", "phong.frag")}
    # two vertex shaders that both name a role, and a fragment of a third: nothing to pair
    got = pair([f("constant.vert", "vertex"), f("phong.vert", "vertex"),
                f("lamb.frag", "fragment")], RUBRIC)
    assert got.programs == {} and got.unpaired == ["lamb.frag"]


def test_the_rubric_scene_fits_the_narrowest_frame() -> None:
    data = files.rubric_scene(RUBRIC, {"constant": ("v", "a"), "lambert": ("v", "b"),
                                       "blinn": ("v", "c"), "phong": ("v", "d")})
    # four_spheres: eye (0, 8, 0) over the target, fov 60°: half-height 8·tan 30° = 4.6188;
    # the narrowest frame 1080x1920 (0.5625): half-width 2.5981; 60 % of it is 1.5588, a
    # 2×2 grid of cells 1.5588 wide, centres ±0.7794, radius 0.35 · 1.5588 = 0.5456
    at = [o["transform"][0]["translate"] for o in data["objects"]]
    assert [o["name"] for o in data["objects"]] == ["constant", "lambert", "blinn", "phong"]
    assert np.allclose(at, [[-0.7794, 0, -0.7794], [0.7794, 0, -0.7794],
                            [-0.7794, 0, 0.7794], [0.7794, 0, 0.7794]], atol=1e-4)
    assert {o["transform"][1]["scale"] for o in data["objects"]} == {0.5456}
    assert data["materials"]["phong"] == {"color": [0.2, 0.6, 1.0], "ambient": 0.1,
                                          "diffuse": 1.0, "specular": 1.0, "shininess": 40,
                                          "shader": {"vertex": "v", "fragment": "d"}}


# ---- messages name files the same way from every path ----------------------------------------
def test_folder_prefixes_are_stripped_longest_first_at_path_boundaries(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    for k in range(16):  # set order used to vary with the names' hashes: try many names
        rel = Path("class") / f"student{k}"
        absolute = tmp_path / rel
        ctx = Context(RUBRIC, None, None, rel)  # type: ignore[arg-type]
        assert ctx.text(f"{absolute}/phong.frag:21: error: x") == "phong.frag:21: error: x"
        assert ctx.text(f"{rel}/lit.vert:3: error: y") == "lit.vert:3: error: y"
        assert ctx.text(f"in {absolute}: z") == "in .: z"
        # a longer name, or the folder inside another path, is not this folder
        assert ctx.text(f"{absolute}0/a.frag") == f"{absolute}0/a.frag"
        assert ctx.text(f"/elsewhere/{rel}/a.frag") == f"/elsewhere/{rel}/a.frag"
    assert Context(RUBRIC, None, None, Path()).text(  # type: ignore[arg-type]
        f"{tmp_path}/a.frag: ends. here") == "a.frag: ends. here"


# ---- a class in the students' styles, graded from a relative and an absolute path -----------
def _make_class(base: Path) -> Path:
    c = base / "class"
    # only shaders, no scene.json: a lone vertex shader, fragments named by role, a stray file
    paired = c / "paired"
    shutil.copy(CORRECT / "lit.vert", write(paired, "lit.vs", ""))
    for src, dst in (("phong.frag", "phong.fs"), ("lambert.frag", "lamb.fs"),
                     ("constant.frag", "basic.fs"), ("blinn.frag", "bling.fs"),
                     ("phong.frag", "extra.fs")):
        shutil.copy(CORRECT / src, write(paired, dst, ""))
    write(paired, "notes.txt", "my notes, not a shader\n")
    # the brief's case: lit.vs + phong.fs alone
    lone = c / "lone"
    shutil.copy(CORRECT / "lit.vert", write(lone, "lit.vs", ""))
    shutil.copy(CORRECT / "phong.frag", write(lone, "phong.fs", ""))
    # a one-file program in a subfolder whose fragment section has an error (line 43)
    vert = (CORRECT / "lit.vert").read_text().splitlines()
    frag = (CORRECT / "phong.frag").read_text().splitlines()
    assert frag[20] == "    vec3 V = normalize(cameraPosition - worldPosition);"
    frag[20] = "    vec3 V = normalize(cameraPos - worldPosition);"  # undeclared
    # line 1 "#type vertex", 2-21 lit.vert (20 lines), 22 "#type fragment", then phong.frag:
    # its line 21 is the file's line 22 + 21 = 43
    write(c / "typed", "shaders/phong.glsl",
          "\n".join(["#type vertex", *vert, "#type fragment", *frag]) + "\n")
    # a scene.json whose shared vertex shader does not compile: line 18 loses its ';', so
    # the driver stops at line 19's first token
    vbroken = shutil.copytree(CORRECT, c / "vbroken")
    lit = (vbroken / "lit.vert").read_text().splitlines()
    assert lit[17].startswith("    worldNormal = ") and lit[17].endswith(";")
    lit[17] = lit[17][:-1]
    (vbroken / "lit.vert").write_text("\n".join(lit) + "\n")
    # hidden: not graded, but said
    shutil.copytree(CORRECT, c / ".backup")
    return c


def _grade_cli(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "batchrender", "grade", *args,
                           "--workers", "2", "--time-limit", "20"], cwd=cwd, env=env,
                          capture_output=True, text=True, check=False, timeout=HANG_S)


@pytest.fixture(scope="module")
def graded(tmp_path_factory: pytest.TempPathFactory, _gpu_session: Any) -> dict[str, Any]:
    """The class graded twice: ``class`` from its parent folder (relative paths), and by
    its absolute path from elsewhere."""
    base = tmp_path_factory.mktemp("files")
    subs = _make_class(base)
    rel = _grade_cli(["class", "--out", "out_rel"], base)
    absolute = _grade_cli([str(subs), "--out", str(base / "out_abs")], ROOT)
    return {"base": base, "rel": rel, "abs": absolute}


def _report(graded: dict[str, Any], student: str) -> dict[str, Any]:
    data: dict[str, Any] = json.loads((graded["base"] / "out_abs" / student /
                                       "report.json").read_text())
    return data


def _items(rep: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return {i["id"]: i for i in rep["items"]}


@pytest.mark.gl
@pytest.mark.slow
def test_relative_and_absolute_submissions_dir_give_identical_bytes(
        graded: dict[str, Any]) -> None:
    assert graded["rel"].returncode == 0, graded["rel"].stderr
    assert graded["abs"].returncode == 0, graded["abs"].stderr
    a, b = graded["base"] / "out_rel", graded["base"] / "out_abs"
    names = sorted(str(p.relative_to(a)) for p in a.rglob("*") if p.is_file())
    assert names == sorted(str(p.relative_to(b)) for p in b.rglob("*") if p.is_file())
    assert "paired/report.json" in names and "vbroken/report.json" in names
    different = [n for n in names if n != "timing.json"
                 and (a / n).read_bytes() != (b / n).read_bytes()]
    assert different == []
    for n in names:  # and no message names a folder of this machine
        if n.endswith(".json") and n != "timing.json":
            assert str(graded["base"]) not in (a / n).read_text(), n


@pytest.mark.gl
@pytest.mark.slow
def test_folders_starting_with_a_dot_are_said_to_be_skipped(graded: dict[str, Any]) -> None:
    for run in (graded["rel"], graded["abs"]):
        assert "skipped 1 folder whose name starts with '.': .backup" in run.stderr
        last = run.stdout.strip().splitlines()[-1]
        assert last.startswith("graded 4 submissions; 0 hit a limit or failed; skipped 1 "
                               "folder whose name starts with '.': .backup; summary: "), last
    assert not (graded["base"] / "out_abs" / "backup").exists()


@pytest.mark.gl
@pytest.mark.slow
def test_a_folder_without_scene_json_is_paired_by_role(graded: dict[str, Any]) -> None:
    rep = _report(graded, "paired")
    codes = [f["code"] for f in rep["findings"]]
    assert codes == ["missing_scene", "no_role"], rep["findings"]
    note, nameless = rep["findings"]
    assert note["message"] == (
        "scene.json: no such file: graded in the rubric's own scene instead, one body per "
        "role, with your shaders paired by role (constant: lit.vs + basic.fs; lambert: "
        "lit.vs + lamb.fs; blinn: lit.vs + bling.fs; phong: lit.vs + phong.fs)")
    assert nameless["message"].startswith("no role found for extra.fs, so no check grades it: "
                                          "a shader's role is read from its file's name")
    assert "phong.frag" in nameless["message"]  # says how to name it
    assert {i: it["status"] for i, it in _items(rep).items()} == dict.fromkeys(
        ("phong_ambient", "phong_diffuse", "phong_specular", "wrong_side", "models",
         "no_deform"), "pass")
    assert rep["score"] == 10
    assert [(o["role"], o["vertex"], o["fragment"]) for o in rep["objects"]] == [
        ("constant", "lit.vs", "basic.fs"), ("lambert", "lit.vs", "lamb.fs"),
        ("blinn", "lit.vs", "bling.fs"), ("phong", "lit.vs", "phong.fs")]

    # lit.vs + phong.fs alone: checks 1 and 2 run on them (not "no_shader"); check 3's
    # scene has one body, so "models" fails for the three roles without a shader
    rep = _report(graded, "lone")
    by = _items(rep)
    assert [by[i]["status"] for i in ("phong_ambient", "phong_diffuse", "phong_specular",
                                      "wrong_side", "no_deform")] == ["pass"] * 5
    assert by["models"]["status"] == "fail"
    assert sorted(f["code"] for f in by["models"]["findings"]) == [
        "missing_role", "missing_role", "missing_role", "too_few_objects"]
    assert all("no_shader" not in (f["code"] for f in i["findings"]) for i in rep["items"])
    assert rep["score"] == 9


@pytest.mark.gl
@pytest.mark.slow
def test_a_one_file_program_in_a_subfolder_with_an_error_at_its_line(
        graded: dict[str, Any]) -> None:
    rep = _report(graded, "typed")
    errors = [f for f in rep["findings"] if f["code"] == "compile_error"]
    assert len(errors) == 1
    assert errors[0]["message"].startswith("shaders/phong.glsl:43: error: `cameraPos' "
                                           "undeclared"), errors[0]["message"]
    by = _items(rep)
    for i in ("phong_ambient", "phong_diffuse", "phong_specular", "wrong_side"):
        assert by[i]["status"] == "not_run"
        assert by[i]["reason"] == ("the fragment section of shaders/phong.glsl does not "
                                   "compile (see compile_error)")


@pytest.mark.gl
@pytest.mark.slow
def test_the_not_run_reason_names_the_vertex_file_that_failed(graded: dict[str, Any]) -> None:
    rep = _report(graded, "vbroken")
    errors = [f["message"] for f in rep["findings"] if f["code"] == "compile_error"]
    # lit.vert is in three programs (Lambert, Phong, Blinn): its error is said once
    assert len(errors) == 1 and errors[0].startswith("lit.vert:19: error: "), errors
    by = _items(rep)
    for i in ("phong_ambient", "phong_diffuse", "phong_specular", "wrong_side"):
        assert by[i]["status"] == "not_run"
        assert by[i]["reason"] == ("the vertex shader lit.vert does not compile (see "
                                   "compile_error)"), by[i]["reason"]



# ---- hostile submissions (issue 13): each finding one line, naming the file -------------------
def _preflight(folder: Path, gpu: Any) -> list[Any]:
    from batchrender.grade.graders import preflight
    from batchrender.meshes import MeshLibrary

    _, findings = preflight(Context(RUBRIC, gpu, MeshLibrary(), folder), folder)
    assert all("\n" not in f.message for f in findings), [f.message for f in findings]
    return findings


@pytest.mark.gl
def test_a_missing_or_fifo_shader_is_named_with_every_path_that_uses_it(
        gpu: Any, tmp_path: Path) -> None:
    sub = shutil.copytree(CORRECT, tmp_path / "s")
    (sub / "lit.vert").unlink()  # matte, shiny and satin use it (scene.json's order)
    (sub / "phong.frag").unlink()
    os.mkfifo(sub / "phong.frag")
    got = [(f.code, f.message) for f in _preflight(sub, gpu)]
    assert got == [
        ("scene_error", "scene.json: materials.matte.shader.vertex: lit.vert: no such file "
                        "(also materials.shiny.shader.vertex, materials.satin.shader.vertex)"),
        ("scene_error", "scene.json: materials.shiny.shader.fragment: phong.frag: not a "
                        "regular file (a FIFO, device or folder cannot be a shader)")]


@pytest.mark.gl
def test_a_fifo_scene_json_is_refused_not_graded_without_it(gpu: Any, tmp_path: Path) -> None:
    sub = shutil.copytree(CORRECT, tmp_path / "s")
    (sub / "scene.json").unlink()
    os.mkfifo(sub / "scene.json")
    got = [(f.code, f.message) for f in _preflight(sub, gpu)]
    assert got == [("scene_error", "scene.json: not a regular file (a FIFO, device or folder "
                                   "cannot be a scene)")]


@pytest.mark.gl
def test_many_scene_problems_are_five_one_line_findings(gpu: Any, tmp_path: Path) -> None:
    sub = shutil.copytree(CORRECT, tmp_path / "s")
    doc = json.loads((sub / "scene.json").read_text())
    doc["objects"] = doc["objects"] * 25  # 100 objects: objects[4..99] repeat a name
    (sub / "scene.json").write_text(json.dumps(doc))
    names = ["constant-cube", "lambert-sphere", "phong-sphere", "blinn-sphere"]
    expected = [f"scene.json: objects[{k}].name: duplicate name '{names[k % 4]}' (also "
                f"objects[{k - 4}])" for k in range(4, 100)]
    found = _preflight(sub, gpu)
    assert [f.code for f in found] == ["scene_error"] * 5
    assert [f.message for f in found[:4]] == expected[:4]
    assert found[4].message == ("scene.json: 92 more problems (the first 92 listed in this "
                                "finding's evidence)")
    assert found[4].evidence["more"] == 92 and found[4].evidence["problems"] == expected[4:]


@pytest.mark.gl
def test_a_compile_log_of_several_lines_is_one_line_its_first_error(gpu: Any,
                                                                   tmp_path: Path) -> None:
    sub = shutil.copytree(CORRECT, tmp_path / "s")
    frag = (sub / "phong.frag").read_text().splitlines()
    assert frag[20] == "    vec3 V = normalize(cameraPosition - worldPosition);"
    frag[20] = "    vec3 V = normalize(cameraPos - worldPos);"  # two undeclared names, line 21
    (sub / "phong.frag").write_text("\n".join(frag) + "\n")
    errors = [f for f in _preflight(sub, gpu) if f.code == "compile_error"]
    assert len(errors) == 1, [f.message for f in errors]
    lines = errors[0].evidence["lines"]  # the driver's cascade, each at its file:line
    assert lines[:2] == ["phong.frag:21: error: `cameraPos' undeclared",
                         "phong.frag:21: error: `worldPos' undeclared"], lines
    assert errors[0].message == (f"phong.frag:21: error: `cameraPos' undeclared (and "
                                 f"{len(lines) - 1} more lines of the compiler's log in this "
                                 "finding's evidence)")
