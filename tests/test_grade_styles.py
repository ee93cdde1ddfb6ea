"""Grading the second synthetic class: shaders written the way real students write them.

tests/submissions_styles/ holds one folder per student, the files as that student has them,
in the styles issue 12 lists: coefficients written into the shader (the course template's
grey ``vec3(0.1)`` or ``vec4(0.1, 0.1, 0.1, 1.0)`` ambient, specular 0.5 or 1, shininess 32
or 40 as a literal or ``const``, the template's object colour), snake_case or prefixed
names, ``transform``, ``u_Model`` + ``u_ViewProj``, ``MVP``, ``a_Pos``/``a_Normal``, the
camera as ``inverse(view)[3]``, light struct arrays with a count, ``std140`` blocks,
``int shininess``, ``vec4`` colours, view-space lighting, ``.vs/.fs``, ``#type``-sectioned
``.shader`` files, ``.txt``, cp1252 bytes in comments, the role words ``lamb``/``bling``/
``basic``, one vertex shader for every program, a folder without ``scene.json``.

Seven students are correct by the lecture's definition (docs/lighting.md) and must get full
marks whatever their style; six have exactly one bug a teacher finds by reading their code,
and must fail the item that bug belongs to — with the finding that names it, in the file
where it is — and pass every other. A correct shader with its coefficients written in must
have them found by the fit: within 0.02, h within 5 %.

The verdicts are a teacher's, not the grader's of the day: do not edit them to make a run
pass. The class is also checked on its own (its scenes, its bytes, and that every program
compiles and links with moderngl alone), so that a failure here is the grader's to explain.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import ROOT

from batchrender.grade.rubric import default_rubric_path, load_rubric

CLASS = ROOT / "tests" / "submissions_styles"
RUBRIC = load_rubric(default_rubric_path())
ITEMS = tuple(i.id for i in RUBRIC.items)
POINTS = {i.id: i.points for i in RUBRIC.items}
ROLES = ("constant", "lambert", "phong", "blinn")
#: the probe's material colour: what a shader that reads the colour uniform gets, and what
#: the reference's diffuse image (the fit's basis) carries
PROBE_COLOUR = tuple(RUBRIC.probe_scene("four_spheres").materials["probe"].color)
#: the course template's object colour, written into some students' shaders
TEMPLATE_COLOUR = (0.385, 0.647, 0.812)

PASS = "pass"


@dataclass(frozen=True)
class Fail:
    """The item fails with a finding of ``code`` whose message names ``file`` (relative to
    the student's folder: where the bug is) and whose evidence holds ``evidence``."""

    code: str
    file: str
    evidence: dict[str, Any] = field(default_factory=dict)


Verdict = str | Fail


def verdicts(**failing: Fail) -> dict[str, Verdict]:
    """Every rubric item: ``PASS`` unless given."""
    assert set(failing) <= set(ITEMS), failing
    return {i: failing.get(i, PASS) for i in ITEMS}


#: student → rubric item → the verdict a teacher gives reading the student's code
EXPECTED: dict[str, dict[str, Verdict]] = {
    # ---- correct: full marks whatever the style ----
    "ana": verdicts(),
    "ben": verdicts(),
    "cem": verdicts(),
    "dana": verdicts(),
    "emil": verdicts(),
    "fay": verdicts(),
    "gus": verdicts(),
    # ---- one bug each ----
    # no N·L test at all: specular on the unlit side
    "hana": verdicts(wrong_side=Fail("leak", "fragment_phong.fs")),
    # the N·L test commented out (its block still runs)
    "ivan": verdicts(wrong_side=Fail("leak", "Phong.shader")),
    # normals through mat3(transform) in the vertex shader: wrong under the probe's
    # non-uniform scale, right once it is made uniform
    "jun": verdicts(
        phong_diffuse=Fail("mismatch", "object.vert", {"agrees_with_uniform_scale": True}),
        phong_specular=Fail("mismatch", "object.vert", {"agrees_with_uniform_scale": True})),
    # reflect(-l, v_normal) with the interpolated, unnormalised normal: only the highlight is
    # wrong, and not because of the scale's shape
    "kim": verdicts(
        phong_specular=Fail("mismatch", "phong.frag", {"agrees_with_uniform_scale": False})),
    # a projection written into the vertex shader for 800x600 (4:3)
    "lena": verdicts(no_deform=Fail("deform", "shaders/main.vert")),
    # no ambient term
    "mia": verdicts(phong_ambient=Fail("mismatch", "phong_fs.glsl")),
}

#: student → (style, bug): for the report and the reader
STYLES: dict[str, tuple[str, str | None]] = {
    "ana": ("course template: vec3(0.1) grey ambient, colour (0.385, 0.647, 0.812), specular "
            "0.5, pow(…, 32) with an int literal; model/view/projection; .vs/.fs; basic/lamb/"
            "bling; one vertex shader", None),
    "ben": ("snake_case model_matrix/view_matrix/projection_matrix; a_Pos/a_Normal without "
            "layout; vec4 ambient (0.1, 0.1, 0.1, 1.0); vec4 object_color/light_color; const "
            "shininess 40, specular 1; camera inverse(view_matrix)[3]; .txt files", None),
    "cem": ("LearnOpenGL names; `transform`; term uniforms with int shininess; one "
            "#type vertex/#type fragment .shader file per program", None),
    "dana": ("u_Model + u_ViewProj; a_Pos/a_Normal; u_Lights[i].Pos/Color with u_LightCount; "
             "u_CameraPos; const AMBIENT 0.1 × u_Color, SPECULAR 0.5, SHININESS 40; "
             "blinn_phong.frag", None),
    "emil": ("MVP + model + view; lighting in view space (V = -P); vec3(0.1) grey, template "
             "colour, specular 1, h 32.0; cp1252 comments", None),
    "fay": ("layout(std140) uniform Matrices {projection; view}; camera inverse(view)[3]; "
            "vec4 objectColor/lightColor; term uniforms; interface blocks; cp1252 N·L comment",
            None),
    "gus": ("no scene.json (files paired by role, one lit.vert); uModelMatrix/uViewMatrix/"
            "uProjectionMatrix, inPosition; vec3(0.1) grey, uColor, const specular 1, h 40",
            None),
    "hana": ("course template, uModel/uView/uProjection; vertex.vs + fragment_<role>.fs",
             "no N·L guard: specular leaks on the unlit side"),
    "ivan": ("Hazel-like #type .shader; u_Model + u_ViewProj; u_Lights[8] struct array + "
             "u_LightCount; vec4 ambient and colour; const shininess 32, specular 1",
             "N·L guard commented out: specular leaks"),
    "jun": ("`transform`; separate constant.vert; vec3(0.1) grey, objectColor uniform, "
            "specular 1, h 32", "normals through mat3(transform), not the normal matrix"),
    "kim": ("snake_case everything with term uniforms; a_Pos/a_Normal; shared.vert",
            "reflect(-l, v_normal) with the unnormalised normal"),
    "lena": ("files in shaders/; view-space lighting; `color` uniform; const specular 0.5, "
             "shininess 40", "projection hard-coded for 4:3 in the vertex shader"),
    "mia": (".glsl files (vertex.glsl, <role>_fs.glsl); camera inverse(view)[3] in the "
            "fragment shader; template colour, specular 0.5, h 32", "no ambient term"),
}


@dataclass(frozen=True)
class Written:
    """Coefficients written into a correct student's Phong shader, as the fit reports them:
    the ambient (``grey``: k_c = value; ``colour``: k_c = value · the colour), the diffuse
    colour that reaches the image on the probe (strength × colour), the specular strength
    (white light) and the shininess."""

    ambient_kind: str
    ambient: float
    diffuse: tuple[float, float, float]
    specular: float
    shininess: float


#: correct students with coefficients written in → what they wrote
WRITTEN: dict[str, Written] = {
    "ana": Written("grey", 0.1, TEMPLATE_COLOUR, 0.5, 32.0),
    "ben": Written("grey", 0.1, PROBE_COLOUR, 1.0, 40.0),  # object_color is a uniform
    "dana": Written("colour", 0.1, PROBE_COLOUR, 0.5, 40.0),  # AMBIENT * u_Color
    "emil": Written("grey", 0.1, TEMPLATE_COLOUR, 1.0, 32.0),
    "gus": Written("grey", 0.1, PROBE_COLOUR, 1.0, 40.0),  # uColor is a uniform
}
#: students whose Phong shader reads every term uniform: graded by isolating the terms
TERM_UNIFORMS = ("cem", "fay", "kim")
#: submission-level findings a student may get without losing anything
NOTES: dict[str, set[str]] = {"gus": {"missing_scene"}}  # graded in the rubric's scene


# ---- the class itself, without the grader ---------------------------------------------------
#: style → (a pattern, the student whose files must match it): every style is in the class
STYLE_MARKS: dict[str, tuple[str, str]] = {
    "grey ambient vec3(0.1)": (r"vec3 ambient = vec3\(0\.1\);", "ana"),
    "grey ambient vec4(0.1, 0.1, 0.1, 1.0)": (r"vec4\(0\.1, 0\.1, 0\.1, 1\.0\)", "ben"),
    "specular 0.5": (r"specularStrength = 0\.5", "ana"),
    "specular 1": (r"specular_strength = 1\.0", "ben"),
    "shininess 32 literal": (r"pow\([^;]*, 32\)", "ana"),
    "shininess 40 const": (r"const float shininess = 40\.0", "ben"),
    "template colour": (r"vec3\(0\.385, 0\.647, 0\.812\)", "ana"),
    "snake_case matrices": (r"uniform mat4 projection_matrix;", "ben"),
    "transform": (r"uniform mat4 transform;", "cem"),
    "u_Model + u_ViewProj": (r"u_ViewProj \* ", "dana"),
    "MVP": (r"uniform mat4 MVP;", "emil"),
    "a_Pos/a_Normal": (r"in vec3 a_Normal;", "dana"),
    "camera inverse(view)[3]": (r"inverse\(view\)\[3\]", "fay"),
    "light struct array": (r"uniform Light u_Lights\[MAX_LIGHTS\];", "dana"),
    "light count": (r"i < u_LightCount", "dana"),
    "std140 block": (r"layout \(std140\) uniform Matrices", "fay"),
    "int shininess": (r"uniform int shininess;", "cem"),
    "vec4 colours": (r"uniform vec4 objectColor;", "fay"),
    "view-space lighting": (r"V = normalize\(-posView\)", "emil"),
    "#type sections": (r"^#type fragment$", "cem"),
}
#: files written as bytes: a cp1252 character inside a comment, not UTF-8
CP1252 = {"emil/lighting.vert": b"\x96", "emil/phong.frag": b"\xf6", "fay/phong.fs": b"\xb7"}
#: files whose role is only in a loose word
ROLE_WORDS = {"ana/basic.fs": "constant", "ana/lamb.fs": "lambert", "ana/bling.fs": "blinn",
              "dana/blinn_phong.frag": "blinn"}
_SECTION = re.compile(r"^[ \t]*#[ \t]*type[ \t]+(\w+)[ \t]*$", re.M)


def _students() -> list[str]:
    return sorted(p.name for p in CLASS.iterdir() if p.is_dir())


def _scene(student: str) -> dict[str, Any] | None:
    path = CLASS / student / "scene.json"
    return json.loads(path.read_text()) if path.is_file() else None


def _programs(student: str) -> dict[str, tuple[str, str]]:
    """role → (vertex, fragment) the student wrote: from the scene (the role is the word in
    the fragment file's name, loose words included), or for gus by the files' names."""
    scene = _scene(student)
    if scene is None:
        return {r: ("lit.vert", f"{r}.frag") for r in ROLES}
    out = {}
    for obj in scene["objects"]:
        sh = scene["materials"][obj["material"]]["shader"]
        rel = f"{student}/{sh['fragment']}"
        stem = Path(sh["fragment"]).name.lower()
        role = ROLE_WORDS.get(rel) or next(r for r in ROLES if r in stem)
        out[role] = (sh["vertex"], sh["fragment"])
    return out


def _text(path: Path) -> str:
    return path.read_bytes().decode("latin-1")  # cp1252 comments pass through


def test_the_class_is_as_students_have_it() -> None:
    assert _students() == sorted(EXPECTED) == sorted(STYLES)
    for student in _students():
        assert set(EXPECTED[student]) == set(ITEMS), student
        bugs = [i for i, v in EXPECTED[student].items() if v != PASS]
        assert (STYLES[student][1] is None) == (not bugs), student
        scene = _scene(student)
        if student == "gus":
            assert scene is None  # files paired by role, the rubric's scene
        else:
            assert scene is not None, student
            # one body per role, each with the student's own files (no built-in shader)
            assert len(scene["objects"]) == len(scene["materials"]) == 4, student
            assert all(isinstance(m["shader"], dict) for m in scene["materials"].values())
        programs = _programs(student)
        assert sorted(programs) == sorted(ROLES), (student, programs)
        for vertex, fragment in programs.values():
            assert (CLASS / student / vertex).is_file() and (CLASS / student / fragment).is_file()
    texts = dict.fromkeys(_students(), "")
    for p in sorted(CLASS.rglob("*")):
        if p.is_file() and p.name != "scene.json":
            texts[p.relative_to(CLASS).parts[0]] += _text(p) + "\n"
    for style, (pattern, student) in STYLE_MARKS.items():
        assert re.search(pattern, texts[student], re.M), (style, student)
    for rel, byte in CP1252.items():
        data = (CLASS / rel).read_bytes()
        assert byte in data, rel
        with pytest.raises(UnicodeDecodeError):
            data.decode("utf-8")
    for student in ("cem", "ivan"):  # one file, two stages
        for _, fragment in _programs(student).values():
            assert _SECTION.findall(_text(CLASS / student / fragment)) == ["vertex",
                                                                           "fragment"]
    # one vertex shader serves every program
    for student in ("ana", "ben", "dana", "emil", "fay", "gus", "hana", "kim", "lena", "mia"):
        assert len({v for v, _ in _programs(student).values()}) == 1, student


def _stage(path: Path, stage: str) -> str:
    """The GLSL of ``stage`` in ``path``: the whole file, or its ``#type`` section."""
    text = _text(path)
    marks = list(_SECTION.finditer(text))
    if not marks:
        return text
    for k, m in enumerate(marks):
        if m.group(1).startswith(stage[:4]):
            end = marks[k + 1].start() if k + 1 < len(marks) else len(text)
            return text[m.end():end].lstrip("\n")
    raise AssertionError(f"{path}: no {stage} section")


@pytest.mark.gl
def test_every_program_compiles_and_links_with_moderngl_alone(gpu: Any) -> None:
    """Not the grader's loader: the files as the driver gets them (cp1252 bytes kept as
    latin-1, a #type file cut in two). A compile_error from the grader is its own."""
    ctx = gpu.ctx
    for student in _students():
        for role, (vertex, fragment) in _programs(student).items():
            prog = ctx.program(vertex_shader=_stage(CLASS / student / vertex, "vertex"),
                               fragment_shader=_stage(CLASS / student / fragment, "fragment"))
            names = set(prog)
            assert names, (student, role)
            prog.release()


# ---- graded once -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def graded(tmp_path_factory: pytest.TempPathFactory, _gpu_session: Any) -> Path:
    """The class graded once with the shipped rubric; the output folder."""
    from batchrender.grade.runner import discover, grade_class

    out = tmp_path_factory.mktemp("styles") / "out"
    grade_class(discover(CLASS), RUBRIC, out, workers=2, rubric_name="lecture6.json")
    return out


def _report(out: Path, student: str) -> dict[str, Any]:
    path = out / student / "report.json"
    assert path.is_file(), f"no report for {student}"
    data: dict[str, Any] = json.loads(path.read_text())
    return data


def _items(out: Path, student: str) -> dict[str, dict[str, Any]]:
    return {i["id"]: i for i in _report(out, student)["items"]}


def _names(message: str, file: str) -> bool:
    """Whether ``message`` names ``file`` as a whole path relative to the submission."""
    return re.search(r"(?<![\w./-])" + re.escape(file) + r"(?![\w.-])", message) is not None


def _brief(findings: list[dict[str, Any]]) -> list[str]:
    return [f"{f['code']}: {f['message'][:300]}" for f in findings]


@pytest.mark.gl
@pytest.mark.parametrize(("student", "item"),
                         [(s, i) for s in sorted(EXPECTED) for i in ITEMS])
def test_each_item_gets_the_teachers_verdict(graded: Path, student: str, item: str) -> None:
    rep = _report(graded, student)
    got = _items(graded, student)[item]
    want = EXPECTED[student][item]
    context = (student, item, got["status"], _brief(got["findings"]), rep["findings"][:3])
    if want == PASS:
        assert got["status"] == "pass" and not got["findings"], context
        assert got["score"] == POINTS[item], context
        return
    assert isinstance(want, Fail)
    assert got["status"] == "fail", context
    assert got["score"] == 0, context
    mine = [f for f in got["findings"] if f["code"] == want.code]
    assert mine, (f"no '{want.code}' finding", *context)
    named = [f for f in mine if _names(f["message"], want.file)]
    assert named, (f"no '{want.code}' finding names {want.file}", *context)
    for key, value in want.evidence.items():
        assert any(f["evidence"].get(key) == value for f in named), (key, value, *context)


@pytest.mark.gl
@pytest.mark.parametrize("student", sorted(EXPECTED))
def test_the_submission_as_a_whole(graded: Path, student: str) -> None:
    rep = _report(graded, student)
    codes = {f["code"] for f in rep["findings"]}
    assert codes <= NOTES.get(student, set()), (student, _brief(rep["findings"]))
    want = sum(POINTS[i] for i, v in EXPECTED[student].items() if v == PASS)
    assert (rep["score"], rep["max"]) == (want, RUBRIC.max_points), student


@pytest.mark.gl
@pytest.mark.parametrize("student", sorted(WRITTEN))
def test_written_in_coefficients_are_found(graded: Path, student: str) -> None:
    """A correct shader with its coefficients written in: the fit finds what the student
    wrote, on every term's item (within 0.02; h within 5 %)."""
    w = WRITTEN[student]
    items = _items(graded, student)
    for item in ("phong_ambient", "phong_diffuse", "phong_specular"):
        model = items[item]["measures"].get("fitted")
        assert model is not None, (student, item, items[item]["measures"])
        context = (student, item, model.get("model"))
        assert model["ambient_kind"] == w.ambient_kind, context
        assert abs(model["ambient_value"] - w.ambient) <= 0.02, context
        diffuse = np.array(model["diffuse"]) * np.array(PROBE_COLOUR)
        assert np.allclose(diffuse, w.diffuse, atol=0.02), (diffuse, *context)
        assert np.allclose(model["specular"], w.specular, atol=0.02), context
        assert abs(model["shininess"] - w.shininess) <= 0.05 * w.shininess, context


@pytest.mark.gl
@pytest.mark.parametrize("student", TERM_UNIFORMS)
def test_term_uniforms_are_isolated_not_fitted(graded: Path, student: str) -> None:
    """Where the term uniforms exist the terms are switched on one at a time, as before."""
    items = _items(graded, student)
    for item in ("phong_ambient", "phong_diffuse", "phong_specular"):
        assert "fitted" not in items[item]["measures"], (student, item)
        assert items[item]["measures"].get("signal_pixels", 0) > 0, (student, item)


# ---- each bug is the only one: repaired, the student gets full marks --------------------------
_PROJECTION_4_3 = (
    "// glm::perspective(glm::radians(60.0f), 800.0f / 600.0f, 0.1f, 100.0f), column by column\n"
    """const mat4 projection = mat4(
    1.2990381, 0.0,       0.0,        0.0,
    0.0,       1.7320508, 0.0,        0.0,
    0.0,       0.0,      -1.0020020, -1.0,
    0.0,       0.0,      -0.2002002,  0.0);
""")
#: buggy student → (file, the buggy text, its repair): the one change a teacher asks for
REPAIRS: dict[str, tuple[str, str, str]] = {
    "hana": ("fragment_phong.fs", "vec3 specular = specularStrength * spec * lightColor;",
             "vec3 specular = diff > 0.0 ? specularStrength * spec * lightColor : vec3(0.0);"),
    "ivan": ("Phong.shader", "        // if (diff > 0.0)\n", "        if (diff > 0.0)\n"),
    "jun": ("object.vert", "Normal = mat3(transform) * aNormal;",
            "Normal = transpose(inverse(mat3(transform))) * aNormal;"),
    "kim": ("phong.frag", "reflect(-l, v_normal)", "reflect(-l, n)"),
    "lena": ("shaders/main.vert", _PROJECTION_4_3, "uniform mat4 projection;\n"),
    "mia": ("phong_fs.glsl", "FragColor = vec4(diffuse + specular, 1.0);",
            "FragColor = vec4(vec3(0.1) + diffuse + specular, 1.0);"),
}


def test_every_bug_has_its_repair() -> None:
    buggy = {s for s, items in EXPECTED.items() if any(v != PASS for v in items.values())}
    assert set(REPAIRS) == buggy
    for student, (rel, bug, _) in REPAIRS.items():
        assert _text(CLASS / student / rel).count(bug) == 1, (student, rel)
        files = {v.file for v in EXPECTED[student].values() if isinstance(v, Fail)}
        assert files == {rel}, (student, files)  # the finding names the file of the bug


@pytest.fixture(scope="module")
def repaired(tmp_path_factory: pytest.TempPathFactory, _gpu_session: Any) -> Path:
    """The buggy students with their one bug repaired, graded once; the output folder."""
    import shutil

    from batchrender.grade.runner import discover, grade_class

    base = tmp_path_factory.mktemp("repaired")
    subs = base / "class"
    subs.mkdir()
    for student, (rel, bug, fix) in REPAIRS.items():
        shutil.copytree(CLASS / student, subs / student)
        path = subs / student / rel
        path.write_bytes(_text(path).replace(bug, fix).encode("latin-1"))
    out = base / "out"
    grade_class(discover(subs), RUBRIC, out, workers=2, rubric_name="lecture6.json")
    return out


@pytest.mark.gl
@pytest.mark.parametrize("student", sorted(REPAIRS))
def test_a_repaired_bug_gives_full_marks(repaired: Path, student: str) -> None:
    """Wrong in one way only: with that one thing repaired, nothing is left to find."""
    rep = _report(repaired, student)
    assert not rep["findings"], _brief(rep["findings"])
    for item in rep["items"]:
        assert item["status"] == "pass" and not item["findings"], (
            item["id"], _brief(item["findings"]))
    assert rep["score"] == rep["max"] == RUBRIC.max_points
