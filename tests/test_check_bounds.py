"""The resolution check's float32 bounds at the extremes (issue 22's reproductions):

- a pane a hair in front of the eye, before the near plane (nothing of it drawn), passes:
  its vertices are within float32's bound on w of the eye plane, so GL may put them on
  either side, and they are not compared;
- a body drawn behind the eye while the geometry puts it clearly in front fails with that
  reason in words, never as "drawn X px (allowed Y px)" with X below Y;
- at a field of view of 0.01°, a projection fixed at 4:3 in a 16:9 frame is caught (the
  slack per row of the projection, docs/resolution-check.md), and the correct frame passes.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from batchrender import api
from batchrender.expectation import ROUNDINGS, basis, expected
from batchrender.frame_check import FrameChecker
from batchrender.records import POSITION
from batchrender.render import Camera, SceneRenderer
from batchrender.resolution_check import evaluate

EYE = np.array([0.3, -0.2, 0.5])
F = np.array([1.0, 2.0, 3.0]) / math.sqrt(14.0)  # the view direction: no axis of the world
S = np.cross(F, [0.0, 1.0, 0.0]) / np.linalg.norm(np.cross(F, [0.0, 1.0, 0.0]))
U = np.cross(S, F)


def pane_scene(depth: float, half: float = 1.0, near: float = 1e-5) -> dict[str, Any]:
    """A square pane of half-size ``half`` facing the eye at ``depth`` in front of it (the
    built-in plane, in xz with normal +y, turned so its normal is the view direction), and
    a ball behind it at depth 5. The view direction is no world axis, so a corner's depth
    is a sum of terms of the pane's size that cancel down to ``depth``."""
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = S * half, F, U * half
    m[:3, 3] = EYE + depth * F
    ball = EYE + 5.0 * F + 0.3 * S
    return {"version": 1,
            "camera": {"eye": EYE.tolist(), "target": (EYE + F).tolist(), "up": [0, 1, 0],
                       "fov_y": 60, "near": near, "far": 100},
            "lights": [{"position": [1, 2, 3]}],
            "meshes": {"sheet": {"builtin": "plane"}, "ball": {"builtin": "sphere"}},
            "materials": {"m": {"shader": "lambert", "color": [0.8, 0.8, 0.8]}},
            "objects": [
                {"name": "pane", "mesh": "sheet", "material": "m",
                 "transform": [{"matrix": m.tolist()}]},
                {"name": "ball", "mesh": "ball", "material": "m",
                 "transform": [{"translate": ball.tolist()}]}],
            "render": {"sizes": ["64x48", "48x64"]}}


def measures(gpu: Any, d: dict[str, Any], size: tuple[int, int]) -> list[Any]:
    r = SceneRenderer(gpu, api.load(d))
    try:
        frame = r.render(*size, capture=True)
        assert frame.capture is not None
        return FrameChecker(r.scene)(frame.capture, frame.supersample)
    finally:
        r.close()


@pytest.mark.gl
@pytest.mark.parametrize("depth", [1e-8, 1e-9, 3e-8])
def test_a_pane_a_hair_before_the_eye_passes(gpu: Any, depth: float) -> None:
    # depth/size below float32's 2⁻²⁴·64 ≈ 3.8e-6: GL's w for the pane's corners may have
    # either sign; before the near plane nothing of it is drawn either way
    d = pane_scene(depth)
    by_size = {f"{w}x{h}": measures(gpu, d, (w, h)) for w, h in ((64, 48), (48, 64))}
    check = evaluate("pane", by_size)
    assert check.failures == [], [str(f) for f in check.failures]
    assert "pane" in check.excluded and "ball" in check.measured
    assert gpu.ctx.error == "GL_NO_ERROR"


def test_the_in_front_margin_is_the_float32_bound_on_w() -> None:
    # the pane's corners at depth 1e-8 are sums of terms about 1 (|p − eye| ≈ 1.4): within
    # 64·2⁻²⁴·(a few) ≈ 1e-5 of the eye plane, so GL may draw them on either side; at
    # depth 1e-3 clear of it
    d = pane_scene(1e-8)
    r = api.load(d)
    pane = r.items[0]
    for depth, inside in ((1e-8, True), (1e-3, False)):
        world = pane.world.copy()
        world[:3, 3] = EYE + depth * F
        e = expected(basis(r.scene.camera), world, pane.mesh.vertices[:, :3], 64, 48,
                     eye_relative=True)
        assert e.depth == pytest.approx([depth] * len(e.depth), rel=1e-6)
        unit = ROUNDINGS * 2.0**-24
        assert ((e.depth_slack > 0.5 * unit) & (e.depth_slack < 4 * unit)).all()
        assert bool((np.abs(e.depth) <= e.depth_slack).all()) is inside


