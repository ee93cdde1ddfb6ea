"""The resolution check's float32 bounds at the extremes (issue 22's reproductions):

- a pane a hair in front of the eye, before the near plane (nothing of it drawn), passes:
  its vertices are within float32's bound on w of the eye plane, so GL may put them on
  either side, and they are not compared;
- a body drawn behind the eye while the geometry puts it clearly in front fails with that
  reason in words, never as "drawn X px (allowed Y px)" with X below Y.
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
from batchrender.render import SceneRenderer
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
