"""Where the geometry says every vertex must land: an independent float64 projection.

Written apart from :mod:`batchrender.transforms` and the renderer on purpose (the check
must not share a mistake with what it checks): no 4 × 4 view or projection matrix, only
the camera's own terms. For a camera at ``eye`` looking at ``target`` with ``up`` and a
vertical field of view ``fov_y``, a frame of ``width × height`` pixels and a world point
p, with d = p − eye:

- f = (target − eye)/|target − eye| (forward), s = f × up / |f × up| (right), u = s × f;
- depth w = f · d (the clip w of a perspective projection: positive in front of the eye);
- x_ndc = c · (s · d) / (a · w), y_ndc = c · (u · d) / w, with c = 1 / tan(fov_y / 2) and
  a = width / height;
- the pixel-edge position in the frame (origin bottom left, as GL's window coordinates):
  X = (x_ndc + 1) · width / 2, Y = (y_ndc + 1) · height / 2.

docs/resolution-check.md derives these and the float32 error bound :func:`expected`
returns with them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from .scene import Camera

#: relative rounding of one float32 operation (the GPU's, u = 2⁻²⁴), and how many a clip
#: coordinate may have accumulated on its magnitude |P|·|V|·|M|·|p|: the three matrices
#: rounded to float32 on upload (3) and three products of 4-term dot products (3 × 4),
#: in any association and with or without fused multiply-adds — 15, to first order; 16
#: covers the second (docs/resolution-check.md)
FLOAT32_EPS = 2.0**-24
ROUNDINGS = 16


@dataclass(frozen=True)
class Basis:
    """The camera's frame: ``eye``, ``forward``, ``right``, ``up`` ``(3,) float64`` (an
    orthonormal right-handed basis), and ``c = 1 / tan(fov_y / 2)``."""

    eye: NDArray[np.float64]
    forward: NDArray[np.float64]
    right: NDArray[np.float64]
    up: NDArray[np.float64]
    c: float


def basis(camera: Camera) -> Basis:
    """The camera's basis, from its eye, target, up and vertical field of view (degrees)."""
    eye = np.asarray(camera.eye, np.float64)
    f = np.asarray(camera.target, np.float64) - eye
    f /= math.sqrt(float(f @ f))
    up = np.asarray(camera.up, np.float64)
    s = np.cross(f, up)
    if not math.sqrt(float(s @ s)) > 1e-9 * max(math.sqrt(float(up @ up)), 1e-300):
        # up ∥ forward: docs/lighting.md's rule, the world axis least aligned with forward
        s = np.cross(f, np.eye(3)[int(np.argmin(np.abs(f)))])
    s /= math.sqrt(float(s @ s))
    u = np.cross(s, f)
    return Basis(eye, f, s, u, 1.0 / math.tan(math.radians(camera.fov_y) / 2.0))


@dataclass(frozen=True)
class Expected:
    """One body's vertices in one frame. ``window : (N, 2) float64`` pixel-edge position
    (x right, y up from the bottom-left corner of the frame); ``depth : (N,)`` the clip w
    (distance along the view axis; ≤ 0 behind the eye); ``slack : (N,) float64`` pixels:
    how far float32 arithmetic on the GPU may move the vertex (never below 1e-3 px);
    ``depth_slack : (N,)``: how far it may move the clip w (a vertex with
    ``|depth| ≤ depth_slack`` may be drawn on either side of the eye)."""

    window: NDArray[np.float64]
    depth: NDArray[np.float64]
    slack: NDArray[np.float64]
    depth_slack: NDArray[np.float64]


@dataclass(frozen=True)
class CameraCoords:
    """A body's vertices in the camera's frame, independent of the frame size: ``right``,
    ``up``, ``depth`` ``(N,) float64`` (s·d, u·d, f·d) and ``magnitude`` ``(N, 3)``: per
    view axis (right, up, depth), the sum of absolute terms a float32 evaluation of that
    coordinate adds up (|view|·|model|·|p|, elementwise: the error bound's scale)."""

    right: NDArray[np.float64]
    up: NDArray[np.float64]
    depth: NDArray[np.float64]
    magnitude: NDArray[np.float64]


