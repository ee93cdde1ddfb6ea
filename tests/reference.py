"""Analytic float64 ray-cast reference renderer for batchrender scenes (format version 1).

This module is the "truth" the OpenGL renderer is tested against. It implements
``docs/lighting.md`` literally and is deliberately independent of ``batchrender``:
it imports only numpy and the standard library.

Every object whose mesh is ``{"builtin": "sphere", ...}`` is treated as the exact unit
sphere (radius 1, centred at the object-space origin) under its world matrix, i.e. an
ellipsoid in world space; tessellation keys are ignored (the reference is the limit of
infinitely fine tessellation). One primary ray is cast through every pixel centre; the
nearest intersection whose view depth lies in ``[near, far]`` is shaded per fragment.

Numerical notes:

* All work is done relative to the eye (the eye is moved to the origin before any
  arithmetic), so a scene translated far from the origin renders the same as one near it.
* Rays are intersected in object space (``p = A^-1 (x - t)`` with ``A`` the linear part
  and ``t`` the translation of the world matrix), so the quadric is always the unit sphere.
* The discriminant is computed from the ray's perpendicular offset from the centre
  (``b^2 - a c = a (1 - |o_perp|^2)``), which avoids the catastrophic cancellation of the
  textbook form when the object-space origin is far away (e.g. scale ``[1e-4, 1, 1]``);
  the roots use the stable ``q = -(b + sign(b) sqrt(disc))``, ``t0 = q / a``, ``t1 = c / q``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "SHADERS",
    "Reference",
    "camera_rays",
    "node_names",
    "render_reference",
    "shade",
    "world_matrices",
]

#: Built-in shader names of the lighting contract.
SHADERS = ("constant", "lambert", "phong", "blinn")

# Guards from docs/lighting.md.
_LIGHT_ON_SURFACE = 1e-6  # d <= this: L = N
_MIN_ATTENUATION_DENOM = 1e-6  # att = 1 / max(c + l d + q d^2, 1e-6)
_MIN_HALF_VECTOR = 1e-6  # |L + V| < this: no Blinn specular

_CAMERA_DEFAULTS = {"up": (0.0, 1.0, 0.0), "fov_y": 60.0, "near": 0.1, "far": 100.0}
_LIGHT_DEFAULTS = {"color": (1.0, 1.0, 1.0), "attenuation": (1.0, 0.0, 0.0)}
_MATERIAL_DEFAULTS = {
    "color": (1.0, 1.0, 1.0),
    "ambient": 0.1,
    "diffuse": 1.0,
    "specular": 1.0,
    "shininess": 32.0,
}


@dataclass(frozen=True)
class Reference:
    """Result of :func:`render_reference` for one frame size."""

    color: np.ndarray  # (H, W, 3) float64 in [0, 1], clamped; background where nothing is hit
    ids: np.ndarray  # (H, W) int32 pre-order node index of the visible hit, -1 for none
    depth: np.ndarray  # (H, W) float64 view depth dot(P - eye, f), +inf where none
    normal: np.ndarray  # (H, W, 3) float64 unit world normal at the hit, 0 where none
    names: list[str]  # node names in pre-order (unnamed: JSON path like "objects[2]")

    def to_8bit(self) -> np.ndarray:
        """(H, W, 3) uint8 ``round(255 * color)`` (halves round up), no gamma."""
        scaled = np.floor(255.0 * np.clip(self.color, 0.0, 1.0) + 0.5)
        return np.asarray(scaled, dtype=np.uint8)


# --------------------------------------------------------------------------------------
# small helpers


def _vec3(value: Any, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{what}: expected 3 finite numbers, got {value!r}")
    return arr


def _normalize(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return (v / |v|, |v|) along the last axis; zero vectors stay zero."""
    length = np.sqrt(_dot(v, v))
    safe = np.where(length > 0.0, length, 1.0)
    return v / safe[..., None], length


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot product along the last axis (broadcasting)."""
    a, b = np.broadcast_arrays(a, b)
    return np.asarray(np.einsum("...i,...i->...", a, b))


# --------------------------------------------------------------------------------------
# transforms and the object tree


def _translate(v: Any) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = _vec3(v, "translate")
    return m


def _rotate(spec: Any) -> np.ndarray:
    """Right-handed rotation by ``angle`` degrees about the normalised axis (glm::rotate)."""
    if not isinstance(spec, Mapping) or "angle" not in spec or "axis" not in spec:
        raise ValueError(f"rotate: expected {{'angle': deg, 'axis': [x, y, z]}}, got {spec!r}")
    axis = _vec3(spec["axis"], "rotate.axis")
    n = float(np.linalg.norm(axis))
    if n == 0.0:
        raise ValueError("rotate.axis must not be zero")
    a = axis / n
    angle = math.radians(float(spec["angle"]))
    c, s = math.cos(angle), math.sin(angle)
    cross = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    m = np.eye(4)
    m[:3, :3] = c * np.eye(3) + s * cross + (1.0 - c) * np.outer(a, a)
    return m


def _scale(v: Any) -> np.ndarray:
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        factors = np.full(3, float(v))
    else:
        factors = _vec3(v, "scale")
    if np.any(factors == 0.0) or not np.all(np.isfinite(factors)):
        raise ValueError(f"scale factors must be finite and non-zero, got {v!r}")
    return np.diag([*factors, 1.0])


def _matrix(rows: Any) -> np.ndarray:
    m = np.asarray(rows, dtype=np.float64)
    if m.shape != (4, 4) or not np.all(np.isfinite(m)):
        raise ValueError(f"matrix: expected 4 rows of 4 finite numbers, got {rows!r}")
    if not np.array_equal(m[3], [0.0, 0.0, 0.0, 1.0]):
        raise ValueError(f"matrix: must be affine (last row [0, 0, 0, 1]), got {rows!r}")
    return m.copy()


_STEPS = {"translate": _translate, "rotate": _rotate, "scale": _scale, "matrix": _matrix}


def _local_matrix(transform: Any, label: str) -> np.ndarray:
    if not isinstance(transform, Sequence) or isinstance(transform, (str, bytes)):
        raise ValueError(f"object {label}: 'transform' must be a list of steps")
    model = np.eye(4)
    for k, step in enumerate(transform):
        if not isinstance(step, Mapping) or len(step) != 1:
            raise ValueError(f"object {label}: transform[{k}] must have exactly one key")
        ((kind, arg),) = step.items()
        if kind not in _STEPS:
            raise ValueError(f"object {label}: unknown transform step {kind!r}")
        try:
            model = model @ _STEPS[kind](arg)
        except ValueError as exc:
            raise ValueError(f"object {label}: transform[{k}]: {exc}") from None
    return model


@dataclass(frozen=True)
class _Node:
    index: int
    name: str
    path: str
    world: np.ndarray
    obj: Mapping[str, Any]

    @property
    def label(self) -> str:
        return repr(self.name) if self.name == self.path else f"{self.name!r} ({self.path})"


def _walk(scene: Mapping[str, Any]) -> list[_Node]:
    nodes: list[_Node] = []

    def visit(obj: Any, path: str, parent: np.ndarray) -> None:
        if not isinstance(obj, Mapping):
            raise ValueError(f"object {path}: must be a JSON object")
        name = obj.get("name")
        name = path if name is None else str(name)
        label = repr(name) if name == path else f"{name!r} ({path})"
        world = parent @ _local_matrix(obj.get("transform", []), label)
        nodes.append(_Node(len(nodes), name, path, world, obj))
        for k, child in enumerate(obj.get("children", [])):
            visit(child, f"{path}.children[{k}]", world)

    for k, obj in enumerate(scene.get("objects", [])):
        visit(obj, f"objects[{k}]", np.eye(4))
    return nodes


def world_matrices(scene: dict[str, Any]) -> list[np.ndarray]:
    """(4, 4) float64 world matrix of every node, groups included, in pre-order."""
    return [node.world for node in _walk(scene)]


def node_names(scene: dict[str, Any]) -> list[str]:
    """Node names in pre-order; unnamed nodes get their JSON path (``objects[1].children[0]``)."""
    return [node.name for node in _walk(scene)]


# --------------------------------------------------------------------------------------
# camera


def _camera(scene: Mapping[str, Any]) -> dict[str, Any]:
    cam = scene.get("camera")
    if not isinstance(cam, Mapping) or "eye" not in cam or "target" not in cam:
        raise ValueError("scene.camera with 'eye' and 'target' is required")
    eye = _vec3(cam["eye"], "camera.eye")
    target = _vec3(cam["target"], "camera.target")
    up = _vec3(cam.get("up", _CAMERA_DEFAULTS["up"]), "camera.up")
    fov_y = float(cam.get("fov_y", _CAMERA_DEFAULTS["fov_y"]))
    near = float(cam.get("near", _CAMERA_DEFAULTS["near"]))
    far = float(cam.get("far", _CAMERA_DEFAULTS["far"]))
    if not 0.0 < fov_y < 180.0:
        raise ValueError(f"camera.fov_y must be in (0, 180) degrees, got {fov_y}")
    if not 0.0 < near < far or not math.isfinite(far):
        raise ValueError(f"camera: need 0 < near < far < inf, got near={near}, far={far}")
    f, flen = _normalize(target - eye)
    if flen == 0.0:
        raise ValueError("camera: eye and target coincide")
    s, slen = _normalize(np.cross(f, up))
    if slen <= 1e-12 * float(np.linalg.norm(up)):
        raise ValueError("camera: up is parallel to the view direction")
    u = np.cross(s, f)
    return {"eye": eye, "f": f, "s": s, "u": u, "fov_y": fov_y, "near": near, "far": far}


def camera_rays(
    scene: dict[str, Any], width: int, height: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Primary rays through the pixel centres: ``(eye (3,), dirs (H, W, 3) unit, f (3,))``.

    Pixel ``(i, j)`` (column ``i`` from the left, row ``j`` from the top) has its centre at
    NDC ``x = 2 (i + 0.5) / W - 1``, ``y = 1 - 2 (j + 0.5) / H`` and the direction
    ``normalize(f + x tan(fov_y/2) aspect s + y tan(fov_y/2) u)``, ``aspect = W / H``.
    """
    width, height = _check_size(width, height)
    cam = _camera(scene)
    return cam["eye"], _directions(cam, width, height), cam["f"]


