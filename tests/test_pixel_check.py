"""The pixel spot checks: the body the colour pass drew at a pixel is the one an independent
float64 ray cast puts there (batchrender/pixel_check.py).

- by hand: a square half filling an 8 × 8 frame, its pixels worked out on paper, against
  ids written here (the right ones pass; one wrong column is named, pixel by pixel);
- on GL: correct frames (the shipped scenes; MSAA, supersampling, an analytic sphere, a
  scene's own fragment shader) are judged at most of their pixels and pass;
- the mistakes after ``gl_Position`` the projection check cannot see, each patched into
  the renderer, are caught: near and far swapped, a triangle dropped, the analytic
  sphere's outline cut 0.05 NDC inwards, fragments discarded in bands, the depth test
  reversed; and issue 22's pane 1e-4 before the eye, which llvmpipe draws half of at
  480x640.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import SCENES

from batchrender import api
from batchrender.batch import run_batch
from batchrender.expectation import basis, camera_coords
from batchrender.gl import programs
from batchrender.glsl import Source
from batchrender.pixel_check import Body, PixelChecker
from batchrender.records import PIXEL
from batchrender.render import Camera, SceneRenderer
from batchrender.scene import Camera as SceneCamera


# ---- by hand ---------------------------------------------------------------------------------
def square_checker() -> PixelChecker:
    # eye at the origin looking down −z, fov 90° (c = 1), an 8 × 8 frame (aspect 1): a
    # point (x, y, −2) lands at x_ndc = x/2. The square x ∈ [−2, 0], y ∈ [−2, 2] at depth
    # 2 covers x_ndc ∈ [−1, 0]: columns 0–3 (centres at x_ndc = (i + ½)/4 − 1 ≤ −⅛, half a
    # pixel or more inside its edge); columns 4–7 see the background. Its diagonal (the
    # two triangles' shared edge) runs x_ndc = (y_ndc − 1)/2: at row j's centre it is
    # between columns, never through a centre.
    cam = SceneCamera(eye=(0, 0, 0), target=(0, 0, -1), up=(0, 1, 0), fov_y=90, near=0.5,
                      far=10)
    quad = np.array([[-2, -2, -2], [0, -2, -2], [0, 2, -2],
                     [-2, -2, -2], [0, 2, -2], [-2, 2, -2]], np.float32)
    b = basis(cam)
    cc = camera_coords(b, np.eye(4), quad, eye_relative=True)
    return PixelChecker(b, [Body(0, "square", False, None)], {0: cc}, 0.5, 10.0, seed=7)


def hand_ids() -> np.ndarray:
    ids = np.full((8, 8), -1, np.int32)  # bottom row first, as GL reads it
    ids[:, :4] = 0
    return ids


def test_the_right_ids_pass_and_a_wrong_column_is_named() -> None:
    check = square_checker()
    good = check(hand_ids(), 8, 8, 1, (), True)
    assert good.wrong == 0 and good.judged >= 48, good  # every pixel is clear of the edge
    bad_ids = hand_ids()
    bad_ids[:, 2] = -1  # column 2 lost
    bad = check(bad_ids, 8, 8, 1, (), True)
    assert bad.judged == good.judged and 0 < bad.wrong <= 8
    assert {(m.x, m.expected, m.found) for m in bad.misses} == {(2, 0, -1)}
    assert all(0 <= m.y < 8 for m in bad.misses)
    # a square drawn where the background should be: found 0, expected -1
    over = hand_ids()
    over[:, 5] = 0
    assert {(m.x, m.expected, m.found) for m in check(over, 8, 8, 1, (), True).misses} == {
        (5, -1, 0)}


def test_supersampled_pixels_are_named_in_the_final_frame() -> None:
    check = square_checker()
    ids = hand_ids()
    ids[:, 3] = -1
    out = check(ids, 8, 8, 2, (), True)  # as if an 8 × 8 framebuffer made a 4 × 4 frame
    assert out.wrong > 0 and {m.x for m in out.misses} == {1}


# ---- on GL -----------------------------------------------------------------------------------
def spots(gpu: Any, d: Any, sizes: list[str], base: Path) -> Any:
    base.mkdir(parents=True, exist_ok=True)
    (base / "s.json").write_text(json.dumps({**d, "render": {**d["render"], "sizes": sizes}}))
    result = run_batch([base / "s.json"], base / "out", gpu=gpu)
    assert gpu.ctx.error == "GL_NO_ERROR"
    (rec,) = result.scenes
    assert rec.status == "ok", rec.error
    assert rec.check is not None
    return rec.check


def two_bodies(**render: Any) -> dict[str, Any]:
    """A cube in front of a sphere, overlapping on screen, on a wide plane."""
    return {"version": 1,
            "camera": {"eye": [0.4, 1.2, 6], "target": [0, 0, 0], "up": [0, 1, 0],
                       "fov_y": 50, "near": 0.5, "far": 40},
            "lights": [{"position": [3, 5, 6]}],
            "meshes": {"ball": {"builtin": "sphere"}, "box": {"builtin": "cube"},
                       "ground": {"builtin": "plane"},
                       "exact": {"builtin": "sphere", "exact": True}},
            "materials": {"a": {"shader": "phong", "color": [0.9, 0.3, 0.2]},
                          "b": {"shader": "constant", "color": [0.2, 0.5, 0.9]},
                          "c": {"shader": "lambert", "color": [0.5, 0.5, 0.5]}},
            "objects": [
                {"name": "box", "mesh": "box", "material": "b",
                 "transform": [{"translate": [-0.3, 0, 1.5]}, {"scale": 0.7}]},
                {"name": "ball", "mesh": "ball", "material": "a",
                 "transform": [{"translate": [0.5, 0.2, -0.5]}, {"scale": 1.2}]},
                {"name": "orb", "mesh": "exact", "material": "a",
                 "transform": [{"translate": [-1.6, 0.6, -1]}, {"scale": [0.8, 0.6, 0.7]}]},
                {"name": "ground", "mesh": "ground", "material": "c",
                 "transform": [{"translate": [0, -1.3, 0]}, {"scale": 8}]}],
            "render": {"sizes": ["320x240"], **render}}


@pytest.mark.gl
@pytest.mark.parametrize("render", [{}, {"msaa": 4}, {"supersample": 2},
                                    {"precision": "float32"}])
def test_correct_frames_are_judged_and_pass(gpu: Any, tmp_path: Path,
                                            render: dict[str, Any]) -> None:
    check = spots(gpu, two_bodies(**render), ["320x240", "97x203", "1280x720"], tmp_path)
    assert check.failures == [], [str(f) for f in check.failures]
    for z, sp in check.spots.items():
        # (with MSAA fewer pixels, each with a ray per sample)
        least = 60 if render.get("msaa") else 150
        assert sp["judged"] >= 0.8 * sp["cast"] and sp["cast"] >= least, (z, sp)


@pytest.mark.gl
@pytest.mark.parametrize("name", sorted(p.name for p in SCENES.glob("*.json")))
def test_the_shipped_scenes_pass_their_spot_checks(gpu: Any, name: str) -> None:
    r = SceneRenderer(gpu, api.load(SCENES / name))
    from batchrender.frame_check import FrameChecker

    check = FrameChecker(r.scene)
    try:
        for w, h in ((64, 48), (640, 480), (1080, 1920)):
            frame = r.render(w, h, capture=True)
            assert frame.capture is not None
            _, sp = check.measure(frame.capture, frame.supersample)
            assert sp is not None and sp.wrong == 0, (w, h, sp)
            assert sp.judged >= 0.5 * sp.cast, (w, h, sp)
    finally:
        r.close()


def custom_scene(folder: Path) -> dict[str, Any]:
    # a course-style fragment shader of our own: flat colour, discarding a checkerboard
    (folder / "holes.frag").write_text(
        "#version 330 core\nuniform vec3 color;\nout vec4 outColor;\n"
        "void main() {\n    if (mod(floor(gl_FragCoord.x / 4.0) + floor(gl_FragCoord.y / 4.0),"
        " 2.0) > 0.5) discard;\n    outColor = vec4(color, 1.0);\n}\n")
    (folder / "plain.vert").write_text(
        "#version 330 core\nlayout(location = 0) in vec3 position;\nuniform mat4 modelMatrix;\n"
        "uniform mat4 viewMatrix;\nuniform mat4 projectionMatrix;\nvoid main() {\n"
        "    gl_Position = projectionMatrix * viewMatrix * modelMatrix * vec4(position, 1.0);\n}\n")
    d = two_bodies()
    d["materials"]["own"] = {"shader": {"vertex": "plain.vert", "fragment": "holes.frag"},
                             "color": [0.9, 0.9, 0.1]}
    d["objects"][0]["material"] = "own"
    return d


@pytest.mark.gl
def test_a_scenes_own_fragment_shader_is_not_judged_where_it_draws(gpu: Any,
                                                                  tmp_path: Path) -> None:
    tmp_path.mkdir(exist_ok=True)
    d = custom_scene(tmp_path)
    check = spots(gpu, d, ["320x240", "640x480"], tmp_path)
    assert check.failures == [], [str(f) for f in check.failures]
    assert all(sp["judged"] > 50 for sp in check.spots.values())


# ---- mistakes after gl_Position --------------------------------------------------------------
@contextmanager
def patched_sources(gpu: Any, edit: Callable[[str, Path], str]) -> Iterator[None]:
    """Every program built meanwhile has its sources passed through ``edit(text, file)``;
    the context's programs are released before and after (none cached across)."""
    original = programs.expand

    def expand(path: Path, *args: Any, **kw: Any) -> Source:
        src = original(path, *args, **kw)
        return Source(edit(src.text, path), src.files, src.stage)

    gpu.release_resources()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(programs, "expand", expand)
        yield
    gpu.release_resources()


