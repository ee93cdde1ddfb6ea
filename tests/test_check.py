"""The silhouette measures and the cross-size comparison, on id maps drawn by hand here.

No OpenGL: the maps are rasterised in this file from analytic shapes with GL's rule (a
pixel belongs to a shape iff its centre is inside), so the expected measures come from the
geometry, not from the renderer.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from conftest import SCENES, minimal_scene
from hypothesis import example, given, settings
from hypothesis import strategies as st

from batchrender import api
from batchrender.meshes import MeshData, MeshLibrary, uv_sphere
from batchrender.records import ROUNDNESS, Failure
from batchrender.resolution_check import compare, evaluate
from batchrender.scene import BuiltinMesh
from batchrender.silhouettes import Silhouette, measure
from batchrender.spheres import mesh_sphere, scene_spheres, sphere_ellipse, sphere_expectations
from batchrender.tolerances import POSITION_PX

Inside = Callable[[np.ndarray, np.ndarray], np.ndarray]


def raster(w: int, h: int, shapes: list[Inside]) -> np.ndarray:
    """(h, w) int32 id map: pixel centres in units of H from the centre, y up (the check's
    convention); shape k covers a pixel when ``inside(x, y)`` holds there (later ones on
    top), -1 elsewhere."""
    cols, rows = np.meshgrid(np.arange(w), np.arange(h))
    x = (cols + 0.5 - w / 2) / h
    y = (h / 2 - (rows + 0.5)) / h
    ids = np.full((h, w), -1, np.int32)
    for k, inside in enumerate(shapes):
        ids[inside(x, y)] = k
    return ids


def ellipse(cx: float, cy: float, a: float, b: float, deg: float, sx: float = 1.0) -> Inside:
    """Semi-axes a (at ``deg`` from +x) and b, centre (cx, cy), units of H; ``sx`` stretches
    the whole picture horizontally (a deliberately wrong aspect)."""
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))

    def inside(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        u, v = x / sx - cx, y - cy
        p, q = u * c + v * s, -u * s + v * c
        return np.asarray((p / a) ** 2 + (q / b) ** 2 <= 1.0)

    return inside


def rectangle(cx: float, cy: float, a: float, b: float, deg: float) -> Inside:
    """Half-sides a (at ``deg`` from +x) and b: corners of 90°."""
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))

    def inside(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        u, v = x - cx, y - cy
        return np.asarray((np.abs(u * c + v * s) <= a) & (np.abs(-u * s + v * c) <= b))

    return inside


# ---- measure, by hand ------------------------------------------------------------------------
def test_rectangle_measured_by_hand() -> None:
    # 10 × 8 frame, H = 8: a pixel is 1/8 = 0.125 units of H; the centre is at pixel edge (5, 4)
    ids = np.full((8, 10), -1, np.int32)
    ids[1:3, 2:6] = 0  # rows 1–2, columns 2–5: a 4 × 2 px rectangle
    ids[4:7, 9] = 3  # on the right border
    (r, b) = measure(ids, ["box", "g1", "g2", "edge"])
    assert (r.index, r.name, r.inside, r.pixels) == (0, "box", True, 8)
    assert r.area == pytest.approx(8 / 64)
    # pixel edges: columns 2 … 6 → x = (2 − 5)/8, (6 − 5)/8; rows 1 … 3 → y = (4 − 3)/8, (4 − 1)/8
    assert r.bbox == pytest.approx((-0.375, 0.125, 0.125, 0.375))
    # centres 2.5 … 5.5 → mean 4 → x = −1/8; rows 1.5, 2.5 → mean 2 → y = 2/8
    assert r.centroid == pytest.approx((-0.125, 0.25))
    # a uniform w × h rectangle has variance w²/12: the equivalent ellipse's semi-axes are
    # 2·√(w²/12) = w/√3; here 4/√3 and 2/√3 px, over H = 8
    assert r.major == pytest.approx(4 / math.sqrt(3) / 8)
    assert r.minor == pytest.approx(2 / math.sqrt(3) / 8)
    assert r.angle == pytest.approx(0.0)
    assert r.perimeter == pytest.approx(12 / 8)  # 2·(4 + 2) pixel edges
    assert r.round_slack is None
    assert (b.index, b.name, b.inside) == (3, "edge", False)
    # 3 × 1 column: tall, so the major axis is vertical
    assert b.angle == pytest.approx(90.0)
    assert b.perimeter == pytest.approx(8 / 8)  # 2·(3 + 1), the frame's edge included


def test_orientation_is_counter_clockwise_with_y_up() -> None:
    ids = np.full((40, 40), -1, np.int32)
    for i in range(5, 35):
        ids[i, i] = 0  # top-left to bottom-right: in y-up coordinates it falls, −45°
        ids[i, 39 - i] = 1  # bottom-left to top-right: +45°
    falling, rising = measure(ids, ["a", "b"])
    assert falling.angle == pytest.approx(-45.0)
    assert rising.angle == pytest.approx(45.0)


def test_rotated_ellipse_and_disc() -> None:
    h = w = 400
    ids = raster(w, h, [ellipse(-0.2, 0.1, 60 / h, 20 / h, 30.0),
                        ellipse(0.2, 0, 40 / h, 40 / h, 0)])
    e, disc = measure(ids, ["e", "disc"])
    # rasterisation moves an outline by < 1 px, so the equivalent-ellipse axes by < 1 px
    assert e.major * h == pytest.approx(60, abs=0.5)
    assert e.minor * h == pytest.approx(20, abs=0.5)
    assert e.angle == pytest.approx(30.0, abs=0.5)
    assert e.centroid == pytest.approx((-0.2, 0.1), abs=0.2 / h)
    assert e.area == pytest.approx(math.pi * 60 * 20 / h**2, rel=0.02)
    assert disc.major * h == pytest.approx(40, abs=0.3)
    assert disc.minor * h == pytest.approx(40, abs=0.3)
    assert disc.major / disc.minor == pytest.approx(1.0, abs=0.01)


def straightforward(ids: np.ndarray) -> dict[int, tuple[float, ...]]:
    """The measures by their definitions, pixel by pixel (slow, obviously right): node →
    (pixels, x0, y0, x1, y1, cx, cy, vxx, vyy, vxy, inside, cracks), units of H."""
    h, w = ids.shape
    out = {}
    for i in np.unique(ids[ids >= 0]):
        rows, cols = np.nonzero(ids == i)
        x = (cols + 0.5 - w / 2) / h  # pixel centres
        y = (h / 2 - (rows + 0.5)) / h
        cov = np.cov(np.stack([x, y]), bias=True) + np.eye(2) / (12 * h * h)
        padded = np.pad(ids == i, 1)  # the frame's edge counts as a different label
        cracks = (np.sum(padded[:, 1:] != padded[:, :-1])
                  + np.sum(padded[1:, :] != padded[:-1, :]))
        inside = rows.min() > 0 and cols.min() > 0 and rows.max() < h - 1 and cols.max() < w - 1
        out[int(i)] = (len(rows), (cols.min() - w / 2) / h, (h / 2 - rows.max() - 1) / h,
                       (cols.max() + 1 - w / 2) / h, (h / 2 - rows.min()) / h, x.mean(),
                       y.mean(), cov[0, 0], cov[1, 1], cov[0, 1], inside, cracks / h)
    return out


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 40), st.integers(1, 40), st.integers(1, 30), st.integers(0, 2**31),
       st.sampled_from([(1 << 21, 1 << 23), (7, 5)]))
def test_measure_equals_the_definitions(h: int, w: int, labels: int, seed: int,
                                        limits: tuple[int, int]) -> None:
    # random overlapping rectangles of random labels; the second `limits` forces many bands
    # of rows (7 pixels each) and chunks of node indices (5 cells) through measure
    rng = np.random.default_rng(seed)
    ids = np.full((h, w), -1, np.int32)
    for _ in range(labels):
        r0, c0 = rng.integers(0, h), rng.integers(0, w)
        dr, dc = rng.integers(1, h + 1), rng.integers(1, w + 1)
        ids[r0:r0 + dr, c0:c0 + dc] = rng.integers(0, labels)
    import batchrender.silhouettes as silhouettes

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(silhouettes, "BAND_PIXELS", limits[0])
        mp.setattr(silhouettes, "CHUNK_CELLS", limits[1])
        got = {s.index: s for s in measure(ids, [f"n{i}" for i in range(labels)])}
    want = straightforward(ids)
    assert set(got) == set(want)
    for i, (n, x0, y0, x1, y1, cx, cy, vxx, vyy, vxy, inside, cracks) in want.items():
        s = got[i]
        assert (s.pixels, s.inside, s.name) == (n, inside, f"n{i}")
        assert s.bbox == pytest.approx((x0, y0, x1, y1), abs=1e-12)
        assert s.centroid == pytest.approx((cx, cy), abs=1e-12)
        assert s.perimeter == pytest.approx(cracks, abs=1e-12)
        lam = np.linalg.eigvalsh([[vxx, vxy], [vxy, vyy]])  # ascending
        assert (s.minor, s.major) == pytest.approx(tuple(2 * np.sqrt(lam)), abs=1e-9)
        if lam[1] - lam[0] > 1e-9 / (h * h):  # an orientation exists
            u = np.linalg.eigh([[vxx, vxy], [vxy, vyy]])[1][:, 1]  # the major axis
            want_deg = math.degrees(math.atan2(u[1], u[0]))
            d = (s.angle - want_deg) % 180.0
            assert min(d, 180.0 - d) < 1e-6


def test_empty_and_unknown_names() -> None:
    assert measure(np.full((4, 4), -1, np.int32), ["a"]) == []
    (s,) = measure(np.full((4, 4), 5, np.int32), ["a"])
    assert s.name == "#5" and not s.inside


def test_silhouette_round_trips_through_json() -> None:
    ids = raster(64, 48, [ellipse(0, 0, 0.2, 0.1, 10)])
    (s,) = measure(ids, ["x"], round_slack={0: 0.001})
    import json

    back = Silhouette.from_dict(json.loads(json.dumps(s.as_dict())))
    assert back == s


# ---- compare ------------------------------------------------------------------------------------
def by_size(shapes: list[Inside], sizes: list[tuple[int, int]], names: list[str],
            stretch_at: dict[tuple[int, int], list[Inside]] | None = None,
            ) -> dict[str, list[Silhouette]]:
    out = {}
    for w, h in sizes:
        use = (stretch_at or {}).get((w, h), shapes)
        out[f"{w}x{h}"] = measure(raster(w, h, use), names)
    return out


def test_same_picture_at_every_size_passes_and_keeps_every_measure() -> None:
    shapes = [ellipse(-0.15, 0.05, 0.08, 0.04, 20), rectangle(0.15, -0.1, 0.06, 0.1, -35),
              ellipse(0.0, 0.3, 0.05, 0.05, 0)]
    sizes = [(160, 120), (320, 240), (480, 270), (300, 300)]
    res = by_size(shapes, sizes, ["e", "r", "disc"])
    check = evaluate("s", res)
    assert check.failures == [] and compare("s", res) == []
    assert check.compared == ["e", "r", "disc"] and check.status == "passed"
    # the report keeps every measure's worst pair, its difference and its tolerance
    area = check.agreement["e"]["area"]
    assert set(area) >= {"sizes", "values", "difference", "tolerance", "ok"}
    assert area["difference"] <= area["tolerance"]
    assert check.agreement["disc"]["angle"]["tolerance"] is None  # round: no orientation
    assert check.agreement["r"]["angle"]["tolerance"] is not None


@pytest.mark.parametrize("stretch", [4 / 3, 3 / 4, 16 / 9 / (4 / 3)],
                         ids=["4:3-fixed-at-square", "4:3-fixed-at-portrait", "16:9-vs-4:3"])
def test_a_stretched_frame_is_caught_with_a_full_message(stretch: float) -> None:
    # centred: a horizontal stretch by s moves both x edges by |s − 1| × the half-width
    # (≈ 0.077 H at 20°): at least 0.25 · 0.077 · 240 ≈ 4.6 px, over the 1.5 px tolerance
    shapes = [ellipse(0.0, 0.05, 0.08, 0.05, 20)]
    wrong = [ellipse(0.0, 0.05, 0.08, 0.05, 20, sx=stretch)]
    res = by_size(shapes, [(320, 240), (300, 300)], ["ball"], {(300, 300): wrong})
    fails = compare("lecture", res)
    measures = {f.measure for f in fails}
    assert {"x0", "x1", "major"} <= measures
    assert "cx" not in measures and "y0" not in measures  # only what a stretch changes
    f = next(f for f in fails if f.measure == "x1")
    text = str(f)
    for part in ("lecture", "ball", "320x240", "300x300", "x1", f"{f.value_a:.5g}",
                 f"{f.value_b:.5g}", f"{f.tolerance:.3g}"):
        assert part in text, (part, text)
    assert f.tolerance == pytest.approx(POSITION_PX / 240)  # 1.5 px of the smaller frame
    assert abs(f.value_a - f.value_b) > f.tolerance and f.severity > 1


def test_only_bodies_inside_at_every_size_are_compared() -> None:
    shapes = [ellipse(0, 0, 0.1, 0.1, 0), ellipse(0.55, 0, 0.1, 0.1, 0),
              ellipse(0.9, 0, 0.1, 0.1, 0)]
    # x spans ±W/2H: ±0.667 at 320x240, ±0.542 at 260x240, ±1.333 at 640x240. "side"
    # (x ∈ [0.45, 0.65]) is cut at 260x240; "far" ([0.8, 1.0]) shows only at 640x240
    res = by_size(shapes, [(320, 240), (260, 240), (640, 240)], ["mid", "side", "far"])
    check = evaluate("s", res)
    assert check.compared == ["mid"]
    assert check.excluded["side"] == "touches the frame's edge at 260x240"
    assert check.excluded["far"] == "not visible at 260x240, 320x240"
    # a body cut at one size would "fail" every measure there — which is why it is left out
    assert check.failures == []


def test_repeated_names_are_told_apart() -> None:
    res = by_size([ellipse(-0.2, 0, 0.05, 0.05, 0), ellipse(0.2, 0, 0.05, 0.05, 0)],
                  [(160, 120), (320, 240)], ["ball", "ball"])
    assert evaluate("s", res).compared == ["ball#0", "ball#1"]


def test_roundness_of_a_centred_sphere() -> None:
    def frames(b: float) -> dict[str, list[Silhouette]]:
        return {f"{w}x{h}": measure(raster(w, h, [ellipse(0, 0, 0.2, b, 0)]), ["sun"],
                                    round_slack={0: 0.0}) for w, h in [(320, 240), (240, 320)]}

    ok = evaluate("s", frames(0.2))
    assert ok.failures == [] and set(ok.roundness["sun"]) == {"320x240", "240x320"}
    # semi-axes 0.2 and 0.19 H: 2.4 px apart at H = 240 and 3.2 px at H = 320, more than the
    # 1.5 px tolerance — a 5 % squeeze is caught at both sizes …
    bad = [f for f in compare("s", frames(0.19)) if f.measure == ROUNDNESS]
    assert {f.size_a for f in bad} == {"320x240", "240x320"}
    assert all(f.size_a == f.size_b and f.value_b == 1.0 for f in bad)
    # … while 0.2 vs 0.197 (0.7 px and 1.0 px) is within it
    assert compare("s", frames(0.197)) == []
    assert "not round" in str(bad[0]) and "sun" in str(bad[0])


def test_failure_str_names_everything() -> None:
    f = Failure("sc", "obj", "640x480", "1920x1080", "area", 0.1, 0.2, 0.003)
    s = str(f)
    assert all(p in s for p in ("sc", "obj", "640x480", "1920x1080", "area", "0.1", "0.2",
                                "0.003"))
    assert f.as_dict()["text"] == s


# The tolerance derivation, as a property: any ellipse or rotated rectangle (corners of 90°)
# drawn at any two sizes agrees within the stated tolerances, and the same shape stretched
# horizontally as a projection with its aspect fixed at 4:3 would draw it does not.
def shapes_inside(min_axis: float, max_axis: float, max_x: float) -> st.SearchStrategy[Inside]:
    """Ellipses and rotated rectangles that stay within |x| ≤ max_x, |y| ≤ 0.45 (units of H)."""
    return st.builds(
        lambda cx, cy, a, b, deg, rect: (rectangle if rect else ellipse)(cx, cy, a, b, deg),
        st.floats(-(max_x - max_axis * 1.5), max_x - max_axis * 1.5),
        st.floats(-(0.45 - max_axis * 1.5), 0.45 - max_axis * 1.5),
        st.floats(min_axis, max_axis), st.floats(min_axis, max_axis),
        st.floats(-90, 90), st.booleans())


NORMAL = [(64, 48), (160, 120), (320, 240), (480, 270), (270, 480), (300, 300)]


@settings(max_examples=60, deadline=None)
@given(shapes_inside(0.03, 0.12, 0.28), st.sampled_from(NORMAL), st.sampled_from(NORMAL))
def test_rasterisation_stays_within_tolerance(shape: Inside, size_a: tuple[int, int],
                                              size_b: tuple[int, int]) -> None:
    # |x| ≤ 0.28 is inside the narrowest of these frames (270x480 spans ±0.281)
    check = evaluate("s", by_size([shape], sorted({size_a, size_b}), ["s"]))
    assert check.failures == [], [str(f) for f in check.failures]
    assert check.compared == ["s"] or size_a == size_b


@settings(max_examples=30, deadline=None)
@given(shapes_inside(0.008, 0.03, 0.05), st.sampled_from([(40, 400), (400, 40), (64, 48)]))
@example(rectangle(0.0, 0.328125, 0.008, 0.02734375, 6.0), (64, 48))  # a sliver, found once
def test_rasterisation_within_tolerance_at_extreme_sizes(shape: Inside,
                                                         size: tuple[int, int]) -> None:
    # 40x400 spans x ∈ ±0.05; at 400x40 a body is 0.6 – 2.4 px across: compared when ≥ 2 px
    check = evaluate("s", by_size([shape], [(40, 400), size, (300, 300)], ["s"]))
    assert check.failures == [], [str(f) for f in check.failures]
    why = check.excluded.get("s", "")
    assert check.compared == ["s"] or why.startswith(("too thin", "not visible")), why


def test_bodies_too_thin_for_the_bound_are_excluded_with_the_reason() -> None:
    # 0.77 px wide at 64x48, tilted 6°: its top rows fall between pixel centres (y1 off by
    # 2 px against 1.5 allowed), so it is not compared, and the report says why and where
    sliver = rectangle(0.0, 0.328125, 0.008, 0.02734375, 6.0)
    sizes = [(40, 400), (64, 48), (300, 300)]
    check = evaluate("s", by_size([sliver], sizes, ["s"]))
    assert check.failures == [] and check.compared == []
    assert check.excluded["s"].startswith("too thin to measure (under 2 px across) at 64x48")
    # the same bar twice as wide is compared, and agrees
    bar = rectangle(0.0, 0.328125, 0.016, 0.02734375, 6.0)
    check = evaluate("s", by_size([bar], sizes, ["s"]))
    assert check.compared == ["s"] and check.failures == []


@settings(max_examples=30, deadline=None)
@given(shapes_inside(0.05, 0.1, 0.28), st.sampled_from([(300, 300), (480, 270), (270, 480)]))
def test_a_4_3_stretch_never_passes(shape: Inside, size: tuple[int, int]) -> None:
    w, h = size
    s = (w / h) / (4 / 3)  # what a projection with its aspect fixed at 4:3 does to x

    def wrong(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return shape(x / s, y)

    # |s − 1| ≥ 1/4, so some x edge moves by ≥ ¼ · 0.05 H ≥ 3 px at H ≥ 240 (tolerance 1.5);
    # stretched, |x| ≤ 0.28 · 4/3 = 0.37 still fits in 480x270 (±0.89)
    res = by_size([shape], [(320, 240), size], ["s"], {size: [wrong]})
    check = evaluate("s", res)
    assert check.compared == ["s"] and check.failures


# ---- spheres: which silhouettes must be round --------------------------------------------------
@pytest.mark.parametrize(("theta_deg", "alpha_deg"), [(0, 10), (12, 5), (30, 20), (50, 30)])
def test_sphere_ellipse_matches_the_cone_sampled(theta_deg: float, alpha_deg: float) -> None:
    th, al = math.radians(theta_deg), math.radians(alpha_deg)
    # the tangent cone: unit directions at angle α from the centre's direction c
    c = np.array([math.sin(th), 0.0, math.cos(th)])
    u = np.array([math.cos(th), 0.0, -math.sin(th)])
    v = np.array([0.0, 1.0, 0.0])
    phi = np.linspace(0, 2 * math.pi, 200_001)
    d = (math.cos(al) * c[:, None] + math.sin(al) * (np.cos(phi) * u[:, None]
                                                     + np.sin(phi) * v[:, None]))
    x, y = d[0] / d[2], d[1] / d[2]  # where each generator meets the plane z = 1
    a, b = sphere_ellipse(th, al)
    assert a == pytest.approx((x.max() - x.min()) / 2, rel=1e-9)
    assert b == pytest.approx(y.max(), rel=1e-8)  # sampled: the maximum within (Δφ)²


def test_uv_sphere_faceting_from_circumradii() -> None:
    lib = MeshLibrary()
    mesh = lib.get(BuiltinMesh(builtin="sphere"))
    fit = mesh_sphere(mesh)
    assert fit is not None
    centre, radius, eps = fit
    assert np.allclose(centre, 0, atol=1e-7) and radius == pytest.approx(1.0, abs=1e-6)
    # independently: a triangle inscribed in the unit sphere lies in a plane at distance
    # √(1 − R²) from the centre, R its circumradius = abc / (4·area)
    t = uv_sphere(16, 32).reshape(-1, 3, 6)[:, :, :3].astype(np.float64)
    la, lb, lc = (np.linalg.norm(t[:, i] - t[:, j], axis=1) for i, j in ((1, 2), (0, 2), (0, 1)))
    area = np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1) / 2
    keep = area > 1e-12
    circ = la[keep] * lb[keep] * lc[keep] / (4 * area[keep])
    assert eps == pytest.approx(1 - np.sqrt(1 - circ**2).min(), abs=1e-6)
    assert 0.005 < eps < 0.02  # 16 × 32: faces ~11° across
    assert mesh_sphere(lib.get(BuiltinMesh(builtin="cube"))) is None  # ε = 1 − 1/√3
    assert mesh_sphere(lib.get(BuiltinMesh(builtin="plane"))) is None
    ico = api.load(SCENES / "lecture_3_models_and_shaders.json").items[0].mesh
    assert mesh_sphere(ico) is None  # an icosahedron is 20 % inside its sphere


# The course's 16-band × 32-segment UV sphere (vertices on the unit sphere), its faceting
# worked out here and not taken from batchrender. Each face is a quad between latitudes φ and
# φ' = φ + π/16 and longitudes λ ± π/32 (at the poles the quad degenerates to a cap
# triangle). Its corners are mirror images across the meridian plane at λ, so its two chords
# along the latitude circles are parallel and the quad is planar, whichever diagonal splits
# it. In that meridian plane (coordinates ρ along the direction λ, y up) the face is the line
# through P = (c·cos φ, sin φ) and P' = (c·cos φ', sin φ'), c = cos(π/32) (the chords'
# midpoints), at distance |P × P'| / |P' − P| from the centre:
#     c·sin Δ / (2·sin(Δ/2)·√(cos²φ̄ + c²·sin²φ̄)) = c·cos(Δ/2) / √(1 − (1 − c²)·sin²φ̄)
# with Δ = π/16 and φ̄ the band's mid-latitude. Nearest the centre where sin²φ̄ is least: the
# two bands next to the equator, φ̄ = ±π/32. There Δ/2 = π/32 too, so the distance is
#     cos²(π/32) / √(1 − sin⁴(π/32)) = cos(π/32) / √(1 + sin²(π/32))
UV_FACETING = 1.0 - math.cos(math.pi / 32) / math.sqrt(1.0 + math.sin(math.pi / 32) ** 2)


def uv_sphere_faces_f64(bands: int = 16, segments: int = 32) -> np.ndarray:
    """(n, 3, 3) float64 triangles of the UV sphere as the course's sphere.h lays it out
    (poles on ±y, caps of single triangles, every other band a ring of quads split along one
    diagonal), built here with no rounding to float32."""
    def at(i: int, j: int) -> tuple[float, float, float]:
        lat = -math.pi / 2 + math.pi * i / bands
        lon = 2 * math.pi * j / segments
        return (math.cos(lat) * math.cos(lon), math.sin(lat), math.cos(lat) * math.sin(lon))

    tris = []
    for i in range(bands):
        for j in range(segments):
            a, b, c, d = at(i, j), at(i, j + 1), at(i + 1, j), at(i + 1, j + 1)
            if i > 0:
                tris.append((a, c, b))
            if i < bands - 1:
                tris.append((c, d, b))
    return np.array(tris, np.float64)


def test_uv_sphere_faceting_worked_out_by_hand() -> None:
    # the closed form above against a brute force over this file's own float64 triangles:
    # each face plane's distance from the centre, |n · p| / |n|
    t = uv_sphere_faces_f64()
    assert t.shape == (2 * 32 * 15, 3, 3)
    n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    dist = np.abs(np.einsum("ij,ij->i", n, t[:, 0])) / np.linalg.norm(n, axis=1)
    assert 1.0 - dist.min() == pytest.approx(UV_FACETING, abs=1e-14)
    assert abs(UV_FACETING - 0.0095616493) < 1e-10  # evaluated by hand
    # and batchrender's measure of its built-in sphere (float32 vertices: the plane
    # distances move by a few float32 ulps, 2⁻²⁴ ≈ 6e-8)
    fit = mesh_sphere(MeshLibrary().get(BuiltinMesh(builtin="sphere")))
    assert fit is not None
    assert fit[2] == pytest.approx(UV_FACETING, abs=3e-7)


def test_sphere_expectations_from_the_scene_alone(tmp_path: Path) -> None:
    scene = minimal_scene(objects=[
        {"name": "centred", "mesh": "ball", "material": "m"},
        {"name": "off", "mesh": "ball", "material": "m", "transform": [{"translate": [2, 0, 0]}]},
        {"name": "egg", "mesh": "ball", "material": "m",
         "transform": [{"translate": [0, 0, -3]}, {"scale": [1, 2, 1]}]},
    ])
    r = api.load(scene, tmp_path)
    assert [s.index for s in scene_spheres(r)] == [0, 1]  # the egg is not a sphere
    exp = sphere_expectations(r, 640, 480)
    assert set(exp) == {0}  # "off" is 22° off axis: visibly elongated at 480 px
    # the mesh is the course's 16 × 32 UV sphere: every vertex on this file's float64 grid
    verts = r.items[0].mesh.vertices[:, :3].astype(np.float64)
    grid = uv_sphere_faces_f64().reshape(-1, 3)
    assert len(verts) == len(grid) == 2880
    assert np.abs(verts[:, None, :] - np.unique(grid.round(12), axis=0)[None]).max(
        axis=2).min(axis=1).max() < 1e-6
    # distance 5, radius 1, fov 60°: a = tan(asin(1/5)) on the image plane, over 2·tan(30°);
    # centred (θ ≈ 1e-8 from float32 vertices), so a − b ≈ 0 and the allowance is 3·ε·a for
    # the faceting ε worked out above (float32 vertices move ε by under 3e-7)
    a = math.tan(math.asin(0.2)) / (2 * math.tan(math.radians(30)))
    assert a == pytest.approx(0.176776695, abs=1e-9)  # = 1 / √32: tan(asin ⅕) = 1/√24
    assert exp[0] == pytest.approx(3 * UV_FACETING * a, abs=3 * 3e-7 * a)
    # at a tiny size even the off-axis sphere is round to within a quarter pixel
    assert set(sphere_expectations(r, 8, 6)) == {0, 1}


def test_meshdata_is_what_measure_sees() -> None:
    # guard for mesh_sphere's input: the course layout (position, normal) per vertex
    m = MeshData("t", np.zeros((3, 6), np.float32))
    assert mesh_sphere(m) is None
