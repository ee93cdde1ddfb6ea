"""Students with their lighting coefficients written into the shader, generated at random.

For bench.fit_trust and tests/test_fit_trust.py: each case is one student folder (a vertex
shader, one fragment shader named for its role and a ``scene.json`` with one body), written
in one of several styles a class has (literals inline, ``const float``, ``#define``, ``vec4``
terms with alpha; ``pow(max(dot(R, V), 0.0), h)`` or ``pow(rv, h)`` under an ``if``; the
half vector written two ways; world or view space; normalising in the fragment shader, in
both stages, or interpolating the unnormalised light and eye vectors; an ``int`` shininess
cast to float; the camera as a uniform or ``inverse(view)[3]``). Case I of seed S draws from
``numpy.random.default_rng([S, I])``, so a case is the same whatever the class's size.

The oracle is the case's own coefficients, as the fit should report them on the rubric's
``four_spheres`` probe (whose material colour a shader reading the colour uniform gets): it
is computed here from what was written, never from the grader. Buggy cases carry one known
bug and the rubric item it must fail.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

MODELS = ("lambert", "phong", "blinn")
STYLES = ("inline", "const", "define", "vec4")
#: bug → the rubric item it must fail (the bench's rubric keeps the default's item ids)
BUGS = {"no_guard": "wrong_side", "mat3_model": "phong_diffuse",
        "no_ambient": "phong_ambient", "eye_at_origin": "phong_specular"}
#: bugs that need a specular term
SPECULAR_BUGS = ("no_guard", "eye_at_origin")
#: the lecture's shininess values, drawn more often than the log-uniform rest
LECTURE_H = (1, 32, 40, 80)


@dataclass(frozen=True)
class Case:
    """One generated student: what its shader computes and how it is written."""

    index: int
    name: str
    model: str  # lambert, phong or blinn
    style: str  # how the coefficients are written: one of STYLES
    ambient_kind: str  # "grey" (k) or "colour" (k times the object colour)
    ambient: float
    diffuse: float
    specular: float  # 0 for lambert
    shininess: float  # 0 for lambert
    colour: tuple[float, float, float] | None  # written in; None: the colour uniform
    guard: str  # "max": pow(max(dot, 0), h) under if (N·L > 0); "if": pow(rv, h) under if
    half: str  # blinn: "normalize" or "length"
    space: str  # "world" or "view"
    normalise: str  # "fragment", "both" or "varyings" (L, V interpolated, normalised here)
    int_shininess: bool
    camera: str  # "uniform" or "inverse_view"
    normal_matrix: str  # "uniform" or "inverse"
    light_colour: bool  # times the lightColor uniform (white on the probe)
    bug: str | None

    @property
    def expected_fail(self) -> str | None:
        return BUGS[self.bug] if self.bug else None

    def truth(self, probe_colour: tuple[float, float, float]) -> dict[str, object]:
        """What the fit must report on a probe whose material colour is ``probe_colour``:
        the ambient per channel, the diffuse colour reaching the image (strength × the
        colour the shader uses), the specular strength and the shininess."""
        c = np.asarray(self.colour if self.colour is not None else probe_colour, np.float64)
        k = np.full(3, self.ambient) if self.ambient_kind == "grey" else self.ambient * c
        return {"ambient": [float(x) for x in k],
                "diffuse_colour": [float(x) for x in self.diffuse * c],
                "specular": self.specular, "shininess": self.shininess}

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


def _draw_h(rng: np.random.Generator, as_int: bool) -> float:
    if rng.random() < 0.35:
        return float(LECTURE_H[int(rng.integers(len(LECTURE_H)))])
    h = float(2.0 ** rng.uniform(0.0, 8.0))  # 1..256, log-uniform
    return float(max(1, round(h))) if as_int else round(h, 1)


def make_case(seed: int, index: int, buggy: bool = False) -> Case:
    """Case ``index`` of ``seed`` (correct, or with one bug drawn from :data:`BUGS`)."""
    rng = np.random.default_rng([seed, index, int(buggy)])
    model = MODELS[int(rng.integers(3))]
    style = STYLES[int(rng.integers(len(STYLES)))]
    bug: str | None = None
    if buggy:
        bugs = [b for b in BUGS if model != "lambert" or b not in SPECULAR_BUGS]
        bug = bugs[int(rng.integers(len(bugs)))]
    int_h = bool(rng.random() < 0.3)
    lit = model != "lambert"
    ambient = 0.1 if rng.random() < 0.35 else round(float(rng.uniform(0.05, 0.3)), 3)
    colour = (None if rng.random() < 0.5
              else tuple(round(float(x), 3) for x in rng.uniform(0.15, 0.95, 3)))
    space = "view" if rng.random() < 0.35 else "world"
    normalise = ("fragment", "both", "varyings")[int(rng.integers(3))]
    if bug == "eye_at_origin":
        space = "world"  # in view space the eye is at the origin: that would be right
    if (space == "view" or bug == "eye_at_origin") and normalise == "varyings":
        normalise = "fragment"
    return Case(
        index=index, name=f"{'bug' if buggy else 'ok'}{index:04d}-{model}-{style}",
        model=model, style=style,
        ambient_kind="grey" if rng.random() < 0.6 else "colour",
        ambient=0.0 if bug == "no_ambient" else ambient,
        diffuse=1.0 if rng.random() < 0.4 else round(float(rng.uniform(0.3, 1.0)), 3),
        specular=(round(float(rng.choice([1.0, 0.5])) if rng.random() < 0.4
                        else float(rng.uniform(0.2, 1.0)), 3) if lit else 0.0),
        shininess=_draw_h(rng, int_h) if lit else 0.0,
        colour=colour,  # type: ignore[arg-type]
        guard="max" if rng.random() < 0.6 else "if",
        half="normalize" if rng.random() < 0.5 else "length",
        space=space, normalise=normalise, int_shininess=int_h and lit,
        camera="uniform" if rng.random() < 0.6 else "inverse_view",
        normal_matrix="uniform" if rng.random() < 0.5 else "inverse",
        light_colour=bool(rng.random() < 0.5), bug=bug)


def glsl_float(x: float) -> str:
    """A GLSL float literal as a student writes it (always with a point)."""
    s = f"{x:.4f}".rstrip("0")
    return s + "0" if s.endswith(".") else s


def vertex_source(c: Case) -> str:
    nm = ("uniform mat3 normalMatrix;\n" if c.normal_matrix == "uniform" and c.space == "world"
          else "")
    cam = ("uniform vec3 cameraPosition;\n" if c.normalise == "varyings"
           and c.camera == "uniform" else "")
    light = "uniform vec3 lightPosition;\n" if c.space == "view" or c.normalise == "varyings" \
        else ""
    outs = ["out vec3 vPos;", "out vec3 vNormal;"]
    body = ["    vec4 world = model * vec4(aPos, 1.0);"]
    if c.space == "world":
        n = ("mat3(model) * aNormal" if c.bug == "mat3_model"
             else "normalMatrix * aNormal" if c.normal_matrix == "uniform"
             else "transpose(inverse(mat3(model))) * aNormal")
        body += ["    vPos = world.xyz;", f"    vNormal = {n};"]
    else:
        n = ("mat3(modelView) * aNormal" if c.bug == "mat3_model"
             else "mat3(transpose(inverse(modelView))) * aNormal")
        body += ["    mat4 modelView = view * model;",
                 "    vPos = vec3(modelView * vec4(aPos, 1.0));", f"    vNormal = {n};",
                 "    vLight = vec3(view * vec4(lightPosition, 1.0));"]
        outs.append("out vec3 vLight;")
    if c.normalise == "both":
        body.append("    vNormal = normalize(vNormal);")
    if c.normalise == "varyings":
        eye = "cameraPosition" if c.camera == "uniform" else "inverse(view)[3].xyz"
        body += ["    vToLight = lightPosition - world.xyz;", f"    vToEye = {eye} - world.xyz;"]
        outs += ["out vec3 vToLight;", "out vec3 vToEye;"]
    body.append("    gl_Position = projection * view * world;")
    return ("#version 330 core\nlayout(location = 0) in vec3 aPos;\n"
            "layout(location = 1) in vec3 aNormal;\n"
            "uniform mat4 model;\nuniform mat4 view;\nuniform mat4 projection;\n"
            f"{nm}{cam}{light}" + "\n".join(outs) + "\n\nvoid main() {\n"
            + "\n".join(body) + "\n}\n")


def fragment_source(c: Case) -> str:
    v4 = c.style == "vec4"
    names = {"k": "AMBIENT", "kd": "DIFFUSE", "ks": "SPECULAR", "h": "SHININESS"}
    values = {"k": c.ambient, "kd": c.diffuse, "ks": c.specular, "h": c.shininess}
    decl: list[str] = []
    if c.style == "inline":
        ref = {k: glsl_float(v) for k, v in values.items()}
    elif c.style in ("const", "define"):
        ref = dict(names)
        for k, v in values.items():
            if k == "h" and c.int_shininess:
                decl.append(f"const int SHININESS = {int(v)};" if c.style == "const"
                            else f"#define SHININESS {int(v)}")
            elif c.style == "const":
                decl.append(f"const float {names[k]} = {glsl_float(v)};")
            else:
                decl.append(f"#define {names[k]} {glsl_float(v)}")
    else:  # vec4: locals in main, the terms as vec4 with alpha
        ref = {"k": "ka", "kd": "kd", "ks": "ks", "h": "shininess"}
    if c.int_shininess and c.style != "vec4":
        ref["h"] = f"float({int(c.shininess) if c.style == 'inline' else 'SHININESS'})"
    ins = ["in vec3 vPos;", "in vec3 vNormal;"]
    uniforms = []
    if c.space == "view":
        ins.append("in vec3 vLight;")
    if c.normalise == "varyings":
        ins += ["in vec3 vToLight;", "in vec3 vToEye;"]
    else:
        if c.space == "world":
            uniforms.append("uniform vec3 lightPosition;")
            if c.camera == "uniform" and c.bug != "eye_at_origin":
                uniforms.append("uniform vec3 cameraPosition;")
            elif c.bug != "eye_at_origin":
                uniforms.append("uniform mat4 view;")
    vec = "vec4" if v4 else "vec3"
    if c.colour is None:
        uniforms.append(f"uniform {vec} objectColor;")
        colour = "objectColor"
    else:
        lit = ", ".join(glsl_float(x) for x in c.colour)
        colour = "objectColour"
        decl_col = (f"{vec} objectColour = vec4({lit}, 1.0);" if v4
                    else f"vec3 objectColour = vec3({lit});")
    if c.light_colour:
        uniforms.append(f"uniform {vec} lightColor;")
    lc = " * lightColor" if c.light_colour else ""
    b: list[str] = []
    if v4:
        b += [f"    float ka = {glsl_float(c.ambient)};",
              f"    float kd = {glsl_float(c.diffuse)};"]
        if c.model != "lambert":
            b.append(f"    float ks = {glsl_float(c.specular)};")
            b.append(f"    int shininessI = {int(c.shininess)};" if c.int_shininess
                     else f"    float shininess = {glsl_float(c.shininess)};")
            if c.int_shininess:
                ref["h"] = "float(shininessI)"
    if c.colour is not None:
        b.append("    " + decl_col)
    b.append("    vec3 N = normalize(vNormal);")
    if c.normalise == "varyings":
        b += ["    vec3 L = normalize(vToLight);", "    vec3 V = normalize(vToEye);"]
    elif c.space == "view":
        b += ["    vec3 L = normalize(vLight - vPos);", "    vec3 V = normalize(-vPos);"]
    else:
        eye = ("vec3(0.0)" if c.bug == "eye_at_origin" else "cameraPosition"
               if c.camera == "uniform" else "inverse(view)[3].xyz")
        b += ["    vec3 L = normalize(lightPosition - vPos);",
              f"    vec3 V = normalize({eye} - vPos);"]
    b.append("    float NdotL = dot(N, L);")
    if c.ambient_kind == "grey":
        amb = (f"vec4({ref['k']}, {ref['k']}, {ref['k']}, 1.0)" if v4
               else f"vec3({ref['k']})")
    else:
        amb = f"{ref['k']} * {colour}"
    b.append(f"    {vec} ambient = {amb};")
    b.append(f"    {vec} diffuse = {ref['kd']} * max(NdotL, 0.0) * {colour}{lc};")
    terms = "ambient + diffuse" if c.bug != "no_ambient" else "diffuse"
    if c.model != "lambert":
        b.append(f"    {vec} specular = {vec}(0.0);")
        if c.model == "phong":
            b.append("    vec3 R = reflect(-L, N);")
            dot = "dot(R, V)"
        else:
            b.append("    vec3 H = normalize(L + V);" if c.half == "normalize"
                     else "    vec3 H = (L + V) / length(L + V);")
            dot = "dot(N, H)"
        white = f"{vec}(1.0){lc}"
        cond = "true" if c.bug == "no_guard" else "NdotL > 0.0"
        if c.guard == "max":
            b += [f"    if ({cond}) {{",
                  f"        specular = {ref['ks']} * pow(max({dot}, 0.0), {ref['h']}) * {white};",
                  "    }"]
        else:
            b += [f"    float sdot = {dot};", f"    if ({cond} && sdot > 0.0) {{",
                  f"        specular = {ref['ks']} * pow(sdot, {ref['h']}) * {white};", "    }"]
        terms += " + specular"
    out = f"vec4(({terms}).rgb, 1.0)" if v4 else f"vec4({terms}, 1.0)"
    b.append(f"    fragColor = {out};")
    head = "#version 330 core\n" + "".join(d + "\n" for d in decl)
    return (head + "\n".join(ins + uniforms) + "\nout vec4 fragColor;\n\nvoid main() {\n"
            + "\n".join(b) + "\n}\n")


def scene(c: Case) -> dict[str, object]:
    """The student's scene: one sphere with its own shaders (the probes are the rubric's)."""
    return {"version": 1,
            "camera": {"eye": [0, 2, 6], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 60},
            "lights": [{"type": "point", "position": [3, 4, 5], "color": [1, 1, 1]}],
            "meshes": {"ball": {"builtin": "sphere"}},
            "materials": {"mine": {"shader": {"vertex": "lit.vert",
                                              "fragment": f"{c.model}.frag"},
                                   "color": [0.2, 0.6, 1.0]}},
            "objects": [{"name": "ball", "mesh": "ball", "material": "mine"}],
            "render": {"sizes": ["320x240"]}}


def write(c: Case, root: Path) -> Path:
    """The case's folder under ``root`` (its shaders, scene.json and case.json, the oracle)."""
    d = root / c.name
    d.mkdir(parents=True, exist_ok=True)
    (d / "lit.vert").write_text(vertex_source(c))
    (d / f"{c.model}.frag").write_text(fragment_source(c))
    (d / "scene.json").write_text(json.dumps(scene(c), indent=1))
    return d


def cases(seed: int, n: int, buggy: int = 0) -> list[Case]:
    """``n`` correct cases and ``buggy`` buggy ones of ``seed``."""
    return ([make_case(seed, i) for i in range(n)]
            + [make_case(seed, i, buggy=True) for i in range(buggy)])

