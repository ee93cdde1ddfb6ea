"""The resolution check: every body measures the same at every frame size.

Convention. A silhouette is measured on the object-id pass (one node index per pixel, no
anti-aliasing) in **units of the frame height H, from the frame centre, y up**: pixel
``(col i, row j)`` (row 0 at the top) is the square ``[i, i+1] × [j, j+1]`` in pixel-edge
coordinates, and a pixel-edge point ``(u, v)`` sits at ``x = (u − W/2) / H``,
``y = (H/2 − v) / H``. So the frame spans ``y ∈ [−½, ½]`` and ``x ∈ [−W/2H, W/2H]``.

Expectation, independent of the renderer's matrices. With a vertical field of view, the
image plane's extent at unit distance is ``2·tan(fov_y/2)`` over H pixels vertically and,
with aspect = W/H, over W pixels horizontally: a pixel has the same size on both axes and
that size scales with 1/H. Two frames of one scene therefore show the same picture, scaled
by the ratio of their heights and cropped to their widths. Every measure below, in units of
H from the centre, must agree across sizes — up to what rasterising at a finite resolution
can move it (the tolerances).

Tolerances, for two frames of heights ``H_a``, ``H_b``, with ``p = 1 / min(H_a, H_b)`` the
larger pixel in units of H:

- **Positions** (bbox edges ``x0 y0 x1 y1``, centroid ``cx cy``) and **axes**
  (``major minor``): ``1.5 p``. A pixel is covered iff its centre is inside the outline
  (GL's rule), so each frame puts an edge within half of *its own* pixel of the true edge;
  two frames differ by at most ``½ p_a + ½ p_b ≤ p``. The other ``½ p`` covers the extreme
  row or column at a tangent or a corner of 90° or more, which can miss every pixel centre
  (a corner of angle φ is missed for ``1 / (2·tan(φ/2)) ≤ ½`` px). The centroid and the
  equivalent-ellipse axes are averages over the same outline, so the outline's 1.5 px bound
  bounds them too (moving every point of the outline outward by δ grows each axis of the
  equivalent ellipse by δ: for an ellipse, a → a + δ).
- **Area** (``pixels / H²``): ``1.5 p × perimeter``. Moving the outline by δ changes the
  area by ``perimeter × δ``; the perimeter is measured as the crack length (pixel edges
  between the object and the rest, in units of H, the larger of the two frames), which
  overestimates a curve's length (by up to √2 at 45°, 4/π on a circle) — the safe side.
- **Orientation** (``angle`` of the major axis, degrees counter-clockwise from +x, in
  (−90, 90]): a perturbation E of the covariance turns its eigenvectors by
  ``E₁₂ / (λ₁ − λ₂)``; an axis error t moves λ = a²/4 by ``a·t/2``, so the angle moves by
  at most ``2·a·t / (a² − b²)`` radians with t = 1.5 p. When that exceeds 45° the body is
  too round for its orientation to mean anything, and the angle is not compared (recorded).

These are bounds, not estimates: over 600 random ellipses and rotated rectangles drawn at
two sizes, the worst measure used 0.80 of its tolerance (a bbox edge of a rectangle), and
over the shipped scenes at their sizes 0.53; ``tests/test_check.py`` checks the bounds as
a property.

Only objects wholly inside the frame (no pixel on the border) at *every* size of the scene
are compared: a crop changes every measure of a cut body. The bounds also assume a body at
least 2 px across at every size (equivalent-ellipse minor semi-axis ``≥ MIN_SEMI_MINOR_PX``):
a sliver narrower than a pixel, nearly parallel to a pixel row or column, can fall between
pixel centres for several rows in a row (a 0.8 px wide bar tilted 6° lost 2 px of its top
edge at 64x48), so thinner bodies are excluded, and the report says at which size.

Roundness: a sphere centred in view has a circular silhouette at every size: its
equivalent-ellipse axes must agree within ``1.5/H`` plus the mesh's faceting
(:func:`sphere_expectations`), so its axis ratio is 1 within that over the minor axis.
"""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from .batch import SceneRecord
    from .meshes import MeshData
    from .resolve import ResolvedScene

#: the rasterisation bound, in pixels of the smaller frame (see the module docstring)
POSITION_PX = 1.5
#: a centred sphere's analytic elongation must stay below this many pixels to count as round
CENTRED_PX = 0.25
#: bodies thinner than this (equivalent-ellipse minor semi-axis, pixels) at some size are
#: not compared: the rasterisation bound needs every row and column across a body to hold a
#: pixel centre (1 px across); twice that leaves room for the measured axis's own error
MIN_SEMI_MINOR_PX = 1.0
#: an orientation tolerance above this many degrees means "too round to have one"
ANGLE_MEANINGLESS_DEG = 45.0
#: meshes whose faces stray further than this (relative) from their sphere are not spheres
MAX_FACETING = 0.05