@pytest.mark.gl
def test_drawn_behind_the_eye_says_so(gpu: Any) -> None:
    # the ball's clip coordinates negated after the draw (x/w, y/w unchanged, w < 0): the
    # geometry puts it 5 in front, GL would draw it behind the eye
    d = pane_scene(1.0)
    r = SceneRenderer(gpu, api.load(d))
    try:
        frame = r.render(64, 48, capture=True)
    finally:
        r.close()
    cap = frame.capture
    assert cap is not None
    ball = next(dr for dr in cap.draws if dr.index == 1)
    positions = cap.positions.copy()
    positions[ball.first:ball.first + ball.count] *= -1.0
    bodies = FrameChecker(api.load(d))(replace(cap, positions=positions), frame.supersample)
    check = evaluate("s", {"64x48": bodies})
    (f,) = check.failures
    text = str(f)
    assert f.measure == POSITION and f.object == "ball" and f.severity > 1
    assert "drawn behind it" in text and "allowed" not in text, text
    assert "in front of the eye" in text and "clip w -" in text, text


def narrow(fov: float, generic: bool) -> dict[str, Any]:
    """A ball and a box 1000 in front of the eye, a few hundredths off the view axis, seen
    at ``fov``: along −z (``generic`` False) or along no axis of the world."""
    eye, f, s, u = ((EYE, F, S, U) if generic else
                    (np.array([0.0, 0.0, 1000.0]), np.array([0.0, 0.0, -1.0]),
                     np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])))
    t = math.tan(math.radians(fov) / 2) * 1000.0  # half the frame's height at the bodies
    ball = eye + 1000.0 * f + t * (0.6 * s + 0.2 * u)
    box = eye + 995.0 * f - t * (0.8 * s + 0.4 * u)
    return {"version": 1,
            "camera": {"eye": eye.tolist(), "target": (eye + f).tolist(), "up": [0, 1, 0],
                       "fov_y": fov, "near": 1, "far": 5000},
            "lights": [],
            "meshes": {"ball": {"builtin": "sphere"}, "box": {"builtin": "cube"}},
            "materials": {"m": {"shader": "constant", "color": [0.8, 0.8, 0.8]}},
            "objects": [
                {"name": "ball", "mesh": "ball", "material": "m",
                 "transform": [{"translate": ball.tolist()}, {"scale": 0.2 * t}]},
                {"name": "box", "mesh": "box", "material": "m",
                 "transform": [{"translate": box.tolist()}, {"scale": 0.1 * t}]}],
            "render": {"sizes": ["1280x720"]}}


@pytest.mark.gl
@pytest.mark.parametrize("generic", [False, True])
@pytest.mark.parametrize("fov", [0.01, 0.003, 0.001])
def test_a_4_3_aspect_is_caught_at_a_narrow_field_of_view(gpu: Any, fov: float,
                                                          generic: bool) -> None:
    d = narrow(fov, generic)
    good = evaluate("n", {"1280x720": measures(gpu, d, (1280, 720))})
    assert good.failures == [] and set(good.measured) == {"ball", "box"}
    true_set_frame = Camera.set_frame

    def four_three(self: Any, width: int, height: int) -> None:
        true_set_frame(self, width, height)
        p = self.projection.copy()
        p[0, 0] *= (width / height) / (4 / 3)
        self.projection = p
        for cb in self._subscribers:
            cb(self)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Camera, "set_frame", four_three)
        bad = measures(gpu, d, (1280, 720))
    check = evaluate("n", {"1280x720": bad})
    assert {f.object for f in check.failures} == {"ball", "box"}
    for b in bad:  # the slack a small share of the mistake: a 4:3 frame's x is 1/3 further
        ndc_x = abs(b.expected_at[0] - 640) / 640 if b.expected_at else 0.0
        assert b.slack_px < 0.6 * b.error_px and b.error_px == pytest.approx(
            ndc_x * 640 / 3, rel=0.05), b
    assert math.isfinite(check.failures[0].severity)
