"""Rubrics: what a submission must contain and how each item is checked and scored.

A rubric is a data file (JSON or TOML) → :func:`load_rubric` → :class:`Rubric` (pydantic,
``extra="forbid"``, frozen), validated like scenes: every problem names the file, the path
inside it and what was expected (:class:`RubricError`). Probe scenes are embedded as scene
format v1 documents and validated by :func:`batchrender.scene.validate_scene`.

The shipped default, ``rubrics/lecture6.json`` (inside the wheel as
``batchrender/rubrics/lecture6.json``), encodes the lecture's three checks; see
:func:`default_rubric_path`.
"""

from __future__ import annotations

import json
import tomllib
from functools import cache
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Discriminator, Field, Tag, ValidationError

from ..errors import Issue, SceneError, json_path
from ..glsl import DEFAULT_ALIASES
from ..sandbox import read_limited
from ..scene import BuiltinMesh, CustomShader, Name, RelPath, Scene, SizeText, validate_scene
from ..sizes import parse_size
from ..validation import MISSING, Model, explained, strict_json, unknown_key

ROLES = ("constant", "lambert", "phong", "blinn")
Role = Literal["constant", "lambert", "phong", "blinn"]
#: the inputs a rubric may require that are attributes (fed by role)
ATTRIBUTE_INPUTS = ("position", "normal")
Input = Literal[
    "position", "normal", "modelMatrix", "viewMatrix", "projectionMatrix", "normalMatrix",
    "cameraPosition", "lightPosition", "lightColor", "lightAttenuation", "materialColor",
    "materialAmbient", "materialDiffuse", "materialSpecular", "materialShininess",
]
UniformName = Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]{0,63}$")]


class RubricError(SceneError):
    """A rubric that cannot be read or validated; names the file and the path inside it."""


class Tolerance(Model):
    """When a submission's image agrees with the reference image.

    Compared over the pixels both images cover with a body (the id pass) where either
    image is brighter than ``pixel`` 8-bit levels — where the term being checked shows: a
    pixel fails when any channel differs by more than ``pixel`` levels; at most ``budget``
    of those pixels may fail; the FLIP mean over them must be at most ``flip_mean``.
    Silhouettes must agree too: at most ``coverage`` of the pixels either image covers may
    be covered by only one of them (rasterisation at the edges; more means the bodies are
    not where the scene puts them).
    """

    pixel: int = Field(16, ge=0, le=255)
    budget: float = Field(0.02, ge=0.0, le=1.0, allow_inf_nan=False)
    flip_mean: float = Field(0.13, ge=0.0, le=1.0, allow_inf_nan=False)
    coverage: float = Field(0.02, ge=0.0, le=1.0, allow_inf_nan=False)


class MaterialVariant(Model):
    """Material parameters a probe variant sets (the rest keep the probe scene's values)."""

    color: tuple[float, float, float] | None = None
    ambient: float | None = Field(None, ge=0.0, le=1e3, allow_inf_nan=False)
    diffuse: float | None = Field(None, ge=0.0, le=1e3, allow_inf_nan=False)
    specular: float | None = Field(None, ge=0.0, le=1e3, allow_inf_nan=False)
    shininess: float | None = Field(None, ge=0.0, le=1e6, allow_inf_nan=False)

    def overrides(self) -> dict[str, Any]:
        return {k: (list(v) if isinstance(v, tuple) else v)
                for k, v in self.model_dump().items() if v is not None}


class ItemBase(Model):
    id: Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]{0,31}$")]
    title: Annotated[str, Field(min_length=1, max_length=200)]
    #: the item's weight: a passed item scores ``points``, a failed one 0
    points: float = Field(1.0, ge=0.0, le=1000.0, allow_inf_nan=False)
    #: inputs the shader(s) the item grades must read; a missing one fails the item
    requires: tuple[Input, ...] = ()


class Fitted(Model):
    """Which coefficients a shader that writes them in must have (its image is fitted:
    docs/grading.md). ``ambient``: "grey" (the course template's ``vec3(0.1)``), "colour"
    (the strength times the object's colour) or "either"; ``shininess``: the range h must
    fall in, or None (the student's choice); ``highlight``: "white" (the same in every
    channel, within 0.02) or "either". The defaults leave every coefficient to the student."""

    ambient: Literal["grey", "colour", "either"] = "either"
    shininess: tuple[float, float] | None = None
    highlight: Literal["white", "either"] = "either"