MEASURES = ("area", "x0", "y0", "x1", "y1", "cx", "cy", "major", "minor", "angle")
ROUNDNESS = "roundness"

_SIZE = re.compile(r"^(\d+)x(\d+)$")


def frame_height(size: str) -> int:
    """``"640x480"`` → 480."""
    m = _SIZE.match(size)
    if not m:
        raise ValueError(f"expected a size WIDTHxHEIGHT, got {size!r}")
    return int(m.group(2))


def size_key(size: str) -> tuple[int, int]:
    """Sort order of sizes: by pixel count, then width."""
    m = _SIZE.match(size)
    w, h = (int(m.group(1)), int(m.group(2))) if m else (0, 0)
    return (w * h, w)


# ---- one frame ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Silhouette:
    """One object in one frame. Lengths in units of the frame HEIGHT, from the frame centre,
    y up (see the module docstring); ``area = pixels / H²``.

    ``major``, ``minor``: semi-axes of the equivalent ellipse (the uniform ellipse with the
    same second moments: a = 2·√λ₁, b = 2·√λ₂ of the covariance of the pixel squares);
    ``angle``: the major axis, degrees counter-clockwise from +x, in (−90, 90].
    ``perimeter``: crack length (pixel edges between the object and anything else, the
    frame's edge included) in units of H. ``round_slack``: None unless the object is a
    sphere centred in view; then the allowance beyond the pixel tolerance for
    ``major − minor`` (units of H): its mesh's faceting and any residual perspective.
    """

    index: int
    name: str
    inside: bool  #: no pixel on the frame border
    pixels: int
    area: float
    bbox: tuple[float, float, float, float]  #: x0, y0, x1, y1 (pixel edges)
    centroid: tuple[float, float]
    major: float
    minor: float
    angle: float
    perimeter: float = 0.0
    round_slack: float | None = None

    def value(self, measure: str) -> float:
        if measure == "area":
            return self.area
        if measure in ("x0", "y0", "x1", "y1"):
            return self.bbox[("x0", "y0", "x1", "y1").index(measure)]
        if measure in ("cx", "cy"):
            return self.centroid[0 if measure == "cx" else 1]
        if measure in ("major", "minor", "angle"):
            return float(getattr(self, measure))
        raise KeyError(measure)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Silhouette:
        """Inverse of :meth:`as_dict` (as read back from a frame's JSON)."""
        x0, y0, x1, y1 = (float(v) for v in d["bbox"])
        cx, cy = (float(v) for v in d["centroid"])
        slack = d.get("round_slack")
        return cls(int(d["index"]), str(d["name"]), bool(d["inside"]), int(d["pixels"]),
                   float(d["area"]), (x0, y0, x1, y1), (cx, cy), float(d["major"]),
                   float(d["minor"]), float(d["angle"]), float(d.get("perimeter", 0.0)),
                   None if slack is None else float(slack))


#: memory bounds for :func:`measure_labels`: rows are read in bands of about this many
#: pixels; the per-object tables are indexed by label, so :func:`measure` first renumbers
#: node indices densely when the largest is not below this many cells
BAND_PIXELS = 1 << 21
CHUNK_CELLS = 1 << 23


def measure(ids: NDArray[np.int32], names: Sequence[str], *,
            round_slack: Mapping[int, float] | None = None) -> list[Silhouette]:
    """Every object visible in ``ids : (H, W) int32`` (node index per pixel, top row first,
    -1 for none), by index. ``names[i]`` names node i. ``round_slack``: node index → the
    roundness allowance of a sphere centred in view (:func:`sphere_expectations`); objects
    not in it get no roundness expectation.

    The map is renumbered into :func:`measure_labels`' labels (index + 1); a batch's
    frames arrive as labels straight from the id pass.
    """
    if not ids.size or int(ids.max()) < 0:
        return []
    index_of = None
    if int(ids.max()) + 1 >= CHUNK_CELLS:  # sparse, large indices: number them 1 … m
        index_of = np.unique(ids[ids >= 0])
        labels = np.where(ids >= 0, np.searchsorted(index_of, ids) + 1, 0)
    else:
        labels = ids.astype(np.int64) + 1
    return measure_labels(labels, names, bottom_up=False, round_slack=round_slack,
                          index_of=index_of)


