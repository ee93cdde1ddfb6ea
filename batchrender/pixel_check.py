"""Pixel spot checks: at a few hundred pixels of a frame, the body the colour pass drew there
is the body an independent float64 ray cast says is nearest.

The colour pass's built-in fragment shaders write each fragment's body (its node index)
into an integer attachment beside the colour, in the same draws
(:attr:`batchrender.capture.Capture.ids`). Here, per frame, rays from the eye through
chosen pixels (along each body's expected silhouette, inside it, and at random; a seed
from the scene's version and the size) meet the scene's own triangles — the analytic
sphere as the sphere it is — in the camera's float64 frame, written apart from
:mod:`batchrender.transforms` and the renderer. A pixel is judged only when its answer
cannot change within the float32 bound: every triangle edge (and the sphere's outline) is
further from its ray than the vertices' slack plus the rasteriser's snapping, and the
nearest body's depth is apart from every other candidate's, and from the near and far
planes, by more than float32 depth can move. With MSAA each sample's own ray is cast (GL
keeps one sample's id), and all of a pixel's rays must agree. Bodies drawn with a scene's
own fragment shader write no id, and may discard or move their fragments' depth: no pixel
one of their triangles may cover is judged. Pure numpy (no GL). Why it holds:
docs/resolution-check.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .expectation import FLOAT32_EPS, ROUNDINGS, Basis, CameraCoords, Expected, project

F64 = NDArray[np.float64]

#: pixels chosen per frame: at random, and shared among the bodies in view (half along
#: each one's silhouette, half inside it)
RANDOM_PIXELS = 64
BODY_PIXELS = 192
#: the rasteriser's vertex snapping (GL asks at least 4 sub-pixel bits: 1/16 px covers it)
SNAP_PX = 1.0 / 16.0
#: how many wrong pixels a frame's record lists (all are counted)
LISTED = 5
_K = ROUNDINGS * FLOAT32_EPS
#: the grid the rays are binned in (pixels a cell), and the cells beyond which a triangle is
#: tried against every ray instead
CELL_PX = 8
BIG_CELLS = 256
_AMBIGUOUS = -2
_CROWD = -3  #: the body of the stand-in fragment a crowded ray is given
#: the most triangles a ray is tried against (more: not judged)
MAX_CANDIDATES = 24


@dataclass(frozen=True)
class PixelMiss:
    """A judged pixel showing the wrong body: ``x``, ``y`` from the frame's top-left corner
    (pixels of the final frame; ``sub`` the supersampled pixel's offset inside it),
    ``expected`` and ``found`` node indices (-1: none, the background)."""

    x: int
    y: int
    expected: int
    found: int


@dataclass(frozen=True)
class PixelSpots:
    """One frame's spot checks: ``cast`` pixels chosen, ``judged`` of them unambiguous,
    ``wrong`` of those showing another body than the ray cast's; ``misses``: the first
    :data:`LISTED` of those; ``note``: why nothing was judged, when so."""

    cast: int
    judged: int
    wrong: int
    misses: tuple[PixelMiss, ...] = ()
    note: str = ""

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> PixelSpots:
        """Inverse of :meth:`as_dict`; ValueError naming the key for anything else."""
        if not isinstance(d, Mapping):
            raise ValueError("expected the pixel spot checks (a JSON object)")

        def count(key: str, v: Any) -> int:
            if isinstance(v, bool) or not isinstance(v, int) or v < -1:
                raise ValueError(f"'{key}': expected a whole number, got {v!r:.40}")
            return int(v)

        misses = d.get("misses", [])
        if not isinstance(misses, list):
            raise ValueError("'misses': expected a list")
        out = []
        for i, m in enumerate(misses):
            if not isinstance(m, Mapping):
                raise ValueError(f"'misses[{i}]': expected a JSON object")
            out.append(PixelMiss(*(count(f"misses[{i}].{k}", m.get(k))
                                   for k in ("x", "y", "expected", "found"))))
        note = d.get("note", "")
        if not isinstance(note, str):
            raise ValueError("'note': expected a string")
        return cls(count("cast", d.get("cast")), count("judged", d.get("judged")),
                   count("wrong", d.get("wrong")), tuple(out), note)


@dataclass(frozen=True)
class Body:
    """What the ray cast knows of one drawn body: ``index``; ``opaque``: drawn with a
    scene's own fragment shader (writes no id, may discard or move its depth); the
    analytic sphere's ``world`` (4, 4) when it is one, else its triangles."""

    index: int
    name: str
    opaque: bool
    sphere: F64 | None  #: the analytic sphere's world matrix, or None for triangles


@dataclass
class _Frame:
    w: int
    h: int
    aspect: float
    c: float
    near: float
    far: float
    reversed_z: bool


def _ray_dirs(f: _Frame, px: F64, py: F64) -> F64:
    """Camera-frame directions (right, up, forward = 1) through window points."""
    x_ndc = 2.0 * px / f.w - 1.0
    y_ndc = 2.0 * py / f.h - 1.0
    return np.stack([x_ndc * f.aspect / f.c, y_ndc / f.c, np.ones_like(px)], axis=1)


def _z_row(f: _Frame) -> tuple[float, float, float]:
    """The projection's depth row (P22, P23) and the window-z scale of z/w: reversed Z
    maps near → 1, far → 0 with clip depth [0, 1]; the standard one [-1, 1] halved."""
    n, fa = f.near, f.far
    if f.reversed_z:
        return n / (fa - n), n * fa / (fa - n), 1.0
    return -(fa + n) / (fa - n), -2.0 * fa * n / (fa - n), 0.5


def _dz_dt(f: _Frame, t: F64) -> F64:
    """|d window z / d view depth| at depth ``t`` (the same in both depth modes)."""
    out: F64 = f.far * f.near / ((f.far - f.near) * np.maximum(t, 1e-300) ** 2)
    return out


class Triangles:
    """Every triangle body's triangles in the camera's frame, per scene (the camera does not
    move): ``cam`` (T, 3, 3) (right, up, depth per vertex), ``mag`` (T, 3, 3) the float32
    bound's magnitudes per view axis, ``body`` (T,) node index. A triangle with a vertex not
    beyond the near plane is clipped to it as GL clips it (what lies before it is never
    drawn), so every vertex here projects; a new vertex on that plane
    carries the larger magnitudes of its edge's two ends (GL's clipped vertex is a convex
    combination of theirs). ``silhouette``: per body, the (E, 2, 3) edges whose two faces
    turn opposite ways to the eye, or that have one face (where its outline can be)."""

    def __init__(self, coords: Mapping[int, CameraCoords], near: float) -> None:
        cams, mags, bodies = [], [], []
        self.silhouette: dict[int, F64] = {}
        #: per body, in order: the vertices (indices into its own) of its whole triangles,
        #: and its clipped triangles' vertices (their own coordinates), so that a frame's
        #: projection of the body's vertices serves (:meth:`project`)
        self.parts: list[tuple[int, NDArray[np.int64], CameraCoords]] = []
        self._all = coords
        for index, cc in coords.items():
            v = np.stack([cc.right, cc.up, cc.depth], axis=1)
            n = len(v) // 3 * 3
            tri, mag = v[:n].reshape(-1, 3, 3), cc.magnitude[:n].reshape(-1, 3, 3)
            self.silhouette[index] = _silhouette(tri)
            dslack = _K * mag[:, :, 2]
            front = tri[:, :, 2] > np.maximum(dslack, near)
            whole = front.all(axis=1)
            cams.append(tri[whole])
            mags.append(mag[whole])
            part = front.any(axis=1) & ~whole
            ct, cm = _clip(tri[part], mag[part], front[part], near)
            cams.append(ct)
            mags.append(cm)
            bodies.append(np.full(int(whole.sum()) + len(ct), index, np.int64))
            kept = (np.nonzero(whole)[0][:, None] * 3 + np.arange(3)).reshape(-1)
            cf, mf = ct.reshape(-1, 3), cm.reshape(-1, 3)
            self.parts.append((index, kept, CameraCoords(cf[:, 0], cf[:, 1], cf[:, 2], mf)))
        self.cam = np.concatenate(cams) if cams else np.zeros((0, 3, 3))
        self.mag = np.concatenate(mags) if mags else np.zeros((0, 3, 3))
        self.body = np.concatenate(bodies) if bodies else np.zeros(0, np.int64)
        flat = self.cam.reshape(-1, 3)
        m = self.mag.reshape(-1, 3)
        self.coords = CameraCoords(flat[:, 0], flat[:, 1], flat[:, 2], m)
        self.neighbour = _neighbours(self.cam, self.body)

    def project(self, b: Basis, width: int, height: int,
                exps: Mapping[int, Expected]) -> Expected:
        """Every vertex here in a frame: taken from the bodies' own projections ``exps``
        where given (the frame check's), the clipped ones (and any body missing) projected."""
        pieces = []
        for index, kept, clipped in self.parts:
            e = exps.get(index)
            if e is None:
                e = project(b, self._all[index], width, height)
            pieces.append((e.window[kept], e.depth[kept], e.slack[kept], e.depth_slack[kept]))
            if len(clipped.depth):
                c = project(b, clipped, width, height)
                pieces.append((c.window, c.depth, c.slack, c.depth_slack))
        if not pieces:
            return Expected(np.zeros((0, 2)), np.zeros(0), np.zeros(0), np.zeros(0))
        window, depth, slack, dslack = (np.concatenate([p[i] for p in pieces])
                                        for i in range(4))
        return Expected(window, depth, slack, dslack)


def _neighbours(cam: F64, body: NDArray[np.int64]) -> NDArray[np.int64]:
    """(T, 3): for the edge opposite each vertex, the other triangle of the same body with
    that same edge (the same two vertices: GL rasterises such a pair without gap or
    overlap), or -1."""
    t = len(cam)
    out = np.full((t, 3), -1, np.int64)
    if t == 0:
        return out
    rows = np.concatenate([np.repeat(body, 3)[:, None].astype(np.float64),
                           cam.reshape(-1, 3)], axis=1)
    vid = _row_ids(rows)
    vid = vid.reshape(t, 3)
    a = np.stack([vid[:, 1], vid[:, 2], vid[:, 0]], axis=1).reshape(-1)
    b = np.stack([vid[:, 2], vid[:, 0], vid[:, 1]], axis=1).reshape(-1)
    key = np.minimum(a, b) * (int(vid.max()) + 1) + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    same = ks[1:] == ks[:-1]
    i = np.nonzero(same)[0]  # ks[i] == ks[i + 1]: keep the runs of exactly two
    pair = i[(np.r_[True, ~same[:-1]][i]) & (np.r_[~same[1:], True][i])]
    e1, e2 = order[pair], order[pair + 1]
    flat = out.reshape(-1)
    flat[e1] = e2 // 3
    flat[e2] = e1 // 3
    return out


def _clip(tri: F64, mag: F64, front: NDArray[np.bool_], z: float) -> tuple[F64, F64]:
    """Triangles with one or two vertices in ``front`` cut to depth ≥ ``z``: one triangle
    or two each."""
    out_t, out_m = [], []
    for keep in (1, 2):
        sel = front.sum(axis=1) == keep
        if not sel.any():
            continue
        t, m, fr = tri[sel], mag[sel], front[sel]
        # rotate each so that the kept vertices come first (in order)
        first = np.argmax(fr if keep == 1 else ~fr, axis=1)
        if keep == 2:
            first = (first + 1) % 3  # the vertex after the dropped one
        idx = (first[:, None] + np.arange(3)[None]) % 3
        r = np.arange(len(t))[:, None]
        t, m = t[r, idx], m[r, idx]

        def cut(i: int, j: int, t: F64 = t, m: F64 = m) -> tuple[F64, F64]:
            a, b = t[:, i], t[:, j]
            s = ((z - a[:, 2]) / (b[:, 2] - a[:, 2]))[:, None]
            p = a + s * (b - a)
            p[:, 2] = z
            return p, np.maximum(m[:, i], m[:, j])

        if keep == 1:  # v0 kept: (v0, v0→v1, v0→v2)
            p1, m1 = cut(0, 1)
            p2, m2 = cut(0, 2)
            out_t.append(np.stack([t[:, 0], p1, p2], axis=1))
            out_m.append(np.stack([m[:, 0], m1, m2], axis=1))
        else:  # v0, v1 kept: (v0, v1, v1→v2) and (v0, v1→v2, v0→v2)
            p1, m1 = cut(1, 2)
            p2, m2 = cut(0, 2)
            out_t += [np.stack([t[:, 0], t[:, 1], p1], axis=1),
                      np.stack([t[:, 0], p1, p2], axis=1)]
            out_m += [np.stack([m[:, 0], m[:, 1], m1], axis=1),
                      np.stack([m[:, 0], m1, m2], axis=1)]
    if not out_t:
        return np.zeros((0, 3, 3)), np.zeros((0, 3, 3))
    return np.concatenate(out_t), np.concatenate(out_m)


def _row_ids(rows: F64) -> NDArray[np.int64]:
    """An id per row of ``rows`` (N, k), the same for equal rows (their bytes: a sort of
    one void column, faster than numpy's unique over axis 0)."""
    r = np.ascontiguousarray(rows)
    v = r.view(np.dtype((np.void, r.dtype.itemsize * r.shape[1]))).ravel()
    _, inv = np.unique(v, return_inverse=True)
    out: NDArray[np.int64] = inv.reshape(-1).astype(np.int64)
    return out


def _silhouette(tri: F64) -> F64:
    """(E, 2, 3): the edges whose two faces turn opposite ways to the eye (at the origin),
    or that have one face: where the outline can be."""
    if len(tri) == 0:
        return np.zeros((0, 2, 3))
    flat = tri.reshape(-1, 3)
    key = _row_ids(flat)
    key = key.reshape(-1, 3)
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    facing = np.sign(np.einsum("ij,ij->i", normal, tri[:, 0]))
    a = key[:, [0, 1, 2]].reshape(-1)
    b = key[:, [1, 2, 0]].reshape(-1)
    pair = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)
    face = np.repeat(np.arange(len(tri)), 3)
    first = np.repeat(np.arange(len(tri)) * 3, 3) + np.tile([0, 1, 2], len(tri))
    second = np.repeat(np.arange(len(tri)) * 3, 3) + np.tile([1, 2, 0], len(tri))
    _, inv, counts = np.unique(pair[:, 0] * (int(pair.max(initial=0)) + 1) + pair[:, 1],
                               return_inverse=True, return_counts=True)
    inv = inv.reshape(-1)
    lo = np.full(len(counts), 2.0)
    hi = np.full(len(counts), -2.0)
    np.minimum.at(lo, inv, facing[face])
    np.maximum.at(hi, inv, facing[face])
    keep = (counts[inv] == 1) | (lo[inv] != hi[inv])
    out: F64 = np.stack([flat[first[keep]], flat[second[keep]]], axis=1)
    return out


