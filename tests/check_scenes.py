"""Scenes and projection mutations for tests/test_check.py.

The scenes are plain JSON dicts (format v1). The mutations are the classic ways a renderer
puts a body in the wrong place — a wrong aspect or field of view, a half-pixel shift, a
glViewport that does not follow the frame — applied to the renderer with a monkeypatch, so
that the resolution check can be shown to catch each of them. For each, :func:`changes`
says (worked out from the mutation alone, not from the check) at which frame sizes it moves
anything at all.
"""

from __future__ import annotations

import copy
import json
import math
import types
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest

Scene = dict[str, Any]

LIGHTS = [{"type": "point", "position": [4, 6, 8]}]
MATERIALS = {
    "flat": {"shader": "constant", "color": [0.9, 0.4, 0.1]},
    "matte": {"shader": "lambert", "color": [0.3, 0.7, 0.3]},
    "shiny": {"shader": "phong", "color": [0.2, 0.5, 1.0], "shininess": 30},
    "satin": {"shader": "blinn", "color": [0.8, 0.8, 0.3], "shininess": 20},
}
MESHES = {"ball": {"builtin": "sphere"}, "box": {"builtin": "cube"},
          "sheet": {"builtin": "plane"}}


def scene(camera: dict[str, Any], objects: list[dict[str, Any]], sizes: list[str],
          **render: Any) -> Scene:
    """A scene with the shared meshes, materials and one light."""
    return {"version": 1, "camera": {"near": 0.1, "far": 100, **camera},
            "lights": copy.deepcopy(LIGHTS), "meshes": copy.deepcopy(MESHES),
            "materials": copy.deepcopy(MATERIALS), "objects": objects,
            "render": {"sizes": sizes, **render}}


def ball(name: str, *steps: dict[str, Any], material: str = "shiny") -> dict[str, Any]:
    return {"name": name, "mesh": "ball", "material": material, "transform": list(steps)}


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    out: np.ndarray = v / np.linalg.norm(v)
    return out


def _r(v: Any) -> list[float]:
    return [round(float(x), 3) for x in np.atleast_1d(v)]


def sample_scenes(sizes: list[str]) -> dict[str, Scene]:
    """A fixed sample of small random scenes (seeded): a random camera, three bodies (a
    sphere, a cube and a plane) each translated, rotated and scaled non-uniformly, all in
    front of the eye. Variants: naive float32 precision, supersampling 2, MSAA 4, ``up``
    parallel to the view (the documented fallback) with a nested group."""
    rng = np.random.default_rng(20240611)
    out = {}
    for k in range(5):
        target = rng.uniform(-0.5, 0.5, 3)
        eye = target + _unit(rng) * rng.uniform(6.0, 11.0)
        f = (target - eye) / np.linalg.norm(target - eye)
        while True:
            up = _unit(rng)
            if np.linalg.norm(np.cross(f, up)) > 0.3:
                break
        camera: dict[str, Any] = {"eye": _r(eye), "target": _r(target), "up": _r(up),
                                  "fov_y": round(float(rng.uniform(30, 70)), 2)}
        objects = []
        for name, mesh, material in (("s", "ball", "shiny"), ("c", "box", "matte"),
                                     ("p", "sheet", "satin")):
            objects.append({
                "name": f"{name}{k}", "mesh": mesh, "material": material,
                "transform": [{"translate": _r(rng.uniform(-1.2, 1.2, 3))},
                              {"rotate": {"angle": round(float(rng.uniform(-180, 180)), 1),
                                          "axis": _r(_unit(rng))}},
                              {"scale": _r(rng.uniform(0.4, 1.0, 3))}]})
        render: dict[str, Any] = {}
        if k == 1:
            render["precision"] = "float32"
        elif k == 2:
            render["supersample"] = 2
        elif k == 3:
            render["msaa"] = 4
        elif k == 4:
            camera = {"eye": [0.2, 7.5, 0.1], "target": [0.2, 0.0, 0.1], "up": [0, 1, 0],
                      "fov_y": 50.0}
            objects = [{"name": "group4", "transform": [{"rotate": {"angle": 30,
                                                                    "axis": [0, 1, 0]}}],
                        "children": objects}]
        out[f"sample{k}"] = scene(camera, objects, list(sizes), **render)
    return out