def measure_labels(labels: NDArray[np.integer[Any]], names: Sequence[str], *,
                   bottom_up: bool = True, round_slack: Mapping[int, float] | None = None,
                   index_of: NDArray[np.integer[Any]] | None = None) -> list[Silhouette]:
    """Every object in ``labels : (H, W)`` non-negative integers — 0 for none, k + 1 for
    node k (or for node ``index_of[k]``) — with rows bottom first when ``bottom_up`` (the
    id pass as GL reads it back, :attr:`batchrender.render.Frame.labels`) else top first.
    Otherwise as :func:`measure`.

    Computed from **runs**: in the flattened map, each maximal stretch of one non-zero
    label within a row is a run between two boundaries — a position where the value
    changes (one comparison pass) or a row starts. A run of label k in image row j over
    columns [c0, c1) adds n = c1 − c0 pixels, Σx and Σx² in closed form (x = c + ½ − W/2),
    n·y, n·y² and y·Σx (y = H/2 − j − ½) to k's moments; its two ends are two cracks (a
    different neighbour or the frame's edge). The cracks between rows come from one more
    comparison of each row with the next, plus the top and bottom rows. So the frame is
    passed over a fixed few times, however many objects, and the rest scales with the runs
    (about the objects' height in pixels), not the pixels.
    """
    h, w = labels.shape
    if h == 0 or w == 0:
        return []
    top = int(labels.max())
    if top <= 0:
        return []
    n_tab = top + 1  # tables indexed by label; 0 (the background) is dropped at the end
    cnt, sx, sxx = np.zeros(n_tab), np.zeros(n_tab), np.zeros(n_tab)
    sy, syy, sxy = np.zeros(n_tab), np.zeros(n_tab), np.zeros(n_tab)
    cracks = np.zeros(n_tab, np.int64)
    big = np.iinfo(np.int64).max
    jmin, jmax = np.full(n_tab, big), np.full(n_tab, -1)
    cmin, cmax = np.full(n_tab, big), np.full(n_tab, -1)
    a = 0.5 - w / 2  # x of column c's centre = c + a (pixels from the centre)
    step = max(1, BAND_PIXELS // w)

    def add(values: NDArray[np.integer[Any]], into: NDArray[np.int64]) -> None:
        into += np.bincount(values, minlength=n_tab)

    for r0 in range(0, h, step):
        r1 = min(h, r0 + step)
        flat = labels[r0:r1].reshape(-1)
        # boundaries: where the value changes, and where a row starts
        b = np.union1d(np.flatnonzero(flat[1:] != flat[:-1]) + 1, np.arange(0, flat.size, w))
        starts = b[flat[b] != 0]
        # exclusive ends: a boundary after a non-zero value (also at a row start: the run
        # before it ended the previous row), and the band's end after its last row's run
        ends = b[1:][flat[b[1:] - 1] != 0]
        if flat[-1] != 0:
            ends = np.append(ends, flat.size)
        if starts.size:
            lab = flat[starts].astype(np.intp)
            row, c0 = np.divmod(starts, w)
            c1 = (ends - row * w).astype(np.float64)
            j = (h - 1 - (r0 + row)) if bottom_up else (r0 + row)
            n = c1 - c0
            s1 = (c0 + c1 - 1) * n / 2  # Σ c over [c0, c1)
            s2 = _squares(c1 - 1) - _squares(c0 - 1.0)  # Σ c²
            x1 = s1 + n * a  # Σ x
            x2 = s2 + 2 * a * s1 + n * a * a  # Σ x²
            y = h / 2 - j - 0.5
            for into, weight in ((cnt, n), (sx, x1), (sxx, x2), (sy, n * y),
                                 (syy, n * y * y), (sxy, x1 * y)):
                into += np.bincount(lab, weight, n_tab)
            np.minimum.at(jmin, lab, j)
            np.maximum.at(jmax, lab, j)
            np.minimum.at(cmin, lab, c0)
            np.maximum.at(cmax, lab, c1.astype(np.int64) - 1)
            cracks += 2 * np.bincount(lab, minlength=n_tab)  # a crack at either end of a run
        below = min(r1, h - 1)  # cracks between row r and r + 1, for r in [r0, below)
        if below > r0:
            upper, lower = labels[r0:below].reshape(-1), labels[r0 + 1:below + 1].reshape(-1)
            d = np.flatnonzero(upper != lower)
            add(upper[d], cracks)
            add(lower[d], cracks)
    add(labels[0], cracks)  # the frame's top and bottom edges
    add(labels[h - 1], cracks)

    slack = round_slack or {}
    out: list[Silhouette] = []
    for lab_k in np.flatnonzero(cnt[1:]) + 1:
        i = int(index_of[lab_k - 1]) if index_of is not None else int(lab_k) - 1
        n_k = cnt[lab_k]
        mx, my = sx[lab_k] / n_k, sy[lab_k] / n_k
        # covariance of the union of pixel squares = covariance of the centres + 1/12 px²
        vxx = max(sxx[lab_k] / n_k - mx * mx, 0.0) + 1.0 / 12.0
        vyy = max(syy[lab_k] / n_k - my * my, 0.0) + 1.0 / 12.0
        vxy = sxy[lab_k] / n_k - mx * my
        half_tr = (vxx + vyy) / 2  # eigenvalues of [[vxx, vxy], [vxy, vyy]]
        rad = math.hypot((vxx - vyy) / 2, vxy)
        l1, l2 = half_tr + rad, max(half_tr - rad, 0.0)
        angle = math.degrees(0.5 * math.atan2(2 * vxy, vxx - vyy))
        if angle <= -90.0:
            angle += 180.0
        j0, j1, c_0, c_1 = int(jmin[lab_k]), int(jmax[lab_k]), int(cmin[lab_k]), int(cmax[lab_k])
        out.append(Silhouette(
            index=i, name=names[i] if i < len(names) else f"#{i}",
            inside=bool(j0 > 0 and j1 < h - 1 and c_0 > 0 and c_1 < w - 1),
            pixels=int(n_k), area=float(n_k) / (h * h),
            bbox=(float((c_0 - w / 2) / h), float((h / 2 - (j1 + 1)) / h),
                  float((c_1 + 1 - w / 2) / h), float((h / 2 - j0) / h)),
            centroid=(float(mx / h), float(my / h)),
            major=2.0 * math.sqrt(l1) / h, minor=2.0 * math.sqrt(l2) / h, angle=angle,
            perimeter=float(cracks[lab_k]) / h,
            round_slack=slack.get(i),
        ))
    return out


def _squares(m: NDArray[np.floating[Any]] | NDArray[np.integer[Any]] | float) -> Any:
    """Σ c² for c = 0 … m (m ≥ −1): m(m + 1)(2m + 1)/6, exact in float64 up to 2⁵³."""
    m = np.asarray(m, np.float64)
    return m * (m + 1) * (2 * m + 1) / 6


# ---- roundness expectations -------------------------------------------------------------------
@dataclass(frozen=True)
class Sphere:
    """A node whose mesh is a sphere and whose world matrix keeps it one (a similarity)."""

    index: int
    centre: NDArray[np.float64]  #: (3,) world
    radius: float  #: world units
    faceting: float  #: 1 − (nearest face plane distance) / radius: how far the mesh is inside


def mesh_sphere(mesh: MeshData) -> tuple[NDArray[np.float64], float, float] | None:
    """``(centre (3,), radius, faceting)`` when every vertex of ``mesh`` lies on one sphere
    (relative spread ≤ 1e-4, centred on its bounding box) and no face plane strays more than
    :data:`MAX_FACETING` inside it; else None. The faceting ε bounds the outline: a convex
    polyhedron inscribed in a sphere of radius R contains the ball of radius (1 − ε)·R."""
    lo, hi = mesh.bounds
    ext = hi - lo
    if not ext.max() > 0.0 or ext.max() - ext.min() > 1e-4 * ext.max():
        return None
    centre = (lo + hi) / 2.0
    p = mesh.vertices[:, :3].astype(np.float64) - centre
    r = np.linalg.norm(p, axis=1)
    radius = float(r.max())
    if float(r.min()) < radius * (1.0 - 1e-4):
        return None
    tri = p.reshape(-1, 3, 3)
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(normal, axis=1)
    keep = length > 1e-12 * radius * radius
    if not keep.any():
        return None
    plane = np.abs(np.einsum("ij,ij->i", normal[keep], tri[keep, 0])) / length[keep]
    faceting = 1.0 - float(plane.min()) / radius
    return (centre, radius, faceting) if faceting <= MAX_FACETING else None


def scene_spheres(scene: ResolvedScene) -> list[Sphere]:
    """The scene's spheres: sphere meshes (:func:`mesh_sphere`) under similarity transforms."""
    fits: dict[int, tuple[NDArray[np.float64], float, float] | None] = {}
    out = []
    for it in scene.items:
        key = id(it.mesh)
        if key not in fits:
            fits[key] = mesh_sphere(it.mesh)
        fit = fits[key]
        if fit is None:
            continue
        m3 = it.world[:3, :3]
        gram = m3.T @ m3  # = s²·I for a rotation times a uniform scale s
        s2 = float(np.trace(gram)) / 3.0
        if not s2 > 0.0 or float(np.abs(gram - s2 * np.eye(3)).max()) > 1e-6 * s2:
            continue
        centre, radius, faceting = fit
        world_centre = (it.world @ np.append(centre, 1.0))[:3]
        out.append(Sphere(it.index, world_centre, radius * math.sqrt(s2), faceting))
    return out


def sphere_ellipse(theta: float, alpha: float) -> tuple[float, float]:
    """Semi-axes ``(a, b)`` of a sphere's silhouette on the image plane at unit distance, for
    a sphere whose centre is ``theta`` radians off the view axis and which subtends the
    half-angle ``alpha`` (sin α = radius / distance); requires θ + α < 90°.

    The tangent cone's generators in the plane of the axis and the centre reach the image
    plane at tan(θ ± α): a = (tan(θ+α) − tan(θ−α)) / 2. Across, at the ellipse's centre,
    the section of the cone gives b = sin α / √(cos²θ − sin²α). At θ = 0 both are tan α.
    """
    a = (math.tan(theta + alpha) - math.tan(theta - alpha)) / 2.0
    b = math.sin(alpha) / math.sqrt(math.cos(theta) ** 2 - math.sin(alpha) ** 2)
    return a, b


def sphere_expectations(scene: ResolvedScene, width: int, height: int,
                        spheres: Sequence[Sphere] | None = None) -> dict[int, float]:
    """Node index → roundness allowance (units of H) for each sphere centred in view in a
    ``width`` × ``height`` frame, from the scene's camera and geometry alone (no projection
    matrix): a sphere is *centred* when its analytic elongation ``a − b``
    (:func:`sphere_ellipse`) is below :data:`CENTRED_PX` of this frame. Allowance = that
    elongation + 3·ε·a for the mesh's faceting ε: an outline between the circles of radii
    (1 − ε)·R and R has equivalent-ellipse axes between (1 − ε)²·R and R / (1 − ε), so
    they differ by at most ≈ 3·ε·R. Spheres cut by the near or far plane are left out.
    """
    cam = scene.scene.camera
    eye = np.asarray(cam.eye, np.float64)
    forward = np.asarray(cam.target, np.float64) - eye
    forward /= np.linalg.norm(forward)
    to_h = 1.0 / (2.0 * math.tan(math.radians(cam.fov_y) / 2.0))  # image plane → units of H
    out = {}
    for s in scene_spheres(scene) if spheres is None else spheres:
        v = s.centre - eye
        d = float(np.linalg.norm(v))
        depth = float(v @ forward)
        if not (d > s.radius and depth - s.radius > cam.near and depth + s.radius < cam.far):
            continue
        theta = math.acos(min(1.0, max(-1.0, depth / d)))
        alpha = math.asin(s.radius / d)
        if theta + alpha >= math.radians(89.0):
            continue
        a, b = (v * to_h for v in sphere_ellipse(theta, alpha))
        if (a - b) * height < CENTRED_PX:
            out[s.index] = (a - b) + 3.0 * s.faceting * a
    return out


class FrameMeasurer:
    """Measures one scene's frames: node names and spheres worked out once per scene."""

    def __init__(self, scene: ResolvedScene) -> None:
        self.scene = scene
        self.spheres = scene_spheres(scene)

    def __call__(self, labels: NDArray[np.uint16]) -> list[Silhouette]:
        """``labels``: the id pass as read back (:attr:`batchrender.render.Frame.labels`)."""
        h, w = labels.shape
        slack = sphere_expectations(self.scene, w, h, self.spheres)
        return measure_labels(labels, self.scene.node_names, round_slack=slack)


# ---- across sizes ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Failure:
    """A failed check. Cross-size: ``measure`` differs between ``size_a`` and ``size_b`` by
    more than ``tolerance``. Roundness (``measure == "roundness"``, one size): ``value_a`` is
    major / minor, ``value_b`` the expected 1."""

    scene: str
    object: str
    size_a: str
    size_b: str
    measure: str
    value_a: float
    value_b: float
    tolerance: float

    def __str__(self) -> str:
        d = abs(self.value_a - self.value_b)
        if self.measure == ROUNDNESS:
            return (f"{self.scene}: {self.object} at {self.size_a}: not round: axis ratio "
                    f"{self.value_a:.4f} vs {self.value_b:g}, |Δ| {d:.3g} > tolerance "
                    f"{self.tolerance:.3g} (a sphere centred in view)")
        unit, note = ("°", "") if self.measure == "angle" else ("", " (units of H)")
        return (f"{self.scene}: {self.object}: {self.measure} {self.size_a} = "
                f"{self.value_a:.5g}{unit} vs {self.size_b} = {self.value_b:.5g}{unit}, "
                f"|Δ| {d:.3g}{unit} > tolerance {self.tolerance:.3g}{unit}{note}")

    @property
    def severity(self) -> float:
        """|Δ| in units of the tolerance (> 1 for every failure)."""
        d = abs(self.value_a - self.value_b)
        return d / self.tolerance if self.tolerance > 0 else math.inf

    def as_dict(self) -> dict[str, Any]:
        return {**asdict(self), "text": str(self)}


def tolerance(measure: str, a: Silhouette, b: Silhouette, h_a: int, h_b: int) -> float | None:
    """The tolerance for ``measure`` between two frames (module docstring); None when the
    measure is not comparable (the orientation of a body too round to have one)."""
    t = POSITION_PX / min(h_a, h_b)
    if measure == "area":
        return t * max(a.perimeter, b.perimeter)
    if measure == "angle":
        major = max(a.major, b.major)
        spread = min(a.major ** 2 - a.minor ** 2, b.major ** 2 - b.minor ** 2)
        if not spread > 0.0:
            return None
        tol = math.degrees(2.0 * major * t / spread)
        return tol if tol < ANGLE_MEANINGLESS_DEG else None
    return t


def _difference(measure: str, a: float, b: float) -> float:
    d = abs(a - b)
    return min(d, 180.0 - d) if measure == "angle" else d  # an axis is a line: mod 180°


@dataclass
class SceneCheck:
    """Everything the check found for one scene, as kept in the report."""

    scene: str
    sizes: list[str]  #: sizes with measures, in size order
    compared: list[str] = field(default_factory=list)  #: objects inside at every size
    excluded: dict[str, str] = field(default_factory=dict)  #: object → why not compared
    #: object → measure → the worst pair: {"sizes", "values", "difference", "tolerance", "ok"}
    agreement: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)
    #: object → size → {"ratio", "tolerance", "ok"}
    roundness: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)
    failures: list[Failure] = field(default_factory=list)
    unmeasured: dict[str, str] = field(default_factory=dict)  #: size → why it has no measures
    note: str = ""  #: why nothing could be compared, when so

    @property
    def status(self) -> str:
        if self.failures:
            return "failed"
        return "passed" if self.compared or self.roundness else "vacuous"

    def failed_at(self, size: str) -> list[Failure]:
        return [f for f in self.failures if size in (f.size_a, f.size_b)]

    def as_dict(self) -> dict[str, Any]:
        return {"status": self.status, "sizes": self.sizes, "compared": self.compared,
                "excluded": self.excluded, "agreement": self.agreement,
                "roundness": self.roundness, "unmeasured": self.unmeasured, "note": self.note,
                "failures": [f.as_dict() for f in self.failures]}

    @classmethod
    def from_dict(cls, scene: str, d: Mapping[str, Any]) -> SceneCheck:
        fails = [Failure(**{k: v for k, v in f.items() if k != "text"})
                 for f in d.get("failures", [])]
        return cls(scene, list(d.get("sizes", [])), list(d.get("compared", [])),
                   dict(d.get("excluded", {})), dict(d.get("agreement", {})),
                   dict(d.get("roundness", {})), fails, dict(d.get("unmeasured", {})),
                   str(d.get("note", "")))


