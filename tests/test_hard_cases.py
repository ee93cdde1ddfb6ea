"""Named hard cases: each renders with no NaN or infinity anywhere (matrices, uniforms, the
shader's float output, the report) and within a stated tolerance of an independent
expectation (the analytic float64 reference, tests/reference.py, or pixels worked out by
hand), or is refused at validation with a clear message, asserted here.

The property tests of the normal matrix and of composition against pyglm are in
tests/test_transforms.py (hypothesis over random transforms); they are not repeated here.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import minimal_scene, scene_dict
from reference import render_reference

from batchrender import api
from batchrender.errors import LimitExceeded, SceneError
from batchrender.gl.resources import Gpu
from batchrender.meshes import MeshLibrary
from batchrender.plan import plan
from batchrender.records import FrameRecord
from batchrender.render import Frame, SceneRenderer
from batchrender.resolve import ResolvedScene, resolve
from batchrender.scene import parse_scene
from batchrender.sizes import MAX_PIXELS, MAX_SIZE
from batchrender.worker import Worker

pytestmark = pytest.mark.gl

FINE = {"builtin": "sphere", "bands": 128, "segments": 256}


# ---- helpers ----------------------------------------------------------------------------------
def finite_values(value: Any) -> bool:
    """A uniform's value (number, tuple, list of tuples) has only finite numbers."""
    return bool(np.all(np.isfinite(np.asarray(value, dtype=np.float64))))


def render_checked(gpu: Any, scene: dict[str, Any], w: int, h: int,
                   base_dir: Path | None = None) -> tuple[Frame, ResolvedScene]:
    """Render with the id pass and check that nothing non-finite exists anywhere: the world
    and normal matrices, the camera's matrices, every uniform of every program used (read
    back from GL), and the shader's float output before 8-bit rounding."""
    r = api.load(scene, base_dir)
    renderer = SceneRenderer(gpu, r)
    frame = renderer.render(w, h, ids=True)
    linear = renderer.render_float(w, h)
    for it in r.items:
        assert np.isfinite(it.world).all() and np.isfinite(it.normal).all(), it.path
    assert np.isfinite(renderer.camera.view).all()
    assert np.isfinite(renderer.camera.projection).all()
    assert renderer.bound_programs
    for prog in renderer.bound_programs:
        for name, u in prog.uniforms.items():
            assert finite_values(u.value), f"{prog.spec.label}: {name} = {u.value}"
    assert np.isfinite(linear).all(), "the shader wrote NaN or infinity"
    assert frame.rgba.dtype == np.uint8 and (frame.rgba[..., 3] == 255).all()
    frame.rgba = frame.rgba.copy()
    return frame, r


def compare(gpu: Any, scene: dict[str, Any], w: int, h: int) -> dict[str, float]:
    """Our frame against the reference: 8-bit error over the pixels both cover (mean, max,
    99th percentile, share above 3 levels) and silhouette mismatch in pixels."""
    f, _ = render_checked(gpu, scene, w, h)
    ref = render_reference(scene, w, h)
    assert f.ids is not None
    both = (f.ids >= 0) & (ref.ids >= 0)
    err = np.abs(f.rgb.astype(int) - ref.to_8bit().astype(int)).max(axis=2)
    return {
        "covered": float(both.sum()),
        "mean": float(err[both].mean()) if both.any() else 0.0,
        "max": float(err[both].max()) if both.any() else 0.0,
        "p99": float(np.percentile(err[both], 99)) if both.any() else 0.0,
        "mismatch": float(((f.ids >= 0) != (ref.ids >= 0)).sum()),
        "ref_covered": float((ref.ids >= 0).sum()),
        "over3": float((err[both] > 3).mean()) if both.any() else 0.0,  #: share > 3 levels
    }


def one_object(mesh: dict[str, Any], material: dict[str, Any], transform: list[Any],
               camera: dict[str, Any], lights: list[Any], **render: Any) -> dict[str, Any]:
    return minimal_scene(
        camera=camera, lights=lights, meshes={"m": mesh}, materials={"mat": material},
        objects=[{"name": "it", "mesh": "m", "material": "mat", "transform": transform}],
        render={"sizes": ["64x48"], **render},
    )


def refused(data: dict[str, Any] | str) -> str:
    """The SceneError message for a scene dict or JSON text (parsed, validated, resolved)."""
    text = data if isinstance(data, str) else json.dumps(data)
    with pytest.raises(SceneError) as e:
        resolve(parse_scene(text, "x.json"), Path("x.json"), MeshLibrary())
    return str(e.value)


PHONG = {"shader": "phong", "color": [0.9, 0.5, 0.2], "ambient": 0.1, "diffuse": 0.8,
         "specular": 0.6, "shininess": 20}
