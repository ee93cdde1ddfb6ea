"""The analytic sphere (``{"builtin": "sphere", "exact": true}``, issue 14): a bound (the
unit cube's 12 triangles) whose fragment shader intersects the eye ray with the unit
sphere, against the float64 ray-caster (tests/reference.py): within 1 level at every
pixel both cover, and no pixel covered by one and not the other except at pixel-centre
ties (a pixel whose reference coverage changes when every sphere is scaled by 1 ± 1e-5).
With MSAA its outline is covered per sample: the resolved edge holds the fraction of the
context's sample positions inside the ellipse, counted here in float64.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import minimal_scene, scene_dict
from reference import render_reference

from batchrender import api
from batchrender.batch import run_batch
from batchrender.errors import SceneError
from batchrender.gl.resources import Gpu
from batchrender.meshes import MeshLibrary, builtin
from batchrender.render import SceneRenderer
from batchrender.scene import BuiltinMesh

EXACT = {"builtin": "sphere", "exact": True}
TIE = 1e-5


def exact(scene: dict[str, Any]) -> dict[str, Any]:
    s = copy.deepcopy(scene)
    for m in s["meshes"].values():
        if m.get("builtin") == "sphere":
            m["exact"] = True
    return s


def scaled(scene: dict[str, Any], k: float) -> dict[str, Any]:
    s = copy.deepcopy(scene)
    for o in s["objects"]:
        o["transform"] = [*o.get("transform", []), {"scale": [k, k, k]}]
    return s


def render(gpu: Any, scene: dict[str, Any], w: int, h: int) -> tuple[np.ndarray, np.ndarray]:
    r = api.load(scene, None)
    ren = SceneRenderer(gpu, r)
    try:
        f = ren.render(w, h, ids=True)
        assert f.ids is not None
        return f.rgb.copy(), f.ids.copy()
    finally:
        ren.close()


def compare(gpu: Any, scene: dict[str, Any], w: int, h: int) -> dict[str, int]:
    """Asserts the contract above; returns the counts (for further checks)."""
    rgb, ids = render(gpu, scene, w, h)
    assert gpu.ctx.error == "GL_NO_ERROR"
    ref = render_reference(scene, w, h)
    tie = (render_reference(scaled(scene, 1 - TIE), w, h).ids
           != render_reference(scaled(scene, 1 + TIE), w, h).ids)
    same = ids == ref.ids
    err = np.abs(rgb.astype(int) - ref.to_8bit().astype(int)).max(axis=2)
    covered = same & (ids >= 0)
    assert covered.any()
    assert err[covered].max() <= 1, f"max error {err[covered].max()} levels"
    bad = ~same & ~tie
    assert not bad.any(), f"{int(bad.sum())} pixels disagree on coverage away from ties"
    # the colour-only frame agrees on the background too (the id pass is not the only truth)
    bg = ~(ref.ids >= 0) & ~tie
    assert err[bg].max(initial=0) == 0
    return {"covered": int(covered.sum()), "ref": int((ref.ids >= 0).sum()),
            "ties": int((~same).sum())}


def one(transform: list[Any], camera: dict[str, Any], lights: list[Any] | None = None,
        shader: str = "phong", **render: Any) -> dict[str, Any]:
    return minimal_scene(
        camera=camera,
        lights=lights if lights is not None else [{"type": "point", "position": [2, 2, 5]}],
        meshes={"ball": dict(EXACT)},
        materials={"m": {"shader": shader, "color": [0.2, 0.6, 1.0], "shininess": 40}},
        objects=[{"name": "it", "mesh": "ball", "material": "m", "transform": transform}],
        render={"sizes": ["64x48"], **render},
    )


# ---- geometry and wiring (no GL) --------------------------------------------------------------
def test_the_bound_is_the_cube_around_the_unit_sphere() -> None:
    m = builtin(BuiltinMesh(builtin="sphere", exact=True))
    assert m.triangles == 12 and m.key != builtin(BuiltinMesh(builtin="cube")).key
    assert np.array_equal(m.bounds, [[-1, -1, -1], [1, 1, 1]])
    assert builtin(BuiltinMesh(builtin="sphere")).triangles == 960  # the default stays
    lib = MeshLibrary()
    assert lib.get(BuiltinMesh(builtin="sphere", exact=True)) is not lib.get(
        BuiltinMesh(builtin="sphere"))


def test_exact_is_for_the_sphere_only() -> None:
    s = minimal_scene(meshes={"ball": {"builtin": "cube", "exact": True}})
    with pytest.raises(SceneError, match="sphere only"):
        api.load(s, None)


def test_programs_per_material() -> None:
    s = minimal_scene(meshes={"ball": dict(EXACT), "mesh": {"builtin": "sphere"}},
                      materials={"m": {"shader": "blinn"}, "c": {"shader": "constant"}},
                      objects=[{"mesh": "ball", "material": "m"},
                               {"mesh": "ball", "material": "c"},
                               {"mesh": "mesh", "material": "m"}])
    r = api.load(s, None)
    labels = [i.program.label for i in r.items]
    assert labels[0].startswith("sphere_exact.vert+sphere_exact.frag") and "SPECULAR=2" in labels[0]
    assert labels[1] == "sphere_exact.vert+sphere_exact.frag [CONSTANT=1]"
    assert labels[2].startswith("lit.vert+lit.frag")
    assert not any("MSAA" in x for x in labels)
    s["render"]["msaa"] = 4  # the per-sample outline only where MSAA is asked for
    labels = [i.program.label for i in api.load(s, None).items]
    assert "MSAA=1" in labels[0] and "MSAA=1" in labels[1] and "MSAA" not in labels[2]


@pytest.mark.gl
def test_back_faces_are_culled_only_beyond_the_near_plane(gpu: Any) -> None:
    """The bound's back faces are culled when all of the cube lies beyond the near plane
    (here: its nearest corner at depth 5 - 1 = 4 against near 3.99 and 4.01)."""
    for near, cull in ((3.99, True), (4.01, False)):
        s = one([], {"eye": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 60,
                     "near": near, "far": 100})
        ren = SceneRenderer(gpu, api.load(s, None))
        try:
            assert [d.cull_back for d in ren._draws] == [cull]
        finally:
            ren.close()
        compare(gpu, s, 160, 120)


def test_a_custom_shader_on_it_is_refused(tmp_path: Path) -> None:
    """The analytic sphere draws with batchrender's own shader; a student's program would
    only see the bound (a cube): refused, naming the object and the material."""
    for name in ("a.vert", "a.frag"):
        (tmp_path / name).write_text("#version 330 core\nvoid main() {}\n")
    own = {"shader": {"vertex": "a.vert", "fragment": "a.frag"}}
    s = minimal_scene(meshes={"ball": dict(EXACT), "mesh": {"builtin": "sphere"}},
                      materials={"m": {"shader": "phong"}, "own": own},
                      objects=[{"mesh": "mesh", "material": "own"},
                               {"mesh": "ball", "material": "m"},
                               {"mesh": "ball", "material": "own"}])
    with pytest.raises(SceneError) as e:
        api.load(s, tmp_path)
    msg = str(e.value)
    assert "\n" not in msg
    assert "objects[2].material: materials.own has a custom shader" in msg
    assert "meshes.ball" in msg and "batchrender's own shader" in msg
    assert "objects[0]" not in msg and "objects[1]" not in msg  # the tessellated one draws
    s["objects"].pop()
    assert len(api.load(s, tmp_path).items) == 2


def test_vertex_shading_on_it_is_refused() -> None:
    """``shading: "vertex"`` asks for Gouraud shading, which needs vertices on the surface:
    refused rather than silently lit per fragment."""
    s = minimal_scene(meshes={"ball": dict(EXACT)},
                      materials={"g": {"shader": "lambert", "shading": "vertex"}},
                      objects=[{"name": "x", "transform": [],
                                "children": [{"mesh": "ball", "material": "g"}]}])
    with pytest.raises(SceneError, match=r'objects\[0\]\.children\[0\]\.material: '
                       r'materials\.g has shading "vertex"; the analytic sphere'):
        api.load(s, None)
    s["meshes"]["ball"] = {"builtin": "sphere"}  # the course sphere takes it
    assert api.load(s, None).effects.per_vertex


# ---- against the reference --------------------------------------------------------------------
@pytest.mark.gl
def test_four_spheres(gpu: Any) -> None:
    c = compare(gpu, exact(scene_dict("lecture_1_four_spheres.json")), 320, 240)
    assert c["covered"] > 4000


@pytest.mark.gl
def test_wrong_side(gpu: Any) -> None:
    compare(gpu, exact(scene_dict("lecture_2_wrong_side.json")), 320, 240)


@pytest.mark.gl
@pytest.mark.parametrize("sx", [1.0, -1.0], ids=["scaled", "mirrored"])
def test_flattened_far_from_the_origin(gpu: Any, sx: float) -> None:
    c = np.array([1e5, 2e5, -1e5])
    s = one([{"translate": c.tolist()}, {"rotate": {"angle": 30, "axis": [1, 1, 0]}},
             {"scale": [sx, 0.3, 1]}],
            {"eye": np.add(c, [0.5, 1.0, 3.0]).tolist(), "target": c.tolist(), "up": [0, 1, 0],
             "fov_y": 60, "near": 0.1, "far": 100},
            [{"type": "point", "position": np.add(c, [2, 2, 3]).tolist()}], precision="float64")
    compare(gpu, s, 320, 240)


@pytest.mark.gl
def test_the_near_plane_cuts_it(gpu: Any) -> None:
    s = one([], {"eye": [0, 0, 1.5], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 90,
                 "near": 0.8, "far": 100}, [{"type": "point", "position": [0.3, 0.5, 0.5]}])
    ref = render_reference(s, 160, 120)
    assert (ref.depth[ref.ids >= 0] > 2.0).any()  # the far side shows through the cut
    compare(gpu, s, 160, 120)


@pytest.mark.gl
def test_the_eye_inside_it(gpu: Any) -> None:
    s = one([{"scale": [2, 1.5, 3]}],
            {"eye": [0.2, 0.1, 0.3], "target": [0, 0, -1], "up": [0, 1, 0], "fov_y": 90,
             "near": 0.1, "far": 100}, [{"type": "point", "position": [0.2, 0.5, 0.0]}],
            shader="blinn")
    c = compare(gpu, s, 160, 120)
    assert c["covered"] == 160 * 120  # every pixel sees the inside


@pytest.mark.gl
def test_a_sphere_a_pixel_wide(gpu: Any) -> None:
    px = 2 * 5 * np.tan(np.radians(30)) / 48  # a pixel's size at the sphere's distance
    s = one([{"translate": [px / 2, px / 2, 0]}, {"scale": [px * 0.55] * 3}],
            {"eye": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 60,
             "near": 0.1, "far": 100})
    c = compare(gpu, s, 64, 48)
    assert c["ref"] == 1 and c["covered"] == 1


@pytest.mark.gl
def test_intersecting_spheres_and_the_course_sphere(gpu: Any) -> None:
    """gl_FragDepth decides visibility against another exact sphere and against triangles."""
    s = minimal_scene(
        meshes={"ball": dict(EXACT)},
        materials={"a": {"shader": "phong", "color": [1, 0.3, 0.2]},
                   "b": {"shader": "lambert", "color": [0.2, 1, 0.3]}},
        objects=[{"mesh": "ball", "material": "a", "transform": [{"translate": [-0.4, 0, 0]}]},
                 {"mesh": "ball", "material": "b",
                  "transform": [{"translate": [0.5, 0.1, 0.3]}, {"scale": [0.8, 1.2, 0.8]}]}])
    compare(gpu, s, 160, 120)
    # and against the tessellated sphere: the id map agrees with the reference's
    s["meshes"]["fine"] = {"builtin": "sphere", "bands": 128, "segments": 256}
    s["objects"][1]["mesh"] = "fine"
    _, ids = render(gpu, s, 160, 120)
    ref = render_reference(s, 160, 120)
    assert ((ids != ref.ids).sum()) <= 0.01 * (ref.ids >= 0).sum()


@pytest.mark.gl
def test_both_depth_modes_give_the_same_image(gpu: Any) -> None:
    standard = Gpu(reversed_z=False)
    try:
        assert not standard.reversed_z
        for s in (exact(scene_dict("lecture_1_four_spheres.json")),
                  one([], {"eye": [0, 0, 1.5], "target": [0, 0, 0], "up": [0, 1, 0],
                           "fov_y": 90, "near": 0.8, "far": 100})):
            a = render(standard, s, 160, 120)
            assert standard.ctx.error == "GL_NO_ERROR"
            gpu.activate()
            b = render(gpu, s, 160, 120)
            assert np.array_equal(a[1], b[1])
            assert np.abs(a[0].astype(int) - b[0].astype(int)).max() <= 1
    finally:
        standard.release()
        gpu.activate()


@pytest.mark.gl
def test_the_resolution_check_passes(gpu: Any, tmp_path: Path) -> None:
    s = exact(scene_dict("lecture_1_four_spheres.json"))
    s.pop("$schema", None)
    s["render"]["sizes"] = ["320x240", "160x160", "120x200"]
    f = tmp_path / "exact.json"
    f.write_text(json.dumps(s))
    result = run_batch([f], tmp_path / "out", gpu=gpu)
    assert gpu.ctx.error == "GL_NO_ERROR"
    assert result.ok, [str(x) for r in result.scenes for x in (r.check.failures if r.check else [])]


def far_sphere(**render: Any) -> dict[str, Any]:
    """The sphere scaled (1, 0.3, 1), 1e5 units out, the camera and light near it."""
    c = np.array([1e5, 2e5, -1e5])
    return one([{"translate": c.tolist()}, {"rotate": {"angle": 30, "axis": [1, 1, 0]}},
                {"scale": [1, 0.3, 1]}],
               {"eye": np.add(c, [0.5, 1.0, 3.0]).tolist(), "target": c.tolist(),
                "up": [0, 1, 0], "fov_y": 60, "near": 0.1, "far": 100},
               [{"type": "point", "position": np.add(c, [2, 2, 3]).tolist()}], **render)


@pytest.mark.gl
@pytest.mark.parametrize("which", ["four spheres", "wrong side", "1e5 out"])
def test_the_targets_at_1080p(gpu: Any, which: str) -> None:
    """Issue 14's targets at 1920x1080, in the default precision mode: within 1 level at
    every covered pixel, no silhouette pixel away from ties."""
    s = {"four spheres": lambda: exact(scene_dict("lecture_1_four_spheres.json")),
         "wrong side": lambda: exact(scene_dict("lecture_2_wrong_side.json")),
         "1e5 out": far_sphere}[which]()
    c = compare(gpu, s, 1920, 1080)
    assert c["covered"] > 80_000


@pytest.mark.gl
def test_the_msaa_edge_is_covered_per_sample(gpu: Any) -> None:
    """A white ellipsoid on black with MSAA 4: every pixel holds 255 · k / 4, k the number
    of sample positions whose eye ray meets the ellipsoid (float64, here)."""
    if gpu.info.max_samples < 4:
        pytest.skip("needs 4x MSAA")
    w, h = 64, 48
    centre, axes, eye = np.array([0.1, 0.05, 0.0]), np.array([1.3, 0.7, 1.0]), np.array([0, 0, 5.0])
    s = one([{"translate": centre.tolist()}, {"scale": axes.tolist()}],
            {"eye": eye.tolist(), "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 60,
             "near": 0.1, "far": 100}, shader="constant", msaa=4, background=[0, 0, 0])
    s["materials"]["m"]["color"] = [1, 1, 1]
    rgb, _ = render(gpu, s, w, h)
    assert gpu.ctx.error == "GL_NO_ERROR"
    positions = gpu.sample_positions(4)
    assert len(set(positions)) == 4
    t = np.tan(np.radians(30))
    inside = np.zeros((h, w), int)
    o = (eye - centre) / axes  # the ray in the ellipsoid's unit-sphere space
    for sx, sy in positions:
        x = (2 * (np.arange(w) + sx) / w - 1) * t * w / h
        y = (2 * (np.arange(h)[::-1] + sy) / h - 1) * t  # rows top first; GL's y is up
        d = np.stack(np.broadcast_arrays(x[None, :], y[:, None], -1.0), axis=-1) / axes
        a, b, c = (d * d).sum(-1), d @ o, o @ o - 1
        inside += b * b - a * c > 0
    edge = (inside > 0) & (inside < 4)
    assert {1, 2, 3} <= set(inside[edge].tolist())  # the edge has every partial coverage
    assert edge.sum() > 30
    err = np.abs(rgb[..., 0].astype(float) - 255 * inside / 4)
    assert err.max() <= 1, f"{int((err > 1).sum())} pixels off the sample fraction"
    assert (rgb[..., 0][edge] % 255 != 0).all()  # intermediate, not per pixel