def _labels(by_size: Mapping[str, Sequence[Silhouette]]) -> dict[int, str]:
    """Display name per node index: its name, with ``#index`` when the name repeats."""
    names: dict[int, str] = {}
    for sils in by_size.values():
        for s in sils:
            names.setdefault(s.index, s.name)
    counts: dict[str, int] = {}
    for n in names.values():
        counts[n] = counts.get(n, 0) + 1
    return {i: (n if counts[n] == 1 else f"{n}#{i}") for i, n in names.items()}


def evaluate(scene: str, by_size: Mapping[str, Sequence[Silhouette]]) -> SceneCheck:
    """Cross-size agreement of every measure for the objects inside the frame at every size,
    and roundness of centred spheres at each size where they are inside."""
    sizes = sorted(by_size, key=size_key)
    result = SceneCheck(scene, sizes)
    label = _labels(by_size)
    at = {size: {s.index: s for s in by_size[size]} for size in sizes}
    heights = {size: frame_height(size) for size in sizes}
    for index in sorted(label):
        name = label[index]
        missing = [z for z in sizes if index not in at[z]]
        cut = [z for z in sizes if index in at[z] and not at[z][index].inside]
        thin = [f"{z} ({2.0 * at[z][index].minor * heights[z]:.2g} px)" for z in sizes
                if index in at[z] and at[z][index].minor * heights[z] < MIN_SEMI_MINOR_PX]
        if missing or cut or thin:
            why = ([f"not visible at {', '.join(missing)}"] if missing else []) + (
                [f"touches the frame's edge at {', '.join(cut)}"] if cut else []) + (
                [f"too thin to measure (under {2 * MIN_SEMI_MINOR_PX:g} px across) at "
                 f"{', '.join(thin)}"] if thin else [])
            result.excluded[name] = "; ".join(why)
        elif len(sizes) >= 2:
            result.compared.append(name)
            result.agreement[name] = _agree(scene, name, [(z, heights[z], at[z][index])
                                                         for z in sizes], result.failures)
        for z in sizes:
            s = at[z].get(index)
            if s is None or s.round_slack is None or not s.inside or not s.minor > 0.0:
                continue
            tol = (POSITION_PX / heights[z] + s.round_slack) / s.minor
            ratio = s.major / s.minor
            ok = ratio - 1.0 <= tol
            result.roundness.setdefault(name, {})[z] = {"ratio": ratio, "tolerance": tol,
                                                         "ok": ok}
            if not ok:
                result.failures.append(Failure(scene, name, z, z, ROUNDNESS, ratio, 1.0, tol))
    if not sizes:
        result.note = "no measured frame"
    elif len(sizes) < 2:
        result.note = "one size only: nothing to compare across sizes"
    return result