# ---- choosing pixels --------------------------------------------------------------------------
def _choose(rng: np.random.Generator, f: _Frame, meshes: Sequence[tuple[Body, Any, Any]],
            share: float = 1.0) -> NDArray[np.int64]:
    """(P, 2) distinct framebuffer pixels (x, y from the bottom-left); ``share`` of the
    usual count (MSAA casts several rays a pixel)."""
    n_random = int(RANDOM_PIXELS * share)
    pts = [np.stack([rng.uniform(0, f.w, n_random), rng.uniform(0, f.h, n_random)], axis=1)]
    shown = [m for m in meshes if m[2] is not None]
    each = max(8, int(BODY_PIXELS * share) // max(len(shown), 1))
    for body, _geo, win in shown:
        pts += (_sphere_pixels(rng, win, each) if body.sphere is not None
                else _mesh_pixels(rng, f, win[0], win[1], each))
    p = np.concatenate(pts) if pts else np.zeros((0, 2))
    p = p[np.isfinite(p).all(axis=1) & (np.abs(p) < 1e9).all(axis=1)]
    q = np.floor(p).astype(np.int64)
    q = q[(q[:, 0] >= 0) & (q[:, 0] < f.w) & (q[:, 1] >= 0) & (q[:, 1] < f.h)]
    out: NDArray[np.int64] = np.unique(q, axis=0)
    return out


def _cross2(a: F64, b: F64) -> F64:
    """The z of the cross product of 2-vectors (..., 2) (numpy's cross is slow for them)."""
    out: F64 = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _window(f: _Frame, cam: F64) -> F64:
    """Window positions of camera-frame points (depth > 0)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        x = (f.c * cam[..., 0] / (f.aspect * cam[..., 2]) + 1.0) * (f.w / 2.0)
        y = (f.c * cam[..., 1] / cam[..., 2] + 1.0) * (f.h / 2.0)
    out: F64 = np.stack([x, y], axis=-1)
    return out


def _mesh_pixels(rng: np.random.Generator, f: _Frame, edges: F64, win: F64,
                 n: int) -> list[F64]:
    """Pixels 1–3 px either side of the body's silhouette edges (by length on screen), and
    inside its triangles (by area on screen); ``win`` (T, 3, 2) its triangles' windows."""
    out = []
    edges = edges[(edges[:, :, 2] > 1e-300).all(axis=1)]
    if len(edges):
        w = _window(f, edges)
        a, b = w[:, 0], w[:, 1]
        with np.errstate(invalid="ignore", over="ignore"):
            length = np.hypot(*(b - a).T)
        keep = np.isfinite(length) & (length > 0) & (length < 1e9)
        a, b, length = a[keep], b[keep], length[keep]
        if len(a):
            m = n // 2
            pick = rng.choice(len(a), size=m, p=length / length.sum())
            on = a[pick] + rng.uniform(0, 1, m)[:, None] * (b[pick] - a[pick])
            normal = (b[pick] - a[pick])[:, ::-1] * np.array([1.0, -1.0]) / length[pick, None]
            off = rng.uniform(1.0, 3.0, m)[:, None]
            out += [on + normal * off, on - normal * off]
    if len(win):
        with np.errstate(invalid="ignore", over="ignore"):
            area = 0.5 * np.abs(_cross2(win[:, 1] - win[:, 0], win[:, 2] - win[:, 0]))
        # what of it can be in the frame
        area = np.where(np.isfinite(area), np.minimum(area, float(f.w * f.h)), 0.0)
        if area.sum() > 0:
            m = n - n // 2
            pick = rng.choice(len(win), size=m, p=area / area.sum())
            bary = rng.dirichlet([2.0, 2.0, 2.0], size=m)
            out.append(np.einsum("ij,ijk->ik", bary, win[pick]))
    return out


def _sphere_pixels(rng: np.random.Generator, win: tuple[F64, F64], n: int) -> list[F64]:
    centre, outline = win
    k = rng.integers(len(outline), size=n)
    radial = outline[k] - centre
    r = np.hypot(*radial.T)[:, None]
    unit = radial / np.maximum(r, 1e-300)
    near_edge = rng.uniform(1.0, 3.0, n // 2)[:, None] * np.where(
        rng.random(n // 2) < 0.5, 1.0, -1.0)[:, None]
    return [outline[k[:n // 2]] + unit[:n // 2] * near_edge,
            centre + radial[n // 2:] * rng.uniform(0, 0.97, n - n // 2)[:, None]]


def _sphere_outline(b: Basis, f: _Frame, world: F64, count: int = 48
                    ) -> tuple[F64, F64] | None:
    """The analytic sphere's projected centre and ``count`` points of its outline
    (window coordinates), or None when the eye is inside it or the outline is not wholly
    in front of the eye."""
    a, t = world[:3, :3], world[:3, 3]
    o = np.linalg.solve(a, b.eye - t)
    oo = float(o @ o)
    if not oo > 1.0 + 1e-9:
        return None
    n = o / math.sqrt(oo)
    e1 = np.cross(n, np.eye(3)[int(np.argmin(np.abs(n)))])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    ang = np.linspace(0, 2 * math.pi, count, endpoint=False)
    r = math.sqrt(1.0 - 1.0 / oo)
    pts = o / oo + r * (np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2)
    world_pts = np.vstack([pts @ a.T + t, t[None]])
    axes = np.stack([b.right, b.up, b.forward])
    cam = (world_pts - b.eye) @ axes.T
    if not (cam[:, 2] > 0).all():
        return None
    x = (f.c * cam[:, 0] / (f.aspect * cam[:, 2]) + 1.0) * f.w / 2.0
    y = (f.c * cam[:, 1] / cam[:, 2] + 1.0) * f.h / 2.0
    win = np.stack([x, y], axis=1)
    return win[-1], win[:-1]


# ---- the ray cast -----------------------------------------------------------------------------
@dataclass
class _Hits:
    """Candidate fragments: ray, body, sure (covers, within the depth range), and the view
    depth interval [lo, hi] it may be drawn at."""

    ray: NDArray[np.int64]
    body: NDArray[np.int64]
    sure: NDArray[np.bool_]
    lo: F64
    hi: F64


def _triangle_hits(f: _Frame, tris: Triangles, exp: Expected, rays: F64,
                   grid: tuple[int, int, NDArray[np.int64], NDArray[np.int64]]) -> _Hits:
    """Every triangle met by every ray it may cover: found through the grid of rays, then
    each edge's distance from the ray's window point against the slack of the edge's
    vertices plus :data:`SNAP_PX`, and the depth there against the depth range."""
    gx, gy, order, starts = grid
    w3 = exp.window.reshape(-1, 3, 2)
    slack3 = exp.slack.reshape(-1, 3)
    margin = np.maximum(np.maximum(slack3[:, 0], slack3[:, 1]), slack3[:, 2]) + SNAP_PX
    lo_xy = np.minimum(np.minimum(w3[:, 0], w3[:, 1]), w3[:, 2]) - margin[:, None]
    hi_xy = np.maximum(np.maximum(w3[:, 0], w3[:, 1]), w3[:, 2]) + margin[:, None]
    # (a vertex whose slack has no bound — GL's w may be off by more than w — leaves its
    # triangle possible anywhere: never sure, never out)
    vis = ((hi_xy[:, 0] >= 0) & (lo_xy[:, 0] <= f.w) & (hi_xy[:, 1] >= 0)
           & (lo_xy[:, 1] <= f.h))
    tidx = np.nonzero(vis)[0]
    lo_xy, hi_xy = lo_xy[tidx], hi_xy[tidx]
    cw, ch = f.w / gx, f.h / gy
    ix0 = np.clip(np.floor(lo_xy[:, 0] / cw), 0, gx - 1).astype(np.int64)
    ix1 = np.clip(np.floor(hi_xy[:, 0] / cw), 0, gx - 1).astype(np.int64)
    iy0 = np.clip(np.floor(lo_xy[:, 1] / ch), 0, gy - 1).astype(np.int64)
    iy1 = np.clip(np.floor(hi_xy[:, 1] / ch), 0, gy - 1).astype(np.int64)
    nx, ny = ix1 - ix0 + 1, iy1 - iy0 + 1
    cells = nx * ny
    # a large triangle is tried against every ray; the others through the grid's cells
    big = cells > BIG_CELLS
    bt = np.nonzero(big)[0]
    cells = np.where(big, 0, cells)
    t_of = np.repeat(np.arange(len(tidx)), cells)
    k = np.arange(len(t_of)) - np.repeat(np.cumsum(cells) - cells, cells)
    cell = (iy0[t_of] + k // nx[t_of]) * gx + ix0[t_of] + k % nx[t_of]
    n_in = starts[cell + 1] - starts[cell]
    has = n_in > 0
    t_of, cell, n_in = t_of[has], cell[has], n_in[has]
    pair = np.repeat(t_of, n_in)
    first = np.repeat(starts[cell], n_in)
    j = np.arange(len(pair)) - np.repeat(np.cumsum(n_in) - n_in, n_in)
    pair_r = order[first + j]
    if len(bt):
        pair = np.concatenate([pair, np.repeat(bt, len(rays))])
        pair_r = np.concatenate([pair_r, np.tile(np.arange(len(rays)), len(bt))])
    p = rays[pair_r]
    inside = ((p[:, 0] >= lo_xy[pair, 0]) & (p[:, 0] <= hi_xy[pair, 0])
              & (p[:, 1] >= lo_xy[pair, 1]) & (p[:, 1] <= hi_xy[pair, 1]))
    pair_t, pair_r, p = tidx[pair[inside]], pair_r[inside], p[inside]
    # a ray among more than MAX_CANDIDATES triangles (sub-pixel ones, most often) is not
    # judged: it is given a fragment of no body that may be anywhere
    crowd = np.bincount(pair_r, minlength=len(rays)) > MAX_CANDIDATES
    skipped = np.nonzero(crowd)[0]
    if len(skipped):
        keep_pair = ~crowd[pair_r]
        pair_t, pair_r, p = pair_t[keep_pair], pair_r[keep_pair], p[keep_pair]
    v = w3[pair_t]
    sl = slack3[pair_t]
    area2 = _cross2(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        dist, room, lam = _edges(v, sl, p)
        degenerate = ~(np.abs(area2) > 1e-9 * (1.0 + np.abs(v).max(axis=(1, 2))) ** 2)
        edge_ok = dist > room
        # within reach of an edge shared with a neighbour of the same body: covered by the
        # pair when inside both triangles' other edges, wherever the shared one lies
        nb = tris.neighbour[pair_t]
        band = (np.abs(dist) <= room) & (nb >= 0)
        # — if the pair lies on the two sides of it (not folded over it: a silhouette)
        for e in range(3):
            sel = np.nonzero(band[:, e])[0]
            if len(sel):
                n = nb[sel, e]
                d2, r2, _ = _edges(w3[n], slack3[n], p[sel])
                shared = tris.neighbour[n] == pair_t[sel, None]
                k = np.argmax(shared, axis=1)  # the neighbour's vertex off the shared edge
                far_v = w3[n, k]
                a, b = v[sel, (e + 1) % 3], v[sel, (e + 2) % 3]
                own = _cross2(b - a, v[sel, e] - a)
                other = _cross2(b - a, far_v - a)
                gap = np.abs(other) / np.sqrt(np.einsum("ij,ij->i", b - a, b - a))
                apart = (np.sign(own) * other < 0) & (gap > slack3[n, k] + room[sel, e])
                edge_ok[sel, e] = ((d2 > r2) | shared).all(axis=1) & apart
        cover_sure = edge_ok.all(axis=1) & ~degenerate
        cover_out = (dist < -room).any(axis=1) & ~degenerate
        # the depth only where the triangle may be drawn
        may = np.nonzero(~cover_out)[0]
        pair_t, pair_r = pair_t[may], pair_r[may]
        v, sl, lam, dist, room = v[may], sl[may], lam[may], dist[may], room[may]
        cover_sure, degenerate = cover_sure[may], degenerate[may]
        m = np.einsum("ij,ij->i", np.clip(np.abs(lam), 0.0, 1.0), sl) + SNAP_PX
        # the view depth there: 1/t interpolates linearly in the window. Only where the
        # ray is inside the triangle by its own edges; elsewhere (near an edge, or covered
        # through its neighbour) the plane's extrapolation means little on a sliver, and
        # the depth is anywhere in the triangle's span
        own = (dist > room).all(axis=1) & ~degenerate
        td = tris.cam[pair_t, :, 2]
        inv_t = np.einsum("ij,ij->i", np.clip(lam, 0.0, 1.0), 1.0 / td)
        t = np.where(inv_t > 0, 1.0 / inv_t, np.inf)
        t_lo = np.where(own, t, td.min(axis=1))
        t_hi = np.where(own, t, td.max(axis=1))
        lo = t_lo - _depth_error(f, tris, pair_t, v, lam, m, t_lo)
        hi = t_hi + _depth_error(f, tris, pair_t, v, lam, m, t_hi)
        known = np.isfinite(lo) & np.isfinite(hi)
        lo = np.where(known, lo, 0.0)
        hi = np.where(known, hi, np.inf)
    sure = cover_sure & known & (lo > f.near) & (hi < f.far)
    keep = ~(known & ((hi < f.near) | (lo > f.far)))
    n = len(skipped)
    return _Hits(np.concatenate([pair_r[keep], skipped]),
                 np.concatenate([tris.body[pair_t[keep]], np.full(n, _CROWD, np.int64)]),
                 np.concatenate([sure[keep], np.zeros(n, bool)]),
                 np.concatenate([lo[keep], np.zeros(n)]),
                 np.concatenate([hi[keep], np.full(n, np.inf)]))


def _edges(v: F64, sl: F64, p: F64) -> tuple[F64, F64, F64]:
    """For triangles ``v`` (P, 3, 2) with vertex slack ``sl`` (P, 3) and points ``p``
    (P, 2): each edge's (the one opposite each vertex) signed distance from the point,
    positive inside; how far that edge may lie from where it should, where the point
    passes it (its ends' slack mixed along it, plus :data:`SNAP_PX`); and the point's
    barycentric coordinates."""
    area2 = _cross2(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    sgn = np.where(area2 >= 0, 1.0, -1.0)
    dist = np.empty((len(p), 3))
    room = np.empty((len(p), 3))
    lam = np.empty((len(p), 3))
    for e in range(3):
        i, j = (e + 1) % 3, (e + 2) % 3
        a, b = v[:, i], v[:, j]
        edge = b - a
        cr = _cross2(edge, p - a) * sgn
        len2 = np.einsum("ij,ij->i", edge, edge)
        dist[:, e] = np.where(len2 > 0, cr / np.sqrt(len2), -np.inf)
        s = np.clip(np.einsum("ij,ij->i", p - a, edge) / len2, 0.0, 1.0)
        room[:, e] = np.where(len2 > 0, (1.0 - s) * sl[:, i] + s * sl[:, j], np.inf)
        lam[:, e] = cr / np.abs(area2)
    return dist, room + SNAP_PX, lam


def _depth_error(f: _Frame, tris: Triangles, tri: NDArray[np.int64], v: F64, lam: F64,
                 slack: F64, t: F64) -> F64:
    """How far float32 can move a fragment's depth, in view depth units. The window z GL
    interpolates is linear in the window, so its error is the barycentric mix (weights
    ``lam``) of the vertices' own (the projection's depth row through the chain's
    magnitudes, as the x and y slack; a vertex GL clips lies on the near plane), plus the
    plane's slope times the vertices' ``slack``, a few roundings of the interpolation
    (worse on slivers) and the depth buffer's own step."""
    p22, p23, scale = _z_row(f)
    m_f = tris.mag[tri, :, 2]
    depth = tris.cam[tri, :, 2]
    dz_clip = _K * (abs(p22) * m_f + abs(p23))
    dw = _K * m_f
    room = np.maximum(depth, f.near) - dw
    zt = np.clip(depth, f.near, f.far)  # as GL's clipped polygon has them
    zw = scale * (p22 * -zt + p23) / zt + (0.5 if scale < 1.0 else 0.0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ez = np.where(room > 0, (dz_clip + np.minimum(np.abs(zw / scale), 1.0) * dw) / room,
                      np.inf) * scale
        mixed = np.einsum("ij,ij->i", np.abs(lam), ez)
        edge2 = np.max([np.sum((v[:, i] - v[:, (i + 1) % 3]) ** 2, axis=1)
                        for i in range(3)], axis=0)
        area2 = np.abs(_cross2(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]))
        spread = zw.max(axis=1) - zw.min(axis=1)
        slope = spread * np.sqrt(edge2) / area2
        interp = 8.0 * FLOAT32_EPS * ((1.0 + edge2 / area2) * spread + np.abs(zw).max(axis=1))
        quant = 2.0 * FLOAT32_EPS if f.reversed_z else 2.0**-23
        out: F64 = (2.0 * mixed + slope * slack + interp + quant) / _dz_dt(f, t)
    return np.where(np.isfinite(out), out, np.inf)


def _sphere_hits(f: _Frame, b: Basis, body: int, world: F64, dirs: F64) -> _Hits:
    """The analytic sphere: the unit sphere under ``world`` met by each ray (float64); the
    hit the fragment shader keeps (the nearest within the depth range, else the far one),
    sure where the ray passes the outline by more than float32's and a pixel's share can
    move it and the depth is clear of the planes."""
    a3, tr = world[:3, :3], world[:3, 3]
    inv = np.linalg.inv(a3)
    axes = np.stack([b.right, b.up, b.forward])
    o = inv @ (b.eye - tr)
    d = (dirs @ axes) @ inv.T  # world direction (forward component 1) in object space
    sv = np.linalg.svd(a3, compute_uv=False)
    kappa = float(sv[0] / sv[-1])
    ol = math.sqrt(float(o @ o))
    aa = np.einsum("ij,ij->i", d, d)
    bb = d @ o
    cc = float(o @ o) - 1.0
    disc = bb * bb - aa * cc  # = aa·(1 − ρ²), ρ the ray's distance from the centre
    rho2m1 = -disc / aa
    eps = 4.0 * _K * (1.0 + ol) * kappa  # ρ² as float32 computes it
    per_px = 4.0 * (1.0 + ol) * kappa / (f.c * f.h)  # |dρ²/d pixel| at most
    m = eps + per_px * SNAP_PX
    sure_in, sure_out = rho2m1 < -m, rho2m1 > m
    sq = np.sqrt(np.maximum(disc, 0.0))
    t0, t1 = (-bb - sq) / aa, (-bb + sq) / aa  # forward component 1: view depth
    with np.errstate(divide="ignore", invalid="ignore"):
        dt = ((eps / (2.0 * np.sqrt(np.maximum(-rho2m1, 1e-300))) + _K * (1.0 + ol))
              / np.sqrt(aa) + 8.0 * _K * (np.abs(t0) + ol * sv[0]))
    first_in = (t0 - dt > f.near) & (t0 + dt < f.far)
    first_out = (t0 + dt < f.near) | (t0 - dt > f.far)
    second_in = (t1 - dt > f.near) & (t1 + dt < f.far)
    second_out = (t1 + dt < f.near) | (t1 - dt > f.far)
    t = np.where(first_in, t0, t1)
    sure = sure_in & (first_in | (first_out & second_in))
    gone = sure_out | (sure_in & first_out & second_out)
    keep = ~gone
    lo = np.where(sure, t - dt, np.minimum(t0, t1) - dt)
    hi = np.where(sure, t + dt, np.maximum(t0, t1) + dt)
    r = np.nonzero(keep)[0]
    return _Hits(r, np.full(len(r), body), sure[keep], lo[keep], hi[keep])


def _answers(n_rays: int, hits: _Hits, opaque: set[int]) -> NDArray[np.int64]:
    """Per ray: the body surely drawn there, -1 for surely none, or ambiguous."""
    out = np.full(n_rays, -1, np.int64)
    if not len(hits.ray):
        return out
    ray, body, sure, lo, hi = hits.ray, hits.body, hits.sure, hits.lo, hits.hi
    # the winner's candidate: the sure fragment nearest (least hi) on each ray
    big = np.where(sure, hi, np.inf)
    best_hi = np.full(n_rays, np.inf)
    np.minimum.at(best_hi, ray, big)
    is_best = sure & (hi == best_hi[ray])
    winner = np.full(n_rays, -1, np.int64)
    winner[ray[is_best]] = body[is_best]
    # every fragment of another body must lie surely behind it
    clash = (body != winner[ray]) & ~(lo > best_hi[ray])
    bad = np.zeros(n_rays, bool)
    bad[ray[clash]] = True
    if opaque:
        bad[ray[np.isin(body, list(opaque))]] = True
    out = np.where(bad, _AMBIGUOUS, winner)
    return out


class PixelChecker:
    """The spot checks of one scene's frames (the camera basis and every body's triangles in
    the camera's frame worked out once)."""

    def __init__(self, b: Basis, bodies: Sequence[Body], coords: Mapping[int, CameraCoords],
                 near: float, far: float, seed: int) -> None:
        self.basis = b
        self.bodies = list(bodies)
        self.near, self.far = near, far
        self.seed = seed
        self.tris = Triangles({body.index: coords[body.index] for body in bodies
                               if body.sphere is None}, near)

    def __call__(self, ids: NDArray[np.int32], width: int, height: int, k: int,
                 samples: Sequence[tuple[float, float]], reversed_z: bool,
                 exps: Mapping[int, Expected] | None = None) -> PixelSpots:
        """``ids`` (H, W) bottom row first at the framebuffer's size (``k`` × the frame's);
        ``exps``: the bodies' vertices already projected in this framebuffer (by index)."""
        b, tris = self.basis, self.tris
        f = _Frame(width, height, width / height, b.c, self.near, self.far, reversed_z)
        exp = tris.project(b, width, height, exps or {})
        win3 = exp.window.reshape(-1, 3, 2)
        geo: list[tuple[Body, Any, Any]] = []
        for body in self.bodies:
            if body.sphere is not None:
                geo.append((body, body.sphere, _sphere_outline(b, f, body.sphere)))
            else:
                mine = win3[tris.body == body.index]
                sil = tris.silhouette[body.index]
                geo.append((body, None, (sil, mine) if len(mine) else None))
        rng = np.random.default_rng([self.seed, width, height])
        per = (len(samples) + (1 if any(b.sphere is not None for b in self.bodies) else 0)
               if samples else 1)
        pix = _choose(rng, f, geo, min(1.0, 2.0 / per))
        if not len(pix):
            return PixelSpots(0, 0, 0, note="no pixel to cast")
        spheres = [body for body in self.bodies if body.sphere is not None]
        # with MSAA each sample's ray (and the centre's, where the analytic sphere's fragment
        # shader shades and sets the depth)
        offsets = (np.array([*([(0.5, 0.5)] if spheres else []), *samples]) if samples
                   else np.array([(0.5, 0.5)]))
        rays = (np.repeat(pix.astype(np.float64), per, axis=0)
                + np.tile(offsets, (len(pix), 1)))
        parts = [_triangle_hits(f, tris, exp, rays, _grid(f, rays))]
        if spheres:
            dirs = _ray_dirs(f, rays[:, 0], rays[:, 1])
            for body in spheres:
                assert body.sphere is not None
                h = _sphere_hits(f, b, body.index, body.sphere, dirs)
                if per > 1 and len(h.ray):  # one depth for the whole pixel: its range
                    pix_of = h.ray // per
                    lo = np.full(len(pix), np.inf)
                    hi = np.full(len(pix), -np.inf)
                    np.minimum.at(lo, pix_of, h.lo)
                    np.maximum.at(hi, pix_of, h.hi)
                    h = _Hits(h.ray, h.body, h.sure, lo[pix_of], hi[pix_of])
                parts.append(h)
        hits = _Hits(np.concatenate([h.ray for h in parts]).astype(np.int64),
                     np.concatenate([h.body for h in parts]).astype(np.int64),
                     np.concatenate([h.sure for h in parts]).astype(bool),
                     np.concatenate([h.lo for h in parts]),
                     np.concatenate([h.hi for h in parts]))
        opaque = {body.index for body in self.bodies if body.opaque}
        ans = _answers(len(rays), hits, opaque).reshape(len(pix), per)
        agreed = (ans == ans[:, :1]).all(axis=1) & (ans[:, 0] != _AMBIGUOUS)
        want = ans[agreed, 0]
        got = ids[pix[agreed, 1], pix[agreed, 0]].astype(np.int64)
        wrong = np.nonzero(got != want)[0]
        at = pix[agreed][wrong]
        misses = tuple(PixelMiss(int(x) // k, (height - 1 - int(y)) // k, int(e), int(g))
                       for (x, y), e, g in zip(at[:LISTED], want[wrong][:LISTED],
                                               got[wrong][:LISTED], strict=True))
        judged = int(agreed.sum())
        return PixelSpots(len(pix), judged, len(wrong), misses,
                          "" if judged else "no pixel was unambiguous")


def _grid(f: _Frame, rays: F64) -> tuple[int, int, NDArray[np.int64], NDArray[np.int64]]:
    """Rays binned in a grid of :data:`CELL_PX` cells over the frame: (gx, gy, ray order by
    cell, each cell's start in that order; gx·gy + 1 entries)."""
    gx, gy = max(1, math.ceil(f.w / CELL_PX)), max(1, math.ceil(f.h / CELL_PX))
    cx = np.clip((rays[:, 0] / (f.w / gx)).astype(np.int64), 0, gx - 1)
    cy = np.clip((rays[:, 1] / (f.h / gy)).astype(np.int64), 0, gy - 1)
    cell = cy * gx + cx
    order = np.argsort(cell, kind="stable")
    starts = np.zeros(gx * gy + 1, np.int64)
    np.cumsum(np.bincount(cell, minlength=gx * gy), out=starts[1:])
    return gx, gy, order, starts
