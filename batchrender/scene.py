"""Scene format version 1: the validated, frozen model of a scene file.

JSON text → :func:`parse_scene` → :class:`Scene` (pydantic, ``extra="forbid"``, frozen).
Every problem becomes an :class:`~batchrender.errors.Issue` with the JSON path and what was
expected; :class:`~batchrender.errors.SceneError` carries them with the file name.
Nothing here touches GL or loads meshes; see :mod:`batchrender.resolve` for that.
"""

from __future__ import annotations

import difflib
import json
import math
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from .errors import Issue, SceneError, json_path
from .sandbox import UnsafePath, check_relative, read_limited
from .sizes import SIZE_PATTERN, frame_bytes_too_big, parse_size, supersampled_too_big
from .validation import (
    MISSING,
    JSONTooDeep,
    Model,
    dedupe,
    explained,
    jsonable,
    strict_json,
    unknown_key,
)

# ---- limits: anything beyond these is refused at validation, with its path -----------------
MAX_COORD = 1e9  #: |coordinate| in world units; keeps every product of matrices finite
MAX_LIGHTS = 8
MAX_NODES = 10_000
MAX_DEPTH = 32
MAX_SIZES = 32
MAX_SHININESS = 1e6
MIN_FOV_Y = 1e-3  #: degrees; cot(fov_y / 2) ≈ 1.1e5, finite in float32 at any frame aspect
MAX_FILE_BYTES = 64 * 1024 * 1024  #: a scene file; mesh files have their own limit
SHADER_NAMES = ("constant", "lambert", "phong", "blinn")