def _agree(scene: str, name: str, frames: Sequence[tuple[str, int, Silhouette]],
           failures: list[Failure]) -> dict[str, dict[str, Any]]:
    """Compare every pair of frames on every measure; record the worst pair per measure."""
    worst: dict[str, dict[str, Any]] = {}
    for m in MEASURES:
        best_ratio = -1.0
        for i, (za, ha, a) in enumerate(frames):
            for zb, hb, b in frames[i + 1:]:
                tol = tolerance(m, a, b, ha, hb)
                va, vb = a.value(m), b.value(m)
                if tol is None:
                    if m not in worst:
                        worst[m] = {"sizes": [za, zb], "values": [va, vb], "difference": None,
                                    "tolerance": None, "ok": True,
                                    "note": "not compared: too round to have an orientation"}
                    continue
                d = _difference(m, va, vb)
                ok = d <= tol
                if not ok:
                    failures.append(Failure(scene, name, za, zb, m, va, vb, tol))
                ratio = d / tol if tol > 0 else math.inf
                if ratio > best_ratio:
                    best_ratio = ratio
                    worst[m] = {"sizes": [za, zb], "values": [va, vb], "difference": d,
                                "tolerance": tol, "ok": ok}
    return worst


def compare(scene: str, by_size: Mapping[str, Sequence[Silhouette]]) -> list[Failure]:
    """Cross-size agreement (every measure, every pair of sizes, objects inside the frame at
    every size) and roundness of spheres centred in view. ``by_size``: ``"WxH"`` → that
    frame's silhouettes (:func:`measure`). Empty when everything agrees."""
    return evaluate(scene, by_size).failures


