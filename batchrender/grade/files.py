"""A submission's files as students have them: which file is a vertex or a fragment shader,
which role a name gives, and, for a folder without the rubric's scene file, the programs
paired by role and the rubric's own scene built around them.

- **Stages**: ``.vert``/``.vs``/``.vsh`` are vertex shaders, ``.frag``/``.fs``/``.fsh``
  fragment shaders; a ``.glsl``, ``.shader`` or ``.txt`` file that has a ``#version`` line is
  a one-file program when it has ``#type vertex`` / ``#type fragment`` sections
  (:func:`batchrender.glsl.sections`), else its stage is read from its name (``phong.vert.glsl``,
  ``phong_vs.glsl``, ``vertex.txt``), else from what it does (it writes ``gl_Position``: a
  vertex shader; it declares an ``out vec4`` or writes ``gl_FragColor``: a fragment shader).
- **Roles** (:func:`role_of`): in each name in turn (the fragment file's, the vertex file's,
  the material's), first the roles' own names — the rubric's words and the spellings of
  :data:`ROLE_SPELLINGS` (``lamb``, ``bling``, ``blinn_phong``, …) — in the rubric's order
  (Blinn before Phong: ``blinn_phong`` is Blinn), then the words that describe a role
  (:data:`ROLE_HINTS`: ``basic``, ``flat``, ``diffuse``, ``specular``, …). Names are compared
  lower-case without separators, so ``BlinnPhong``, ``blinn-phong`` and ``blinn_phong`` agree.
- **Pairing** (:func:`pair`): each fragment file (or one-file program) whose name gives a
  role is one program of that role; its vertex shader is the folder's only one, else the one
  with the same name (``phong.vert`` for ``phong.frag``), else the one of the same role, else
  the only one whose name gives no role (``lit.vert``). The first program of a role (by path)
  is graded.
- **The rubric's scene** (:func:`rubric_scene`): one sphere per paired role, on a grid that
  fits the narrowest frame the rubric renders, under the camera, lights and material of the
  rubric's first probe.

Nothing here touches GL or writes a file; it reads only inside the submission's folder.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any

from ..errors import ShaderError
from ..glsl import read_source, split_lines, stages_in
from ..sandbox import UnsafePath, resolve_inside
from .rubric import DeformItem, LeakItem, MatchItem, Rubric

VERTEX_EXTENSIONS = (".vert", ".vs", ".vsh")
FRAGMENT_EXTENSIONS = (".frag", ".fs", ".fsh")
#: extensions whose stage is read from the file's sections, name or content
GENERIC_EXTENSIONS = (".glsl", ".shader", ".txt")
SHADER_EXTENSIONS = VERTEX_EXTENSIONS + FRAGMENT_EXTENSIONS + GENERIC_EXTENSIONS

#: how students spell a role's own name, beside the rubric's words
ROLE_SPELLINGS: dict[str, tuple[str, ...]] = {
    "constant": ("const",),
    "lambert": ("lamb", "lambertian"),
    "blinn": ("blin", "bling", "blinnphong", "blinn_phong"),
    "phong": ("phong",),
}
#: words that describe a role without naming it: matched only where no role's name occurs
ROLE_HINTS: dict[str, tuple[str, ...]] = {
    "constant": ("basic", "flat", "unlit", "color", "colour"),
    "lambert": ("diffuse",),
    "phong": ("specular",),
}
#: name parts that give a generic file's stage (``phong_vs.glsl``, ``phong.frag.txt``)
_STAGE_TOKENS = {
    "vertex": {"vert", "vertex", "vs", "vsh", "vshader", "vertexshader"},
    "fragment": {"frag", "fragment", "fs", "fsh", "fshader", "fragmentshader", "pixel", "ps"},
}
MAX_DEPTH = 3  #: folder levels searched below the submission's folder
MAX_FILES = 256  #: directory entries looked at, at most
_VERSION = re.compile(r"^[ \t]*#[ \t]*version\b")
_COMMENTS = re.compile(r"/\*.*?\*/|//[^\n]*", re.S)
_WRITES_POSITION = re.compile(r"\bgl_Position\s*=")
_FRAGMENT_OUT = re.compile(r"\bgl_Frag(?:Color|Data)\b|\bout\s+(?:(?:highp|mediump|lowp)\s+)?"
                           r"vec4\b")
_CAMEL = re.compile(r"(?<=[a-z0-9])(?=[A-Z])")


def _squash(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "", text.lower())


def _tokens(name: str) -> list[str]:
    return [t for t in re.split(r"[^a-z0-9]+", _CAMEL.sub("_", name).lower()) if t]


def role_tiers(rubric: Rubric) -> list[list[tuple[str, tuple[str, ...]]]]:
    """The words per role, strongest first: each role's own names (the rubric's words and
    :data:`ROLE_SPELLINGS`), then :data:`ROLE_HINTS`; roles in the rubric's order."""
    roles = rubric.submission.roles
    names: list[tuple[str, tuple[str, ...]]] = [
        (r, tuple(dict.fromkeys((*words, *ROLE_SPELLINGS.get(r, ()))))) for r, words in
        roles.items()]
    hints: list[tuple[str, tuple[str, ...]]] = [(r, ROLE_HINTS[r]) for r in roles
                                                 if r in ROLE_HINTS]
    return [names, hints]


