"""All of batchrender's matrix math, in one convention.

Convention (see docs/lighting.md):

- Right-handed world, column vectors: ``p_world = M @ p_object``.
- Every matrix here is a ``(4, 4) float64`` (or ``(3, 3) float64``) numpy array in math
  (row, column) order. :func:`to_gl` turns one into the column-major float32 bytes GLSL wants.
- Angles are in degrees at the API, radians inside.
- Clip space is OpenGL's: x, y, z in [-1, 1] after the divide, the camera looks down -z.

Nothing here knows about scenes or GL; the scene resolver and the renderer both call in.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

Mat4 = NDArray[np.float64]
Mat3 = NDArray[np.float64]
Vec3 = NDArray[np.float64]

#: Singular-matrix threshold for |det| of a 3×3 block relative to the product of its column
#: norms (1 for an orthogonal matrix, 0 for a singular one). Scales like 1e-4 keep this at 1.
DEGENERACY_TOL = 1e-12


def vec3(v: ArrayLike) -> Vec3:
    """``v : 3 floats`` → ``(3,) float64``."""
    a = np.asarray(v, dtype=np.float64).reshape(3)
    return a


def identity() -> Mat4:
    return np.eye(4, dtype=np.float64)


def translate(t: ArrayLike) -> Mat4:
    """Translation by ``t : (3,)`` world units (as ``glm::translate(I, t)``)."""
    m = np.eye(4)
    m[:3, 3] = vec3(t)
    return m


def scale(s: float | ArrayLike) -> Mat4:
    """Scale by a number or per axis ``(sx, sy, sz)`` (as ``glm::scale(I, s)``)."""
    sv = np.full(3, float(s)) if isinstance(s, int | float) else vec3(s)
    return np.diag([*sv, 1.0])


def rotate(angle_deg: float, axis: ArrayLike) -> Mat4:
    """Right-handed rotation by ``angle_deg`` degrees about ``axis`` (as ``glm::rotate``).

    Rodrigues' formula: R = c·I + s·[k]× + (1 - c)·k kᵀ for the unit axis k.
    """
    k = vec3(axis)
    n = np.linalg.norm(k)
    if not n > 0.0:
        raise ValueError("rotation axis must have non-zero length")
    k = k / n  # unit axis
    a = math.radians(angle_deg)
    c, s = math.cos(a), math.sin(a)
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])  # [k]×
    m = np.eye(4)
    m[:3, :3] = c * np.eye(3) + s * kx + (1.0 - c) * np.outer(k, k)
    return m


def compose(steps: Sequence[Mat4]) -> Mat4:
    """``step1 @ step2 @ ...``: the last step acts on the vertices first (glm call order)."""
    m = identity()
    for s in steps:
        m = m @ s
    return m


def degeneracy(m3: Mat3) -> float:
    """|det| relative to the product of column norms: 1 for orthogonal, 0 for singular."""
    norms = np.prod(np.linalg.norm(m3, axis=0))
    if not norms > 0.0 or not np.isfinite(norms):
        return 0.0
    return float(abs(np.linalg.det(m3)) / norms)


def normal_matrix(model: Mat4) -> Mat3:
    """``transpose(inverse(mat3(model)))`` in float64: ``(4, 4) → (3, 3)``.

    Keeps normals perpendicular to transformed tangents: (N n)ᵀ (M t) = nᵀ Nᵀ M t = nᵀ t = 0
    requires Nᵀ M = I, i.e. N = M⁻ᵀ. Normals are re-normalised in the shader, so the
    overall scale of N does not matter; for a singular ``mat3(model)`` this raises.
    """
    m3 = model[:3, :3]
    if degeneracy(m3) < DEGENERACY_TOL:
        raise ValueError("singular model matrix: no normal matrix (a zero scale?)")
    inv: Mat3 = np.linalg.inv(m3).astype(np.float64)
    return inv.T


def look_at(
    eye: ArrayLike, target: ArrayLike, up: ArrayLike
) -> tuple[Mat4, bool]:
    """World → view matrix, as ``glm::lookAt(eye, target, up)``.

    Returns ``(view : (4, 4) float64, fallback_used : bool)``. When ``up`` is parallel to the
    view direction (no unique roll), the world axis least aligned with the view direction
    replaces it — deterministic, and reported by the caller. ``eye == target`` is refused
    (there is no view direction); scene validation rejects it earlier.
    """
    e, t, u = vec3(eye), vec3(target), vec3(up)
    f = t - e
    fn = np.linalg.norm(f)
    if not fn > 0.0:
        raise ValueError("camera eye equals target: no view direction")
    f = f / fn  # forward, unit
    s = np.cross(f, u)  # side = forward × up
    fallback = False
    if not float(np.linalg.norm(s)) > 1e-9 * max(float(np.linalg.norm(u)), 1e-300):
        # up ∥ forward: take the world axis least aligned with forward (ties: x before y before z)
        axis = np.eye(3)[int(np.argmin(np.abs(f)))]
        s = np.cross(f, axis)
        fallback = True
    s = s / np.linalg.norm(s)  # side, unit
    uu = np.cross(s, f)  # true up, unit (s ⟂ f, both unit)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, uu, -f  # rows: camera axes in world coordinates
    m[:3, 3] = -m[:3, :3] @ e  # then move the eye to the origin
    return m, fallback


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> Mat4:
    """View → clip, as ``glm::perspective(radians(fov_y), aspect, near, far)``.

    ``fov_y_deg`` is the full vertical field of view, ``aspect`` = width / height of the frame
    being rendered. Depth maps view z = -near → -1 and z = -far → +1.
    """
    if not (0.0 < fov_y_deg < 180.0 and aspect > 0.0 and 0.0 < near < far):
        raise ValueError(f"bad perspective: fov_y={fov_y_deg} aspect={aspect} {near=} {far=}")
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)  # cot(fov/2): y scale
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect  # x scale: same pixel size in x as in y
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)  # z: -near → -1, -far → +1 after the divide
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0  # w = -z_view (perspective divide)
    return m


def perspective_reversed_z(fov_y_deg: float, aspect: float, near: float, far: float) -> Mat4:
    """View → clip for a ``[0, 1]`` clip depth with near → 1 and far → 0 ("reversed Z").

    For ``glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE)`` with a float32 depth buffer, clear
    0 and ``GL_GREATER``. The x, y and w rows are those of :func:`perspective` (the same
    image); only depth differs: ``depth = z_clip / w = near·(far + z) / ((far - near)·(-z))``,
    about ``near / distance``, which a float keeps to 2⁻²⁴ *relative* precision at every
    distance (a fixed-point or ``1 - near/distance`` depth loses it far from the eye).
    """
    m = perspective(fov_y_deg, aspect, near, far)
    # z_clip = A·z + B with A·(-near) + B = near (depth 1) and A·(-far) + B = 0 (depth 0)
    m[2, 2] = near / (far - near)
    m[2, 3] = far * near / (far - near)
    return m


def to_gl(m: NDArray[np.float64]) -> bytes:
    """A math-order float64 matrix → column-major float32 bytes for a GLSL ``mat3``/``mat4``.
    Refuses (ValueError) a matrix that is not finite in float32."""
    if not fits_float32(m):
        raise ValueError("non-finite matrix (or beyond float32's range)")
    return np.ascontiguousarray(m.T, dtype=np.float32).tobytes()


FLOAT32_MAX = float(np.finfo(np.float32).max)  #: 3.4e38


def fits_float32(m: NDArray[np.float64]) -> bool:
    """Finite, and finite once rounded to float32 (what GLSL receives)."""
    return bool(np.all(np.isfinite(m)) and np.all(np.abs(m) <= FLOAT32_MAX))


def normal_for_gl(n: Mat3) -> Mat3:
    """The normal matrix as uploaded: ``n`` times a power of two that puts its largest entry
    in [0.5, 1) when that entry lies outside [2⁻⁶⁰, 2⁶⁰] — a scale of 1e-50 has normal-matrix
    entries of 1e50, beyond float32. Normals are re-normalised in the shader, so a positive
    factor changes no normal; a power of two changes only exponents (exact)."""
    big = float(np.abs(n).max())
    if 2.0**-60 <= big <= 2.0**60:
        return n
    _, e = math.frexp(big)  # big = mantissa · 2^e, mantissa in [0.5, 1)
    out: Mat3 = np.ldexp(n, -e)
    return out