# ---- records: a batch's scenes, and out/ gathered back -----------------------------------------
def check_scenes(scenes: Iterable[SceneRecord]) -> list[SceneCheck]:
    """Run the checks over each scene's measured frames and store them in ``rec.check``."""
    out = []
    for rec in scenes:
        if rec.status == "failed" and not rec.frames:
            rec.check = None  # never loaded: nothing was measured
            continue
        by_size: dict[str, list[Silhouette]] = {}
        unmeasured: dict[str, str] = {}
        for fr in rec.frames:
            if fr.status != "ok":
                unmeasured[fr.size] = "the frame failed to render"
            elif fr.silhouettes is None:
                unmeasured[fr.size] = "rendered without measures (--no-check)"
            else:
                by_size[fr.size] = [Silhouette.from_dict(d) for d in fr.silhouettes]
        result = evaluate(rec.scene, by_size)
        result.unmeasured = unmeasured
        rec.check = result.as_dict()
        out.append(result)
    return out


def checks_of(scenes: Iterable[SceneRecord]) -> dict[str, SceneCheck]:
    """The checks stored in the records, by scene."""
    return {rec.scene: SceneCheck.from_dict(rec.scene, rec.check)
            for rec in scenes if rec.check is not None}


_FRAME_FILE = re.compile(r"^\d+x\d+\.json$")


