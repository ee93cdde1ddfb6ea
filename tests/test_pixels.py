"""Pixels against expectations worked out independently of the renderer.

- Tiny frames (8×8, 16×9) whose every pixel is derived by hand in the comments.
- Sphere scenes against the analytic float64 ray-cast reference (tests/reference.py), with
  tolerances stated and justified next to each assertion.
- Orientation (top stays top) and roundness at landscape and portrait sizes.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from conftest import SCENES, minimal_scene, scene_dict
from reference import camera_rays, render_reference

from batchrender import api

pytestmark = pytest.mark.gl


def top_down(material: dict[str, Any], *, size: str = "8x8", transform: list[Any] | None = None,
             lights: list[Any] | None = None) -> dict[str, Any]:
    """The course's plane (the square [-1, 1]² at y = 0, normal +y) seen from (0, 2, 0).

    fov_y = 90° at height 2 sees y-extent ±2 (tan 45° · 2), so on an 8×8 frame each pixel is
    0.5 × 0.5 world units and the plane covers exactly the middle 4 × 4 pixels. ``up = -z``
    puts -z at the top of the image.
    """
    return minimal_scene(
        camera={"eye": [0, 2, 0], "target": [0, 0, 0], "up": [0, 0, -1], "fov_y": 90,
                "near": 0.1, "far": 10},
        lights=lights if lights is not None else [],
        meshes={"plane": {"builtin": "plane"}},
        materials={"m": material},
        objects=[{"name": "plane", "mesh": "plane", "material": "m",
                  "transform": transform or []}],
        render={"sizes": [size], "background": [0, 0, 0]},
    )


def test_constant_plane_8x8_by_hand(gpu: Any) -> None:
    # constant colour (0.2, 0.4, 0.6) → round(255 · c) = (51, 102, 153) on rows/cols 2..5;
    # the plane's edges fall on pixel boundaries 2.0 and 6.0, half a pixel from any centre
    (f,) = api.render(top_down({"shader": "constant", "color": [0.2, 0.4, 0.6]}), gpu=gpu)
    expected = np.zeros((8, 8, 3), np.uint8)
    expected[2:6, 2:6] = (51, 102, 153)
    np.testing.assert_array_equal(f.rgb, expected)


def test_orientation_and_aspect_16x9_by_hand(gpu: Any) -> None:
    # A plane scaled by 0.5 at z = -1 covers x ∈ [-0.5, 0.5], z ∈ [-1.5, -0.5].
    # 16×9, fov 90°, height 2: visible half-height 2, half-width 2·16/9 = 3.556.
    # columns: x = ±0.5 → ndc ±0.1406 → pixel (ndc + 1)/2 · 16 = 6.875 … 9.125 → cols 7, 8
    # rows: up = -z, so ndc_y = -z/2 ∈ [0.25, 0.75] → row (1 - ndc_y)/2 · 9 = 1.125 … 3.375
    #       → rows 1, 2: the top of the image, where -z is.
    scene = top_down({"shader": "constant", "color": [1, 1, 1]}, size="16x9",
                     transform=[{"translate": [0, 0, -1]}, {"scale": 0.5}])
    (f,) = api.render(scene, gpu=gpu)
    expected = np.zeros((9, 16), bool)
    expected[1:3, 7:9] = True
    np.testing.assert_array_equal(f.rgb[..., 0] == 255, expected)
    assert not f.rgb[~expected].any()


def test_lambert_plane_8x8_by_hand(gpu: Any) -> None:
    # Light (0, 1, 0), white, attenuation (1, 0, 0); ambient 0, diffuse 1, colour white.
    # At P = (x, 0, z): L = (−x, 1, −z)/d, d = √(x² + z² + 1), N = +y → value = N·L = 1/d.
    # Pixel centres on the plane: x, z ∈ {−0.75, −0.25, 0.25, 0.75}.
    #   (±0.25, ±0.25): 1/√1.125 = 0.94281 → 240.42 → 240
    #   (±0.75, ±0.25): 1/√1.625 = 0.78446 → 200.04 → 200
    #   (±0.75, ±0.75): 1/√2.125 = 0.68599 → 174.93 → 175
    # World positions interpolate exactly on a plane, so float32 is the only error (< 0.01).
    scene = top_down({"shader": "lambert", "color": [1, 1, 1], "ambient": 0, "diffuse": 1},
                     lights=[{"type": "point", "position": [0, 1, 0]}])
    (f,) = api.render(scene, gpu=gpu)
    block = np.array([[175, 200, 200, 175], [200, 240, 240, 200],
                      [200, 240, 240, 200], [175, 200, 200, 175]])
    expected = np.zeros((8, 8), int)
    expected[2:6, 2:6] = block
    for c in range(3):
        np.testing.assert_array_equal(f.rgb[..., c], expected)


def test_phong_and_blinn_plane_8x8_by_hand(gpu: Any) -> None:
    # Light S = (0, 1, 0), eye E = (0, 2, 0), N = +y; ambient 0.1, diffuse 0.5, specular 0.5,
    # shininess 4, colour white. For the pixel centre P = (0.25, 0, 0.25):
    #   L = (−0.25, 1, −0.25)/1.06066 → N·L = 0.94281
    #   V = (−0.25, 2, −0.25)/2.03101 → (−0.12309, 0.98473, −0.12309)
    #   R = 2(N·L)N − L = (0.23570, 0.94281, 0.23570); R·V = 0.87039; ^4 = 0.57392
    #   phong = 0.1 + 0.5·0.94281 + 0.5·0.57392 = 0.85837 → 218.88 → 219
    #   H = normalize(L + V) = normalize(−0.35879, 1.92754, −0.35879) → N·H = 0.96679; ^4 =
    #   0.87366; blinn = 0.1 + 0.47141 + 0.43683 = 1.00824 → clamped to 1 → 255
    # The other pixels follow from the same formulas (computed below, not by the renderer).
    def expect(model: str) -> np.ndarray:
        out = np.zeros((8, 8))
        for j in range(2, 6):
            for i in range(2, 6):
                p = np.array([(2 * (i + 0.5) / 8 - 1) * 2, 0.0, -(1 - 2 * (j + 0.5) / 8) * 2])
                light, eye, n = np.array([0, 1.0, 0]), np.array([0, 2.0, 0]), np.array([0, 1.0, 0])
                lv = (light - p) / np.linalg.norm(light - p)
                vv = (eye - p) / np.linalg.norm(eye - p)
                if model == "phong":
                    s = max(np.dot(2 * np.dot(n, lv) * n - lv, vv), 0.0)
                else:
                    h = (lv + vv) / np.linalg.norm(lv + vv)
                    s = max(np.dot(n, h), 0.0)
                out[j, i] = min(0.1 + 0.5 * np.dot(n, lv) + 0.5 * s**4, 1.0)
        return np.floor(out * 255 + 0.5)

    for model, centre in (("phong", 219), ("blinn", 255)):
        mat = {"shader": model, "color": [1, 1, 1], "ambient": 0.1, "diffuse": 0.5,
               "specular": 0.5, "shininess": 4}
        (f,) = api.render(top_down(mat, lights=[{"type": "point", "position": [0, 1, 0]}]),
                          gpu=gpu)
        got = f.rgb[..., 1].astype(int)
        assert got[3, 4] == centre  # the pixel at P = (0.25, 0, 0.25) worked out above
        # ±1 level: float32 arithmetic may land a value within 1e-3 of a rounding boundary
        assert np.abs(got - expect(model)).max() <= 1


def _compare(scene: dict[str, Any], w: int, h: int, gpu: Any) -> dict[str, float]:
    (f,) = api.render(scene, [(w, h)], gpu=gpu, ids=True)
    ref = render_reference(scene, w, h)
    assert f.ids is not None
    both = (f.ids >= 0) & (ref.ids >= 0)
    err = np.abs(f.rgb.astype(int) - ref.to_8bit().astype(int)).max(axis=2)
    return {
        "mean": float(err[both].mean()),
        "max": float(err[both].max()),
        "p99": float(np.percentile(err[both], 99)),
        "mismatch": float(((f.ids >= 0) != (ref.ids >= 0)).sum()),
        "covered": float(both.sum()),
        "ids_agree": float((f.ids[both] == ref.ids[both]).mean()),
    }


def test_four_spheres_fine_tessellation_matches_reference(gpu: Any) -> None:
    scene = scene_dict("lecture_1_four_spheres.json")
    scene["meshes"]["ball"] = {"builtin": "sphere", "bands": 128, "segments": 256}
    m = _compare(scene, 320, 240, gpu)
    # 128 × 256 facets: the chord sag is 1 − cos(π/256) = 7.5e-5 of the radius (≈ 0.002 px
    # here), and interpolated normals are off by second order (< 1e-4 rad), so the only
    # error left is float32 arithmetic and 8-bit rounding: at most 2 levels, mean ≪ 1, and
    # silhouettes within a handful of pixels whose centres lie on an edge.
    assert m["covered"] > 4 * 500
    assert m["max"] <= 2 and m["mean"] < 0.1, m
    assert m["mismatch"] <= 8, m
    assert m["ids_agree"] == 1.0


def test_four_spheres_course_tessellation_close_to_reference(gpu: Any) -> None:
    scene = scene_dict("lecture_1_four_spheres.json")
    m = _compare(scene, 320, 240, gpu)
    # The course's 16 × 32 sphere is a polygon inscribed in the true sphere: its outline lies
    # inside the circle by up to the sag 1 − cos(π/32) = 0.48 % of the radius, 2/3 of that on
    # average. A pixel centre falls in that sliver with probability = its width, so about
    # perimeter × mean width pixels differ per sphere; bound: twice that, for 4 spheres.
    eye = np.array(scene["camera"]["eye"], float)
    dist = np.linalg.norm(eye - np.array([2.5, 0, 0]))
    r_px = math.tan(math.asin(1 / dist)) / math.tan(math.radians(30)) * 240 / 2  # ≈ 18 px
    sag = 1 - math.cos(math.pi / 32)
    assert m["mismatch"] <= 2 * 4 * (2 * math.pi * r_px) * (2 / 3 * sag * r_px) + 8, m
    # Normals interpolated across 11.25° facets move the h = 40 highlight by a few levels
    # (measured: mean 0.6, p99 5, max 23 in the highlight's steep flank): mean < 1, p99 ≤ 8.
    assert m["mean"] < 1.0 and m["p99"] <= 8, m


def test_wrong_side_has_no_specular_on_the_unlit_side(gpu: Any) -> None:
    scene = scene_dict("lecture_2_wrong_side.json")
    scene["meshes"]["ball"] = {"builtin": "sphere", "bands": 128, "segments": 256}
    w, h = 160, 120
    (f,) = api.render(scene, [(w, h)], gpu=gpu, ids=True)
    ref = render_reference(scene, w, h)
    light = np.array(scene["lights"][0]["position"], float)
    # unlit where N·L < 0 in the reference, with a margin of 0.05 so that a facet's normal
    # (≤ 0.7° off with 256 segments) cannot cross the terminator
    eye = np.array(scene["camera"]["eye"], float)
    _, dirs, f_axis = camera_rays(scene, w, h)
    t = ref.depth / np.einsum("ijk,k->ij", dirs, f_axis)
    pts = eye + dirs * np.where(np.isfinite(t), t, 0)[..., None]
    to_light = light - pts
    ndotl = np.einsum("ijk,ijk->ij", ref.normal, to_light) / np.linalg.norm(to_light, axis=2)
    unlit = (ref.ids == 0) & (ndotl < -0.05) & (f.ids == 0)
    assert unlit.sum() > 1000
    ambient = np.floor(np.array(scene["materials"]["phong1"]["color"]) * 0.1 * 255 + 0.5)
    # exactly ambient (± 1 level of rounding): any specular leak would add to it
    assert np.abs(f.rgb[unlit].astype(int) - ambient).max() <= 1


@pytest.mark.parametrize("size", [(1920, 1080), (1080, 1920)], ids=["landscape", "portrait"])
def test_sphere_stays_round(gpu: Any, size: tuple[int, int]) -> None:
    w, h = size
    scene = minimal_scene()  # a unit sphere straight ahead at distance 5, fov_y 60
    (f,) = api.render(scene, [size], gpu=gpu, ids=True)
    assert f.ids is not None
    ys, xs = np.nonzero(f.ids == 0)
    cx, cy = xs.mean() + 0.5, ys.mean() + 0.5
    cov = np.cov(np.stack([xs, ys]).astype(float))
    minor, major = np.sqrt(np.linalg.eigvalsh(cov))
    # analytic radius: tan(asin(1/5)) / tan(30°) · h/2 pixels
    r = math.tan(math.asin(1 / 5)) / math.tan(math.radians(30)) * h / 2
    # a disc of radius r has σ = r/2 on every axis; 1.5 px of edge noise moves σ by < 1.5/r
    tol = 1.5 / r
    assert abs(major / minor - 1) < tol, (major, minor)
    assert abs(2 * major / r - 1) < 0.01 + tol  # 1 % for the 16 × 32 polygon's area
    assert abs(cx - w / 2) < 1.0 and abs(cy - h / 2) < 1.0


def test_frames_have_no_nan_and_are_opaque(gpu: Any) -> None:
    frames = api.render(scene_dict("lecture_3_models_and_shaders.json"), [(64, 48), (48, 64)],
                        gpu=gpu, base_dir=SCENES)
    for f in frames:
        assert f.rgba.dtype == np.uint8 and (f.rgba[..., 3] == 255).all()
        assert f.rgb.std() > 5  # something drawn