def role_of(texts: list[str], rubric: Rubric) -> str | None:
    """The role the first of ``texts`` that gives one gives (see the module docstring)."""
    tiers = role_tiers(rubric)
    for text in texts:
        low = _squash(text)
        if not low:
            continue
        for tier in tiers:
            for role, words in tier:
                if any(_squash(w) and _squash(w) in low for w in words):
                    return role
    return None


def naming_hint(rubric: Rubric) -> str:
    """How to name files so that their role is found (for messages)."""
    roles = rubric.submission.roles
    examples = ", ".join(f"{words[0] if words else role}.frag" for role, words in roles.items())
    also = []
    for role, words in roles.items():
        more = [w for w in (*ROLE_SPELLINGS.get(role, ()), *ROLE_HINTS.get(role, ()))
                if w not in words]
        if more:
            also.append(f"{', '.join(more)} for {role}")
    return ("a shader's role is read from its file's name: name each fragment shader (or "
            f"one-file '#type' program) after the lighting model it implements: {examples}"
            + (f" (also understood: {'; '.join(also)})" if also else ""))


# ---- the files of a folder ---------------------------------------------------------------------
@dataclass(frozen=True)
class ShaderFile:
    """A shader file of a submission: its path relative to the folder, its stage
    (``"vertex"``, ``"fragment"`` or ``"both"``: a one-file program) and its name's role."""

    rel: str
    stage: str
    role: str | None


def _stem(rel: str) -> str:
    """The file's name without its extensions' stage parts (``phong.vert.glsl`` → ``phong``)."""
    name = PurePosixPath(rel).name
    parts = [t for t in re.split(r"[._\-\s]+", name) if t]
    keep = [p for i, p in enumerate(parts) if i == 0 or (
        f".{p.lower()}" not in SHADER_EXTENSIONS
        and p.lower() not in _STAGE_TOKENS["vertex"] | _STAGE_TOKENS["fragment"])]
    return "_".join(keep)


def stage_of(rel: str, text: str) -> str | None:
    """``"vertex"``, ``"fragment"``, ``"both"`` (a one-file program), or None: not a shader
    (a generic file without ``#version``, or one whose stage cannot be told)."""
    ext = PurePosixPath(rel).suffix.lower()
    stages = stages_in(text)
    if len(stages) == 2:
        return "both"
    if stages:
        return stages[0]
    if ext in VERTEX_EXTENSIONS:
        return "vertex"
    if ext in FRAGMENT_EXTENSIONS:
        return "fragment"
    if not any(_VERSION.match(line) for line in split_lines(text)):
        return None
    tokens = set(_tokens(PurePosixPath(rel).name.removesuffix(PurePosixPath(rel).suffix)))
    by_name = [s for s, words in _STAGE_TOKENS.items() if tokens & words]
    if len(by_name) == 1:
        return by_name[0]
    code = _COMMENTS.sub(" ", text)
    if _WRITES_POSITION.search(code):
        return "vertex"
    if _FRAGMENT_OUT.search(code):
        return "fragment"
    return None