def _check_size(width: int, height: int) -> tuple[int, int]:
    if int(width) != width or int(height) != height or width < 1 or height < 1:
        raise ValueError(f"frame size must be positive integers, got {width}x{height}")
    return int(width), int(height)


def _directions(cam: Mapping[str, Any], width: int, height: int) -> np.ndarray:
    tan_half = math.tan(math.radians(cam["fov_y"]) / 2.0)
    aspect = width / height
    x = 2.0 * (np.arange(width) + 0.5) / width - 1.0
    y = 1.0 - 2.0 * (np.arange(height) + 0.5) / height
    sx = (x * (tan_half * aspect))[None, :, None] * cam["s"]
    uy = (y * tan_half)[:, None, None] * cam["u"]
    dirs, _ = _normalize(cam["f"] + sx + uy)
    return dirs


# --------------------------------------------------------------------------------------
# lighting contract


def _material(material: Mapping[str, Any], label: str = "material") -> dict[str, Any]:
    if not isinstance(material, Mapping):
        raise ValueError(f"{label}: material must be a JSON object")
    shader = material.get("shader")
    if isinstance(shader, Mapping):
        raise ValueError(f"{label}: custom (dict) shaders are not supported by the reference")
    if shader not in SHADERS:
        raise ValueError(f"{label}: unknown shader {shader!r} (expected one of {SHADERS})")
    params: dict[str, Any] = {"shader": shader}
    params["color"] = _vec3(material.get("color", _MATERIAL_DEFAULTS["color"]), "color")
    for key in ("ambient", "diffuse", "specular"):
        value = np.asarray(material.get(key, _MATERIAL_DEFAULTS[key]), dtype=np.float64)
        if value.shape not in ((), (3,)) or not np.all(np.isfinite(value)):
            raise ValueError(f"{label}: {key} must be a finite number (or 3 numbers)")
        params[key] = value
    shininess = float(material.get("shininess", _MATERIAL_DEFAULTS["shininess"]))
    if not (math.isfinite(shininess) and shininess >= 0.0):
        raise ValueError(f"{label}: shininess must be finite and >= 0, got {shininess}")
    params["shininess"] = shininess
    return params