def after_main(code: str) -> Callable[[str, Path], str]:
    """Insert ``code`` at the start of every built-in fragment shader's main()."""
    def edit(text: str, path: Path) -> str:
        if path.suffix == ".frag" and path.name != "id.frag":
            return text.replace("void main() {", "void main() {\n" + code, 1)
        return text
    return edit


def caught(check: Any, names: set[str] | None = None) -> list[str]:
    pix = [str(f) for f in check.failures if f.measure == PIXEL]
    assert pix, [str(f) for f in check.failures]
    assert not [f for f in check.failures if f.measure != PIXEL], "gl_Position is right"
    if names is not None:
        assert names & {f.object for f in check.failures if f.measure == PIXEL}
    return pix


@pytest.mark.gl
def test_a_dropped_triangle_is_caught(gpu: Any, tmp_path: Path) -> None:
    # the first triangle of every draw lost (the ground's first half, a face of the cube)
    with patched_sources(gpu, after_main("if (gl_PrimitiveID == 0) discard;")):
        check = spots(gpu, two_bodies(), ["320x240", "640x480"], tmp_path)
    caught(check, {"ground", "box", "background"})


@pytest.mark.gl
def test_fragments_discarded_in_bands_are_caught(gpu: Any, tmp_path: Path) -> None:
    with patched_sources(gpu, after_main(
            "if (mod(floor(gl_FragCoord.y), 32.0) < 4.0) discard;")):
        check = spots(gpu, two_bodies(msaa=4), ["320x240", "200x300"], tmp_path)
    caught(check)
    assert len({f.size_a for f in check.failures}) == 2