def shader_files(root: Path, rubric: Rubric) -> list[ShaderFile]:
    """The shader files in ``root`` (resolved) and up to :data:`MAX_DEPTH` folders below it,
    sorted by path; hidden files and folders, and links leading out, are skipped."""
    out: list[ShaderFile] = []
    seen = 0
    for top, dirs, names in os.walk(root):
        here = Path(top)
        depth = len(here.relative_to(root).parts)
        dirs[:] = sorted(d for d in dirs if not d.startswith(".") and d != "__MACOSX"
                         and depth < MAX_DEPTH)
        for name in sorted(names):
            seen += 1
            if seen > MAX_FILES:
                return sorted(out, key=lambda f: f.rel)
            if name.startswith(".") or PurePosixPath(name).suffix.lower() \
                    not in SHADER_EXTENSIONS:
                continue
            rel = (here / name).relative_to(root).as_posix()
            try:
                text = read_source(resolve_inside(root, rel))
            except (UnsafePath, ShaderError):
                continue
            found = shader_file(rel, text, rubric)
            if found is not None:
                out.append(found)
    return sorted(out, key=lambda f: f.rel)


def shader_file(rel: str, text: str, rubric: Rubric) -> ShaderFile | None:
    """The file at ``rel`` holding ``text`` as a shader file (its stage and its name's role),
    or None when it is not one (:func:`stage_of`)."""
    stage = stage_of(rel, text)
    if stage is None:
        return None
    parent = PurePosixPath(rel).parent.name
    return ShaderFile(rel, stage, role_of([_stem(rel), parent], rubric))


def names_role(rels: list[str], words: str, rubric: Rubric) -> tuple[str | None, int]:
    """The role the first of the files' names gives (their stems; :func:`role_of`), else
    the one ``words`` (what the C++ calls the program: ``phongShader``) name outright — a
    role's own name, not a word that describes one (``basicTexture`` is no constant) — and
    how sure that is (lower is surer: a name before a hint, the first file before the
    next, the files before ``words``)."""
    tiers = role_tiers(rubric)
    for k, rel in enumerate(rels):
        low = _squash(_stem(rel))
        for t, tier in enumerate(tiers):  # as role_of: names, then hints, per name
            for role, names in tier:
                if any(_squash(w) and _squash(w) in low for w in names):
                    return role, k * len(tiers) + t
    low = _squash(words)
    for role, names in tiers[0]:
        if any(_squash(w) and _squash(w) in low for w in names):
            return role, len(rels) * len(tiers)
    return None, len(rels) * len(tiers)


# ---- pairing by role ---------------------------------------------------------------------------
@dataclass
class Pairing:
    """Programs found by role in a folder without a scene file."""

    programs: dict[str, tuple[str, str]] = field(default_factory=dict)  #: role → (vertex, frag)
    unnamed: list[str] = field(default_factory=list)  #: fragment files whose role is unknown
    unpaired: list[str] = field(default_factory=list)  #: fragment files without a vertex shader
    extra: dict[str, list[str]] = field(default_factory=dict)  #: role → files not graded

    def as_dict(self) -> dict[str, Any]:
        return {"programs": {r: list(p) for r, p in self.programs.items()},
                "unnamed": self.unnamed, "unpaired": self.unpaired, "extra": self.extra}


def _base(rel: str) -> str:
    return f"{PurePosixPath(rel).parent}/{_squash(_stem(rel))}"


def _vertex_for(frag: ShaderFile, vertices: list[ShaderFile]) -> str | None:
    if len(vertices) == 1:
        return vertices[0].rel
    same_name = [v for v in vertices if _base(v.rel) == _base(frag.rel)]
    same_role = [v for v in vertices if v.role is not None and v.role == frag.role]
    no_role = [v for v in vertices if v.role is None]
    for group in (same_name, same_role, no_role):
        if group:
            here = [v for v in group if PurePosixPath(v.rel).parent
                    == PurePosixPath(frag.rel).parent]
            return (here or group)[0].rel
    return None


def pair(files: list[ShaderFile], rubric: Rubric) -> Pairing:
    """Programs by role (see the module docstring); every file in order of its path."""
    out = Pairing()
    vertices = [f for f in files if f.stage == "vertex"]
    found: dict[str, list[tuple[str, str]]] = {}
    for f in files:
        if f.stage == "vertex":
            continue
        if f.role is None:
            out.unnamed.append(f.rel)
            continue
        vertex = f.rel if f.stage == "both" else _vertex_for(f, vertices)
        if vertex is None:
            out.unpaired.append(f.rel)
            continue
        found.setdefault(f.role, []).append((vertex, f.rel))
    for role in rubric.submission.roles:
        if role in found:
            out.programs[role] = found[role][0]
            if len(found[role]) > 1:
                out.extra[role] = [frag for _, frag in found[role][1:]]
    return out


