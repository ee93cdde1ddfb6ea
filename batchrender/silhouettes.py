"""Silhouettes: each body's outline in one frame, measured from the object-id pass.

Pure numpy (no GL). Lengths are in units of the frame height H, from the frame centre,
y up; the convention and why: docs/resolution-check.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Silhouette:
    """One object in one frame. Lengths in units of the frame HEIGHT, from the frame centre,
    y up (docs/resolution-check.md); ``area = pixels / H²``.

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