@pytest.mark.gl
def test_the_analytic_spheres_outline_cut_inwards_is_caught(gpu: Any, tmp_path: Path) -> None:
    def shrink(text: str, path: Path) -> str:
        return text.replace("const float MARGIN = 0.01;", "const float MARGIN = -0.05;")

    d = two_bodies()
    with patched_sources(gpu, shrink):
        check = spots(gpu, d, ["320x240", "640x480", "97x203"], tmp_path)
    failures = caught(check, {"orb"})
    assert any("ray cast puts orb there" in f for f in failures), failures


@pytest.mark.gl
def test_near_and_far_swapped_are_caught(gpu: Any, tmp_path: Path) -> None:
    true_set_frame = Camera.set_frame

    def swapped(self: Any, width: int, height: int) -> None:
        # the depth row with near and far exchanged (x, y and w rows unchanged):
        # standard −(f+n)/(f−n), −2fn/(f−n) → its negation; reversed Z n/(f−n), fn/(f−n) →
        # f/(n−f), fn/(n−f)
        true_set_frame(self, width, height)
        p = self.projection.copy()
        n, f = self.near, self.far
        if gpu.reversed_z:
            p[2, 2], p[2, 3] = f / (n - f), f * n / (n - f)
        else:
            p[2] = -p[2]
        self.projection = p
        for cb in self._subscribers:
            cb(self)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Camera, "set_frame", swapped)
        check = spots(gpu, two_bodies(), ["320x240"], tmp_path)
    # x and y rows do not depend on near and far: gl_Position's x/w, y/w are right
    caught(check, {"box", "ball", "orb"})