def gather(out_dir: Path) -> list[SceneRecord]:
    """Read ``out_dir/<scene>/scene.json`` and every ``<W>x<H>.json`` back into records:
    the frames of any number of runs (CI jobs, shards) written into one folder."""
    import json
    from dataclasses import fields

    from .batch import FrameRecord, SceneRecord, settle

    scene_keys = {f.name for f in fields(SceneRecord)} - {"frames"}
    frame_keys = {f.name for f in fields(FrameRecord)}
    out = []
    for d in sorted(p for p in out_dir.iterdir() if p.is_dir()):
        frame_files = sorted((p for p in d.iterdir() if _FRAME_FILE.match(p.name)),
                             key=lambda p: size_key(p.stem))
        meta = d / "scene.json"
        if not meta.is_file() and not frame_files:
            continue
        rec = SceneRecord(d.name, "")
        if meta.is_file():
            try:
                data = json.loads(meta.read_text())
                rec = SceneRecord(**{k: v for k, v in data.items() if k in scene_keys})
            except (ValueError, TypeError) as e:
                rec.status, rec.error = "failed", f"{meta}: unreadable scene record: {e}"
        else:
            rec.status = "ok"
        rec.check = None
        for f in frame_files:
            try:
                data = json.loads(f.read_text())
                fr = FrameRecord(**{k: v for k, v in data.items() if k in frame_keys})
            except (ValueError, TypeError) as e:
                fr = FrameRecord(d.name, f.stem, status="failed",
                                 error=f"{f}: unreadable frame record: {e}")
            rec.frames.append(fr)
        rec.sizes = [fr.size for fr in rec.frames] or rec.sizes
        settle(rec)
        out.append(rec)
    return out