class MatchItem(ItemBase):
    """The student's ``role`` shader on ``probe`` with ``material`` vs the built-in
    ``reference`` shader on the same scene: the images must agree within ``tolerance``.
    A shader with its coefficients written in is fitted instead; ``fitted`` says which of
    its coefficients are the student's choice."""

    check: Literal["match"]
    probe: Name
    role: Role
    reference: Role
    material: MaterialVariant = Field(default_factory=MaterialVariant)
    size: SizeText = "320x240"
    tolerance: Tolerance = Field(default_factory=Tolerance)
    fitted: Fitted = Field(default_factory=Fitted)


class LeakItem(ItemBase):
    """No specular on the unlit side: the student's ``role`` shader on ``probe`` with the
    specular-only ``material``; the unlit region is where the reference's diffuse-only
    render is exactly 0, shrunk by ``erode`` pixels (the terminator is rasterised slightly
    differently by different normal interpolations). A pixel there brighter than ``level``
    8-bit levels leaks; more than ``budget_pixels`` leaking pixels fail the item."""

    check: Literal["no_leak"]
    probe: Name
    role: Role
    material: MaterialVariant = Field(default_factory=MaterialVariant)
    size: SizeText = "320x240"
    level: int = Field(2, ge=0, le=255)
    erode: int = Field(1, ge=0, le=8)
    budget_pixels: int = Field(0, ge=0)


class SceneShadersItem(ItemBase):
    """The student's scene holds at least ``min_objects`` bodies and at least one body per
    role in ``roles``; with ``own_shaders`` a body counts for a role only when its material
    uses the student's own GLSL files (a built-in shader name does not count)."""

    check: Literal["scene_shaders"]
    min_objects: int = Field(4, ge=0, le=10_000)
    roles: tuple[Role, ...] = ("constant", "lambert", "phong", "blinn")
    own_shaders: bool = True


class DeformItem(ItemBase):
    """The student's scene rendered at every size of ``sizes``: no body's silhouette may
    change shape between sizes (:mod:`batchrender.resolution_check`). Every vertex shader of
    the scene must read each input of ``requires`` (by default the projection, whose aspect
    follows the frame)."""

    check: Literal["no_deform"]
    sizes: tuple[SizeText, ...] = Field(("640x480", "1920x1080", "1080x1920", "800x800"),
                                        min_length=2, max_length=8)
    requires: tuple[Input, ...] = ("projectionMatrix",)


def _item_tag(v: Any) -> str | None:
    if isinstance(v, dict):
        c = v.get("check")
        return c if isinstance(c, str) else None
    return getattr(v, "check", None)


Item = Annotated[
    Annotated[MatchItem, Tag("match")] | Annotated[LeakItem, Tag("no_leak")]
    | Annotated[SceneShadersItem, Tag("scene_shaders")] | Annotated[DeformItem, Tag("no_deform")],
    Discriminator(_item_tag, custom_error_type="check",
                  custom_error_message='expected "check": "match", "no_leak", '
                                       '"scene_shaders" or "no_deform"'),
]


class Limits(Model):
    """What one submission may use. ``seconds`` is wall-clock from the moment its worker is
    ready (a fresh process with its own context) to its last item; ``startup_seconds``
    bounds the worker's start (our code, not the student's). ``memory_mb`` is the worker's
    address-space limit (RLIMIT_AS). ``triangles`` bounds the triangles of the student's
    scene (every object counted), ``mesh_mb`` each mesh file it reads."""

    seconds: float = Field(60.0, gt=0.0, le=3600.0, allow_inf_nan=False)
    startup_seconds: float = Field(120.0, gt=0.0, le=3600.0, allow_inf_nan=False)
    memory_mb: int = Field(2048, ge=256, le=1 << 20)
    triangles: int = Field(2_000_000, ge=1, le=100_000_000)
    mesh_mb: float = Field(64.0, gt=0.0, le=1024.0, allow_inf_nan=False)