LOOK = {"target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 45, "near": 0.1, "far": 100}


NAN_FRAG = """#version 330 core
uniform float materialShininess;  // 40, so z = 0 below
out vec4 fragColor;
void main() {
    float z = materialShininess - 40.0;
    fragColor = vec4(z / z, 1.0 / z, -1.0 / z, 1.0);  // NaN, +inf, -inf
}
"""


def test_the_float_pass_shows_what_the_8_bit_frame_hides(gpu: Any, tmp_path: Path) -> None:
    """Why render_checked reads the float output: a shader writing NaN, +inf, -inf gives an
    ordinary-looking 8-bit pixel, but not an ordinary float one."""
    (tmp_path / "nan.frag").write_text(NAN_FRAG)
    (tmp_path / "plain.vert").write_text(COURSE_VERT)
    scene = minimal_scene(materials={"m": {"shader": {"vertex": "plain.vert",
                                                      "fragment": "nan.frag"},
                                           "shininess": 40}})
    renderer = SceneRenderer(gpu, api.load(scene, tmp_path))
    frame = renderer.render(16, 12)
    linear = renderer.render_float(16, 12)
    assert frame.rgb[6, 8].tolist() == [0, 255, 0]  # looks like a colour
    assert np.isnan(linear[6, 8, 0]) and np.isposinf(linear[6, 8, 1])
    assert np.isneginf(linear[6, 8, 2])


# ---- non-uniform, zero and negative scale ---------------------------------------------------
@pytest.mark.parametrize(("scale", "eye", "light"), [
    ((1, 0.01, 1), (0, 2.5, 3.5), (1.5, 3, 2)),  # a flat disc seen obliquely from above
    ((1e-4, 1, 1), (4, 0.6, 1.2), (3, 2, 1)),  # a disc 1e-4 thick, seen nearly face-on
], ids=["flat-y", "flat-x-1e-4"])
def test_non_uniform_scale_matches_the_analytic_ellipsoid(gpu: Any, scale: Any, eye: Any,
                                                          light: Any) -> None:
    scene = one_object(FINE, PHONG, [{"scale": list(scale)}], {"eye": list(eye), **LOOK},
                       [{"position": list(light)}])
    m = compare(gpu, scene, 160, 120)
    assert m["covered"] > 2000, m
    # 128 × 256 facets leave float32 and 8-bit rounding almost everywhere. At the rim the
    # normal turns through 45° within 0.6° of latitude (for y scaled by 0.01) — inside one
    # 1.4° band, across which it is interpolated linearly — so a few rim pixels are off by
    # much more (measured: 7 of 2182 by > 3 levels, the worst by 113): mean < 0.5 level,
    # 99 % within 3 levels and at most 1 % beyond, silhouettes within 1 % of the area
    assert m["mean"] < 0.5 and m["p99"] <= 3 and m["over3"] <= 0.01, m
    assert m["mismatch"] <= 0.01 * m["ref_covered"] + 4, m


@pytest.mark.parametrize(("transform", "expected"), [
    ([{"scale": [1, 0, 1]}], "objects[0].transform[0].scale: must be non-zero "
                             "(a zero scale is singular)"),
    ([{"scale": 0}], "objects[0].transform[0].scale: must be non-zero (a zero scale is singular)"),
    ([{"matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [1, 1, 0, 0], [0, 0, 0, 1]]}],
     "objects[0].transform: the world matrix is singular (flattens the object to nothing)"),
    ([{"matrix": [[1, 2, 3, 0], [2, 4, 6, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}],
     "objects[0].transform: the world matrix is singular (flattens the object to nothing)"),
], ids=["zero-axis", "zero-uniform", "matrix-rank-2", "matrix-dependent-rows"])
def test_zero_scale_and_singular_matrices_are_refused(transform: Any, expected: str) -> None:
    scene = minimal_scene()
    scene["objects"][0]["transform"] = transform
    assert refused(scene) == f"x.json: {expected}"


def test_singular_product_of_parent_and_child_is_refused_at_the_child() -> None:
    # each step alone is invertible; parent · child projects onto the xy plane
    scene = minimal_scene()
    flat = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 1, 1e-30, 0], [0, 0, 0, 1]]
    scene["objects"] = [{"name": "g", "transform": [{"matrix": flat}],
                         "children": [{"name": "ball", "mesh": "ball", "material": "m",
                                       "transform": [{"scale": [1, 1, 1e-300]}]}]}]
    msg = refused(scene)
    assert msg.startswith("x.json: objects[0]") and "singular" in msg, msg


@pytest.mark.parametrize("s", [1e-50, 1e-30, 1e6], ids=str)
def test_tiny_and_huge_uniform_scales_stay_finite(gpu: Any, s: float) -> None:
    # Not singular (the shape is intact), but the normal matrix 1/s (1e50) is beyond
    # float32: uploaded scaled by a power of two (shaders normalise), so no infinity
    # reaches a uniform. At 1e-50 the object rounds to a point in float32 (nothing drawn);
    # at 1e6 (the largest scale) the camera is inside it and its inside fills the frame.
    scene = minimal_scene()
    scene["objects"][0]["transform"] = [{"scale": s}]
    scene["camera"]["far"] = 2e6  # the inside of the 1e6 sphere is 1e6 away
    for precision in ("float64", "float32"):
        scene["render"]["precision"] = precision
        f, _ = render_checked(gpu, scene, 32, 24)
        assert f.ids is not None
        assert (f.ids == 0).all() if s > 1 else not (f.ids == 0).any()


def test_world_matrix_beyond_float32_is_refused() -> None:
    # each step within the limits (scale ≤ 1e6), seven nested: 1e42 > 3.4e38
    node: dict[str, Any] = {"name": "ball", "mesh": "ball", "material": "m",
                            "transform": [{"scale": 1e6}]}
    for i in range(6):
        node = {"name": f"g{i}", "transform": [{"scale": 1e6}], "children": [node]}
    scene = minimal_scene(objects=[node])
    path = "objects[0]" + ".children[0]" * 6
    assert refused(scene) == (f"x.json: {path}.transform: the world matrix overflows (entries "
                              "beyond float32's ±3.4e38, which the GPU uses)")


def test_negative_scale_mirrors_with_lighting_right_and_faces_kept(gpu: Any) -> None:
    # An ellipsoid mirrored in x (det < 0) is the same surface as the unmirrored one, since
    # the ellipsoid is symmetric in x: the image must match both the reference and the
    # unmirrored render. Culling would drop its (now clockwise) faces; a model-matrix normal
    # would light the mirrored side wrongly.
    cam = {"eye": [2, 1.5, 4], **LOOK}
    lights = [{"position": [-3, 2, 2]}]  # on the -x side, which the mirror maps to +x
    mirrored = one_object(FINE, PHONG, [{"scale": [-1.2, 0.7, 1]}], cam, lights)
    plain = one_object(FINE, PHONG, [{"scale": [1.2, 0.7, 1]}], cam, lights)
    r = api.load(mirrored)
    assert r.items[0].mirrored and not api.load(plain).items[0].mirrored
    m = compare(gpu, mirrored, 160, 120)
    assert m["covered"] > 2000 and m["mean"] < 0.5 and m["p99"] <= 3, m
    assert m["mismatch"] <= 0.01 * m["ref_covered"], m
    (a,), (b,) = api.render(mirrored, [(160, 120)], gpu=gpu), api.render(plain, [(160, 120)],
                                                                         gpu=gpu)
    # the same surface and the same normals, triangles in the opposite order: equal within
    # float32 rounding
    assert np.abs(a.rgb.astype(int) - b.rgb.astype(int)).max() <= 2


def test_mirrored_plane_faces_away_by_hand(gpu: Any) -> None:
    # The course's plane ([-1, 1]² at y = 0, normal +y) seen from (0, 2, 0) with fov 90° on
    # 8×8 covers the middle 4×4 pixels (test_pixels.top_down). Mirrored by scale y = -1 the
    # points are the same but the normal matrix diag(1, -1, 1) turns the normal to -y: the
    # light above is on the wrong side, so lambert gives the ambient 0.2 · 1 → 51, and the
    # faces (now clockwise from above) are still drawn.
    cam = {"eye": [0, 2, 0], "target": [0, 0, 0], "up": [0, 0, -1], "fov_y": 90, "near": 0.1,
           "far": 10}
    mat = {"shader": "lambert", "color": [1, 1, 1], "ambient": 0.2, "diffuse": 1}
    expected = np.zeros((8, 8), int)
    expected[2:6, 2:6] = 51
    scene = one_object({"builtin": "plane"}, mat, [{"scale": [1, -1, 1]}], cam,
                       [{"position": [0, 1, 0]}], sizes=["8x8"])
    f, _ = render_checked(gpu, scene, 8, 8)
    np.testing.assert_array_equal(f.rgb[..., 0], expected)


# ---- far from the origin ----------------------------------------------------------------------
def far_scene(offset: float, precision: str = "float64") -> dict[str, Any]:
    """A sphere of radius 0.01 seen from 0.05 away, lit from nearby, all shifted by offset."""
    o = np.array([offset, offset, offset])
    return one_object(
        FINE, PHONG, [{"translate": o.tolist()}, {"scale": 0.01}],
        {"eye": np.add(o, (0.02, 0.01, 0.05)).tolist(), "target": o.tolist(), "up": [0, 1, 0],
         "fov_y": 40, "near": 0.001, "far": 10},
        [{"position": np.add(o, (0.05, 0.05, 0.03)).tolist()}], precision=precision)


def test_small_object_1e5_out_renders_as_at_the_origin(gpu: Any) -> None:
    near, _ = render_checked(gpu, far_scene(0.0), 120, 90)
    far, _ = render_checked(gpu, far_scene(1e5), 120, 90)
    assert near.ids is not None and far.ids is not None and (near.ids == 0).sum() > 1000
    # eye-relative float64 composition: the GPU sees the same small numbers in both cases
    assert (near.ids != far.ids).sum() <= 2
    assert np.abs(near.rgb.astype(int) - far.rgb.astype(int)).max() <= 1
    m = compare(gpu, far_scene(1e5), 120, 90)
    assert m["mean"] < 0.5 and m["mismatch"] <= 0.01 * m["ref_covered"], m


def test_naive_float32_breaks_1e5_out(gpu: Any) -> None:
    """The same case with precision float32 (model and view uploaded as a naive program
    does): float32 spacing at 1e5 is 0.0078, most of the sphere's radius, so the render
    falls apart. This is what the float64 default is for (and this test could fail)."""
    (good,) = api.render(far_scene(1e5), gpu=gpu, ids=True)
    (bad,) = api.render(far_scene(1e5, "float32"), gpu=gpu, ids=True)
    assert good.ids is not None and bad.ids is not None
    assert (good.ids != bad.ids).sum() > 0.2 * (good.ids == 0).sum()


# ---- depth: near 1e-4, far 1e6 ----------------------------------------------------------------
def two_planes(distance: float, back_first: bool, custom: bool = False) -> dict[str, Any]:
    """Camera at the origin looking down -z, near 1e-4, far 1e6. A red square (the plane
    turned to face +z, half-width 0.3·d) at distance d in front of a green one at 1.01·d
    (half-width d, filling the frame): the middle of the frame must be red."""
    def square(name: str, z: float, half: float) -> dict[str, Any]:
        return {"name": name, "mesh": "plane", "material": name,
                "transform": [{"translate": [0, 0, -z]},
                              {"rotate": {"angle": 90, "axis": [1, 0, 0]}}, {"scale": half}]}
    front, back = square("red", distance, 0.3 * distance), square("green", 1.01 * distance,
                                                                  distance)
    shader: Any = {"vertex": "course.vert", "fragment": "course.frag"} if custom else "constant"
    return minimal_scene(
        camera={"eye": [0, 0, 0], "target": [0, 0, -1], "up": [0, 1, 0], "fov_y": 60,
                "near": 1e-4, "far": 1e6},
        lights=[], meshes={"plane": {"builtin": "plane"}},
        materials={"red": {"shader": shader, "color": [1, 0, 0]},
                   "green": {"shader": shader, "color": [0, 1, 0]}},
        objects=[back, front] if back_first else [front, back],
        render={"sizes": ["32x32"]},
    )


# The lecture's way of writing shaders: its own uniform names, our projection matrix.
COURSE_VERT = """#version 330 core
layout(location = 0) in vec3 vp;
uniform mat4 model;
uniform mat4 view;
uniform mat4 projection;
void main() {
    gl_Position = projection * view * model * vec4(vp, 1.0);
}
"""
COURSE_FRAG = """#version 330 core
uniform vec3 objectColor;
out vec4 frag_colour;
void main() { frag_colour = vec4(objectColor, 1.0); }
"""

DISTANCES = [1e-3, 1.0, 30.0, 1e3, 1e5, 9e5]


@pytest.mark.parametrize("custom", [False, True], ids=["builtin", "course-shader"])
def test_surfaces_1_percent_apart_keep_their_order_from_1e_4_to_1e6(gpu: Any, tmp_path: Path,
                                                                     custom: bool) -> None:
    (tmp_path / "course.vert").write_text(COURSE_VERT)
    (tmp_path / "course.frag").write_text(COURSE_FRAG)
    # the red square spans ndc ±0.3/tan 30° = ±0.52 → pixels 7.7 … 24.3: rows/cols 8..23
    middle = (slice(8, 24), slice(8, 24))
    for d in DISTANCES:
        for back_first in (True, False):
            (f,) = api.render(two_planes(d, back_first, custom), gpu=gpu, base_dir=tmp_path,
                              ids=True)
            assert f.ids is not None
            assert (f.rgb[middle] == (255, 0, 0)).all(), (d, back_first)
            assert (f.ids[middle] == int(back_first)).all(), (d, back_first)  # id pass too
            assert (f.rgb[0, 0] == (0, 255, 0)).all()  # the back square fills the rest


def test_standard_24_bit_depth_would_lose_the_order(gpu: Any) -> None:
    """Why the float32 reversed-Z depth: with OpenGL's default depth (24-bit, 1 - near/z)
    the same squares at 1e3 swap (depth steps of 6e-8 against a difference of 1e-9). A
    second Gpu on the same context; every pass sets its own depth mode."""
    assert gpu.reversed_z, "this context should support glClipControl (OpenGL 4.5)"
    standard = Gpu(ctx=gpu.ctx, reversed_z=False)
    try:
        (f,) = api.render(two_planes(1e3, back_first=True), gpu=standard)
        assert (f.rgb[16, 16] == (0, 255, 0)).all()  # the back square wins: wrong order
    finally:
        standard.release_resources()
    (f,) = api.render(two_planes(1e3, back_first=True), gpu=gpu)  # and ours is intact after
    assert (f.rgb[16, 16] == (255, 0, 0)).all()


# ---- camera ---------------------------------------------------------------------------------
def test_up_parallel_to_the_view_falls_back_deterministically(gpu: Any) -> None:
    # The lecture's four spheres seen from above with the default up (0, 1, 0) ∥ the view.
    # Fallback (transforms.look_at, documented): the world axis least aligned with
    # f = (0, -1, 0) is x, so side s = f × x = (0, 0, 1) and true up u = s × f = (1, 0, 0):
    # +x ("east") at the top of the image, +z ("south") on the right. From the eye at
    # height 11.5 a centre 2.5 off-axis projects to ndc 2.5 / 11.5 / tan 30° = 0.3765
    # vertically (row index (1 - 0.3765) · 60 - 0.5 = 36.9 on 160×120) and
    # 2.5 / 11.5 / (tan 30° · 4/3) = 0.2824 horizontally (column 1.2824 · 80 - 0.5 = 102.1);
    # the silhouette's centroid sits a fraction of a pixel further out (perspective).
    scene = scene_dict("lecture_1_four_spheres.json")
    scene["camera"]["up"] = [0, 1, 0]
    r = api.load(scene)
    assert any("camera.up is parallel" in n for n in r.notes)
    f, _ = render_checked(gpu, scene, 160, 120)
    assert f.ids is not None
    names = r.node_names
    rows, cols = {}, {}
    for name in ("east", "south"):
        ys, xs = np.nonzero(f.ids == names.index(name))
        rows[name], cols[name] = ys.mean(), xs.mean()
    assert abs(rows["east"] - 36.9) < 1 and abs(cols["east"] - 79.5) < 0.5  # top middle
    assert abs(cols["south"] - 102.1) < 1 and abs(rows["south"] - 59.5) < 0.5  # right
    # and exactly the reference's image with that up given explicitly
    explicit = scene_dict("lecture_1_four_spheres.json")
    explicit["camera"]["up"] = [1, 0, 0]
    (g,) = api.render(explicit, [(160, 120)], gpu=gpu)
    np.testing.assert_array_equal(f.rgb, g.rgb)


def test_eye_equal_to_target_is_refused() -> None:
    scene = minimal_scene()
    scene["camera"]["target"] = scene["camera"]["eye"]
    assert refused(scene) == ("x.json: camera: eye and target must differ (there is no view "
                              "direction)")


def test_fov_0_01_degrees_matches_the_reference(gpu: Any) -> None:
    # half-angle 8.7e-5 rad; a unit sphere 2e4 away subtends 5e-5: 57 % of the frame height
    cam = {"eye": [0, 0, 2e4], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 0.01,
           "near": 1.0, "far": 1e5}
    scene = one_object(FINE, PHONG, [], cam, [{"position": [2e3, 3e3, 2e4]}])
    m = compare(gpu, scene, 160, 120)
    assert m["ref_covered"] > 3000, m
    assert m["mean"] < 0.5 and m["max"] <= 2, m
    assert m["mismatch"] <= 0.01 * m["ref_covered"], m


def test_fov_179_degrees_matches_the_reference(gpu: Any) -> None:
    # half-angle 89.5° (tan = 114.6): the image is nearly all periphery. A wide flat
    # ellipsoid below (the floor, filling the lower half up to the horizon), a sphere 88°
    # off-axis (stretched radially by 1/cos² ≈ 800), and a speck straight ahead.
    cam = {"eye": [0, 0, 0], "target": [0, 0, -1], "up": [0, 1, 0], "fov_y": 179,
           "near": 0.01, "far": 1e3}
    scene = one_object(FINE, PHONG, [], cam, [{"position": [0, 3, -5]}])
    scene["objects"] = [
        {"name": "floor", "mesh": "m", "material": "mat",
         "transform": [{"translate": [0, -1, 0]}, {"scale": [50, 0.1, 50]}]},
        {"name": "ahead", "mesh": "m", "material": "mat",
         "transform": [{"translate": [0, 0, -0.05]}, {"scale": 0.02}]},
        {"name": "side", "mesh": "m", "material": "mat",
         "transform": [{"translate": [3, 0.5, -0.1]}, {"scale": 0.5}]},
    ]
    m = compare(gpu, scene, 240, 180)
    assert m["ref_covered"] > 0.4 * 240 * 180, m
    assert m["mean"] < 0.5 and m["max"] <= 2, m
    assert m["mismatch"] <= 0.01 * m["ref_covered"], m


# ---- shininess ------------------------------------------------------------------------------
def test_shininess_0_is_defined_as_1_by_hand(gpu: Any) -> None:
    # GLSL leaves pow(0, 0) undefined; docs/lighting.md defines f(s) = 1 for shininess 0, so
    # the specular term is specular · Lc wherever N·L ≥ 0, including where s = max(R·V, 0)
    # is 0. Plane seen from (0, 2, 0) (8×8, fov 90°, pixel centres at x, z ∈ ±0.25, ±0.75),
    # light at (1.5, 0.05, 0): N·L > 0 on the whole plane. Ambient 0, diffuse 0, specular
    # 0.4 → 0.4 · 255 = 102 on every covered pixel, for phong and blinn, per fragment and
    # per vertex. At P = (-0.75, 0, -0.75): L ≈ (0.91, 0.02, 0.30), R = reflect(-L, N) ≈
    # (-0.91, 0.02, -0.30), V = (0.75, 2, 0.75)/2.26 → R·V ≈ -0.38 < 0: s = 0, pow(0, 0).
    cam = {"eye": [0, 2, 0], "target": [0, 0, 0], "up": [0, 0, -1], "fov_y": 90, "near": 0.1,
           "far": 10}
    p, light, eye = np.array([-0.75, 0, -0.75]), np.array([1.5, 0.05, 0]), np.array([0, 2, 0.0])
    lv = (light - p) / np.linalg.norm(light - p)
    r = 2 * lv[1] * np.array([0, 1.0, 0]) - lv
    assert r @ ((eye - p) / np.linalg.norm(eye - p)) < 0  # the pixel where s = 0
    expected = np.zeros((8, 8), int)
    expected[2:6, 2:6] = 102
    for shader in ("phong", "blinn"):
        for shading in ("fragment", "vertex"):
            mat = {"shader": shader, "color": [1, 1, 1], "ambient": 0, "diffuse": 0,
                   "specular": 0.4, "shininess": 0, "shading": shading}
            scene = one_object({"builtin": "plane"}, mat, [], cam, [{"position": light.tolist()}],
                               sizes=["8x8"])
            f, _ = render_checked(gpu, scene, 8, 8)
            np.testing.assert_array_equal(f.rgb[..., 1], expected, err_msg=f"{shader} {shading}")


def test_shininess_1e4_is_a_tiny_finite_highlight(gpu: Any) -> None:
    # s^1e4 = exp(-1e4 θ²/2): the highlight is about 1° wide, and underflows to exactly 0
    # elsewhere (no NaN from pow); its peak and position match the reference.
    mat = dict(PHONG, shininess=1e4, specular=1.0)
    scene = one_object(FINE, mat, [], {"eye": [0, 0, 4], **LOOK}, [{"position": [1, 1, 4]}])
    m = compare(gpu, scene, 200, 150)
    assert m["mean"] < 0.5 and m["mismatch"] <= 0.01 * m["ref_covered"], m
    # the highlight's few pixels may be a few levels off (normals interpolated across 0.7°
    # facets, against a highlight 1° wide), the rest within float32 rounding
    assert m["p99"] <= 2, m


def test_shininess_1_on_the_wrong_side_scene_matches_the_reference(gpu: Any) -> None:
    # Lecture check 2 (shininess 1: a very broad specular lobe): the whole frame against the
    # reference, not only the unlit side (tests/test_pixels.py checks there is no leak).
    scene = scene_dict("lecture_2_wrong_side.json")
    assert scene["materials"]["phong1"]["shininess"] == 1
    scene["meshes"]["ball"] = FINE
    m = compare(gpu, scene, 160, 120)
    # The cut "no specular where N·L < 0" is a discontinuity: with shininess 1, just on the
    # lit side of the terminator, where R points at the eye, the specular is nearly full,
    # so a pixel centre within float32 of the terminator may flip between that white and
    # ambient (measured at 1920×1080 with 128 × 256 facets: 4 of 222456 pixels). Elsewhere
    # 8-bit rounding: mean < 0.3 level, at most 0.2 % of the pixels beyond 3 levels.
    assert m["covered"] > 1500 and m["mean"] < 0.3 and m["over3"] <= 0.002, m
    assert m["mismatch"] <= 0.01 * m["ref_covered"], m


# ---- lights in awkward places ---------------------------------------------------------------
def light_on_surface(shading: str, mesh: dict[str, Any] = FINE) -> dict[str, Any]:
    """The light on the north pole of a unit sphere (a vertex of the mesh and a point of
    the true sphere) with attenuation (0, 0, 1), and a second sphere 0.1 above it."""
    mat = dict(PHONG, shininess=8, shading=shading)
    scene = one_object(mesh, mat, [], {"eye": [0, 2.5, 2.5], **LOOK},
                       [{"position": [0, 1, 0], "attenuation": [0, 0, 1]}])
    scene["objects"].append({"name": "above", "mesh": "m", "material": "mat",
                             "transform": [{"translate": [0.3, 1.6, 0]}, {"scale": 0.5}]})
    return scene


def test_light_on_the_surface_with_attenuation_0_0_1(gpu: Any) -> None:
    # On a convex surface a light *on* it lights nothing else of it: for P and S on the
    # unit sphere N·L = (P·S - 1)/d = -d/2 ≤ 0. So the sphere is ambient, except at d ≤ 1e-6
    # where the guard takes L = N and att = 1/max(d², 1e-6) = 1e6 (finite). The sphere above,
    # 0.1 … 0.4 from the light, gets att up to 100 and saturates.
    m = compare(gpu, light_on_surface("fragment"), 160, 120)
    # One rim pixel of the upper sphere may flip (measured: 1 of 6664): there N·L crosses 0
    # at grazing incidence with att ≈ 8, so a facet's normal decides lit or not.
    assert m["mean"] < 0.2 and m["p99"] <= 1 and m["over3"] <= 0.002, m
    assert m["mismatch"] <= 0.01 * m["ref_covered"], m
    f, _ = render_checked(gpu, light_on_surface("fragment"), 160, 120)
    assert (f.rgb[..., 0] == 255).sum() > 10  # saturated near the light, finite


def test_light_on_the_surface_per_vertex_hits_d_0_exactly(gpu: Any) -> None:
    # Per vertex the pole vertex is evaluated at d = 0 exactly: the guards give L = N,
    # att = 1e6, a saturated (not NaN, not black) colour that the pole's fan interpolates.
    # The course's 16 × 32 sphere: its pole fan (11.25° of latitude) covers some 10 pixels.
    f, _ = render_checked(gpu, light_on_surface("vertex", {"builtin": "sphere"}), 160, 120)
    assert f.ids is not None
    pole_fan = (f.ids == 0) & (f.rgb[..., 0] > 100)  # the sphere's ambient alone is 23
    assert pole_fan.sum() >= 5, pole_fan.sum()


def test_light_inside_a_sphere_leaves_only_ambient_by_hand(gpu: Any) -> None:
    # The light at the centre: every outer surface faces away (N·L = -1), so no diffuse and
    # no specular — only ambient 0.1 · (0.9, 0.5, 0.2) → round(255 · (0.09, 0.05, 0.02)) =
    # (23, 13, 5) on every covered pixel (attenuated or not).
    for att in ([1, 0, 0], [0, 0, 1]):
        scene = one_object(FINE, PHONG, [], {"eye": [0, 1, 4], **LOOK},
                           [{"position": [0, 0, 0], "attenuation": att}])
        f, _ = render_checked(gpu, scene, 64, 48)
        assert f.ids is not None and (f.ids == 0).sum() > 200
        np.testing.assert_array_equal(np.unique(f.rgb[f.ids == 0], axis=0), [[23, 13, 5]])


# ---- awkward meshes -------------------------------------------------------------------------
# The plane's two triangles with zero normals (repaired to the face normal, +y), a triangle
# of one repeated vertex, a collinear one, and the first triangle again (duplicate vertices,
# coplanar with itself).
AWKWARD_H = """// zero normals, degenerate triangles, duplicate vertices
static const float awkward[] = {
   1, 0,  1,  0, 0, 0,    1, 0, -1,  0, 0, 0,   -1, 0, -1,  0, 0, 0,
  -1, 0,  1,  0, 0, 0,    1, 0,  1,  0, 0, 0,   -1, 0, -1,  0, 0, 0,
   0.5, 0, 0.5, 0, 1, 0,  0.5, 0, 0.5, 0, 1, 0,  0.5, 0, 0.5, 0, 1, 0,
  -1, 0, 0,  0, 0, 0,     0, 0, 0,   0, 0, 0,    1, 0, 0,   0, 0, 0,
   1, 0,  1,  0, 1, 0,    1, 0, -1,  0, 1, 0,   -1, 0, -1,  0, 1, 0,
};
"""
AWKWARD_OBJ = """# a quad whose corners are listed twice, plus a face of one repeated vertex
v 1 0 1
v 1 0 -1
v -1 0 -1
v -1 0 1
v 1 0 1
v -1 0 -1
f 1 2 3
f 4 5 6
f 2 2 2
f 1 1 3
"""


@pytest.mark.parametrize(("name", "text"), [("awkward.h", AWKWARD_H), ("awkward.obj", AWKWARD_OBJ)])
def test_zero_normals_degenerate_triangles_duplicate_vertices(gpu: Any, tmp_path: Path, name: str,
                                                              text: str) -> None:
    # Same 8×8 set-up as test_pixels' Lambert plane: light (0, 1, 0), ambient 0, diffuse 1,
    # N = +y → value 1/d at the pixel centres: 240 (inner), 200 (edge), 175 (corner). The
    # degenerate triangles cover no pixel; the repaired normals are the face's +y.
    (tmp_path / name).write_text(text)
    cam = {"eye": [0, 2, 0], "target": [0, 0, 0], "up": [0, 0, -1], "fov_y": 90, "near": 0.1,
           "far": 10}
    mat = {"shader": "lambert", "color": [1, 1, 1], "ambient": 0, "diffuse": 1}
    scene = one_object({"file": name}, mat, [], cam, [{"position": [0, 1, 0]}], sizes=["8x8"])
    r = api.load(scene, tmp_path)
    if name.endswith(".h"):
        assert any("zero-length normals replaced" in n for n in r.notes), r.notes
    f, _ = render_checked(gpu, scene, 8, 8, tmp_path)
    block = np.array([[175, 200, 200, 175], [200, 240, 240, 200],
                      [200, 240, 240, 200], [175, 200, 200, 175]])
    expected = np.zeros((8, 8), int)
    expected[2:6, 2:6] = block
    np.testing.assert_array_equal(f.rgb[..., 0], expected)


# ---- frame sizes ----------------------------------------------------------------------------
@pytest.mark.parametrize("size", [(1, 1), (4096, 16), (16, 4096), (MAX_SIZE, 16),
                                  (16, MAX_SIZE)], ids=lambda s: f"{s[0]}x{s[1]}")
def test_extreme_frame_sizes_match_the_reference(gpu: Any, size: tuple[int, int]) -> None:
    assert gpu.info.max_size == MAX_SIZE  # llvmpipe: the format's limit is the context's
    scene = minimal_scene()
    scene["meshes"]["ball"] = FINE
    m = compare(gpu, scene, *size)
    assert m["ref_covered"] >= 1, m
    assert m["mean"] < 1.0 and m["max"] <= 3, m
    assert m["mismatch"] <= 0.01 * m["ref_covered"] + 4, m


def test_sizes_above_the_maximum_are_refused() -> None:
    scene = minimal_scene()
    scene["render"]["sizes"] = ["64x48", f"{MAX_SIZE + 1}x16"]
    assert refused(scene) == (f"x.json: render.sizes[1]: {MAX_SIZE + 1}x16: each side must "
                              f"be at most {MAX_SIZE}")
    scene["render"]["sizes"] = ["16384x16384"]
    assert refused(scene) == (f"x.json: render.sizes[0]: 16384x16384: at most {MAX_PIXELS} "
                              "pixels a frame")


def test_beyond_the_context_a_frame_fails_with_the_reason_and_the_batch_goes_on(
        gpu: Any, tmp_path: Path) -> None:
    """The side limit is the context's: known only at render, it fails that frame, naming
    the file and the size (the pixel limit is refused at validation: test_hostile_input)."""
    side = gpu.info.max_size
    scene = minimal_scene()
    scene["render"] = {"sizes": ["64x48", f"{side}x16"], "supersample": 2}
    file = tmp_path / "big.json"
    file.write_text(json.dumps(scene))
    p = plan([file], None, MeshLibrary())
    worker = Worker(tmp_path / "out", gpu=gpu, resolved=p.resolved)
    records: list[FrameRecord] = [worker.run(t) for t in p.tasks]
    assert [r.status for r in records] == ["ok", "failed"]
    assert records[1].error == (f"{file}: render.sizes[1]: {side}x16 × render.supersample 2 "
                                f"is {2 * side}x32; this context's maximum frame side is {side}")
    written = json.loads((tmp_path / "out" / "big" / f"{side}x16.json").read_text())
    assert written["status"] == "failed" and "maximum frame side" in written["error"]
    (f,) = api.render(scene | {"render": {"sizes": ["64x48"]}}, [(64, 48)], gpu=gpu)
    assert f.rgb.any()  # the context is fine afterwards


def test_limit_exceeded_is_raised_by_the_renderer(gpu: Any) -> None:
    r = SceneRenderer(gpu, api.load(minimal_scene()))
    with pytest.raises(LimitExceeded, match="maximum frame side is"):
        r.render(gpu.info.max_size + 1, 1)


# ---- JSON that must be refused with its path ------------------------------------------------
def scene_text(**replace: str) -> str:
    """The minimal scene as JSON text with ``"key": value`` spans replaced verbatim."""
    text = json.dumps(minimal_scene())
    for old, new in replace.items():
        assert old in text, old
        text = text.replace(old, new, 1)
    return text


JSON_CASES = [
    ("nan", {'"fov_y": 60': '"fov_y": NaN'},
     "camera.fov_y: NaN is not valid JSON (numbers must be finite)"),
    ("infinity", {'"far": 100': '"far": Infinity'},
     "camera.far: Infinity is not valid JSON (numbers must be finite)"),
    ("minus-infinity", {'"position": [2, 2, 5]': '"position": [2, -Infinity, 5]'},
     "lights[0].position[1]: -Infinity is not valid JSON (numbers must be finite)"),
    ("1e309", {'"shininess": 40': '"shininess": 1e309'},
     "materials.m.shininess: number 1e309 is out of range (not a finite double)"),
    ("1e308-coordinate", {'"eye": [0, 0, 5]': '"eye": [1e308, 0, 5]'},
     "camera.eye[0]: must be ≤ 1000000000.0, got 1e+308"),
    ("1e308-shininess", {'"shininess": 40': '"shininess": 1e308'},
     "materials.m.shininess: must be ≤ 1000000.0, got 1e+308"),
    ("1e308-color", {'"color": [0.2, 0.6, 1.0]': '"color": [0.2, 1e308, 1.0]'},
     "materials.m.color[1]: must be ≤ 1.0, got 1e+308"),
    ("1e308-scale", {'"material": "m"}': '"material": "m", "transform": [{"scale": 1e308}]}'},
     "objects[0].transform[0].scale: must be ≤ 1000000.0, got 1e+308"),
    ("huge-bands", {'{"builtin": "sphere"}': '{"builtin": "sphere", "bands": 1000000000}'},
     "meshes.ball.bands: must be ≤ 1024, got 1000000000"),
    ("huge-integer", {'{"builtin": "sphere"}': '{"builtin": "sphere", "segments": ' + "9" * 400
                                               + "}"},
     "meshes.ball.segments: must be ≤ 2048"),
    ("huge-msaa", {'"sizes": ["64x48"]': '"sizes": ["64x48"], "msaa": 1e6'},
     "render.msaa: must be ≤ 64, got 1000000.0"),
    ("huge-size", {'"sizes": ["64x48"]': '"sizes": ["99999x99999"]'},
     "render.sizes[0]: 99999x99999: each side must be at most 16384"),
    ("many-sizes", {'"sizes": ["64x48"]': '"sizes": [' + ", ".join(
        f'"{i}x{i}"' for i in range(1, 101)) + "]"},
     "render.sizes: expected at most 32 item(s), got 100"),
    ("many-lights", {'"lights": [{"type": "point", "position": [2, 2, 5]}]':
                     '"lights": [' + ", ".join(['{"position": [0, 0, 0]}'] * 9) + "]"},
     "lights: expected at most 8 item(s), got 9"),
]


@pytest.mark.parametrize(("replace", "expected"), [c[1:] for c in JSON_CASES],
                         ids=[c[0] for c in JSON_CASES])
def test_json_refused_with_its_path(replace: dict[str, str], expected: str) -> None:
    msg = refused(scene_text(**replace))
    assert msg.startswith(f"x.json: {expected}"), msg


def test_absurd_object_count_is_refused_with_the_path() -> None:
    scene = minimal_scene()
    scene["objects"] = [{"mesh": "ball", "material": "m"}] * 20_001
    msg = refused(scene)
    assert msg == "x.json: objects: expected at most 10000 item(s), got 20001", msg[:200]


# ---- the report -----------------------------------------------------------------------------
def test_hard_cases_leave_no_nan_in_the_frame_records(gpu: Any, tmp_path: Path) -> None:
    """Render several of the cases above through the batch's worker and read back every
    record it wrote, refusing NaN and infinity while parsing."""
    cases = {
        "flat": one_object(FINE, PHONG, [{"scale": [1e-4, 1, 1]}], {"eye": [4, 0.6, 1.2], **LOOK},
                           [{"position": [3, 2, 1]}]),
        "far": far_scene(1e5),
        "depth": two_planes(9e5, True),
        "on_surface": one_object(FINE, PHONG, [], {"eye": [0, 2.5, 2.5], **LOOK},
                                 [{"position": [0, 1, 0], "attenuation": [0, 0, 1]}]),
        "shiny0": one_object(FINE, dict(PHONG, shininess=0), [], {"eye": [0, 0, 4], **LOOK},
                             [{"position": [1, 1, 4]}]),
    }
    files = []
    for name, scene in cases.items():
        scene["render"]["sizes"] = ["1x1", "33x17"]
        files.append(tmp_path / f"{name}.json")
        files[-1].write_text(json.dumps(scene))
    p = plan(files, None, MeshLibrary())
    assert all(s.status == "ok" for s in p.scenes), [s.error for s in p.scenes]
    worker = Worker(tmp_path / "out", gpu=gpu, resolved=p.resolved)
    records = [worker.run(t) for t in p.tasks]
    assert all(r.status == "ok" for r in records), [r.error for r in records]

    def strict(text: str) -> Any:
        def refuse(name: str) -> Any:
            raise AssertionError(f"{name} in a record")
        return json.loads(text, parse_constant=refuse)

    for t in p.tasks:
        rec = strict((tmp_path / "out" / t.scene / f"{t.size}.json").read_text())
        assert rec["status"] == "ok" and rec["render_ms"] >= 0
    for s in p.scenes:  # the scene records (effects, programs, notes) are finite too
        strict(json.dumps(s.effects, allow_nan=False))