# ---- what a person reads ----------------------------------------------------------------------
def cell(rec: SceneRecord, size: str, check: SceneCheck | None) -> str:
    """One table cell: ✓, ✗ with the failing measure, or – (not rendered at this size)."""
    fr = next((f for f in rec.frames if f.size == size), None)
    if fr is None:
        return "–"
    if fr.status != "ok":
        return "✗ render"
    fails = check.failed_at(size) if check else []
    if not fails:
        return "✓"
    worst: dict[str, float] = {}
    for f in fails:
        worst[f.measure] = max(worst.get(f.measure, 0.0), f.severity)
    measures = sorted(worst, key=lambda m: -worst[m])  # the furthest out of tolerance first
    return f"✗ {measures[0]}" + (f" +{len(measures) - 1}" if len(measures) > 1 else "")


def table(scenes: Sequence[SceneRecord]) -> str:
    """Scenes × sizes: ✓, or ✗ with the (first) failing measure."""
    checks = checks_of(scenes)
    sizes = sorted({f.size for rec in scenes for f in rec.frames}, key=size_key)
    rows = [["scene", *(sizes or ["frames"])]]  # no frame at all: every scene failed to load
    for rec in scenes:
        if rec.status == "failed" and not rec.frames:
            rows.append([rec.scene, *(["✗ load"] * max(len(sizes), 1))])
        else:
            rows.append([rec.scene, *(cell(rec, z, checks.get(rec.scene)) for z in sizes)])
    width = [max(len(r[i]) for r in rows if i < len(r)) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(width[i]) for i, c in enumerate(r)).rstrip() for r in rows]
    return "\n".join([lines[0], "  ".join("─" * w for w in width), *lines[1:]])


LEGEND = ("✓ rendered, checks passed · ✗ failed: the measure furthest out of tolerance "
          "(+ how many more) · – not rendered at this size")


def summary_lines(scenes: Sequence[SceneRecord], *, limit: int = 20,
                  checked: bool = True) -> list[str]:
    """The failures, one line each (at most ``limit``), then the scenes × sizes table.
    ``checked``: False when the run had ``--no-check``."""
    checks = checks_of(scenes)
    fails = [f for c in checks.values() for f in c.failures]
    lines = [f"✗ {f}" for f in fails[:limit]]
    if len(fails) > limit:
        lines.append(f"… and {len(fails) - limit} more failed checks (see report.json)")
    status = [c.status for c in checks.values()]
    alone = [s for s, c in checks.items() if len(c.sizes) >= 2 and not c.compared]
    if checks:
        lines.append(
            f"checks: {status.count('passed')} scenes passed, {status.count('failed')} failed "
            f"({len(fails)} failed checks)"
            + (f", {status.count('vacuous')} with nothing to check" if "vacuous" in status
               else "")
            + (f"; no object inside the frame at every size of {', '.join(alone)}"
               if alone else ""))
    elif checked:
        lines.append("checks: nothing to check (no scene rendered)")
    else:
        lines.append("checks: off (--no-check)")
    return [*lines, LEGEND, table(scenes)]


# ---- the `check` command ----------------------------------------------------------------------
def configure(parser: argparse.ArgumentParser) -> None:
    parser.description = ("Gather the frames and measures under OUT (from any number of "
                          "runs or CI jobs), run the cross-size checks, rewrite OUT/report.json "
                          "and OUT/index.html.")
    parser.add_argument("out", type=Path, metavar="OUT", help="the output folder to gather")
    parser.add_argument("--junit", type=Path, metavar="FILE",
                        help="also write JUnit XML: one test case per scene × size × check")
    parser.add_argument("-q", "--quiet", action="store_true", help="only the table")


def run(args: argparse.Namespace) -> int:
    """Exit 0 when every frame rendered and every check passed, 1 otherwise, 2 when OUT
    holds no frames."""
    import sys

    from .batch import BatchResult
    from .cli import EXIT_FAILED, EXIT_OK, EXIT_USAGE
    from .contact_sheet import write_index
    from .junit import write_junit
    from .output import write_json

    out: Path = args.out
    if not out.is_dir():
        print(f"batchrender check: no such folder: {out}", file=sys.stderr)
        return EXIT_USAGE
    scenes = gather(out)
    if not scenes:
        print(f"batchrender check: no scene folders with frame records in {out}",
              file=sys.stderr)
        return EXIT_USAGE
    check_scenes(scenes)
    renderers = sorted({f.gl_renderer for s in scenes for f in s.frames if f.gl_renderer})
    result = BatchResult(scenes, {"gathered_from": str(out), "renderers": renderers}, out)
    write_json(out / "report.json", result.as_dict())
    write_index(out, scenes)
    if args.junit:
        write_junit(args.junit, scenes)
    s = result.summary()
    lines = summary_lines(scenes)
    if args.quiet:
        lines = lines[-1:]
    else:
        lines.insert(0, f"gathered {s['frames']} frames of {s['scenes']} scenes from {out}; "
                        f"report: {out / 'report.json'}, page: {out / 'index.html'}")
    print("\n".join(lines))
    return EXIT_OK if result.ok else EXIT_FAILED
