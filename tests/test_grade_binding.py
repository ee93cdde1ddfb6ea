"""Issue 19: grades a teacher can sign. Each reproduction D1–D15 of the issue as a student:
a correct, guarded, normal-matrix Phong (with the course's other three roles) that scores
10/10, with one change. The shaders are written for this test in the styles the study of
real students' code found (docs/grading.md, "What students write"); the verdicts are a
teacher's, written before grading: do not edit them to make a run pass.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import pytest

from batchrender.grade.rubric import default_rubric_path, load_rubric

RUBRIC = load_rubric(default_rubric_path())
KEEP = os.environ.get("BATCHRENDER_KEEP_GRADES")  #: a folder to copy the outputs to
POINTS = {i.id: i.points for i in RUBRIC.items}
ITEMS = tuple(POINTS)

VERT = """#version 330 core
layout(location = 0) in vec3 vp;
layout(location = 1) in vec3 vn;
uniform mat4 modelMatrix;
uniform mat4 viewMatrix;
uniform mat4 projectionMatrix;
out vec3 worldPos;
out vec3 worldNormal;
void main() {
    vec4 w = modelMatrix * vec4(vp, 1.0);
    worldPos = w.xyz;
    worldNormal = transpose(inverse(mat3(modelMatrix))) * vn;
    gl_Position = projectionMatrix * viewMatrix * w;
}
"""
CONSTANT = """#version 330 core
uniform vec3 objectColor;
out vec4 fragColor;
void main() { fragColor = vec4(objectColor, 1.0); }
"""
LAMBERT = """#version 330 core
in vec3 worldPos;
in vec3 worldNormal;
uniform vec3 lightPosition;
uniform vec3 objectColor;
out vec4 fragColor;
void main() {
    vec3 n = normalize(worldNormal);
    vec3 l = normalize(lightPosition - worldPos);
    fragColor = vec4((0.1 + max(dot(n, l), 0.0)) * objectColor, 1.0);
}
"""
BLINN = """#version 330 core
in vec3 worldPos;
in vec3 worldNormal;
uniform vec3 lightPosition;
uniform vec3 cameraPosition;
uniform vec3 objectColor;
out vec4 fragColor;
void main() {
    vec3 n = normalize(worldNormal);
    vec3 l = normalize(lightPosition - worldPos);
    vec3 v = normalize(cameraPosition - worldPos);
    float nl = max(dot(n, l), 0.0);
    float s = nl > 0.0 ? pow(max(dot(n, normalize(l + v)), 0.0), 40.0) : 0.0;
    fragColor = vec4((0.1 + nl) * objectColor + vec3(s), 1.0);
}
"""
#: the base: every coefficient a uniform the names settle, guarded, the normal matrix
PHONG = """#version 330 core
in vec3 worldPos;
in vec3 worldNormal;
uniform vec3 lightPosition;
uniform vec3 lightColor;
uniform vec3 cameraPosition;
uniform vec3 objectColor;
uniform float ambientStrength;
uniform float diffuseStrength;
uniform float specularStrength;
uniform float shininess;
out vec4 fragColor;
void main() {
    vec3 n = normalize(worldNormal);
    vec3 l = normalize(lightPosition - worldPos);
    vec3 v = normalize(cameraPosition - worldPos);
    float nl = dot(n, l);
    vec3 ambient = ambientStrength * objectColor;
    vec3 diffuse = diffuseStrength * max(nl, 0.0) * lightColor * objectColor;
    vec3 specular = vec3(0.0);
    if (nl > 0.0) {
        specular = specularStrength * pow(max(dot(reflect(-l, n), v), 0.0), shininess)
                   * lightColor;
    }
    fragColor = vec4(ambient + diffuse + specular, 1.0);
}
"""

#: D2: the course's notation r_a, r_d, r_s; a light-type enum the shading branches on
#: (point = 2); nested attenuation in an array of point lights with its count
COURSE = """#version 330 core
struct Attenuation { float constant; float linear; float quadratic; };
struct PointLight { int type; vec3 POSITION; vec3 color; Attenuation attenuation; };
#define MAX_LIGHTS 8
uniform PointLight pointLights[MAX_LIGHTS];
uniform int lightCount;
in vec3 worldPos;
in vec3 worldNormal;
uniform vec3 cameraPosition;
uniform vec3 objectColor;
uniform float r_a;
uniform float r_d;
uniform float r_s;
uniform float h;
out vec4 fragColor;
void main() {
    vec3 n = normalize(worldNormal);
    vec3 v = normalize(cameraPosition - worldPos);
    vec3 c = r_a * objectColor;
    for (int i = 0; i < lightCount; i++) {
        if (pointLights[i].type != 2) continue;
        vec3 d = pointLights[i].POSITION - worldPos;
        float dist = length(d);
        vec3 l = d / dist;
        Attenuation a = pointLights[i].attenuation;
        float att = 1.0 / (a.constant + a.linear * dist + a.quadratic * dist * dist);
        float nl = dot(n, l);
        vec3 lit = r_d * max(nl, 0.0) * objectColor;
        GUARD
            lit += r_s * pow(max(dot(reflect(-l, n), v), 0.0), h) * vec3(1.0);
        c += att * lit * pointLights[i].color;
    }
    fragColor = vec4(c, 1.0);
}
"""


def course(position: str = "position", guard: str = "if (nl > 0.0)",
           rs: str = "r_s") -> str:
    return (COURSE.replace("POSITION", position).replace("GUARD", guard)
            .replace("r_s", rs))


def phong(*pairs: tuple[str, str]) -> str:
    out = PHONG
    for old, new in pairs:
        assert out.count(old) >= 1, old
        out = out.replace(old, new)
    return out


#: coefficients written in (the course template's), guarded; h as written
WRITTEN = """#version 330 core
in vec3 worldPos;
in vec3 worldNormal;
uniform vec3 lightPosition;
uniform vec3 cameraPosition;
out vec4 fragColor;
void main() {
    vec3 n = normalize(worldNormal);
    vec3 l = normalize(lightPosition - worldPos);
    vec3 v = normalize(cameraPosition - worldPos);
    vec3 objectColor = vec3(0.385, 0.647, 0.812);
    float nl = dot(n, l);
    float spec = pow(max(dot(reflect(-l, N_REFLECT), v), 0.0), SHININESS);
    SPEC_GUARD
    fragColor = vec4(AMBIENT + max(nl, 0.0) * DIFFUSE_COLOUR + spec * vec3(1.0), 1.0);
}
"""


def written(shininess: str = "32.0", guard: str = "if (nl <= 0.0) spec = 0.0;",
            ambient: str = "vec3(0.1)", diffuse: str = "objectColor",
            n_reflect: str = "n", uniforms: str = "") -> str:
    out = (WRITTEN.replace("SHININESS", shininess).replace("SPEC_GUARD", guard)
           .replace("AMBIENT", ambient).replace("DIFFUSE_COLOUR", diffuse)
           .replace("N_REFLECT", n_reflect))
    if "objectColor" in uniforms:  # the colour read from the app, not written in
        out = out.replace("    vec3 objectColor = vec3(0.385, 0.647, 0.812);\n", "")
    return out.replace("out vec4 fragColor;", uniforms + "out vec4 fragColor;")


LIGHTS_100 = """#version 330 core
struct Light { vec3 position; vec3 color; bvec2 mask; };
uniform Light lights[100];
uniform int numLights;
in vec3 worldPos;
in vec3 worldNormal;
uniform vec3 cameraPosition;
uniform vec3 objectColor;
uniform float ambientStrength;
uniform float diffuseStrength;
uniform float specularStrength;
uniform float shininess;
out vec4 fragColor;
void main() {
    vec3 n = normalize(worldNormal);
    vec3 v = normalize(cameraPosition - worldPos);
    vec3 c = ambientStrength * objectColor;
    for (int i = 0; i < numLights; i++) {
        if (lights[i].mask.y) continue;  // a light switched off by the app
        vec3 l = normalize(lights[i].position - worldPos);
        float nl = dot(n, l);
        c += diffuseStrength * max(nl, 0.0) * lights[i].color * objectColor;
        if (nl > 0.0)
            c += specularStrength * pow(max(dot(reflect(-l, n), v), 0.0), shininess)
                 * lights[i].color;
    }
    fragColor = vec4(c, 1.0);
}
"""

UV_VERT = VERT.replace("layout(location = 1) in vec3 vn;\n",
                       "layout(location = 1) in vec3 vn;\nlayout(location = 2) in vec2 uv;\n"
                       ).replace("out vec3 worldNormal;\n", "out vec3 worldNormal;\nout vec2 vUv;\n"
                                 ).replace("    gl_Position", "    vUv = uv;\n    gl_Position")
MODEL_RENAMED = VERT.replace("modelMatrix", "transformationMatrix")

#: student → files (beyond the shared ones) and the teacher's verdicts (item → status);
#: every item not listed passes
STUDENTS: dict[str, dict[str, Any]] = {
    "base": {"files": {}, "verdicts": {}},
    # the uv reaches the fragment shader, so the driver keeps the attribute active
    "d01_uv": {"files": {"lit.vert": UV_VERT, "phong.frag": phong(
        ("in vec3 worldNormal;", "in vec3 worldNormal;\nin vec2 vUv;"),
        ("    fragColor = vec4(ambient + diffuse + specular, 1.0);",
         "    if (vUv.x > 2.0) ambient = vec3(1.0, 0.0, 1.0);  // never: uv is in [0, 1]\n"
         "    fragColor = vec4(ambient + diffuse + specular, 1.0);"))}, "verdicts": {}},
    "d02_course": {"files": {"phong.frag": course()}, "verdicts": {}},
    "d03_unguarded": {"files": {"phong.frag": course(guard="")},
                      "verdicts": {"wrong_side": "fail"}},
    "d03_opaque_rs": {"files": {"phong.frag": course(guard="", rs="q3")},
                      "verdicts": {"wrong_side": "fail"}},
    "d04_worldspacepos": {"files": {"phong.frag": course(position="worldSpacePos")},
                          "verdicts": {}},
    "d05_ambient_colour": {"files": {"phong.frag": phong(
        ("uniform float ambientStrength;",
         "uniform vec3 ambientColor;\nuniform float kAmbient;"),
        ("vec3 ambient = ambientStrength * objectColor;",
         "vec3 ambient = ambientColor * kAmbient;"))}, "verdicts": {}},
    "d06_tinted": {"files": {"phong.frag": phong(
        ("* lightColor;\n    }", "* lightColor * objectColor;\n    }"))}, "verdicts": {}},
    "d07_unnormalised": {"files": {"phong.frag": written(n_reflect="worldNormal")},
                         "verdicts": {"phong_specular": "fail"}},
    "d08_lights100": {"files": {"phong.frag": LIGHTS_100}, "verdicts": {}},
    "d09_initializer": {"files": {"phong.frag": written(
        ambient="0.1 * tint", uniforms="uniform vec3 tint = vec3(0.3, 0.3, 1.0);\n")},
        "verdicts": {}},
    "d11_transformation": {"files": {"lit.vert": MODEL_RENAMED}, "verdicts": {}},
    "d12_light_ambient": {"files": {"phong.frag": phong(
        ("uniform vec3 lightPosition;\nuniform vec3 lightColor;",
         "struct Light { vec3 position; vec3 color; vec3 ambient; };\nuniform Light lights[4];"
         "\nuniform int lightsCount;"),
        ("lightPosition", "lights[0].position"), ("lightColor", "lights[0].color"),
        ("uniform float ambientStrength;\n", ""),
        ("vec3 ambient = ambientStrength * objectColor;",
         "vec3 ambient = lights[0].ambient * objectColor;"))}, "verdicts": {}},
    "d13_colour_twice": {"files": {"phong.frag": written(
        diffuse="objectColor * objectColor", uniforms="uniform vec3 objectColor;\n")},
                         "verdicts": {"phong_diffuse": "fail"}},
    "d14_unguarded_h60": {"files": {"phong.frag": written(shininess="60.0", guard="")},
                          "verdicts": {"wrong_side": "fail"}},
    "d15_ambient_colour_written": {"files": {"phong.frag": written(
        ambient="vec3(0.1, 0.05, 0.0)")}, "verdicts": {}},
    # D10: the eye at the origin in world space (a misplaced highlight); no ambient at all
    "d10_eye_at_origin": {"files": {"phong.frag": written().replace(
        "normalize(cameraPosition - worldPos)", "normalize(-worldPos)").replace(
        "uniform vec3 cameraPosition;\n", "")},
        # guarded, so a teacher passes wrong_side; but no highlight reaches the lit side of
        # the probe (the eye inside the sphere): the grader cannot tell, and says so
        "verdicts": {"phong_specular": "fail", "wrong_side": "not_judged"}},
    "d10_no_ambient": {"files": {"phong.frag": written(ambient="vec3(0.0)")},
                       "verdicts": {"phong_ambient": "fail"}},
}


def _write_class(root: Path, only: tuple[str, ...] = ()) -> None:
    for student, spec in STUDENTS.items():
        if only and student not in only:
            continue
        d = root / student
        d.mkdir(parents=True)
        files = {"lit.vert": VERT, "constant.frag": CONSTANT, "lambert.frag": LAMBERT,
                 "blinn.frag": BLINN, "phong.frag": PHONG, **spec["files"]}
        for name, text in files.items():
            (d / name).write_text(text)


@pytest.fixture(scope="module")
def graded(tmp_path_factory: pytest.TempPathFactory, _gpu_session: Any) -> Path:
    from batchrender.grade.runner import discover, grade_class

    base = tmp_path_factory.mktemp("binding")
    _write_class(base / "class")
    out = base / "out"
    grade_class(discover(base / "class"), RUBRIC, out, workers=2, rubric_name="lecture6.json")
    if KEEP:
        import shutil
        shutil.rmtree(KEEP, ignore_errors=True)
        shutil.copytree(out, KEEP)
    return out


def _report(out: Path, student: str) -> dict[str, Any]:
    data: dict[str, Any] = json.loads((out / student / "report.json").read_text())
    return data


def _brief(item: dict[str, Any]) -> list[str]:
    return [f"{f['code']}: {f['message'][:240]}" for f in item["findings"]]


@pytest.mark.gl
@pytest.mark.parametrize(("student", "item"), [(s, i) for s in STUDENTS for i in ITEMS])
def test_each_item_gets_the_teachers_verdict(graded: Path, student: str, item: str) -> None:
    rep = _report(graded, student)
    got = {i["id"]: i for i in rep["items"]}[item]
    want = STUDENTS[student]["verdicts"].get(item, "pass")
    assert got["status"] == want, (student, item, got["reason"], _brief(got),
                                   rep["findings"][:2], got["measures"].get("fitted"))
    assert got["score"] == (POINTS[item] if want == "pass" else 0)


def _items(out: Path, student: str) -> dict[str, dict[str, Any]]:
    return {i["id"]: i for i in _report(out, student)["items"]}


@pytest.mark.gl
def test_d01_the_extra_attribute_is_listed_not_refused(graded: Path) -> None:
    rep = _report(graded, "d01_uv")
    assert not [f for f in rep["findings"] if f["code"] == "compile_error"]
    rows = {b["input"]: b for b in _items(graded, "d01_uv")["phong_ambient"]["bindings"]}
    assert rows["uv"]["fed_by"] == "constant (0, 0, 0, 1)"


@pytest.mark.gl
def test_d02_the_enum_and_the_notation_are_bound(graded: Path) -> None:
    rows = {b["input"]: b for b in _items(graded, "d02_course")["phong_diffuse"]["bindings"]}
    assert rows["pointLights[0].type"]["fed_by"] == "2"
    assert rows["pointLights[0].type"]["rule"] == "experiment"
    assert "by experiment" in rows["pointLights[0].type"]["note"]
    assert rows["pointLights[0].attenuation.constant"]["fed_by"] == "lightAttenuation[0].x"
    assert (rows["r_a"]["fed_by"], rows["r_d"]["fed_by"], rows["r_s"]["fed_by"]) == (
        "materialAmbient", "materialDiffuse", "materialSpecular")
    # an opaque name is decided by experiment: the specular strength reaches the shader,
    # so the missing guard shows
    leak = _items(graded, "d03_opaque_rs")["wrong_side"]
    assert [f["code"] for f in leak["findings"]] == ["leak"]


@pytest.mark.gl
def test_d08_an_arrays_unfed_members_are_one_finding(graded: Path) -> None:
    for item in ("phong_ambient", "phong_diffuse", "phong_specular", "wrong_side"):
        unfed = [f for f in _items(graded, "d08_lights100")[item]["findings"]
                 if f["code"] == "unfed_input"]
        assert len(unfed) == 1, (item, unfed)
        assert unfed[0]["evidence"]["count"] == 100
        assert "lights[i].mask" in unfed[0]["message"]


@pytest.mark.gl
def test_d09_an_initializer_is_kept_not_unfed(graded: Path) -> None:
    item = _items(graded, "d09_initializer")["phong_ambient"]
    assert not item["findings"], item["findings"]
    rows = {b["input"]: b for b in item["bindings"]}
    assert rows["tint"]["fed_by"] == "its GLSL initializer"
    assert rows["tint"]["note"] == "= (0.3, 0.3, 1)"


@pytest.mark.gl
def test_d10_d15_messages_say_what_the_evidence_shows(graded: Path) -> None:
    spec = _items(graded, "d10_eye_at_origin")["phong_specular"]
    messages = " ".join(f["message"] for f in spec["findings"])
    # the highlight is not where the lecture's model has it (here: barely in view at all)
    assert ("not where the lecture's reflection puts it" in messages
            or "where the lecture's model has it" in messages), messages
    # one coefficient, one name, in every item
    models = {i: it["measures"]["fitted"]["model"] for i, it in
              _items(graded, "d10_no_ambient").items() if "fitted" in it["measures"]}
    assert len(models) == 3 and all(m.startswith("no ambient") for m in models.values()), models
    models = {i: it["measures"]["fitted"]["model"] for i, it in
              _items(graded, "d15_ambient_colour_written").items()
              if "fitted" in it["measures"]}
    assert all(m.startswith("ambient colour (0.10, 0.05, 0.00)") for m in models.values()), (
        models)


@pytest.mark.gl
def test_d13_the_colour_twice_is_named(graded: Path) -> None:
    item = _items(graded, "d13_colour_twice")["phong_diffuse"]
    assert any("applied twice" in f["message"] for f in item["findings"]), item["findings"]


def test_not_judged_is_neither_points_nor_a_fail(tmp_path: Path) -> None:
    """An item the probe could not exercise: "needs a teacher" on the pages and in
    summary.csv, no points, and the class's outputs say which (report.py's own writers)."""
    from batchrender.grade.report import write_class, write_submission
    from batchrender.grade.results import ItemResult, SubmissionResult

    res = SubmissionResult("s", "s", items=[
        ItemResult("phong_ambient", "a", 1, "pass", 1.0),
        ItemResult("wrong_side", "w", 2, "not_judged", 0.0,
                   reason="no specular term reached the lit side")])
    write_submission(tmp_path, res, RUBRIC)
    write_class(tmp_path, [res], RUBRIC)
    rep = json.loads((tmp_path / "s" / "report.json").read_text())
    assert rep["needs_teacher"] == ["wrong_side"] and rep["score"] == 1
    row = (tmp_path / "summary.csv").read_text().splitlines()[1].split(",")
    header = (tmp_path / "summary.csv").read_text().splitlines()[0].split(",")
    assert row[header.index("wrong_side")] == "needs a teacher"
    assert "needs a teacher" in (tmp_path / "index.html").read_text()
    assert "not judged, needs a teacher" in (tmp_path / "s" / "index.html").read_text()


@pytest.mark.gl
def test_a_folder_not_graded_at_all_exits_non_zero(tmp_path: Path) -> None:
    from batchrender import cli

    subs = tmp_path / "class"
    (subs / "empty").mkdir(parents=True)
    (subs / "empty" / "notes.md").write_text("nothing to grade\n")
    _write_class(subs, only=("base",))  # one graded student next to it
    assert cli.main(["grade", str(subs), "--out", str(tmp_path / "out"), "--workers", "1",
                     "-q"]) == 1