def _default_role_names() -> dict[Role, tuple[str, ...]]:
    # blinn before phong: a "blinn_phong.frag" is Blinn's
    return {"constant": ("constant",), "lambert": ("lambert",), "blinn": ("blinn",),
            "phong": ("phong",)}


class SubmissionLayout(Model):
    """What a submission folder holds: one scene file (``scene``, relative to the folder)
    whose materials name the student's shaders. A material's role is its built-in shader's
    name, or, for the student's own GLSL, the first role (in the order given here) one of
    whose words occurs in the fragment file's name, the vertex file's name or the
    material's name (checked in that order, case-insensitive)."""

    scene: RelPath = "scene.json"
    roles: dict[Role, tuple[Annotated[str, Field(min_length=1, max_length=32)], ...]] = Field(
        default_factory=_default_role_names)


class Rubric(Model):
    """A whole rubric file (version 1)."""

    rubric: Literal[1]
    title: Annotated[str, Field(min_length=1, max_length=200)]
    submission: SubmissionLayout = Field(default_factory=SubmissionLayout)
    #: canonical input → the names a student's shader may use for it (replaces the
    #: built-in list for that input; "position"/"normal" name vertex attributes)
    aliases: dict[Input, tuple[UniformName, ...]] = Field(default_factory=dict)
    limits: Limits = Field(default_factory=Limits)
    #: probe scenes (scene format v1), built-in meshes and shaders only
    probes: dict[Name, dict[str, Any]] = Field(default_factory=dict)
    items: tuple[Item, ...] = Field(min_length=1, max_length=64)

    @property
    def max_points(self) -> float:
        return float(sum(i.points for i in self.items))

    def alias_table(self) -> dict[str, tuple[str, ...]]:
        """The Gpu's alias table: the built-in one with this rubric's entries replacing."""
        return {**DEFAULT_ALIASES, **{k: tuple(v) for k, v in self.aliases.items()}}

    def accepted_names(self, canonical: str) -> tuple[str, ...]:
        if canonical in ATTRIBUTE_INPUTS and canonical not in self.aliases:
            return ()
        return self.alias_table().get(canonical, (canonical,))

    def probe_scene(self, name: str) -> Scene:
        return validate_scene(self.probes[name], f"rubric probe {name}")

    def sizes(self) -> list[tuple[int, int]]:
        """Every frame size the rubric renders (for the limit checks)."""
        out: list[str] = []
        for i in self.items:
            out += list(i.sizes) if isinstance(i, DeformItem) else \
                [i.size] if isinstance(i, MatchItem | LeakItem) else []
        return [parse_size(s) for s in out]


def _describe(err: Any) -> str:
    t, ctx = err["type"], err.get("ctx") or {}
    if t == "missing":
        return MISSING
    if t == "literal_error":
        return f"expected {ctx.get('expected', '')}, got {json.dumps(err.get('input'))[:60]}"
    return str(err["msg"])


def _clean(loc: tuple[int | str, ...]) -> tuple[int | str, ...]:
    tags = {"match", "no_leak", "scene_shaders", "no_deform"}
    return tuple(p for p in loc if not (isinstance(p, str) and ("[" in p or p in tags)))


