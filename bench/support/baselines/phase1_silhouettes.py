"""Phase 1's silhouette measures (commit 4daf5fe, batchrender/check.py), kept verbatim as
the baseline ``bench.levers`` times the run-based :func:`batchrender.silhouettes.measure_labels`
against: per-row and per-column histograms of every labelled pixel, from an int32 id map
(top row first, -1 for none) that the float id target had to be converted into."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from batchrender.silhouettes import Silhouette

BAND_PIXELS = 1 << 21
CHUNK_CELLS = 1 << 23


def phase1_measure(ids: NDArray[np.int32], names: Sequence[str], *,
            round_slack: Mapping[int, float] | None = None) -> list[Silhouette]:
    """Every object visible in ``ids : (H, W) int32`` (node index per pixel, top row first,
    -1 for none), by index. ``names[i]`` names node i. ``round_slack``: node index → the
    roundness allowance of a sphere centred in view (:func:`sphere_expectations`); objects
    not in it get no roundness expectation.

    Computed from per-row and per-column histograms of the labelled pixels (their count,
    and the sum of x per row): each labelled pixel is touched a fixed few times however
    many objects there are, in bands of rows and chunks of node indices so that memory
    stays bounded.
    """
    h, w = ids.shape
    top = int(ids.max()) if ids.size else -1
    if top < 0:
        return []
    step = max(1, BAND_PIXELS // w)
    bands = [(r, min(h, r + step)) for r in range(0, h, step)]
    # pixel centres in pixels from the frame centre, y up (divided by H at the end)
    xs = np.arange(w) + 0.5 - w / 2
    ys = h / 2 - (np.arange(h) + 0.5)
    cracks = _crack_counts(ids, top + 1, bands)
    slack = round_slack or {}
    out: list[Silhouette] = []
    per_chunk = max(1, CHUNK_CELLS // (h + w))
    for lo in range(0, top + 1, per_chunk):  # node indices lo … lo + k − 1
        k = min(per_chunk, top + 1 - lo)
        by_row = np.zeros((h, k))  # pixels of each node per row
        x_by_row = np.zeros((h, k))  # Σ x of each node's pixels per row
        by_col = np.zeros((w, k))  # pixels of each node per column
        for r0, r1 in bands:
            band = ids[r0:r1]
            mask = (band >= lo) & (band < lo + k)
            rr, cc = np.nonzero(mask)
            if not rr.size:
                continue
            node = band[mask].astype(np.intp) - lo  # row-major, as np.nonzero
            b = r1 - r0
            key = rr * k + node  # cell (row in band, node)
            by_row[r0:r1] = np.bincount(key, minlength=b * k).reshape(b, k)
            x_by_row[r0:r1] = np.bincount(key, xs[cc], b * k).reshape(b, k)
            by_col += np.bincount(cc * k + node, minlength=w * k).reshape(w, k)
        n = by_row.sum(axis=0)
        seen = np.flatnonzero(n)
        if not seen.size:
            continue
        rows, xrow, cols, n = by_row[:, seen], x_by_row[:, seen], by_col[:, seen], n[seen]
        mx, my = (xs @ cols) / n, (ys @ rows) / n
        # covariance of the union of pixel squares = covariance of the centres + 1/12 px²
        vxx = np.maximum((xs * xs) @ cols / n - mx * mx, 0.0) + 1.0 / 12.0
        vyy = np.maximum((ys * ys) @ rows / n - my * my, 0.0) + 1.0 / 12.0
        vxy = (ys @ xrow) / n - mx * my
        row_hit, col_hit = rows > 0, cols > 0
        rmin, rmax = row_hit.argmax(axis=0), h - 1 - row_hit[::-1].argmax(axis=0)
        cmin, cmax = col_hit.argmax(axis=0), w - 1 - col_hit[::-1].argmax(axis=0)
        for j, i in enumerate(int(v) + lo for v in seen):
            half_tr = (vxx[j] + vyy[j]) / 2  # eigenvalues of [[vxx, vxy], [vxy, vyy]]
            rad = math.hypot((vxx[j] - vyy[j]) / 2, vxy[j])
            l1, l2 = half_tr + rad, max(half_tr - rad, 0.0)
            angle = math.degrees(0.5 * math.atan2(2 * vxy[j], vxx[j] - vyy[j]))
            if angle <= -90.0:
                angle += 180.0
            out.append(Silhouette(
                index=i, name=names[i] if i < len(names) else f"#{i}",
                inside=bool(rmin[j] > 0 and rmax[j] < h - 1 and cmin[j] > 0 and cmax[j] < w - 1),
                pixels=int(n[j]), area=float(n[j]) / (h * h),
                bbox=(float((cmin[j] - w / 2) / h), float((h / 2 - (rmax[j] + 1)) / h),
                      float((cmax[j] + 1 - w / 2) / h), float((h / 2 - rmin[j]) / h)),
                centroid=(float(mx[j] / h), float(my[j] / h)),
                major=2.0 * math.sqrt(l1) / h, minor=2.0 * math.sqrt(l2) / h, angle=angle,
                perimeter=float(cracks[i]) / h,
                round_slack=slack.get(i),
            ))
    return out


def _crack_counts(ids: NDArray[np.int32], n: int,
                  bands: Sequence[tuple[int, int]]) -> NDArray[np.intp]:
    """Per label < n: pixel edges it shares with a different label or the frame's edge."""
    h = ids.shape[0]
    total = np.zeros(n, np.intp)

    def add(values: NDArray[np.int32]) -> None:
        v = values[values >= 0]
        total[:] += np.bincount(v, minlength=n)[:n]

    for r0, r1 in bands:
        pairs = [(ids[r0:r1, :-1], ids[r0:r1, 1:])]  # left | right
        if r0 + 1 < h:
            below = min(r1, h - 1)
            pairs.append((ids[r0:below], ids[r0 + 1:below + 1]))  # above / below
        for a, b in pairs:
            diff = a != b
            add(a[diff])
            add(b[diff])
    for edge in (ids[0, :], ids[-1, :], ids[:, 0], ids[:, -1]):
        add(edge)
    return total


