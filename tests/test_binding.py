"""Binding by introspection (batchrender/gl/binding.py): shaders written the way students
write them — snake_case names, ``transform``, ``u_Model`` + ``u_ViewProj``, ``MVP``, light
structs and arrays with a count, std140 blocks, ``int shininess``, a ``vec4`` colour,
``lightIntensity``, the camera as ``inverse(view)[3]`` — each compiled on the real context,
rendered, and held to the built-in Phong shader's image of the same scene (within 1 level);
the binding table of one of them worked out by hand; the conversions by value."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from batchrender import api
from batchrender.gl.binding import (
    MVP,
    VP,
    ActiveInput,
    Feed,
    Writer,
    binding_rows,
    feed_for,
    normalise,
    unfed,
)
from batchrender.gl.resources import f32, i32
from batchrender.glsl import DEFAULT_ALIASES

SIZE = (64, 48)

# ---- the shaders ------------------------------------------------------------------------------
VERTEX = """#version 330 core
{attrs}
{decl}
out vec3 vWorld;
out vec3 vNormal;
void main() {{
    vec4 world = {model} * vec4({pos}, 1.0);
    vWorld = world.xyz;
    vNormal = {normal};
    gl_Position = {clip};
}}
"""

# the lighting contract (docs/lighting.md) for point lights without attenuation, written out
FRAGMENT = """#version 330 core
in vec3 vWorld;
in vec3 vNormal;
{decl}
out vec4 fragColor;
vec3 light(vec3 P, vec3 N, vec3 V, vec3 S, vec3 Lc, vec3 col, float kd, float ks, float h) {{
    vec3 toLight = S - P;
    float d = length(toLight);
    vec3 L = d > 1e-6 ? toLight / d : N;
    float NdotL = dot(N, L);
    vec3 c = kd * max(NdotL, 0.0) * col * Lc;
    if (NdotL >= 0.0) {{
        float s = max(dot(reflect(-L, N), V), 0.0);
        c += ks * (h == 0.0 ? 1.0 : pow(s, h)) * Lc;
    }}
    return c;
}}
void main() {{
    float len = length(vNormal);
    vec3 N = len > 0.0 ? vNormal / len : vec3(0.0, 0.0, 1.0);
    vec3 V = normalize(({eye}) - vWorld);
    vec3 color = {ambient};
    {lights}
    fragColor = vec4(clamp(color, 0.0, 1.0), {alpha});
}}
"""

LAYOUT = "layout(location = 0) in vec3 {p};\nlayout(location = 1) in vec3 {n};"
COURSE_FRAG = {
    "decl": "uniform vec3 lightPosition; uniform vec3 lightColor; uniform vec3 cameraPosition;\n"
            "uniform vec3 materialColor; uniform float materialAmbient, materialDiffuse,\n"
            "    materialSpecular, materialShininess;",
    "eye": "cameraPosition", "ambient": "materialAmbient * materialColor",
    "lights": "color += light(vWorld, N, V, lightPosition, lightColor, materialColor, "
              "materialDiffuse, materialSpecular, materialShininess);",
    "alpha": "1.0"}
COURSE_VERT = {"attrs": LAYOUT.format(p="position", n="normal"), "pos": "position",
               "nrm": "normal", "model": "modelMatrix",
               "decl": "uniform mat4 modelMatrix; uniform mat4 viewMatrix; "
                       "uniform mat4 projectionMatrix;",
               "clip": "projectionMatrix * viewMatrix * world"}

STYLES: dict[str, tuple[dict[str, str], dict[str, str]]] = {
    "snake_case": (
        {"attrs": LAYOUT.format(p="in_position", n="in_normal"), "pos": "in_position",
         "nrm": "in_normal", "model": "model_matrix",
         "decl": "uniform mat4 model_matrix; uniform mat4 view_matrix; "
                 "uniform mat4 projection_matrix;",
         "clip": "projection_matrix * view_matrix * world"},
        {"decl": "uniform vec3 light_position; uniform vec3 light_color;\n"
                 "uniform vec3 camera_position; uniform vec3 object_color;\n"
                 "uniform float ambient_strength, diffuse_strength, specular_strength,\n"
                 "    material_shininess;",
         "eye": "camera_position", "ambient": "ambient_strength * object_color",
         "lights": "color += light(vWorld, N, V, light_position, light_color, object_color, "
                   "diffuse_strength, specular_strength, material_shininess);",
         "alpha": "1.0"}),
    # no layout qualifiers: the attributes by name
    "transform_viewproj": (
        {"attrs": "in vec3 aPos;\nin vec3 aNormal;", "pos": "aPos", "nrm": "aNormal",
         "model": "transform", "decl": "uniform mat4 transform; uniform mat4 u_ViewProj;",
         "clip": "u_ViewProj * world"},
        {"decl": "uniform vec3 uLightPos; uniform vec3 uLightColor; uniform vec3 u_CameraPos;"
                 "\nuniform vec3 uColor; uniform float u_Ambient, u_Diffuse, u_Specular, "
                 "u_Shininess;",
         "eye": "u_CameraPos", "ambient": "u_Ambient * uColor",
         "lights": "color += light(vWorld, N, V, uLightPos, uLightColor, uColor, u_Diffuse, "
                   "u_Specular, u_Shininess);",
         "alpha": "1.0"}),
    "mvp": (
        {"attrs": LAYOUT.format(p="a_Pos", n="a_Normal"), "pos": "a_Pos", "nrm": "a_Normal",
         "model": "u_Model", "decl": "uniform mat4 u_Model; uniform mat4 MVP;",
         "clip": "MVP * vec4(a_Pos, 1.0)"},
        dict(COURSE_FRAG, decl=COURSE_FRAG["decl"].replace("cameraPosition", "viewPos"),
             eye="viewPos")),
    "light_structs": (
        COURSE_VERT,
        dict(COURSE_FRAG,
             decl="struct Light { vec3 Pos; vec3 Color; };\nuniform Light u_Lights[4];\n"
                  "uniform int u_LightCount;\n" + COURSE_FRAG["decl"].replace(
                      "uniform vec3 lightPosition; uniform vec3 lightColor; ", ""),
             lights="for (int i = 0; i < u_LightCount; ++i) color += light(vWorld, N, V, "
                    "u_Lights[i].Pos, u_Lights[i].Color, materialColor, materialDiffuse, "
                    "materialSpecular, materialShininess);")),
    "light_arrays": (
        COURSE_VERT,
        dict(COURSE_FRAG,
             decl="uniform vec3 lightsArray[4];\nuniform vec3 lightColors[4];\n"
                  "uniform int numLights;\n" + COURSE_FRAG["decl"].replace(
                      "uniform vec3 lightPosition; uniform vec3 lightColor; ", ""),
             lights="for (int i = 0; i < numLights; ++i) color += light(vWorld, N, V, "
                    "lightsArray[i], lightColors[i], materialColor, materialDiffuse, "
                    "materialSpecular, materialShininess);")),
    "std140_blocks": (
        # a mat3 in a block: std140 pads each of its columns to 16 bytes
        dict(COURSE_VERT, model="model",
             decl="layout(std140) uniform Matrices { mat4 projection; mat4 view; };\n"
                  "layout(std140) uniform Object { mat4 model; mat3 normalMatrix; } object;\n"
                  "#define model object.model",
             normal="object.normalMatrix * normal", clip="projection * view * world"),
        {"decl": "layout(std140) uniform Material { vec3 objectColor; float shininess;\n"
                 "    float ambientStrength; float diffuseStrength; float specularStrength; "
                 "} material;\n"
                 "layout(std140) uniform Light { vec3 position; vec3 color; } light0;\n"
                 "uniform vec3 viewPos;",
         "eye": "viewPos", "ambient": "material.ambientStrength * material.objectColor",
         "lights": "color += light(vWorld, N, V, light0.position, light0.color, "
                   "material.objectColor, material.diffuseStrength, "
                   "material.specularStrength, material.shininess);",
         "alpha": "1.0"}),
    "int_shininess": (
        COURSE_VERT,
        dict(COURSE_FRAG,
             decl=COURSE_FRAG["decl"].replace(",\n    materialSpecular, materialShininess;",
                                              ", materialSpecular;\nuniform int shininess;"),
             lights="color += light(vWorld, N, V, lightPosition, lightColor, materialColor, "
                    "materialDiffuse, materialSpecular, float(shininess));")),
    # a vec4 colour (its alpha is the output's) and a vec3 ambient strength (broadcast)
    "vec4_colour": (
        COURSE_VERT,
        {"decl": "uniform vec3 lightPos; uniform vec3 lightColor; uniform vec3 viewPos;\n"
                 "uniform vec4 objectColor; uniform vec3 ambient;\n"
                 "uniform float diffuse, specular, shininess;",
         "eye": "viewPos", "ambient": "ambient * objectColor.rgb",
         "lights": "color += light(vWorld, N, V, lightPos, lightColor, objectColor.rgb, "
                   "diffuse, specular, shininess);",
         "alpha": "objectColor.a"}),
    "light_intensity": (
        COURSE_VERT,
        dict(COURSE_FRAG,
             decl=COURSE_FRAG["decl"] + "\nuniform float lightIntensity; uniform float "
                                        "u_Intensity;",
             lights="color += light(vWorld, N, V, lightPosition, lightColor * lightIntensity "
                    "* u_Intensity, materialColor, materialDiffuse, materialSpecular, "
                    "materialShininess);")),
    # the camera from the view matrix, as inverse(view)[3]
    "inverse_view_eye": (
        dict(COURSE_VERT, decl="uniform mat4 model; uniform mat4 view; uniform mat4 projection;"
                               "\nout vec3 vEye;", model="model",
             clip="projection * view * world; vEye = inverse(view)[3].xyz"),
        dict(COURSE_FRAG, decl=COURSE_FRAG["decl"].replace(" uniform vec3 cameraPosition;",
                                                           "") + "\nin vec3 vEye;",
             eye="vEye")),
}


def scene(shader: Any, precision: str) -> dict[str, Any]:
    """Two bodies (a non-uniform scale, a translation: model and normal matrices differ per
    draw) under one light, the camera off-axis."""
    return {
        "version": 1,
        "camera": {"eye": [0.5, 1.0, 5.0], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 50,
                   "near": 0.1, "far": 100},
        "lights": [{"type": "point", "position": [2, 3, 4], "color": [1, 0.9, 0.8]}],
        "meshes": {"ball": {"builtin": "sphere"}},
        "materials": {"m": {"shader": shader, "color": [0.2, 0.6, 1.0], "ambient": 0.15,
                            "diffuse": 0.9, "specular": 0.8, "shininess": 40}},
        "objects": [
            {"name": "a", "mesh": "ball", "material": "m",
             "transform": [{"translate": [-1.1, 0, 0]}, {"scale": [0.9, 0.6, 0.9]}]},
            {"name": "b", "mesh": "ball", "material": "m",
             "transform": [{"translate": [1.1, 0.2, -0.5]},
                           {"rotate": {"angle": 30, "axis": [0, 0, 1]}}, {"scale": 0.8}]},
        ],
        "render": {"sizes": ["64x48"], "background": [0.05, 0.05, 0.05],
                   "precision": precision},
    }


def vertex(parts: dict[str, str]) -> str:
    """The vertex shader of a style; the normal through the normal matrix it computes from
    the model matrix, unless the style says otherwise."""
    default = f"transpose(inverse(mat3({parts['model']}))) * {parts['nrm']}"
    return VERTEX.format(**{"normal": default, **parts})


def write_style(tmp_path: Path, style: str) -> dict[str, str]:
    vert, frag = STYLES[style]
    (tmp_path / f"{style}.vert").write_text(vertex(vert))
    (tmp_path / f"{style}.frag").write_text(FRAGMENT.format(**frag))
    return {"vertex": f"{style}.vert", "fragment": f"{style}.frag"}


def render(gpu: Any, data: dict[str, Any], base: Path) -> np.ndarray:
    return frames(gpu, data, base)[0]


def frames(gpu: Any, data: dict[str, Any], base: Path) -> tuple[np.ndarray, np.ndarray]:
    """The colour pass (RGBA) and the id pass (the style's own vertex shader + id.frag)."""
    (frame,) = api.render(data, [SIZE], gpu=gpu, base_dir=base, ids=True)
    assert frame.ids is not None
    return frame.rgba, frame.ids


@pytest.mark.gl
@pytest.mark.parametrize("precision", ["float64", "float32"])
@pytest.mark.parametrize("style", list(STYLES))
def test_student_style_renders_as_the_builtin_phong(gpu: Any, tmp_path: Path, style: str,
                                                    precision: str) -> None:
    shader = write_style(tmp_path, style)
    student, student_ids = frames(gpu, scene(shader, precision), tmp_path)
    reference, reference_ids = frames(gpu, scene("phong", precision), tmp_path)
    assert gpu.ctx.error == "GL_NO_ERROR"
    assert (student_ids == reference_ids).all()  # the id pass binds the same way
    lit = reference[..., :3].max(axis=2)
    assert (lit > 200).sum() > 5 and (lit > 40).sum() > 300  # highlights and lit bodies
    diff = np.abs(student.astype(int) - reference.astype(int))
    assert diff.max() <= 1, f"{style}: up to {diff.max()} levels off at {diff.sum(axis=2).argmax()}"
    program = gpu.program(api.load(scene(shader, precision), tmp_path).items[0].program)
    assert unfed(program) == [], binding_rows(program)


@pytest.mark.gl
def test_before_the_fix_each_style_would_differ(gpu: Any, tmp_path: Path) -> None:
    """The probe is sharp enough: a shader whose intensity uniform stays 0, or whose int
    shininess gets a float's bits, differs from the reference by far more than 1 level."""
    vert, frag = STYLES["light_intensity"]
    (tmp_path / "x.vert").write_text(vertex(vert))
    (tmp_path / "x.frag").write_text(FRAGMENT.format(**dict(
        frag, decl=frag["decl"].replace("u_Intensity", "u_Unknown"),
        lights=frag["lights"].replace("u_Intensity", "u_Unknown"))))
    shader = {"vertex": "x.vert", "fragment": "x.frag"}
    student = render(gpu, scene(shader, "float64"), tmp_path)
    reference = render(gpu, scene("phong", "float64"), tmp_path)
    assert np.abs(student.astype(int) - reference.astype(int)).max() > 50
    program = gpu.program(api.load(scene(shader, "float64"), tmp_path).items[0].program)
    assert unfed(program) == ["u_Unknown (float) was left at 0: no input matches"]


@pytest.mark.gl
def test_values_as_their_types(gpu: Any, tmp_path: Path) -> None:
    """What the driver holds after a render: int 40 (not 1109393408), count 1, alpha 1."""
    for style in ("int_shininess", "light_structs", "light_arrays", "vec4_colour",
                  "light_intensity"):
        shader = write_style(tmp_path, style)
        render(gpu, scene(shader, "float64"), tmp_path)
        glo = gpu.program(api.load(scene(shader, "float64"), tmp_path).items[0].program).glo
        if style == "int_shininess":
            assert glo["shininess"].value == 40
        if style == "light_structs":
            assert glo["u_LightCount"].value == 1
            assert glo["u_Lights[0].Color"].value == pytest.approx((1, 0.9, 0.8))
            assert glo["u_Lights[1].Color"].value == (0, 0, 0)
        if style == "light_arrays":
            assert glo["numLights"].value == 1
        if style == "vec4_colour":
            assert glo["objectColor"].value == pytest.approx((0.2, 0.6, 1.0, 1.0))
            assert glo["ambient"].value == pytest.approx((0.15, 0.15, 0.15))
        if style == "light_intensity":
            assert glo["lightIntensity"].value == 1.0 and glo["u_Intensity"].value == 1.0
    assert gpu.ctx.error == "GL_NO_ERROR"


# ---- the binding table, by hand ---------------------------------------------------------------
TABLE_VERT = """#version 330 core
layout(location = 0) in vec3 a_Pos;
layout(location = 1) in vec3 a_Normal;
uniform mat4 u_Model;
uniform mat4 u_ViewProj;
out vec3 vN;
out vec3 vW;
void main() {
    vec4 w = u_Model * vec4(a_Pos, 1.0);
    vW = w.xyz;
    vN = mat3(u_Model) * a_Normal;
    gl_Position = u_ViewProj * w;
}
"""
TABLE_FRAG = """#version 330 core
struct Light { vec3 Pos; vec3 Color; };
uniform Light u_Lights[2];
uniform int u_LightCount;
uniform float lightIntensity;
uniform int shininess;
uniform vec4 color;
uniform vec3 u_Foo;
uniform vec3 viewPos;
layout(std140) uniform Matrices { mat4 projection; mat4 view; mat3 normalMat; float k; };
in vec3 vN;
in vec3 vW;
out vec4 c;
void main() {
    vec3 s = u_Foo + viewPos + normalMat * vN + (projection * view * vec4(vW, k)).xyz;
    for (int i = 0; i < u_LightCount; ++i) s += u_Lights[i].Pos * u_Lights[i].Color;
    c = color * lightIntensity * float(shininess) + vec4(s, 0.0);
}
"""


def row(name: str, kind: str, type_: str, fed_by: str | None, rule: str | None, note: str = "",
        array: int = 1, block: str | None = None) -> dict[str, Any]:
    return {"input": name, "kind": kind, "type": type_, "array": array, "block": block,
            "fed_by": fed_by, "rule": rule, "note": note}


@pytest.mark.gl
def test_binding_table_by_hand(gpu: Any, tmp_path: Path) -> None:
    (tmp_path / "t.vert").write_text(TABLE_VERT)
    (tmp_path / "t.frag").write_text(TABLE_FRAG)
    from batchrender.glsl import ProgramSpec

    program = gpu.program(ProgramSpec(tmp_path / "t.vert", tmp_path / "t.frag", (), tmp_path))
    assert gpu.ctx.error == "GL_NO_ERROR"
    light = "u_Lights[{}].{}"
    expected = [
        row("a_Pos", "attribute", "vec3", "position", "name"),
        row("a_Normal", "attribute", "vec3", "normal", "name"),
        row("u_Model", "uniform", "mat4", "modelMatrix", "name"),
        row("u_ViewProj", "uniform", "mat4", "projectionMatrix·viewMatrix", "name"),
        row(light.format(0, "Pos"), "uniform", "vec3", "lightPosition[0]", "role"),
        row(light.format(0, "Color"), "uniform", "vec3", "lightColor[0]", "role"),
        row(light.format(1, "Pos"), "uniform", "vec3", "lightPosition[1]", "role"),
        row(light.format(1, "Color"), "uniform", "vec3", "lightColor[1]", "role"),
        row("u_LightCount", "uniform", "int", "lightCount", "name"),
        row("lightIntensity", "uniform", "float", "constant 1", "name"),
        row("shininess", "uniform", "int", "materialShininess", "alias",
            "written as int (rounded)"),
        row("color", "uniform", "vec4", "materialColor", "alias", "w = 1"),
        row("u_Foo", "uniform", "vec3", None, None, "no input matches"),
        row("viewPos", "uniform", "vec3", "cameraPosition", "alias"),
        row("projection", "block member", "mat4", "projectionMatrix", "alias",
            block="Matrices"),
        row("view", "block member", "mat4", "viewMatrix", "alias", block="Matrices"),
        row("normalMat", "block member", "mat3", "normalMatrix", "name", block="Matrices"),
        row("k", "block member", "float", None, None, "no input matches", block="Matrices"),
    ]
    key = lambda r: (r["kind"], r["input"])  # noqa: E731
    assert sorted(binding_rows(program), key=key) == sorted(expected, key=key)
    assert sorted(unfed(program)) == [
        "k (float, in uniform block Matrices) was left at 0: no input matches",
        "u_Foo (vec3) was left at 0: no input matches"]
    assert sorted(r.input for r in program.unfed) == ["k", "u_Foo"]
    # the inputs it reads, through the product too: a grader's "requires" sees them
    for canonical in ("modelMatrix", "viewMatrix", "projectionMatrix", "lightPosition",
                      "lightColor", "lightCount", "materialShininess", "materialColor",
                      "cameraPosition", "normalMatrix", "position", "normal"):
        assert program.has(canonical), canonical
    assert not program.has("materialAmbient") and not program.has("lightAttenuation")
    assert program.attributes == ("a_Pos", "a_Normal")
    assert program.per_camera and not program.per_draw


@pytest.mark.gl
def test_builtin_programs_are_wholly_fed(gpu: Any) -> None:
    """The built-in shaders' rows: every input by its alias, written as it is packed."""
    from batchrender.glsl import ProgramSpec, shader_dir

    d = shader_dir()
    defines = (("LIGHTS", 2), ("ATTENUATION", 1), ("SPECULAR", 3), ("PER_VERTEX", 0),
               ("ALL_EFFECTS", 1))
    for spec in (ProgramSpec(d / "lit.vert", d / "lit.frag", defines, d),
                 ProgramSpec(d / "constant.vert", d / "constant.frag", (), d)):
        for override in (None, "id.frag"):
            program = gpu.program(spec, override)
            rows = binding_rows(program)
            assert rows and unfed(program) == []
            assert {r["rule"] for r in rows if r["kind"] == "uniform"} == {"alias"}
            assert all(r["fed_by"] == r["input"] or r["kind"] == "attribute" for r in rows)
            assert {r["note"] for r in rows} == {""}, rows


# ---- names and conversions, no GL -------------------------------------------------------------
@pytest.mark.parametrize(("name", "expected"), [
    ("model_matrix", "modelMatrix"), ("uModelMatrix", "modelMatrix"), ("u_Model", "modelMatrix"),
    ("transform", "modelMatrix"), ("view_matrix", "viewMatrix"), ("u_ViewProj", VP),
    ("viewProjection", VP), ("VP", VP), ("MVP", MVP), ("u_MVP", MVP),
    ("modelViewProjection", MVP), ("u_ModelViewProjectionMatrix", MVP),
    ("projMatrix", "projectionMatrix"), ("viewPos", "cameraPosition"),
    ("u_CameraPos", "cameraPosition"), ("eye", "cameraPosition"),
    ("u_LightCount", "lightCount"), ("numLights", "lightCount"), ("lightsCount", "lightCount"),
    ("lightIntensity", "constant 1"), ("u_Intensity", "constant 1"),
    ("lightsArray", "lightPosition"), ("u_LightPosWorld", "lightPosition"),
])
def test_names(name: str, expected: str) -> None:
    types = {"modelMatrix": 0x8B5C, "viewMatrix": 0x8B5C, VP: 0x8B5C, MVP: 0x8B5C,
             "projectionMatrix": 0x8B5C, "cameraPosition": 0x8B51, "lightCount": 0x1404,
             "constant 1": 0x1406, "lightPosition": 0x8B51}
    feed, why = feed_for(ActiveInput(name, "uniform", types[expected]), DEFAULT_ALIASES)
    assert feed is not None and feed.source == expected, why


def test_a_name_whose_type_cannot_hold_it_is_unfed_with_the_reason() -> None:
    feed, why = feed_for(ActiveInput("model", "uniform", 0x8B51), DEFAULT_ALIASES)  # vec3
    assert feed is None
    assert why == "its name says modelMatrix (a mat4), which a vec3 cannot hold"


def test_normalise() -> None:
    assert [normalise(w) for w in ("u_ModelMatrix", "uModel", "m_Color", "MVP", "a_Pos")] == [
        "modelmatrix", "model", "color", "mvp", "pos"]
    assert normalise("inPosition", attribute=True) == "position"
    assert normalise("vPosition", attribute=True) == "position"
    assert normalise("uniformity") == "uniformity"  # a lower-case letter after u: no prefix


def values(gl_type: int, source: str, data: bytes, array: int = 1, **feed: Any) -> Any:
    w = Writer(ActiveInput("x", "uniform", gl_type, array), Feed(source, "name", **feed),
               None, None)
    return w.values(data).ravel().tolist(), w.passthrough


def test_conversions() -> None:
    assert values(0x1404, "materialShininess", f32(40.0)) == ([40], False)  # int
    assert values(0x8B56, "materialShininess", f32(40.0))[0] == [1]  # bool
    assert values(0x1406, "lightCount", i32(3))[0] == [3.0]  # float from int
    assert values(0x8B52, "materialColor", f32([0.2, 0.5, 1.0]))[0] == pytest.approx(
        [0.2, 0.5, 1.0, 1.0])  # vec4 colour: alpha 1
    assert values(0x8B51, "materialAmbient", f32(0.25))[0] == [0.25] * 3  # broadcast
    assert values(0x8B52, "materialAmbient", f32(0.25))[0] == [0.25] * 3 + [1.0]
    lights = f32([[1, 2, 3], [4, 5, 6]])
    assert values(0x8B51, "lightPosition", lights, element=1)[0] == [4, 5, 6]
    assert values(0x8B51, "lightPosition", lights, element=2)[0] == [0, 0, 0]  # no light 2
    # a light the scene does not have is switched off: attenuation (1, 0, 0), not 1/0
    assert values(0x1406, "lightAttenuation", lights, element=2, component=0)[0] == [1]
    assert values(0x8B51, "lightAttenuation", lights, array=3)[0][6:] == [1, 0, 0]
    assert values(0x1406, "lightAttenuation", lights, element=1, component=2)[0] == [6]
    assert values(0x8B51, "lightPosition", lights, array=3)[0] == [1, 2, 3, 4, 5, 6, 0, 0, 0]
    m4 = np.arange(16, dtype=np.float32).tobytes()  # column-major
    assert values(0x8B5B, "modelMatrix", m4)[0] == [0, 1, 2, 4, 5, 6, 8, 9, 10]  # mat3(m4)
    m3 = np.arange(9, dtype=np.float32).tobytes()
    assert values(0x8B5C, "normalMatrix", m3)[0] == [0, 1, 2, 0, 3, 4, 5, 0, 6, 7, 8, 0,
                                                     0, 0, 0, 1]  # mat4(m3)
    # the built-in shaders' case: bytes as they are
    assert values(0x8B51, "materialColor", f32([0.2, 0.5, 1.0]))[1] is True
    assert values(0x1405, "objectId", i32(7)) == ([7], True)  # uint from int


@pytest.mark.parametrize(("name", "gl_type", "fed_by"), [
    ("u_Lights[2].linear", 0x1406, "lightAttenuation[2].y"),  # LearnOpenGL's c, l, q
    ("light.constant", 0x1406, "lightAttenuation[0].x"),
    ("light.ambient", 0x8B51, "materialAmbient"),  # lights[0].ambient · objectColor (D12)
    ("pointLights[0].attenuation.quadratic", 0x1406, "lightAttenuation[0].z"),  # nested (D2)
    ("pointLights[0].worldSpacePos", 0x8B51, "lightPosition[0]"),  # D4
    ("r_s", 0x1406, "materialSpecular"),  # the course's notation (D2)
    ("material.rd", 0x8B51, "materialDiffuse"),
    ("transformationMatrix", 0x8B5C, "modelMatrix"),  # D11
    ("nol", 0x1404, "lightCount"),
    ("light.diffuse", 0x8B51, "lightColor[0]"),
    ("pointLights[1].position", 0x8B52, "lightPosition[1]"),  # a vec4: w = 1
    ("u_Lights[0].Intensity", 0x1406, "constant 1"),
    ("material.shininess", 0x1406, "materialShininess"),
    ("u_Camera.position", 0x8B51, "cameraPosition"),
    ("lighting.view", 0x8B5C, "viewMatrix"),  # a light-named struct, not a light's property
])
def test_members(name: str, gl_type: int, fed_by: str) -> None:
    feed, why = feed_for(ActiveInput(name, "uniform", gl_type), DEFAULT_ALIASES)
    assert feed is not None and feed.label == fed_by, why


def test_a_sampler_is_unfed_with_the_reason() -> None:
    feed, why = feed_for(ActiveInput("material.diffuse", "uniform", 0x8B5E), DEFAULT_ALIASES)
    assert feed is None
    assert why == "its name says materialDiffuse (a float), which a sampler2D cannot hold"
    assert ActiveInput("u_Foo", "uniform", 0x8B51, 3).label == "u_Foo (vec3[3])"