def camera_coords(b: Basis, world: NDArray[np.float64], positions: NDArray[np.float32], *,
                  eye_relative: bool) -> CameraCoords:
    """``positions : (N, 3)`` (object space) of a body with ``world : (4, 4)`` in the
    camera's frame. ``eye_relative``: the renderer's float64 mode (model and view composed
    relative to the eye, so the magnitudes are those of p − eye); else the naive float32
    mode's (world and view apart)."""
    p = positions.astype(np.float64)
    m3, t = world[:3, :3], world[:3, 3]
    d = p @ m3.T + (t - b.eye)
    axes = np.stack([b.right, b.up, b.forward])
    cam = d @ axes.T
    # magnitudes: |model · p| term by term, then through the view's rotation (and, in the
    # naive mode, its translation by −R·eye), per view axis
    ap = np.abs(p)
    if eye_relative:
        mag_world = ap @ np.abs(m3).T + np.abs(t - b.eye)
        view_trans = np.zeros(3)
    else:
        mag_world = ap @ np.abs(m3).T + np.abs(t)
        view_trans = np.abs(axes @ b.eye)
    mag = mag_world @ np.abs(axes).T + view_trans
    return CameraCoords(cam[:, 0], cam[:, 1], cam[:, 2], mag)


def project(b: Basis, cc: CameraCoords, width: int, height: int) -> Expected:
    """Where the vertices ``cc`` land in a ``width × height`` frame, and their slack.

    The slack bounds the GPU's float32 error, row by row of the projection (its x row is
    (c/a, 0, 0, 0), its y row (0, c, 0, 0), its w row (0, 0, −1, 0)): each clip coordinate
    is a sum of products whose magnitudes are at most |P|·|V|·|M|·|p| (elementwise absolute
    values) in that row; :data:`ROUNDINGS` roundings of relative size 2⁻²⁴ on it move x by
    δx = n·u·(c/a)·m_right, y by δy = n·u·c·m_up and w by δw = n·u·m_depth, so x/w by
    (δx + |x/w|·δw)/(|w| − δw), and the pixel by that × width/2 (y: × height/2); the
    slack is the length of that (x, y) bound. docs/resolution-check.md."""
    aspect = width / height
    w = cc.depth
    k = ROUNDINGS * FLOAT32_EPS
    dx = k * (b.c / aspect) * cc.magnitude[:, 0]
    dy = k * b.c * cc.magnitude[:, 1]
    dw = k * cc.magnitude[:, 2]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        x_ndc = b.c * cc.right / (aspect * w)
        y_ndc = b.c * cc.up / w
        window = np.stack([(x_ndc + 1.0) * (width / 2.0), (y_ndc + 1.0) * (height / 2.0)],
                          axis=1)
        room = np.abs(w) - dw  # the least |w| the GPU's w can have (≤ 0: any)
        sx = np.where(room > 0, (dx + np.abs(x_ndc) * dw) / room, np.inf) * (width / 2.0)
        sy = np.where(room > 0, (dy + np.abs(y_ndc) * dw) / room, np.inf) * (height / 2.0)
        slack = np.maximum(np.hypot(sx, sy), 1e-3)
    return Expected(window, w, slack, dw)


def expected(b: Basis, world: NDArray[np.float64], positions: NDArray[np.float32],
             width: int, height: int, *, eye_relative: bool) -> Expected:
    """Where ``positions : (N, 3)`` of a body with ``world : (4, 4)`` land in a
    ``width × height`` frame (:func:`camera_coords`, then :func:`project`)."""
    return project(b, camera_coords(b, world, positions, eye_relative=eye_relative),
                   width, height)


def to_window(clip: NDArray[np.float32],
              viewport: tuple[float, float, float, float]) -> tuple[NDArray[np.float64],
                                                                    NDArray[np.float64]]:
    """GL's own mapping of captured ``clip : (N, 4)`` coordinates through ``viewport``
    (x, y, width, height): the window position ``(N, 2)`` and the clip w ``(N,)``."""
    c = clip.astype(np.float64)
    x0, y0, vw, vh = viewport
    w = c[:, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        win = np.stack([x0 + (c[:, 0] / w + 1.0) * vw / 2.0,
                        y0 + (c[:, 1] / w + 1.0) * vh / 2.0], axis=1)
    return win, w