# ---- the old check's minimal false positives, and other awkward but correct frames -------------
def false_positives() -> dict[str, Scene]:
    return {
        # a telephoto camera far away, near 1e-4 and far 1e6: reversed-Z depth, tiny fov
        "fp_telephoto": scene(
            {"eye": [0, 0, 100], "target": [0, 0, 0], "fov_y": 3, "near": 1e-4, "far": 1e6},
            [ball("front"), ball("back", {"translate": [0.8, 0.3, -1]})], ["640x480"]),
        # a sphere partly hiding a slightly squashed one behind it
        "fp_occluded": scene(
            {"eye": [0, 0, 10], "target": [0, 0, 0], "fov_y": 30},
            [ball("front"),
             ball("back", {"translate": [0.2, 0.1, -1]}, {"scale": [1, 0.9, 1]})],
            ["64x48", "640x480"]),
        # the built-in plane seen almost edge on: a sliver
        "fp_sliver": scene(
            {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_y": 40},
            [{"name": "sheet", "mesh": "sheet", "material": "matte",
              "transform": [{"rotate": {"angle": 5, "axis": [1, 0, 0]}}]}],
            ["64x48", "640x480"]),
        # the near plane (view depth 1) cuts the sphere (depth 0.5 … 2.5)
        "near_cut": scene(
            {"eye": [0, 0, 1.5], "target": [0, 0, 0], "fov_y": 60, "near": 1.0},
            [ball("cut"), ball("whole", {"translate": [0.5, 0, -3]}, {"scale": 0.5})],
            ["64x48", "160x120"]),
        # the eye inside a big sphere (a third of its vertices behind the eye, some almost
        # in the eye's plane), a small body in front of it
        "eye_inside": scene(
            {"eye": [0, 0, 1], "target": [0, 0, -1], "fov_y": 70, "near": 0.01},
            [ball("dome", {"scale": 3}, material="matte"),
             ball("inner", {"translate": [0.3, 0.2, -1]}, {"scale": 0.3})],
            ["64x48", "160x120"]),
        # a body cut by the right border (half out at 64x48, mostly out at 48x64)
        "half_out": scene(
            {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_y": 40},
            [ball("edge", {"translate": [2.2, 0, 0]}), ball("mid", {"scale": 0.5})],
            ["64x48", "48x64", "160x120"]),
    }


def bodies(d: Scene) -> list[str]:
    """The names of the scene's drawn nodes (those with a mesh), in pre-order."""
    out: list[str] = []

    def visit(objs: list[dict[str, Any]]) -> None:
        for o in objs:
            if "mesh" in o:
                out.append(o["name"])
            visit(o.get("children", []))

    visit(d["objects"])
    return out


def write_scenes(folder: Path, scenes: dict[str, Scene]) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    files = []
    for name, d in scenes.items():
        f = folder / f"{name}.json"
        f.write_text(json.dumps(d))
        files.append(f)
    return files


def strict_json(path: Path) -> Any:
    """``path`` parsed with NaN, Infinity and -Infinity refused."""
    def refuse(token: str) -> Any:
        raise ValueError(f"{path}: non-finite number {token} in strict JSON")

    return json.loads(path.read_text(), parse_constant=refuse)


# ---- mutations -------------------------------------------------------------------------------
# Each patches the renderer for the duration of a monkeypatch. The projection mutations
# replace Camera.set_frame: the true projection is computed (so every subscriber is set up as
# usual), then replaced by the wrong one and re-announced. ``self.aspect = 0`` first defeats
# set_frame's "same aspect, nothing to do" shortcut, so every size gets its own (wrong)
# projection — a half-pixel shift depends on the width, not only the aspect.

Projection = Callable[[Any, int, int], np.ndarray]


def _wrong_projection(fn: Projection) -> Callable[[Any, int, int], None]:
    from batchrender.render import Camera

    true_set_frame = Camera.set_frame

    def set_frame(self: Any, width: int, height: int) -> None:
        self.aspect = 0.0
        true_set_frame(self, width, height)
        self.projection = fn(self, width, height)
        for cb in self._subscribers:
            cb(self)

    return set_frame


def _aspect_4_3(cam: Any, w: int, h: int) -> np.ndarray:
    out: np.ndarray = cam._perspective(cam.fov_y, 4.0 / 3.0, cam.near, cam.far)
    return out


def _aspect_inverted(cam: Any, w: int, h: int) -> np.ndarray:
    out: np.ndarray = cam._perspective(cam.fov_y, h / w, cam.near, cam.far)
    return out


def _fov_horizontal(cam: Any, w: int, h: int) -> np.ndarray:
    # fov_y taken as the horizontal field of view: the vertical one is then narrower on a
    # landscape frame, wider on a portrait one
    fov_v = math.degrees(2.0 * math.atan(math.tan(math.radians(cam.fov_y) / 2.0) * h / w))
    out: np.ndarray = cam._perspective(fov_v, w / h, cam.near, cam.far)
    return out


def _aspect_1_01(cam: Any, w: int, h: int) -> np.ndarray:
    out: np.ndarray = cam._perspective(cam.fov_y, w / h * 1.01, cam.near, cam.far)
    return out


def _half_pixel(cam: Any, w: int, h: int) -> np.ndarray:
    # x_clip += w_clip / W: x_ndc moves by 1/W, half a pixel (a pixel is 2/W in NDC)
    t = np.eye(4)
    t[0, 3] = 1.0 / w
    out: np.ndarray = t @ cam._perspective(cam.fov_y, w / h, cam.near, cam.far)
    return out


PROJECTIONS: dict[str, Projection] = {
    "aspect-4:3": _aspect_4_3,
    "aspect-inverted": _aspect_inverted,
    "fov-horizontal": _fov_horizontal,
    "aspect-x1.01": _aspect_1_01,
    "half-pixel": _half_pixel,
}
VIEWPORTS = ("viewport-width-1", "viewport-first-size")
COLOR_ONLY = "color-pass-4:3"
MUTATIONS = (*PROJECTIONS, *VIEWPORTS, COLOR_ONLY)


def changes(mutation: str, size: str, first: str) -> bool:
    """Whether ``mutation`` moves anything in a frame of ``size`` (``first``: the size the
    scene is rendered at first), from the mutation alone: the 4:3 aspect is right on a 4:3
    frame, the inverted aspect and the horizontal fov on a square one, the stuck viewport at
    the first size; the others are wrong at every size."""
    w, h = (int(x) for x in size.split("x"))
    if mutation in ("aspect-4:3", COLOR_ONLY):
        return w / h != 4.0 / 3.0
    if mutation in ("aspect-inverted", "fov-horizontal"):
        return w != h
    if mutation == "viewport-first-size":
        return size != first
    return True


def mutate(mp: pytest.MonkeyPatch, mutation: str) -> None:
    """Apply ``mutation`` to the renderer (undone with ``mp``)."""
    import moderngl

    from batchrender.render import Camera, SceneRenderer

    if mutation in PROJECTIONS:
        mp.setattr(Camera, "set_frame", _wrong_projection(PROJECTIONS[mutation]))
        return
    true_pass = SceneRenderer._color_pass
    if mutation == COLOR_ONLY:
        wrong = _wrong_projection(_aspect_4_3)

        def color_only(self: Any, *args: Any, **kw: Any) -> Any:
            cam = self.camera
            cam.set_frame = types.MethodType(wrong, cam)  # this pass only
            try:
                return true_pass(self, *args, **kw)
            finally:
                del cam.set_frame
                cam.aspect = 0.0  # the next pass (the id pass) recomputes the true one

        mp.setattr(SceneRenderer, "_color_pass", color_only)
        return
    assert mutation in VIEWPORTS, mutation
    # glViewport wrong during the colour pass only: the property's setter changes the value
    # it is given while a colour pass runs
    prop = moderngl.Context.viewport
    active: list[Any] = []
    first: dict[Any, tuple[int, ...]] = {}

    def fix(value: tuple[int, ...]) -> tuple[int, ...]:
        x, y, w, h = value
        if mutation == "viewport-width-1":
            return (x, y, w - 1, h)
        return first.setdefault(active[-1], (x, y, w, h))

    def fset(ctx: Any, value: tuple[int, ...]) -> None:
        prop.fset(ctx, fix(tuple(value)) if active else value)

    def pass_(self: Any, *args: Any, **kw: Any) -> Any:
        active.append(self)
        try:
            return true_pass(self, *args, **kw)
        finally:
            active.pop()

    mp.setattr(moderngl.Context, "viewport", property(prop.fget, fset))
    mp.setattr(SceneRenderer, "_color_pass", pass_)


@contextmanager
def mutated(mutation: str) -> Iterator[None]:
    """``with mutated(name):`` the renderer has that mutation."""
    with pytest.MonkeyPatch.context() as mp:
        mutate(mp, mutation)
        yield