def _light(light: Mapping[str, Any], k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if not isinstance(light, Mapping):
        raise ValueError(f"lights[{k}]: must be a JSON object")
    kind = light.get("type", "point")
    if kind != "point":
        raise ValueError(f"lights[{k}]: only point lights are defined, got {kind!r}")
    position = _vec3(light.get("position"), f"lights[{k}].position")
    color = _vec3(light.get("color", _LIGHT_DEFAULTS["color"]), f"lights[{k}].color")
    att = _vec3(
        light.get("attenuation", _LIGHT_DEFAULTS["attenuation"]), f"lights[{k}].attenuation"
    )
    return position, color, att


def _specular_power(s: np.ndarray, shininess: float) -> np.ndarray:
    """f(s) = s^shininess, and 1 when shininess == 0 (the limit; pow(0, 0) := 1)."""
    if shininess == 0.0:
        return np.ones_like(s)
    return np.asarray(np.power(s, shininess))


def shade(
    points: np.ndarray,
    normals: np.ndarray,
    eye: np.ndarray,
    material: Mapping[str, Any],
    lights: Sequence[Mapping[str, Any]],
    *,
    clamp: bool = True,
) -> np.ndarray:
    """Evaluate the lighting contract of docs/lighting.md.

    ``points`` and ``normals`` are ``(..., 3)`` world-space arrays (normals are normalised
    here), ``eye`` is the eye position (3,) (or broadcastable to ``points``), ``material``
    is a scene material dict (defaults applied) and ``lights`` the scene's light list.
    Returns the ``(..., 3)`` float64 colour, clamped to ``[0, 1]`` unless ``clamp=False``.
    """
    mat = _material(material)
    P = np.asarray(points, dtype=np.float64)
    N, _ = _normalize(np.broadcast_to(np.asarray(normals, dtype=np.float64), P.shape))
    color = mat["color"]
    if mat["shader"] == "constant":
        out = np.broadcast_to(color, P.shape).copy()
        return np.clip(out, 0.0, 1.0) if clamp else out

    E = np.asarray(eye, dtype=np.float64)
    V, vlen = _normalize(E - P)
    V = np.where((vlen > 0.0)[..., None], V, N)  # only for P == E (never a visible hit)
    out = np.broadcast_to(mat["ambient"] * color, P.shape).copy()  # ambient added once
    for k, light in enumerate(lights):
        S, Lc, (c, lin, quad) = _light(light, k)
        to_light = S - P
        d = np.sqrt(_dot(to_light, to_light))
        on_surface = d <= _LIGHT_ON_SURFACE
        L = np.where(on_surface[..., None], N, to_light / np.where(on_surface, 1.0, d)[..., None])
        att = 1.0 / np.maximum(c + lin * d + quad * d * d, _MIN_ATTENUATION_DENOM)
        n_dot_l = _dot(N, L)
        out += (mat["diffuse"] * np.maximum(n_dot_l, 0.0) * att)[..., None] * color * Lc
        if mat["shader"] == "lambert":
            continue
        lit_side = n_dot_l >= 0.0  # spec = 0 if N.L < 0
        if mat["shader"] == "phong":
            R = 2.0 * n_dot_l[..., None] * N - L
            s = np.maximum(_dot(R, V), 0.0)
            ok = lit_side
        else:  # blinn
            H, hlen = _normalize(L + V)
            s = np.maximum(_dot(N, H), 0.0)
            ok = lit_side & (hlen >= _MIN_HALF_VECTOR)
        f_s = np.where(ok, _specular_power(s, mat["shininess"]), 0.0)
        out += (mat["specular"] * f_s * att)[..., None] * Lc
    return np.clip(out, 0.0, 1.0) if clamp else out


# --------------------------------------------------------------------------------------
# ray casting


def _resolve(table: Mapping[str, Any], ref: Any, kind: str, label: str) -> Mapping[str, Any]:
    if isinstance(ref, Mapping):  # inline definition
        return ref
    if not isinstance(ref, str) or ref not in table:
        raise ValueError(f"object {label}: unknown {kind} {ref!r}")
    value = table[ref]
    if not isinstance(value, Mapping):
        raise ValueError(f"object {label}: {kind} {ref!r} must be a JSON object")
    return value


def _intersect(
    o: np.ndarray, d: np.ndarray, cos_f: np.ndarray, near: float, far: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest ray parameter of ``o + t d`` on the unit sphere with depth in [near, far].

    ``o`` (3,) is the object-space ray origin, ``d`` (3, N) the object-space directions
    (not unit), ``cos_f`` (N,) = dot(world direction, f) so that depth = t * cos_f.
    Returns ``(index, t, depth)`` for the rays with a visible hit only.
    """
    a = np.einsum("ij,ij->j", d, d)
    b = o @ d  # half of the usual b
    k = b / a
    # |o_perp|^2 with o_perp = o - (b / a) d, the ray point closest to the centre
    r2 = (o[0] - k * d[0]) ** 2 + (o[1] - k * d[1]) ** 2 + (o[2] - k * d[2]) ** 2
    idx = np.nonzero(r2 <= 1.0)[0]
    a, b, cos_sel = a[idx], b[idx], cos_f[idx]
    r = np.sqrt(r2[idx])
    h = (1.0 - r) * (1.0 + r)  # disc / a, where disc = b^2 - a c, without cancellation
    sq = np.sqrt(a * np.maximum(h, 0.0))
    q = -(b + np.copysign(sq, b))
    olen = float(np.linalg.norm(o))
    c = (olen - 1.0) * (olen + 1.0)
    nz = q != 0.0  # q == 0 only for b == 0 and disc == 0, where both roots are 0
    t0 = np.where(nz, q / a, 0.0)
    t1 = np.where(nz, c / np.where(nz, q, 1.0), 0.0)
    t_front = np.minimum(t0, t1)
    t_back = np.maximum(t0, t1)
    z_front = t_front * cos_sel
    z_back = t_back * cos_sel
    front_ok = (z_front >= near) & (z_front <= far)
    back_ok = ~front_ok & (z_back >= near) & (z_back <= far)
    keep = front_ok | back_ok
    t = np.where(front_ok, t_front, t_back)[keep]
    depth = np.where(front_ok, z_front, z_back)[keep]
    return idx[keep], t, depth


def render_reference(scene: dict[str, Any], width: int, height: int) -> Reference:
    """Ray-cast ``scene`` at ``width`` x ``height`` with one ray per pixel centre."""
    width, height = _check_size(width, height)
    if scene.get("version", 1) != 1:
        raise ValueError(f"unsupported scene version {scene.get('version')!r}")
    cam = _camera(scene)
    nodes = _walk(scene)
    meshes = scene.get("meshes", {})
    materials = scene.get("materials", {})
    lights = scene.get("lights", [])
    for k, light in enumerate(lights):
        _light(light, k)  # validate early
    background = _vec3(
        scene.get("render", {}).get("background", (0.0, 0.0, 0.0)), "render.background"
    )

    eye = cam["eye"]
    dirs = _directions(cam, width, height).reshape(-1, 3)
    dirs_t = np.ascontiguousarray(dirs.T)  # (3, N): component rows are fast to combine
    cos_f = cam["f"] @ dirs_t
    npix = dirs.shape[0]

    # Geometry: every node with a mesh must be a builtin sphere with a built-in shader.
    shapes: list[tuple[_Node, dict[str, Any], np.ndarray, np.ndarray]] = []
    for node in nodes:
        if node.obj.get("mesh") is None:
            continue  # group node: transform only
        mesh = _resolve(meshes, node.obj["mesh"], "mesh", node.label)
        if mesh.get("builtin") != "sphere":
            raise ValueError(
                f"object {node.label}: only builtin sphere meshes are supported by the "
                f"reference, got {dict(mesh)!r}"
            )
        if node.obj.get("material") is None:
            raise ValueError(f"object {node.label}: has a mesh but no material")
        material = dict(_resolve(materials, node.obj["material"], "material", node.label))
        _material(material, f"object {node.label}")  # validate (custom shader etc.)
        A = node.world[:3, :3]
        if np.linalg.det(A) == 0.0:
            raise ValueError(f"object {node.label}: singular world matrix")
        A_inv = np.linalg.inv(A)
        # Eye-relative: o = A^-1 (eye - t), subtraction first (no cancellation via inv(M)).
        o = A_inv @ (eye - node.world[:3, 3])
        shapes.append((node, material, A_inv, o))

    best_depth = np.full(npix, np.inf)
    best_t = np.full(npix, np.nan)
    best_shape = np.full(npix, -1, dtype=np.int64)
    with np.errstate(divide="ignore", invalid="ignore"):
        for k, (_, _, A_inv, o) in enumerate(shapes):
            idx, t, depth = _intersect(o, A_inv @ dirs_t, cos_f, cam["near"], cam["far"])
            closer = depth < best_depth[idx]  # ties: the earlier node in pre-order wins
            idx = idx[closer]
            best_depth[idx] = depth[closer]
            best_t[idx] = t[closer]
            best_shape[idx] = k

    color = np.broadcast_to(np.clip(background, 0.0, 1.0), (npix, 3)).copy()
    normal = np.zeros((npix, 3))
    ids = np.full(npix, -1, dtype=np.int32)
    # Lights relative to the eye: shading is translation invariant, and this keeps
    # S - P and E - P free of cancellation far from the world origin.
    rel_lights = [
        dict(light, position=(_vec3(light["position"], "light") - eye).tolist()) for light in lights
    ]
    for k, (node, material, A_inv, o) in enumerate(shapes):
        sel = np.nonzero(best_shape == k)[0]
        if sel.size == 0:
            continue
        t = best_t[sel]
        d_sel = dirs[sel]
        p_obj = o + t[:, None] * (d_sel @ A_inv.T)
        n_world, _ = _normalize(p_obj @ A_inv)  # inverse(A)^T p_obj
        rel_p = t[:, None] * d_sel  # P - eye
        color[sel] = shade(rel_p, n_world, np.zeros(3), material, rel_lights)
        normal[sel] = n_world
        ids[sel] = node.index

    if not (np.all(np.isfinite(color)) and np.all(np.isfinite(normal))):
        raise AssertionError("reference produced non-finite colour or normal")  # pragma: no cover
    return Reference(
        color=color.reshape(height, width, 3),
        ids=ids.reshape(height, width),
        depth=best_depth.reshape(height, width),
        normal=normal.reshape(height, width, 3),
        names=[node.name for node in nodes],
    )
