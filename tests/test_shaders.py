"""GLSL loading: defines after #version, includes, errors mapped to the shader's own file and
line, every built-in variant compiling, and what each program exposes."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

import pytest

from batchrender.errors import ShaderError
from batchrender.glsl import ProgramSpec, expand, shader_dir

VERT = """#version 330 core
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
uniform mat4 modelMatrix;
uniform mat4 viewMatrix;
uniform mat4 projectionMatrix;
out vec3 vNormal;
void main() {
    vNormal = normal;
    gl_Position = projectionMatrix * viewMatrix * modelMatrix * vec4(position, 1.0);
}
"""

BAD_LINE_6 = """#version 330 core
// line 2
in vec3 vNormal;
out vec4 fragColor;
void main() {
    fragColor = vec4(vNormal, 1.0) +;
}
"""

DEFINES = (("LIGHTS", 3), ("ATTENUATION", 1), ("SPECULAR", 2))


def write(d: Path, name: str, text: str) -> Path:
    p = d / name
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text)
    return p


def shader_error(gpu: Any, spec: ProgramSpec, override: str | None = None) -> str:
    with pytest.raises(ShaderError) as e:
        gpu.program(spec, override)
    return str(e.value)


# ---- expansion (no GL) ----------------------------------------------------------------------
def test_defines_go_right_after_version(tmp_path: Path) -> None:
    f = write(tmp_path, "x.frag", "// a comment first\n#version 330 core\nvoid main() {}\n")
    src = expand(f, DEFINES, tmp_path)
    assert src.text.splitlines() == [
        "// a comment first", "#version 330 core",
        "#define LIGHTS 3", "#define ATTENUATION 1", "#define SPECULAR 2",
        "#line 3 0", "void main() {}",
    ]
    assert src.files == (f,)


def test_missing_version_is_refused(tmp_path: Path) -> None:
    f = write(tmp_path, "x.frag", "// no version here\nvoid main() {}\n")
    with pytest.raises(ShaderError) as e:
        expand(f, (), tmp_path)
    assert str(e.value) == f"{f}:1: no #version line (the course uses '#version 330 core')"


@pytest.mark.parametrize(("include", "why"), [
    ("../x.glsl", "must stay inside the scene's folder (no '..')"),
    ("sub/../../x.glsl", "must stay inside the scene's folder (no '..')"),
    ("/etc/passwd", "must be relative to the scene's folder, not absolute"),
    ("absent.glsl", "no such file"),
    ("sub", "not a regular file"),
], ids=["dotdot", "dotdot-nested", "absolute", "absent", "directory"])
def test_includes_stay_inside_the_root(tmp_path: Path, include: str, why: str) -> None:
    root = tmp_path / "root"
    write(tmp_path, "x.glsl", "// outside the root\n")
    (root / "sub").mkdir(parents=True)
    f = write(root, "x.frag", f'#version 330 core\n// 2\n#include "{include}"\nvoid main() {{}}\n')
    with pytest.raises(ShaderError) as e:
        expand(f, (), root)
    assert str(e.value) == f'{f}:3: #include "{include}": {why}'


def test_include_through_a_link_out_of_the_root_is_refused(tmp_path: Path) -> None:
    root = tmp_path / "root"
    root.mkdir()
    outside = write(tmp_path, "secret.glsl", "// outside\n")
    (root / "link.glsl").symlink_to(outside)
    f = write(root, "x.frag", '#version 330 core\n#include "link.glsl"\nvoid main() {}\n')
    with pytest.raises(ShaderError, match="leads outside the scene's folder"):
        expand(f, (), root)


def test_includes_nest_at_most_four_deep(tmp_path: Path) -> None:
    for i in range(6):
        write(tmp_path, f"i{i}.glsl", f'#include "i{i + 1}.glsl"\n')
    write(tmp_path, "i6.glsl", "// bottom\n")
    f = write(tmp_path, "x.frag", '#version 330 core\n#include "i0.glsl"\nvoid main() {}\n')
    with pytest.raises(ShaderError, match="includes nest too deep or too many"):
        expand(f, (), tmp_path)


def test_include_expansion_keeps_every_file(tmp_path: Path) -> None:
    lib = write(tmp_path, "lib/a.glsl", '// a\n#include "lib/b.glsl"\nfloat a() { return b(); }\n')
    b = write(tmp_path, "lib/b.glsl", "float b() { return 1.0; }\n")
    f = write(tmp_path, "x.frag", '#version 330 core\n#include "lib/a.glsl"\nvoid main() {}\n')
    src = expand(f, (), tmp_path)
    assert src.files == (f, lib, b)
    assert "float b() { return 1.0; }" in src.text and "#include" not in src.text


# ---- errors from the driver, mapped back (GL) -----------------------------------------------
@pytest.mark.gl
@pytest.mark.parametrize("defines", [(), DEFINES], ids=["no-defines", "with-defines"])
def test_syntax_error_names_file_and_line(gpu: Any, tmp_path: Path, defines: Any) -> None:
    vs = write(tmp_path, "ok.vert", VERT)
    fs = write(tmp_path, "bad.frag", BAD_LINE_6)
    msg = shader_error(gpu, ProgramSpec(vs, fs, defines, tmp_path))
    assert f"{fs}:6: error:" in msg
    assert all(line.startswith(f"{fs}:6:") for line in msg.splitlines())


@pytest.mark.gl
def test_error_line_is_right_when_version_is_not_the_first_line(gpu: Any,
                                                                tmp_path: Path) -> None:
    vs = write(tmp_path, "ok.vert", VERT)
    fs = write(tmp_path, "bad.frag", "// header comment\n" + BAD_LINE_6)
    assert f"{fs}:7: error:" in shader_error(gpu, ProgramSpec(vs, fs, DEFINES, tmp_path))


@pytest.mark.gl
def test_error_in_the_vertex_shader(gpu: Any, tmp_path: Path) -> None:
    vs = write(tmp_path, "bad.vert", VERT.replace("vNormal = normal;", "vNormal = normal"))
    fs = write(tmp_path, "ok.frag", BAD_LINE_6.replace(" +;", ";"))
    msg = shader_error(gpu, ProgramSpec(vs, fs, DEFINES, tmp_path))
    assert msg.startswith(f"{vs}:10: error:")  # the statement ends on line 10


LIB_SYNTAX = "// lib\nfloat f() {\n    float x = 1.0\n    return x;\n}\n"  # error: line 4
LIB_UNDECLARED = "// lib\n//\n//\nfloat f() {\n    return 2.0 * undeclaredThing;\n}\n"  # line 5


@pytest.mark.gl
@pytest.mark.parametrize(("lib", "line"), [(LIB_SYNTAX, 4), (LIB_UNDECLARED, 5)],
                         ids=["syntax", "undeclared"])
def test_error_in_an_included_file_names_that_file(gpu: Any, tmp_path: Path, lib: str,
                                                   line: int) -> None:
    """Mesa reports an undeclared identifier with source string 0 but the included file's
    line: the loader must still name the included file."""
    vs = write(tmp_path, "ok.vert", VERT)
    inc = write(tmp_path, "inc/lib.glsl", lib)
    fs = write(tmp_path, "main.frag", '#version 330 core\nin vec3 vNormal;\nout vec4 fragColor;\n'
               '#include "inc/lib.glsl"\nvoid main() {\n    fragColor = vec4(f());\n}\n')
    msg = shader_error(gpu, ProgramSpec(vs, fs, DEFINES, tmp_path))
    assert msg.splitlines()[0].startswith(f"{inc}:{line}: error:"), msg
    assert f"{fs}:" not in msg.splitlines()[0]


@pytest.mark.gl
def test_error_after_an_include_keeps_the_main_file_line(gpu: Any, tmp_path: Path) -> None:
    vs = write(tmp_path, "ok.vert", VERT)
    write(tmp_path, "lib.glsl", "// one\n// two\n// three\nfloat f() { return 1.0; }\n")
    fs = write(tmp_path, "main.frag", '#version 330 core\n#include "lib.glsl"\n'
               "out vec4 fragColor;\nvoid main() {\n    fragColor = vec4(f()) +;\n}\n")
    assert shader_error(gpu, ProgramSpec(vs, fs, (), tmp_path)).startswith(f"{fs}:5: error:")


@pytest.mark.gl
def test_link_error_is_a_shader_error(gpu: Any, tmp_path: Path) -> None:
    vs = write(tmp_path, "ok.vert", VERT)
    fs = write(tmp_path, "mismatch.frag", "#version 330 core\nin vec2 vNormal;\n"
               "out vec4 fragColor;\nvoid main() { fragColor = vec4(vNormal, 0.0, 1.0); }\n")
    msg = shader_error(gpu, ProgramSpec(vs, fs, (), tmp_path))
    assert msg.startswith(f"{vs} + {fs}: linking failed: ")
    assert "vNormal" in msg and "vec2" in msg


@pytest.mark.gl
def test_an_attribute_beyond_position_and_normal_gets_a_constant(gpu: Any,
                                                                 tmp_path: Path) -> None:
    """A uv at location 2 (issue 19, D1): no vertex data, so GL's current value (0, 0, 0, 1)
    for every vertex, listed in the binding table; not a compile error."""
    vs = write(tmp_path, "uv.vert", "#version 330 core\nlayout(location = 0) in vec3 position;\n"
               "layout(location = 2) in vec2 uv;\nout vec2 vUv;\n"
               "void main() { vUv = uv; gl_Position = vec4(position, 1.0); }\n")
    fs = write(tmp_path, "uv.frag", "#version 330 core\nin vec2 vUv;\nout vec4 fragColor;\n"
               "void main() { fragColor = vec4(vUv, 0.0, 1.0); }\n")
    program = gpu.program(ProgramSpec(vs, fs, (), tmp_path))
    rows = {r.input: r for r in program.binding}
    assert rows["uv"].fed_by == "constant (0, 0, 0, 1)" and rows["uv"].rule == "constant"
    assert program.attributes == ("position", None) and not program.unfed


@pytest.mark.gl
def test_failures_are_cached(gpu: Any, tmp_path: Path) -> None:
    spec = ProgramSpec(write(tmp_path, "ok.vert", VERT), write(tmp_path, "bad.frag", BAD_LINE_6),
                       (), tmp_path)
    with pytest.raises(ShaderError) as first:
        gpu.program(spec)
    with pytest.raises(ShaderError) as again:
        gpu.program(spec)
    assert again.value is first.value


@pytest.mark.gl
def test_course_uniform_names_map_to_canonical_ones(gpu: Any, tmp_path: Path) -> None:
    vs = write(tmp_path, "course.vert", "#version 330 core\nlayout(location = 0) in vec3 pos;\n"
               "layout(location = 1) in vec3 nrm;\nuniform mat4 model;\nuniform mat4 view;\n"
               "uniform mat4 projectMatrix;\nout vec3 n;\n"
               "void main() { n = nrm; gl_Position = projectMatrix * view * model * "
               "vec4(pos, 1.0); }\n")
    fs = write(tmp_path, "course.frag", "#version 330 core\nin vec3 n;\nuniform vec3 objectColor;\n"
               "uniform vec3 lightPos;\nout vec4 c;\n"
               "void main() { c = vec4(objectColor * max(dot(n, lightPos), 0.0), 1.0); }\n")
    prog = gpu.program(ProgramSpec(vs, fs, (), tmp_path))
    assert prog.attributes == ("pos", "nrm")
    assert set(prog.uniforms) == {"modelMatrix", "viewMatrix", "projectionMatrix",
                                  "materialColor", "lightPosition"}
    assert prog.uniforms["projectionMatrix"] is prog.glo["projectMatrix"]


# ---- every built-in variant compiles (GL) ---------------------------------------------------
def lit(lights: int, attenuation: int, specular: int, per_vertex: int) -> ProgramSpec:
    d = shader_dir()
    defines = (("LIGHTS", lights), ("ATTENUATION", attenuation), ("SPECULAR", specular),
               ("PER_VERTEX", per_vertex))
    return ProgramSpec(d / "lit.vert", d / "lit.frag", defines, d)


def constant() -> ProgramSpec:
    d = shader_dir()
    return ProgramSpec(d / "constant.vert", d / "constant.frag", (), d)


VARIANTS = list(itertools.product((0, 1, 3, 8), (0, 1), (0, 1, 2, 3), (0, 1)))
SPECULAR_NAMES = {0: "lambert", 1: "phong", 2: "blinn", 3: "runtime"}


@pytest.mark.gl
@pytest.mark.parametrize(("lights", "attenuation", "specular", "per_vertex"), VARIANTS,
                         ids=[f"L{li}-att{a}-{SPECULAR_NAMES[s]}-{'vertex' if v else 'fragment'}"
                              for li, a, s, v in VARIANTS])
def test_lit_variant_compiles(gpu: Any, lights: int, attenuation: int, specular: int,
                              per_vertex: int) -> None:
    spec = lit(lights, attenuation, specular, per_vertex)
    prog = gpu.program(spec)
    assert prog.attributes[0] == "position"
    u = prog.uniforms
    assert {"modelMatrix", "viewMatrix", "projectionMatrix", "materialColor"} <= set(u)
    assert ("lightPosition" in u) == (lights > 0)
    assert ("lightAttenuation" in u) == (lights > 0 and attenuation == 1)
    assert ("materialShininess" in u) == (lights > 0 and specular != 0)
    assert ("materialSpecular" in u) == (lights > 0 and specular != 0)
    if lights:
        assert prog.attributes[1] == "normal" and "normalMatrix" in u
        assert u["lightPosition"].array_length == lights
        assert u["lightColor"].array_length == lights
        assert ("specularModel" in prog.glo) == (specular == 3)
    ident = gpu.program(spec, "id.frag")  # the id pass: this vertex shader + id.frag
    assert "objectId" in ident.uniforms and "materialColor" not in ident.uniforms
    assert ident is not prog and gpu.program(spec) is prog  # each compiled once


@pytest.mark.gl
def test_constant_program_has_no_lighting(gpu: Any) -> None:
    prog = gpu.program(constant())
    # (and the body it writes beside the colour, for the check's pixel spots)
    assert set(prog.uniforms) == {"modelMatrix", "viewMatrix", "projectionMatrix",
                                  "materialColor", "batchrenderBody"}
    assert prog.attributes == ("position", None)
    ident = gpu.program(constant(), "id.frag")
    assert set(ident.uniforms) == {"modelMatrix", "viewMatrix", "projectionMatrix", "objectId"}


@pytest.mark.gl
def test_lambert_has_no_specular_inputs(gpu: Any) -> None:
    lambert, phong = gpu.program(lit(1, 0, 0, 0)), gpu.program(lit(1, 0, 1, 0))
    material = {k for k in lambert.uniforms if k.startswith("material")}
    assert material == {"materialColor", "materialAmbient", "materialDiffuse"}
    assert "materialShininess" not in lambert.uniforms
    assert {"materialShininess", "materialSpecular", "cameraPosition"} <= set(phong.uniforms)
    assert lambert.spec.label == ("lit.vert+lit.frag [LIGHTS=1 ATTENUATION=0 SPECULAR=0 "
                                  "PER_VERTEX=0]")