# ---- the rubric's scene ------------------------------------------------------------------------
_DEFAULT_CAMERA: dict[str, Any] = {"eye": [0, 0, 8], "target": [0, 0, 0], "up": [0, 1, 0],
                                   "fov_y": 60, "near": 0.1, "far": 100}
_MATERIAL_KEYS = ("color", "ambient", "diffuse", "specular", "shininess")


def _template(rubric: Rubric) -> dict[str, Any]:
    """The probe the rubric's first image check uses (else its first probe; else {})."""
    for item in rubric.items:
        if isinstance(item, MatchItem | LeakItem) and item.probe in rubric.probes:
            return rubric.probes[item.probe]
    return next(iter(rubric.probes.values()), {})


def _sizes(rubric: Rubric) -> list[str]:
    for item in rubric.items:
        if isinstance(item, DeformItem):
            return list(item.sizes)
    return ["640x480"]


def _sub(a: list[float], b: list[float]) -> list[float]:
    return [x - y for x, y in zip(a, b, strict=True)]


def _cross(a: list[float], b: list[float]) -> list[float]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _unit(a: list[float]) -> list[float]:
    n = math.sqrt(sum(x * x for x in a))
    return [x / n for x in a] if n > 0 else a


def rubric_scene(rubric: Rubric, programs: dict[str, tuple[str, str]]) -> dict[str, Any]:
    """A scene (format v1, as a dict) with one sphere per program, in ``programs``' order:
    the camera, lights, render settings and material of the rubric's first probe, the bodies
    on a grid in the plane through the camera's target that fits the narrowest frame the
    rubric's deformation check renders (60 % of its half-width)."""
    probe = _template(rubric)
    camera = dict(probe.get("camera") or _DEFAULT_CAMERA)
    eye = [float(x) for x in camera["eye"]]
    target = [float(x) for x in camera["target"]]
    up = [float(x) for x in camera.get("up", [0, 1, 0])]
    forward = _unit(_sub(target, eye))
    right = _unit(_cross(forward, up))
    if not any(right):  # up parallel to the view: any perpendicular will do
        right = _unit(_cross(forward, [1.0, 0.0, 0.0] if abs(forward[0]) < 0.9 else
                             [0.0, 1.0, 0.0]))
    upward = _cross(right, forward)
    distance = math.sqrt(sum(x * x for x in _sub(target, eye)))
    half_h = distance * math.tan(math.radians(float(camera.get("fov_y", 60))) / 2)
    sizes = [tuple(int(v) for v in s.split("x")) for s in _sizes(rubric)]
    aspect = min(w / h for w, h in sizes)
    half = 0.6 * half_h * min(1.0, aspect)
    n = max(1, len(programs))
    cols = math.ceil(math.sqrt(n))
    rows = math.ceil(n / cols)
    cell = 2 * half / max(cols, rows)
    radius = round(0.35 * cell, 4)
    template: dict[str, Any] = next(iter((probe.get("materials") or {}).values()), {})
    base = {k: template[k] for k in _MATERIAL_KEYS if k in template}
    materials: dict[str, Any] = {}
    objects: list[dict[str, Any]] = []
    for k, (role, (vertex, fragment)) in enumerate(programs.items()):
        materials[role] = {**base, "shader": {"vertex": vertex, "fragment": fragment}}
        x = (k % cols - (cols - 1) / 2) * cell
        y = ((rows - 1) / 2 - k // cols) * cell
        at = [round(t + x * r + y * u, 4) for t, r, u in zip(target, right, upward,
                                                              strict=True)]
        objects.append({"name": role, "mesh": "ball", "material": role,
                        "transform": [{"translate": at}, {"scale": radius}]})
    render = {k: v for k, v in (probe.get("render") or {}).items()
              if k in ("background", "precision")}
    return {"version": 1, "camera": camera,
            "lights": probe.get("lights") or [{"type": "point", "position": eye}],
            "meshes": {"ball": {"builtin": "sphere"}}, "materials": materials,
            "objects": objects, "render": {**render, "sizes": [_sizes(rubric)[0]]}}