Coord = Annotated[float, Field(allow_inf_nan=False, ge=-MAX_COORD, le=MAX_COORD)]
Unit = Annotated[float, Field(allow_inf_nan=False, ge=0.0, le=1.0)]
Gain = Annotated[float, Field(allow_inf_nan=False, ge=0.0, le=1e3)]
Vec3 = tuple[Coord, Coord, Coord]
Color = tuple[Unit, Unit, Unit]
Name = Annotated[str, Field(pattern=r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}$")]


def _length(v: Sequence[float]) -> float:
    return math.sqrt(sum(x * x for x in v))


# ---- camera and lights ------------------------------------------------------------------------
class Camera(Model):
    """A perspective camera. ``fov_y``: full vertical field of view in degrees."""

    eye: Vec3
    target: Vec3
    up: Vec3 = (0.0, 1.0, 0.0)
    #: at least MIN_FOV_Y: a narrower view scales by cot(fov_y / 2) beyond what float32 holds
    fov_y: float = Field(60.0, ge=MIN_FOV_Y, lt=180.0, allow_inf_nan=False)
    near: float = Field(0.1, gt=0.0, le=MAX_COORD, allow_inf_nan=False)
    far: float = Field(100.0, gt=0.0, le=MAX_COORD, allow_inf_nan=False)

    @model_validator(mode="after")
    def _consistent(self) -> Camera:
        if not self.far > self.near:
            raise PydanticCustomError(
                "camera", "far ({far}) must be greater than near ({near})",
                {"far": self.far, "near": self.near},
            )
        d = tuple(t - e for t, e in zip(self.target, self.eye, strict=True))
        if not _length(d) > 1e-9 * max(1.0, _length(self.eye)):
            raise PydanticCustomError(
                "camera", "eye and target must differ (there is no view direction)", {}
            )
        if not _length(self.up) > 0.0:
            raise PydanticCustomError("camera", "up must be a non-zero vector", {})
        return self


class PointLight(Model):
    """A point light; ``attenuation`` = (c, l, q) in att = 1 / (c + l·d + q·d²)."""

    type: Literal["point"] = "point"
    position: Vec3
    color: tuple[Gain, Gain, Gain] = (1.0, 1.0, 1.0)
    attenuation: tuple[Gain, Gain, Gain] = (1.0, 0.0, 0.0)

    @field_validator("attenuation")
    @classmethod
    def _not_all_zero(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        if not any(x > 0.0 for x in v):
            raise PydanticCustomError(
                "attenuation", "at least one of (c, l, q) must be > 0", {}
            )
        return v

    @property
    def attenuated(self) -> bool:
        """False for the constant (c, 0, 0) case, which needs no per-fragment arithmetic."""
        return self.attenuation[1] != 0.0 or self.attenuation[2] != 0.0


# ---- meshes -----------------------------------------------------------------------------------
class BuiltinMesh(Model):
    """A mesh generated in code. ``sphere`` is the course's UV sphere (16 bands × 32 segments)
    by default; ``bands``/``segments`` refine it; ``decimals`` rounds every float as a header
    printed with that many decimals would (the lecture's listing shows 3). ``exact`` (sphere
    only) draws the analytic sphere instead: a bound (the unit cube's 12 triangles) whose
    fragment shader intersects the eye ray with the unit sphere (shaders/sphere_exact.frag)."""

    builtin: Literal["sphere", "plane", "cube"]
    bands: int = Field(16, ge=2, le=1024)
    segments: int = Field(32, ge=3, le=2048)
    decimals: int | None = Field(None, ge=1, le=9)
    exact: bool = False

    @model_validator(mode="after")
    def _exact_sphere_only(self) -> BuiltinMesh:
        if self.exact and self.builtin != "sphere":
            raise PydanticCustomError("exact", "'exact' is for the sphere only (the analytic "
                                      "sphere); a {what} is drawn as its triangles",
                                      {"what": self.builtin})
        return self


def _relative(v: str) -> str:
    try:
        check_relative(v)
    except UnsafePath as e:
        raise PydanticCustomError("path", "{why}", {"why": str(e)}) from None
    return v


#: A path relative to the scene's (or submission's) folder that cannot leave it by its
#: spelling; links are checked when the file is opened (paths.resolve_inside).
RelPath = Annotated[str, AfterValidator(_relative)]


class FileMesh(Model):
    """A mesh file inside the scene's folder: trimesh formats or the course's C headers."""

    file: RelPath
    decimals: int | None = Field(None, ge=1, le=9)


def _mesh_tag(v: Any) -> str | None:
    if isinstance(v, dict):
        has = [k for k in ("builtin", "file") if k in v]
        return has[0] if len(has) == 1 else None
    if isinstance(v, BuiltinMesh | FileMesh):
        return "builtin" if isinstance(v, BuiltinMesh) else "file"
    return None


MeshSpec = Annotated[
    Annotated[BuiltinMesh, Tag("builtin")] | Annotated[FileMesh, Tag("file")],
    Discriminator(
        _mesh_tag,
        custom_error_type="mesh",
        custom_error_message='expected {"builtin": "sphere" | "plane" | "cube"} or {"file": "..."}',
    ),
]


# ---- materials --------------------------------------------------------------------------------
class CustomShader(Model):
    """A pair of GLSL files next to the scene, following the course's conventions."""

    vertex: RelPath
    fragment: RelPath


def _shader_tag(v: Any) -> str | None:
    if isinstance(v, str):
        return "builtin"
    if isinstance(v, dict | CustomShader):
        return "custom"
    return None


ShaderSpec = Annotated[
    Annotated[Literal["constant", "lambert", "phong", "blinn"], Tag("builtin")]
    | Annotated[CustomShader, Tag("custom")],
    Discriminator(
        _shader_tag,
        custom_error_type="shader",
        custom_error_message=(
            'expected "constant", "lambert", "phong", "blinn" '
            'or {"vertex": "x.vert", "fragment": "x.frag"}'
        ),
    ),
]


class Material(Model):
    """Material parameters of the lighting contract (docs/lighting.md)."""

    shader: ShaderSpec
    color: Color = (1.0, 1.0, 1.0)
    ambient: float = Field(0.1, ge=0.0, le=1e3, allow_inf_nan=False)
    diffuse: float = Field(1.0, ge=0.0, le=1e3, allow_inf_nan=False)
    specular: float = Field(1.0, ge=0.0, le=1e3, allow_inf_nan=False)
    shininess: float = Field(32.0, ge=0.0, le=MAX_SHININESS, allow_inf_nan=False)
    #: where lighting is evaluated: per fragment (Phong shading) or per vertex (Gouraud)
    shading: Literal["fragment", "vertex"] = "fragment"


# ---- transforms and the object tree -----------------------------------------------------------
def _nonzero(v: float, what: str) -> float:
    if v == 0.0:
        raise PydanticCustomError("scale", "must be non-zero (a zero {what} is singular)",
                                  {"what": what})
    return v


class Rotation(Model):
    angle: float = Field(allow_inf_nan=False, ge=-1e6, le=1e6)
    axis: Vec3

    @field_validator("axis")
    @classmethod
    def _axis(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        if not _length(v) > 0.0:
            raise PydanticCustomError("axis", "rotation axis must be a non-zero vector", {})
        return v


class Translate(Model):
    translate: Vec3


class Rotate(Model):
    rotate: Rotation


ScaleValue = Annotated[float, Field(allow_inf_nan=False, ge=-1e6, le=1e6)]


def _scale_tag(v: Any) -> str | None:
    if isinstance(v, int | float) and not isinstance(v, bool):
        return "uniform"
    return "axes" if isinstance(v, list | tuple) else None


class Scale(Model):
    scale: Annotated[
        Annotated[ScaleValue, Tag("uniform")]
        | Annotated[tuple[ScaleValue, ScaleValue, ScaleValue], Tag("axes")],
        Discriminator(_scale_tag, custom_error_type="scale",
                      custom_error_message="expected a number or [sx, sy, sz]"),
    ]

    @field_validator("scale")
    @classmethod
    def _no_zero(cls, v: float | tuple[float, ...]) -> float | tuple[float, ...]:
        for x in (v,) if isinstance(v, float | int) else v:
            _nonzero(x, "scale")
        return v


Row4 = tuple[Coord, Coord, Coord, Coord]


class MatrixStep(Model):
    """A 4×4 affine matrix as 4 rows in math order (translation in the last column)."""

    matrix: tuple[Row4, Row4, Row4, Row4]

    @field_validator("matrix")
    @classmethod
    def _affine(cls, m: tuple[Row4, ...]) -> tuple[Row4, ...]:
        if tuple(m[3]) != (0.0, 0.0, 0.0, 1.0):
            raise PydanticCustomError(
                "matrix", "the last row must be [0, 0, 0, 1] (an affine matrix)", {}
            )
        return m


_STEP_KEYS = ("translate", "rotate", "scale", "matrix")


def _step_tag(v: Any) -> str | None:
    if isinstance(v, dict):
        has = [k for k in _STEP_KEYS if k in v]
        return has[0] if len(has) == 1 and len(v) == 1 else None
    classes: tuple[type[Model], ...] = (Translate, Rotate, Scale, MatrixStep)
    for k, cls in zip(_STEP_KEYS, classes, strict=True):
        if isinstance(v, cls):
            return k
    return None


Step = Annotated[
    Annotated[Translate, Tag("translate")]
    | Annotated[Rotate, Tag("rotate")]
    | Annotated[Scale, Tag("scale")]
    | Annotated[MatrixStep, Tag("matrix")],
    Discriminator(
        _step_tag,
        custom_error_type="step",
        custom_error_message=(
            'expected an object with exactly one key: "translate", "rotate", "scale" or "matrix"'
        ),
    ),
]


class Node(Model):
    """An object: optional geometry plus a transform, and children placed in its frame."""

    name: Annotated[str, Field(min_length=1, max_length=100)] | None = None
    mesh: str | None = None
    material: str | None = None
    transform: tuple[Step, ...] = Field(default=(), max_length=64)
    children: tuple[Node, ...] = Field(default=(), max_length=MAX_NODES)

    @model_validator(mode="after")
    def _geometry(self) -> Node:
        if self.mesh is not None and self.material is None:
            raise PydanticCustomError("node", "an object with a mesh needs a material", {})
        if self.mesh is None and self.material is not None:
            raise PydanticCustomError("node", "a material without a mesh draws nothing", {})
        return self


# ---- render settings --------------------------------------------------------------------------
def _size(v: Any) -> str:
    if not isinstance(v, str):
        raise PydanticCustomError("size", 'expected a string such as "640x480"', {})
    try:
        w, h = parse_size(v)
    except ValueError as e:
        raise PydanticCustomError("size", "{why}", {"why": str(e)}) from None
    return f"{w}x{h}"


SizeText = Annotated[str, BeforeValidator(_size),
                     Field(json_schema_extra={"pattern": SIZE_PATTERN})]


class Render(Model):
    """How to render: sizes, background and the quality knobs (all opt-in)."""

    sizes: tuple[SizeText, ...] = Field(default=("640x480",), min_length=1,
                                  max_length=MAX_SIZES)
    background: Color = (0.0, 0.0, 0.0)
    #: MSAA samples (0 or 1 = off); capped at the context's GL_MAX_SAMPLES, noted in the report
    msaa: int = Field(0, ge=0, le=64)
    #: supersampling factor per axis (1 = off): render k·W × k·H, box-filter down
    supersample: int = Field(1, ge=1, le=4)
    #: float64: model-view composed on the CPU relative to the eye (stable far from the
    #: origin); float32: model and view uploaded separately as a naive GL program does
    precision: Literal["float64", "float32"] = "float64"

    @field_validator("sizes")
    @classmethod
    def _sizes(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        if len(set(v)) != len(v):
            raise PydanticCustomError("size", "each size may appear once", {})
        return v

    @property
    def size_tuples(self) -> list[tuple[int, int]]:
        return [parse_size(s) for s in self.sizes]


class Scene(Model):
    """A whole scene file (version 1)."""

    schema_: str | None = Field(None, alias="$schema")
    version: Literal[1]
    camera: Camera
    lights: tuple[PointLight, ...] = Field(default=(), max_length=MAX_LIGHTS)
    meshes: dict[Name, MeshSpec] = Field(default_factory=dict, max_length=256)
    materials: dict[Name, Material] = Field(default_factory=dict, max_length=256)
    objects: tuple[Node, ...] = Field(min_length=1, max_length=MAX_NODES)
    render: Render = Field(default_factory=Render)

    model_config = ConfigDict(
        extra="forbid", frozen=True, populate_by_name=True,
        json_schema_extra={"title": "batchrender scene, version 1"},
    )

    def walk(self) -> Iterator[tuple[str, Node, int]]:
        """Pre-order ``(json_path, node, depth)`` over the whole object tree."""
        stack: list[tuple[str, Node, int]] = [
            (f"objects[{i}]", n, 0) for i, n in reversed(list(enumerate(self.objects)))
        ]
        while stack:
            path, node, depth = stack.pop()
            yield path, node, depth
            stack.extend(
                (f"{path}.children[{i}]", c, depth + 1)
                for i, c in reversed(list(enumerate(node.children)))
            )


# ---- loading ----------------------------------------------------------------------------------
def _describe(err: Any) -> str:
    """A pydantic error → what was expected, in plain words."""
    t, ctx, inp = err["type"], err.get("ctx") or {}, err.get("input")
    got = f", got {json.dumps(inp)[:60]}" if jsonable(inp) else ""
    if t == "missing":
        return MISSING
    if t in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {"greater_than": ">", "greater_than_equal": "≥", "less_than": "<",
              "less_than_equal": "≤"}[t]
        bound = next(iter(ctx.values()))
        return f"must be {op} {bound}{got}"
    if t in ("float_type", "float_parsing", "int_type", "int_parsing", "int_from_float"):
        return f"expected {'an integer' if t.startswith('int') else 'a number'}{got}"
    if t == "finite_number":
        return "must be a finite number"
    if t in ("tuple_type", "list_type"):
        return f"expected an array{got}"
    if t == "too_short":
        return f"expected at least {ctx.get('min_length')} item(s), got {ctx.get('actual_length')}"
    if t == "too_long":
        return f"expected at most {ctx.get('max_length')} item(s), got {ctx.get('actual_length')}"
    if t == "model_type" or t == "dict_type":
        return f"expected an object{got}"
    if t == "string_type":
        return f"expected a string{got}"
    if t == "string_pattern_mismatch":
        return f"expected a name of letters, digits, '_', '.', '-' (at most 64){got}"
    if t == "literal_error":
        return f"expected {ctx.get('expected', '')}{got}"
    if t in _OWN_ERRORS:  # raised by our validators: the message already says it all
        return str(err["msg"])
    return f"{err['msg']}{got}"


_OWN_ERRORS = {"step", "mesh", "shader", "scale", "camera", "node", "size", "path",
               "axis", "matrix", "attenuation"}


# Pydantic adds union tags and validator names to error locations; a JSON path has neither.
_TAGS = {"builtin", "file", "custom", "translate", "rotate", "scale", "matrix", "uniform", "axes"}


def _clean_loc(loc: tuple[int | str, ...], data: Any) -> tuple[int | str, ...]:
    """Drop the location parts that are pydantic's (tags, `function-after[...]`), keeping
    those that exist in the JSON document."""
    out: list[int | str] = []
    node = data
    for k, part in enumerate(loc):
        if isinstance(part, str) and ("[" in part or ("-" in part and part not in _key_set(node))):
            continue
        if _is_tag(loc[:k], part):  # even when the JSON object has a key of that name
            continue
        in_dict = isinstance(node, dict) and part in node
        in_list = isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node)
        if in_dict or in_list:
            out.append(part)
            node = node[part]
        elif part in _TAGS and not (isinstance(node, dict) and part in node):
            continue
        else:
            out.append(part)
            node = None
    return tuple(out)


def _is_tag(prev: tuple[int | str, ...], part: int | str) -> bool:
    """Whether ``part`` is the tag pydantic inserts after a tagged union's own location
    (``meshes.<name>``, ``materials.<name>.shader``, ``transform[i]``, a step's ``scale``),
    which a JSON path must skip even when the object has a key of that name."""
    if not isinstance(part, str) or part not in _TAGS:
        return False
    prev = tuple(p for p in prev if not (isinstance(p, str) and "[" in p))
    return (
        (len(prev) == 2 and prev[0] == "meshes")
        or (len(prev) == 3 and prev[0] == "materials" and prev[2] == "shader")
        or (len(prev) >= 2 and prev[-2] == "transform" and isinstance(prev[-1], int))
        or (part in ("uniform", "axes") and prev[-1:] == ("scale",))
    )


def _key_set(node: Any) -> set[str]:
    return set(node) if isinstance(node, dict) else set()


def validate_scene(data: Any, file: str = "<scene>") -> Scene:
    """Parsed JSON → :class:`Scene`, or :class:`SceneError` listing every problem found."""
    too_deep = _too_deep(data)
    if too_deep:  # before pydantic, whose recursion limit would give a worse message
        raise SceneError(file, [Issue(too_deep, f"objects nest at most {MAX_DEPTH} deep")])
    context: dict[str, Any] = {}
    try:
        scene = Scene.model_validate(data, context=context)
    except ValidationError as e:
        issues = []
        meant: set[str | None] = set()
        errors = e.errors(include_url=False)
        locs = [tuple(err["loc"]) for err in errors]
        for err in errors:
            raw = tuple(err["loc"])
            if err["type"] == "too_short" and any(o[: len(raw)] == raw and o != raw for o in locs):
                continue  # a tuple whose items failed also counts as too short: say it once
            loc = _clean_loc(raw, data)
            if err["type"] == "extra_forbidden":
                issue, m = unknown_key(loc, data, context)
                issues.append(issue)
                meant.add(m)
                continue
            issues.append(_short_array(loc, data) or Issue(json_path(loc), _describe(err)))
        raise SceneError(file, explained(dedupe(issues), meant)) from None
    issues = [*_cross_references(scene), *_frame_limits(scene.render)]
    if issues:
        raise SceneError(file, issues)
    return scene


def _too_deep(data: Any) -> str | None:
    """The JSON path of the first object nested deeper than MAX_DEPTH, if any."""
    if not isinstance(data, dict) or not isinstance(data.get("objects"), list):
        return None
    stack = [(f"objects[{i}]", n, 0) for i, n in enumerate(data["objects"])]
    while stack:
        path, node, depth = stack.pop()
        if depth >= MAX_DEPTH:
            return path
        if isinstance(node, dict) and isinstance(node.get("children"), list):
            stack += [(f"{path}.children[{i}]", c, depth + 1)
                      for i, c in enumerate(node["children"])]
    return None


def _short_array(loc: tuple[int | str, ...], data: Any) -> Issue | None:
    """A missing item past the end of a JSON array → "expected N items, got M" on the array.
    (N is the smallest length that has the missing index; the tuples here are of 3 or 4.)"""
    if not loc or not isinstance(loc[-1], int):
        return None
    parent: Any = data
    for part in loc[:-1]:
        try:
            parent = parent[part]
        except (KeyError, IndexError, TypeError):
            return None
    if not isinstance(parent, list) or loc[-1] < len(parent):
        return None
    want = 4 if loc[-1] == 3 else 3
    noun = "rows" if parent and all(isinstance(x, list) for x in parent) else "numbers"
    return Issue(json_path(loc[:-1]), f"expected {want} {noun}, got {len(parent)}")


def _cross_references(scene: Scene) -> Iterator[Issue]:
    """What pydantic cannot see alone: names that refer to other parts of the file."""
    names: dict[str, str] = {}
    for count, (path, node, depth) in enumerate(scene.walk(), start=1):
        if count > MAX_NODES:
            yield Issue("objects", f"at most {MAX_NODES} objects in the whole tree")
            return
        if depth >= MAX_DEPTH:
            yield Issue(path, f"objects nest at most {MAX_DEPTH} deep")
            return
        if node.mesh is not None and node.mesh not in scene.meshes:
            yield Issue(f"{path}.mesh", _unknown("mesh", node.mesh, scene.meshes))
        if node.material is not None and node.material not in scene.materials:
            yield Issue(f"{path}.material", _unknown("material", node.material, scene.materials))
        if node.name is not None:
            if node.name in names:
                yield Issue(f"{path}.name",
                            f"duplicate name {node.name!r} (also {names[node.name]})")
            names[node.name] = path


def _frame_limits(render: Render) -> Iterator[Issue]:
    """Each size whose supersampled frame passes the pixel limit (known without a context;
    a side beyond the context's own limit is refused when rendering)."""
    k = render.supersample
    for i, (w, h) in enumerate(render.size_tuples):
        # the samples the context allows are known when rendering: here at least 2
        samples = 2 if render.msaa > 1 else 0
        why = supersampled_too_big(w, h, k) or frame_bytes_too_big(
            w, h, k, samples, f"render.msaa {render.msaa} (at least 2 samples)"
            if samples else "")
        if why:
            yield Issue(f"render.sizes[{i}]", why)


def _unknown(kind: str, name: str, known: dict[str, Any]) -> str:
    close = difflib.get_close_matches(name, list(known), n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return f"unknown {kind} {name!r}{hint}; defined: {', '.join(sorted(known)) or 'none'}"


def _node_too_deep(loc: tuple[int | str, ...]) -> str | None:
    """The JSON path of the node MAX_DEPTH levels down ``loc`` when ``loc`` runs down
    ``objects[i].children[j]…`` that far, else None."""
    chain = loc[:2 + 2 * MAX_DEPTH]
    keys, indices = chain[0::2], chain[1::2]
    if (len(chain) == 2 + 2 * MAX_DEPTH and keys[0] == "objects"
            and all(k == "children" for k in keys[1:])
            and all(isinstance(i, int) for i in indices)):
        return json_path(chain)
    return None


def parse_scene(text: str | bytes, file: str = "<scene>") -> Scene:
    """Scene JSON text → :class:`Scene`. Refuses NaN, Infinity, overflowing numbers and
    duplicate keys, which Python's json module would otherwise accept."""
    try:
        data, bad = strict_json(text)
    except JSONTooDeep as e:  # before json recurses: the first node too deep, else where
        node = _node_too_deep(e.loc)
        if node:
            raise SceneError(file, [Issue(node, f"objects nest at most {MAX_DEPTH} deep")]) \
                from None
        raise SceneError(file, [Issue(e.path, f"line {e.lineno}, column {e.colno}: JSON nested "
                                      f"more than {e.limit} deep; at most {e.limit}")]) from None
    except json.JSONDecodeError as e:
        raise SceneError(file, f"line {e.lineno}, column {e.colno}: invalid JSON: {e.msg}") \
            from None
    except (ValueError, RecursionError) as e:
        raise SceneError(file, f"invalid JSON: {e}") from None
    if bad:
        raise SceneError(file, bad)
    if not isinstance(data, dict):
        raise SceneError(file, "expected a JSON object at the top level")
    return validate_scene(data, file)


def load_scene(path: Path) -> Scene:
    """Read and validate a scene file; every failure is a :class:`SceneError` naming it."""
    try:
        text = read_limited(path, MAX_FILE_BYTES)
    except ValueError as e:
        raise SceneError(str(path), str(e)) from None
    except OSError as e:
        raise SceneError(str(path), f"cannot read: {e.strerror or e}") from None
    return parse_scene(text, str(path))


def json_schema() -> dict[str, Any]:
    """The JSON Schema of version 1, for editors (``"$schema"`` in a scene)."""
    schema = Scene.model_json_schema(by_alias=True)
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **schema}
