"""The analytic sphere (``{"builtin": "sphere", "exact": true}``, issue 14): a bound (the
unit cube's 12 triangles) whose fragment shader intersects the eye ray with the unit
sphere, against the float64 ray-caster (tests/reference.py): within 1 level at every
pixel both cover, and no pixel covered by one and not the other except at pixel-centre
ties (a pixel whose reference coverage changes when every sphere is scaled by 1 ± 1e-5).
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
    from batchrender.errors import SceneError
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