@pytest.mark.gl
def test_a_reversed_depth_test_is_caught(gpu: Any, tmp_path: Path) -> None:
    from batchrender.gl.resources import Gpu

    true_begin = Gpu.begin_pass

    def reversed_test(self: Any, fbo: Any, rgba: Any) -> None:
        true_begin(self, fbo, rgba)
        self.ctx.depth_func = "<" if self.reversed_z else ">"
        fbo.clear(color=rgba, depth=1.0 if self.reversed_z else 0.0)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Gpu, "begin_pass", reversed_test)
        check = spots(gpu, two_bodies(), ["320x240"], tmp_path)
    caught(check, {"box", "ball"})


@pytest.mark.gl
def test_the_pane_llvmpipe_draws_half_of_is_caught(gpu: Any, tmp_path: Path) -> None:
    # issue 22: a pane of half-size 1000 facing the eye 1e-4 in front of it (near 1e-5)
    # must fill every frame; at 480x640 llvmpipe loses one of its two triangles. The
    # projection of its corners is right (they are far outside the frame), the picture
    # is not: a true failure, of the renderer
    d = {"version": 1,
         "camera": {"eye": [0, 0, 0], "target": [0, 0, -1], "up": [0, 1, 0], "fov_y": 60,
                    "near": 1e-5, "far": 100},
         "lights": [{"position": [1, 2, 3]}], "meshes": {"sheet": {"builtin": "plane"}},
         "materials": {"m": {"shader": "lambert", "color": [0.8, 0.8, 0.8]}},
         "objects": [{"name": "pane", "mesh": "sheet", "material": "m",
                      "transform": [{"translate": [0, 0, -1e-4]},
                                    {"rotate": {"angle": 90, "axis": [1, 0, 0]}},
                                    {"scale": 1000}]}],
         "render": {"sizes": ["480x640"]}}
    check = spots(gpu, d, ["480x640", "64x48", "640x480"], tmp_path)
    assert check.spots["480x640"]["judged"] > 0
    frame = api.render(d, [(480, 640)], gpu=gpu)[0]
    lost = bool((frame.rgb.reshape(-1, 3) == np.asarray(frame.rgb[0, 0])).all(axis=1).any()
                and len(np.unique(frame.rgb.reshape(-1, 3), axis=0)) > 1)
    if not lost:
        pytest.skip("this driver draws the whole pane")
    (f,) = [f for f in check.failures if f.size_a == "480x640"]
    assert f.measure == PIXEL and f.object == "pane" and "shows the background" in str(f)