def validate_rubric(data: Any, file: str = "<rubric>") -> Rubric:
    """Parsed JSON/TOML → :class:`Rubric`, or :class:`RubricError` listing every problem."""
    if not isinstance(data, dict):
        raise RubricError(file, "expected an object (a table) at the top level")
    context: dict[str, Any] = {}
    try:
        rubric = Rubric.model_validate(data, context=context)
    except ValidationError as e:
        found: list[Issue] = []
        meant: set[str | None] = set()
        for err in e.errors(include_url=False):
            loc = _clean(tuple(err["loc"]))
            if err["type"] == "extra_forbidden":
                issue, m = unknown_key(loc, data, context)
                found.append(issue)
                meant.add(m)
            else:
                found.append(Issue(json_path(loc), _describe(err)))
        raise RubricError(file, explained(found, meant)) from None
    issues: list[Issue] = []
    seen: set[str] = set()
    for k, item in enumerate(rubric.items):  # what one model alone cannot see: references
        if item.id in seen:
            issues.append(Issue(f"items[{k}].id", f"item ids must be unique: {item.id!r} "
                                                  "is used twice"))
        seen.add(item.id)
        if isinstance(item, MatchItem | LeakItem) and item.probe not in rubric.probes:
            issues.append(Issue(f"items[{k}]", f"unknown probe {item.probe!r}; defined: "
                                               f"{', '.join(sorted(rubric.probes)) or 'none'}"))
    for name, probe in rubric.probes.items():
        try:
            scene = validate_scene(probe, file)
        except SceneError as se:
            issues += [Issue(f"probes.{name}" + (f".{i.path}" if i.path else ""), i.message)
                       for i in se.issues]
            continue
        for key, mesh in scene.meshes.items():
            if not isinstance(mesh, BuiltinMesh):
                issues.append(Issue(f"probes.{name}.meshes.{key}",
                                    "a probe uses built-in meshes only"))
        for key, mat in scene.materials.items():
            if isinstance(mat.shader, CustomShader):
                issues.append(Issue(f"probes.{name}.materials.{key}.shader",
                                    "a probe names a built-in shader (the grader swaps in the "
                                    "student's and the reference's)"))
    if issues:
        raise RubricError(file, issues)
    return rubric


#: the most a rubric file may hold (the shipped ones: a few KiB), read no further
MAX_RUBRIC_BYTES = 1 << 20


def load_rubric(path: Path) -> Rubric:
    """Read a ``.json`` or ``.toml`` rubric, as a scene is read: a regular file (no FIFO,
    no device) of at most :data:`MAX_RUBRIC_BYTES`; JSON nested at most 100 deep, TOML as
    deep as its parser goes; every failure is a :class:`RubricError`."""
    try:
        raw = read_limited(path, MAX_RUBRIC_BYTES)
    except OSError as e:
        raise RubricError(str(path), f"cannot read: {e.strerror or e}") from None
    except ValueError as e:  # not a regular file, too big
        raise RubricError(str(path), str(e)) from None
    bad: list[Issue] = []
    kind = path.suffix.lstrip(".").upper() or "JSON"
    try:
        if path.suffix.lower() == ".toml":
            data = tomllib.loads(raw.decode("utf-8"))
        else:
            data, bad = strict_json(raw)  # NaN, Infinity and 1e400 with their JSON paths
    except (ValueError, UnicodeDecodeError) as e:
        raise RubricError(str(path), f"invalid {kind}: {e}") from None
    except RecursionError:  # tomllib recurses per level (JSON's depth is scanned first)
        raise RubricError(str(path), f"invalid {kind}: nested too deep") from None
    if bad:
        raise RubricError(str(path), bad)
    try:
        return validate_rubric(data, str(path))
    except RecursionError:
        raise RubricError(str(path), "nested too deep") from None


@cache
def rubric_dir() -> Path:
    """The shipped rubrics: inside the installed package, else the source tree's top level."""
    here = Path(__file__).resolve().parent.parent  # the batchrender package
    for candidate in (here / "rubrics", here.parent / "rubrics"):
        if (candidate / "lecture6.json").is_file():
            return candidate
    raise FileNotFoundError(f"shipped rubrics not found next to {here}")


def default_rubric_path() -> Path:
    return rubric_dir() / "lecture6.json"


def with_limits(rubric: Rubric, *, seconds: float | None = None,
                memory_mb: int | None = None) -> Rubric:
    """The rubric with its limits overridden (the command line's --time-limit/--memory-mb),
    validated like the file's."""
    update: dict[str, Any] = {}
    if seconds is not None:
        update["seconds"] = seconds
    if memory_mb is not None:
        update["memory_mb"] = memory_mb
    if not update:
        return rubric
    try:
        limits = Limits.model_validate({**rubric.limits.model_dump(), **update})
    except ValidationError as e:
        flags = {"seconds": "--time-limit", "memory_mb": "--memory-mb"}
        raise ValueError("; ".join(f"{flags.get(str(err['loc'][0]), err['loc'][0])}: "
                                   f"{err['msg']}" for err in e.errors())) from None
    return rubric.model_copy(update={"limits": limits})
