"""The resolution check: every vertex the colour pass drew lands where the geometry puts it.

- ``expectation.expected`` against a second implementation (pyglm's lookAt, glm's
  perspective and glm's model transforms, as a P·V·M chain plus the viewport transform), a
  case worked out by hand, and the documented ``up`` ∥ forward fallback;
- on real GL: the shipped scenes at sizes from 1x1 to 4096x2160 pass; the old check's false
  positives and other awkward but correct frames pass;
- the classic projection and viewport mistakes, patched into the renderer
  (tests/check_scenes.py), are each caught at every size they change, naming every body;
- stale frames in an output folder are refused; shards merged in one folder give the
  verdicts of one run; reports hold no NaN or infinity.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from check_scenes import (
    COLOR_ONLY,
    MUTATIONS,
    Scene,
    bodies,
    changes,
    false_positives,
    mutated,
    sample_scenes,
    scene,
    strict_json,
    write_scenes,
)
from conftest import HANG_S, ROOT, SCENES, scene_dict
from hypothesis import given, settings
from hypothesis import strategies as st
from pyglm import glm
from reference import world_matrices

from batchrender import api, cli
from batchrender.batch import run_batch
from batchrender.errors import LimitExceeded
from batchrender.expectation import basis, expected
from batchrender.frame_check import BodyMeasure, FrameChecker
from batchrender.outdir import gather
from batchrender.records import EXTENT, PIXEL, POSITION, BatchResult, SceneRecord
from batchrender.render import SceneRenderer
from batchrender.resolution_check import check_scenes, evaluate
from batchrender.scene import Camera

SHIPPED = sorted(p.name for p in SCENES.glob("*.json"))


def cam(eye: Any, target: Any, up: Any = (0, 1, 0), fov_y: float = 60.0) -> Camera:
    return Camera(eye=tuple(eye), target=tuple(target), up=tuple(up), fov_y=fov_y,
                  near=0.1, far=100.0)


def where(camera: Camera, points: Any, width: int, height: int,
          world: np.ndarray | None = None, eye_relative: bool = True) -> Any:
    return expected(basis(camera), np.eye(4) if world is None else world,
                    np.asarray(points, np.float32), width, height, eye_relative=eye_relative)


# ---- the expectation, by hand ----------------------------------------------------------------
def test_expected_worked_out_by_hand() -> None:
    # eye E = (0, 0, 5) looking at the origin, up (0, 1, 0), fov_y 90°, a 2 × 2 frame.
    #   f = (0, 0, −1);  s = f × up = (0·0 − (−1)·1, (−1)·0 − 0·0, 0·1 − 0·0) = (1, 0, 0);
    #   u = s × f = (0·(−1) − 0·0, 0·0 − 1·(−1), 1·0 − 0·0) = (0, 1, 0);
    #   c = 1 / tan(45°) = 1, aspect 2/2 = 1.
    # p = (1, 0, 0): d = p − E = (1, 0, −5), depth w = f·d = 5, s·d = 1, u·d = 0:
    #   x_ndc = c·1 / (1·5) = 1/5, y_ndc = 0  →  X = (1/5 + 1)·2/2 = 1 + 1/5 = 1.2, Y = 1.
    # p = (0, 1, 0): likewise (1, 1.2).  p = (1, 1, 4): d = (1, 1, −1), w = 1, ndc (1, 1):
    #   the top-right corner (2, 2).  p = (−2, 0, −5): d = (−2, 0, −10), w = 10,
    #   x_ndc = −0.2 → X = 0.8.  p = (0, 0, 6): d = (0, 0, 1), w = −1: behind the eye.
    c = cam((0, 0, 5), (0, 0, 0), fov_y=90.0)
    pts = [(1, 0, 0), (0, 1, 0), (1, 1, 4), (-2, 0, -5), (0, 0, 0)]
    e = where(c, pts, 2, 2)
    assert e.window == pytest.approx(np.array(
        [(1.2, 1.0), (1.0, 1.2), (2.0, 2.0), (0.8, 1.0), (1.0, 1.0)]), abs=1e-12)
    assert e.depth == pytest.approx([5, 5, 1, 10, 5], abs=1e-12)
    assert where(c, [(0, 0, 6)], 2, 2).depth == pytest.approx([-1.0])
    # a 4 × 2 frame (aspect 2): x_ndc = 1/5 / 2 = 0.1 → X = 1.1 · 4/2 = 2.2; y unchanged
    assert where(c, [(1, 0, 0), (0, 1, 0)], 4, 2).window == pytest.approx(
        np.array([(2.2, 1.0), (2.0, 1.2)]), abs=1e-12)
    # fov_y 60°: c = 1/tan(30°) = √3, so x_ndc = √3/5 and X = 1 + √3/5 on the 2 × 2 frame
    e60 = where(cam((0, 0, 5), (0, 0, 0), fov_y=60.0), [(1, 0, 0)], 2, 2)
    assert e60.window[0] == pytest.approx((1 + math.sqrt(3) / 5, 1.0), abs=1e-12)
    # the slack is never below 1e-3 px (and here, float32 rounding of numbers ~5, that floor)
    assert e.slack == pytest.approx([1e-3] * 5)
    # the float32 ("naive") mode differs only in its slack
    naive = where(c, pts, 2, 2, eye_relative=False)
    assert np.array_equal(naive.window, e.window) and (naive.slack >= 1e-3).all()


# ---- the expectation against pyglm --------------------------------------------------------------
def dperspective(fov_y_deg: float, aspect: float, near: float, far: float) -> Any:
    """glm::perspective (perspectiveRH_NO) in double precision: pyglm's own returns float32
    only, so its layout is written out here and held to pyglm's to float32 precision by
    :func:`test_double_perspective_is_glms`. glm indexes ``m[column, row]``."""
    t = math.tan(math.radians(fov_y_deg) / 2.0)
    m = glm.dmat4(0.0)
    m[0, 0] = 1.0 / (aspect * t)
    m[1, 1] = 1.0 / t
    m[2, 2] = -(far + near) / (far - near)
    m[2, 3] = -1.0
    m[3, 2] = -(2.0 * far * near) / (far - near)
    return m


def as_numpy(m: Any) -> np.ndarray:
    """A glm matrix in math order (rows), checked on a translation."""
    a = np.array(m, np.float64)
    probe = np.array(glm.translate(glm.dmat4(1.0), glm.dvec3(1, 2, 3)), np.float64)
    assert probe[:3, 3].tolist() == [1, 2, 3]  # numpy's view of a glm matrix: math order
    return a


@settings(max_examples=40, deadline=None)
@given(st.floats(1.0, 179.0), st.floats(0.01, 100.0), st.floats(1e-4, 10.0),
       st.floats(2.0, 1e5))
def test_double_perspective_is_glms(fov: float, aspect: float, near: float,
                                    ratio: float) -> None:
    far = near * ratio
    ours = as_numpy(dperspective(fov, aspect, near, far))
    theirs = as_numpy(glm.perspective(math.radians(fov), aspect, near, far))
    # float32: a few ulps (far − near rounds too; the depth row is not what is compared)
    assert ours == pytest.approx(theirs, rel=1e-5, abs=1e-30)
    assert np.count_nonzero(ours) == 5


def vec(lo: float, hi: float) -> st.SearchStrategy[tuple[float, float, float]]:
    f = st.floats(lo, hi, allow_nan=False)
    return st.tuples(f, f, f)


@st.composite
def cameras(draw: st.DrawFn) -> dict[str, Any]:
    eye = np.array(draw(vec(-20, 20)))
    target = np.array(draw(vec(-5, 5)))
    if np.linalg.norm(target - eye) < 0.5:
        target = eye + np.array([0.0, 0.0, -1.0])
    f = (target - eye) / np.linalg.norm(target - eye)
    up = np.array(draw(vec(-1, 1)))
    if np.linalg.norm(np.cross(f, up)) < 1e-3 * max(np.linalg.norm(up), 1e-3):
        up = np.eye(3)[int(np.argmin(np.abs(f)))]  # at least 54° from f
    return {"eye": eye, "target": target, "up": up, "fov": draw(st.floats(1.0, 170.0)),
            "w": draw(st.integers(1, 4096)), "h": draw(st.integers(1, 4096))}


@st.composite
def models(draw: st.DrawFn) -> Any:
    """glm.translate · glm.rotate · glm.scale (the course's order), in double precision."""
    t = draw(vec(-5, 5))
    axis = draw(vec(-1, 1))
    if max(abs(a) for a in axis) < 0.1:
        axis = (0.0, 0.0, 1.0)
    angle = draw(st.floats(-360, 360))
    s = [m * sg for m, sg in zip(draw(vec(0.1, 3.0)), draw(st.tuples(*[st.sampled_from(
        [-1, 1])] * 3)), strict=True)]
    one = glm.dmat4(1.0)
    return (glm.translate(one, glm.dvec3(*t)) * glm.rotate(one, math.radians(angle),
                                                             glm.dvec3(*axis))
            * glm.scale(one, glm.dvec3(*s)))


@settings(max_examples=150, deadline=None)
@given(cameras(), models(), st.lists(vec(-1, 1), min_size=1, max_size=8), st.booleans())
def test_expected_agrees_with_glm(c: dict[str, Any], model: Any, pts: list[Any],
                                  relative: bool) -> None:
    w, h = c["w"], c["h"]
    p32 = np.array(pts, np.float32)
    view = glm.lookAt(glm.dvec3(*c["eye"]), glm.dvec3(*c["target"]), glm.dvec3(*c["up"]))
    pv = dperspective(c["fov"], w / h, 0.1, 100.0) * view * model
    camera = cam(c["eye"], c["target"], c["up"], c["fov"])
    e = expected(basis(camera), as_numpy(model), p32, w, h, eye_relative=relative)
    for k, p in enumerate(p32.astype(np.float64)):
        clip = pv * glm.dvec4(*p, 1.0)
        dist = float(np.linalg.norm(as_numpy(model)[:3, :3] @ p + as_numpy(model)[:3, 3]
                                    - c["eye"]))
        # both subtract the eye from numbers up to ~30: float64 leaves ~1e-14 absolute
        size = dist + float(np.linalg.norm(c["eye"])) + 10.0
        assert e.depth[k] == pytest.approx(clip.w, rel=1e-9, abs=1e-12 * size)
        if clip.w <= max(1e-3 * dist, 0.01):
            continue  # behind the eye or nearly in its plane: no window position to compare
        x = (clip.x / clip.w + 1.0) * w / 2.0  # glViewport(0, 0, w, h)
        y = (clip.y / clip.w + 1.0) * h / 2.0
        scale = abs(x) + abs(y) + w + h
        assert abs(e.window[k, 0] - x) <= 1e-9 * scale, (k, e.window[k], (x, y))
        assert abs(e.window[k, 1] - y) <= 1e-9 * scale, (k, e.window[k], (x, y))
        assert math.isfinite(e.slack[k]) and e.slack[k] >= 1e-3


@pytest.mark.parametrize(("eye", "target", "up", "axis"), [
    # straight down −y with up +y: |f| = (0, 1, 0), x and z tie, x first
    ((0, 5, 0), (0, 0, 0), (0, 1, 0), (1, 0, 0)),
    ((0, 5, 0), (0, 0, 0), (0, -3, 0), (1, 0, 0)),  # antiparallel up: parallel too
    ((1, 2, -4), (1, 2, 3), (0, 0, 2), (1, 0, 0)),  # along +z: x and y tie, x first
    ((0, 0, 0), (3, 3, 0), (1, 1, 0), (0, 0, 1)),  # along (1, 1, 0): z the least aligned
    ((0, 0, 0), (-1, 2, -3), (2, -4, 6), (1, 0, 0)),  # |f| ∝ (1, 2, 3): x
    ((0, 0, 0), (-3, 1, 2), (3, -1, -2), (0, 1, 0)),  # |f| ∝ (3, 1, 2): y
    ((0, 0, 0), (1e-13, 4, 0), (0, 1, 0), (0, 0, 1)),  # parallel within 1e-9: z by a hair
    ((0, 5, 0), (0, 0, 0), (-1e-6, 1, 0), (-1e-6, 1, 0)),  # 1e-6 off: kept (right = −z)
])
def test_up_parallel_to_the_view_falls_back_to_the_least_aligned_axis(
        eye: Any, target: Any, up: Any, axis: Any) -> None:
    # docs/scene-format.md: when up ∥ the view, "the world axis least aligned with the view
    # direction (x before y before z on ties) replaces it"; glm.lookAt with that axis as up
    # is the second implementation
    rng = np.random.default_rng(7)
    pts = (np.asarray(target, np.float64) + rng.uniform(-1, 1, (20, 3))).astype(np.float32)
    e = where(cam(eye, target, up), pts, 64, 48)
    view = glm.lookAt(glm.dvec3(*eye), glm.dvec3(*target), glm.dvec3(*axis))
    pv = dperspective(60.0, 64 / 48, 0.1, 100.0) * view
    for k, p in enumerate(pts.astype(np.float64)):
        clip = pv * glm.dvec4(*p, 1.0)
        if clip.w > 1e-3:
            want = ((clip.x / clip.w + 1) * 32, (clip.y / clip.w + 1) * 24)
            assert e.window[k] == pytest.approx(want, rel=1e-9, abs=1e-9 * 64)


def test_looking_straight_down_puts_plus_x_at_the_top() -> None:
    # docs/scene-format.md: "looking straight down -y with up (0, 1, 0) therefore puts +x at
    # the top of the image": f = (0, −1, 0), s = f × x̂ = (0, 0, 1), u = s × f = (1, 0, 0)
    e = where(cam((0, 5, 0), (0, 0, 0)), [(1, 0, 0), (0, 0, 1)], 64, 48)
    # fov 60°: c = √3, depth 5: (1, 0, 0) at y_ndc = √3/5, (0, 0, 1) at x_ndc = √3/5 / (4/3)
    k = math.sqrt(3) / 5
    assert e.window == pytest.approx(np.array([(32, (1 + k) * 24), ((1 + k * 0.75) * 32, 24)]),
                                     abs=1e-9)


# ---- evaluate over measures made by hand ---------------------------------------------------------
def measure(index: int, name: str, extent: Any, *, slack: float = 1e-3, worst: float = 0.5,
            vertices: int = 10, note: str = "") -> BodyMeasure:
    return BodyMeasure(index, name, vertices, worst * slack, slack, worst,
                       None if extent is None else tuple(extent), True,
                       (1.0, 2.0), (1.0, 2.0 + worst * slack), note,
                       extent_slack_px=slack)


def test_extents_agree_within_the_two_frames_allowances() -> None:
    # each drawn vertex is within its allowance (px) of the exact position, whose extent in
    # units of H is the same at every size: an edge moves by at most the largest allowance
    # among the extent's vertices, so two frames' extents may differ by
    # slack_a / H_a + slack_b / H_b = 1e-3/48 + 2e-3/480 = 2.5e-5 H, and no more
    tol = 1e-3 / 48 + 2e-3 / 480
    base = (-0.2, -0.1, 0.15, 0.3)

    def frames(dx1: float) -> dict[str, list[BodyMeasure]]:
        moved = (base[0], base[1], base[2] + dx1, base[3])
        return {"64x48": [measure(0, "a", base), measure(1, "b", (0, 0, 0.1, 0.1))],
                "640x480": [measure(0, "a", moved, slack=2e-3),
                            measure(1, "b", (0, 0, 0.1, 0.1), slack=2e-3)]}

    ok = evaluate("s", frames(0.9 * tol))
    assert ok.failures == [] and ok.compared == ["a", "b"] and ok.status == "passed"
    assert ok.agreement["a"]["x1"]["tolerance"] == pytest.approx(tol, rel=1e-12)
    assert ok.agreement["a"]["x1"]["difference"] == pytest.approx(0.9 * tol, rel=1e-9)
    bad = evaluate("s", frames(1.1 * tol))
    (f,) = bad.failures
    assert (f.object, f.measure, f.detail, f.size_a, f.size_b) == ("a", EXTENT, "x1", "64x48",
                                                                   "640x480")
    assert (f.value_a, f.value_b) == pytest.approx((0.15, 0.15 + 1.1 * tol))
    assert f.tolerance == pytest.approx(tol) and f.severity == pytest.approx(1.1)
    assert bad.status == "failed" and "extent x1" in str(f) and "a" in str(f)


def test_evaluate_position_failures_and_exclusions() -> None:
    by_size = {
        "64x48": [measure(0, "ball", (0, 0, 0.1, 0.1), worst=3.0),  # drawn wrong here
                  measure(1, "ball", (0.2, 0, 0.3, 0.1)),  # a second "ball": told apart
                  measure(2, "gone", None, worst=0.0, vertices=0, note="wholly behind the eye")],
        "32x24": [measure(0, "ball", (0, 0, 0.1, 0.1)), measure(1, "ball", (0.2, 0, 0.3, 0.1)),
                  measure(2, "gone", None, worst=0.0, vertices=0, note="wholly behind the eye")],
    }
    c = evaluate("s", by_size)
    (f,) = c.failures
    assert (f.object, f.measure, f.size_a, f.size_b) == ("ball#0", POSITION, "64x48", "64x48")
    assert f.value_a == pytest.approx(3e-3) and f.tolerance == pytest.approx(1e-3)
    assert "(1.00, 2.00)" in str(f) and "(1.00, 2.00)" in f.detail and "ball#0" in str(f)
    assert c.measured == ["ball#0", "ball#1"] and c.excluded == {"gone": "wholly behind the eye"}
    # a body drawn wrong at one size has no extent to compare there: only ball#1 is compared
    assert c.compared == ["ball#1"]
    assert c.positions["ball#0"]["64x48"]["ok"] is False
    assert c.positions["ball#0"]["32x24"]["ok"] is True
    # one size alone: the frame check still fails it, nothing is compared across sizes
    one = evaluate("s", {"64x48": by_size["64x48"]})
    assert [x.object for x in one.failures] == ["ball#0"] and one.compared == []


# ---- on GL: correct frames pass ------------------------------------------------------------------
def in_front(d: Scene, r: Any) -> dict[str, int]:
    """Per drawn node, how many of its mesh's vertices lie in front of the eye (view depth
    f·(p − eye) > 0), with world matrices composed by tests/reference.py (not batchrender)
    and the camera taken from the JSON."""
    worlds = world_matrices(d)
    eye = np.asarray(d["camera"]["eye"], np.float64)
    f = np.asarray(d["camera"]["target"], np.float64) - eye
    f /= np.linalg.norm(f)
    out = {}
    for it in r.items:
        p = it.mesh.vertices[:, :3].astype(np.float64)
        wm = worlds[it.index]
        out[it.name] = int(np.count_nonzero((p @ wm[:3, :3].T + wm[:3, 3] - eye) @ f > 0))
    return out


def size_of(z: str) -> tuple[int, int]:
    w, h = z.split("x")
    return int(w), int(h)


@pytest.mark.gl
@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scenes_land_where_the_geometry_says(gpu: Any, name: str) -> None:
    r = api.load(SCENES / name)
    names = bodies(scene_dict(name))
    front = in_front(scene_dict(name), r)
    renderer = SceneRenderer(gpu, r)
    checker = FrameChecker(r)
    by_size: dict[str, Any] = {}
    sizes = ["1x1", "16x16", "7x3", "3x7", *r.scene.render.sizes, "4096x2160"]
    try:
        for z in sizes:
            w, h = size_of(z)
            try:
                renderer.check_size(w, h)
            except LimitExceeded:
                assert z == "4096x2160"  # only the largest may exceed a context's limits
                continue
            frame = renderer.render(w, h, capture=True)
            assert gpu.ctx.error == "GL_NO_ERROR", (z, gpu.ctx.error)
            cap = frame.capture
            assert cap is not None and cap.skipped == ()
            k = frame.supersample
            assert (cap.width, cap.height) == (w * k, h * k)
            assert all(d.viewport == (0, 0, w * k, h * k) for d in cap.draws)
            measures = checker(cap, k)
            assert [m.name for m in measures] == names
            for m in measures:
                assert m.ok, (z, m)
                # every vertex in front of the eye compared (the orrery's floor reaches
                # behind it: 3 of its 6)
                assert m.vertices == front[m.name] > 0 and m.note == "", (z, m)
                # the float32 allowance stays far below a half-pixel shift
                assert 1e-3 <= m.slack_px < 0.1, (z, m)
            by_size[z] = measures
    finally:
        renderer.close()
    assert gpu.ctx.error == "GL_NO_ERROR"
    check = evaluate(name, by_size)
    assert check.failures == [], [str(f) for f in check.failures]
    assert check.measured == names and check.compared == names
    assert set(check.sizes) == set(by_size)


def strict_outputs(out: Path) -> dict[str, Any]:
    """report.json and every frame record under ``out``, parsed strictly (no NaN/inf)."""
    for f in out.glob("*/*.json"):
        strict_json(f)
    report: dict[str, Any] = strict_json(out / "report.json")
    return report


def batch(gpu: Any, folder: Path, scenes: dict[str, Scene], **kw: Any) -> BatchResult:
    files = write_scenes(folder, scenes)
    result = run_batch(files, folder / "out", gpu=gpu, **kw)
    assert gpu.ctx.error == "GL_NO_ERROR"
    strict_outputs(folder / "out")
    return result


def checks(result: BatchResult | list[SceneRecord]) -> dict[str, Any]:
    recs = result.scenes if isinstance(result, BatchResult) else result
    return {s.scene: s.check for s in recs}


@pytest.mark.gl
def test_the_old_false_positives_and_awkward_frames_pass(gpu: Any, tmp_path: Path) -> None:
    scenes = false_positives()
    result = batch(gpu, tmp_path, scenes)
    for rec in result.scenes:
        d = scenes[rec.scene]
        c = rec.check
        front = in_front(d, api.load(d, tmp_path))
        for fr in rec.frames:
            assert fr.bodies is not None
            assert {b.name: b.vertices for b in fr.bodies} == front, (rec.scene, fr.size)
        assert rec.status == "ok" and c is not None, (rec.scene, rec.error)
        assert c.failures == [], [str(f) for f in c.failures]
        assert c.status == "passed" and c.measured == bodies(d), (rec.scene, c.excluded)
        sizes = d["render"]["sizes"]
        for b in bodies(d):
            assert set(c.positions[b]) == set(sizes) and all(
                v["ok"] for v in c.positions[b].values())
        if len(sizes) > 1:  # every body's extent compared across sizes, and agreeing
            assert c.compared == bodies(d)
    assert result.ok


# ---- mutations are caught ------------------------------------------------------------------------
MULTI = ["16x16", "64x48", "48x64", "80x36"]


def shipped_copies(folder: Path, sizes: dict[str, list[str]]) -> list[Path]:
    """The shipped scenes (name → sizes) copied into ``folder`` with their meshes, each
    rendered at the sizes given instead of its own (``name`` may add a suffix to the
    shipped stem: ``lecture_2_wrong_side-one``)."""
    if not (folder / "models").exists():
        shutil.copytree(SCENES / "models", folder / "models")
    files = []
    for name, zs in sizes.items():
        d = scene_dict(name.split("-")[0] + ".json")
        d["render"]["sizes"] = zs
        f = folder / f"{name}.json"
        f.write_text(json.dumps(d))
        files.append(f)
    return files


@pytest.fixture(scope="module")
def mutation_batch(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[Path],
                                                                        dict[str, Scene]]:
    """The shipped scenes and the sample at MULTI, and two one-size scenes."""
    folder = tmp_path_factory.mktemp("mutations")
    shipped = {p.removesuffix(".json"): MULTI for p in SHIPPED}
    shipped["lecture_2_wrong_side-one"] = ["48x64"]
    files = shipped_copies(folder, shipped)
    samples = sample_scenes(MULTI)
    samples["sample0-one"] = sample_scenes(["16x16"])["sample0"]
    files += write_scenes(folder, samples)
    wanted = {f.stem: json.loads(f.read_text()) for f in files}
    return files, wanted


@pytest.mark.gl
def test_the_mutation_batch_passes_unmutated(gpu: Any, tmp_path: Path,
                                             mutation_batch: Any) -> None:
    files, wanted = mutation_batch
    result = run_batch(files, tmp_path / "out", gpu=gpu)
    strict_outputs(tmp_path / "out")
    assert result.ok, [str(f) for c in checks(result).values() for f in c.failures]
    for name, c in checks(result).items():
        assert c.measured == bodies(wanted[name]), (name, c.excluded)


@pytest.mark.gl
@pytest.mark.parametrize("mutation", MUTATIONS)
def test_a_mutation_is_caught_at_every_size_it_changes(gpu: Any, tmp_path: Path,
                                                       mutation_batch: Any,
                                                       mutation: str) -> None:
    files, wanted = mutation_batch
    with mutated(mutation):
        result = run_batch(files, tmp_path / "out", gpu=gpu)
    assert gpu.ctx.error == "GL_NO_ERROR"
    strict_outputs(tmp_path / "out")
    assert not result.ok
    for rec in result.scenes:
        d, c = wanted[rec.scene], rec.check
        assert rec.status == "ok" and c is not None, (rec.scene, rec.error)
        names = set(bodies(d))
        sizes = d["render"]["sizes"]
        for z in sizes:
            at = c.failed_at(z)
            if not changes(mutation, z, sizes[0]):
                assert at == [], (rec.scene, z, [str(f) for f in at])
                continue
            pos = [f for f in at if f.measure == POSITION]
            assert {f.object for f in pos} == names, (rec.scene, z, [str(f) for f in at])
            k = d["render"].get("supersample", 1)
            for f in pos:
                assert (f.size_a, f.size_b) == (z, z) and f.severity > 1
                if mutation == "half-pixel":  # every vertex moved by half a drawn pixel
                    assert f.value_a == pytest.approx(0.5 / k, abs=1e-3), str(f)
                text = str(f)
                assert rec.scene in text and f.object in text and z in text, text
        assert c.status == ("failed" if any(changes(mutation, z, sizes[0]) for z in sizes)
                            else "passed"), (rec.scene, mutation)
    # one size alone catches every mutation but the viewport stuck at the first size
    one = checks(result)["lecture_2_wrong_side-one"]
    assert one.status == ("passed" if mutation == "viewport-first-size" else "failed")


@pytest.mark.gl
def test_a_colour_pass_only_mistake_is_caught_while_the_id_pass_is_right(gpu: Any) -> None:
    r = api.load(SCENES / "lecture_1_four_spheres.json")

    def frame() -> tuple[Any, Any, Any]:
        renderer = SceneRenderer(gpu, r)
        try:
            f = renderer.render(48, 48, ids=True, capture=True)
            return f.ids, f.rgb.copy(), FrameChecker(r)(f.capture)
        finally:
            renderer.close()

    ids, rgb, good = frame()
    with mutated(COLOR_ONLY):
        ids_bad, rgb_bad, bad = frame()
    assert np.array_equal(ids, ids_bad)  # the id pass is untouched
    assert not np.array_equal(rgb, rgb_bad)  # the colour is not
    assert all(m.ok for m in good)
    assert [m.name for m in bad if not m.ok] == bodies(
        scene_dict("lecture_1_four_spheres.json"))


# ---- the 1x1 frame, stale records, shards, strict reports ------------------------------------
@pytest.mark.gl
def test_a_1x1_size_does_not_silence_a_wrong_aspect(gpu: Any, tmp_path: Path) -> None:
    sizes = ["1x1", "640x480", "1920x1080"]
    files = shipped_copies(tmp_path, {"lecture_1_four_spheres": sizes})
    names = set(bodies(scene_dict("lecture_1_four_spheres.json")))
    with mutated("aspect-4:3"):
        result = run_batch(files, tmp_path / "out", gpu=gpu)
    strict_outputs(tmp_path / "out")
    assert not result.ok
    (c,) = checks(result).values()
    assert c.failed_at("640x480") == []  # 4:3 is right there
    for z in ("1x1", "1920x1080"):
        assert {f.object for f in c.failed_at(z) if f.measure == POSITION} == names, z
    assert all(set(c.positions[n]) == set(sizes) for n in names)


def two_versions() -> tuple[Scene, Scene]:
    first = scene({"eye": [0, 0, 6], "target": [0, 0, 0], "fov_y": 45},
                  [{"name": "ball", "mesh": "ball", "material": "shiny"},
                   {"name": "box", "mesh": "box", "material": "matte",
                    "transform": [{"translate": [1.5, 0.5, -1]}, {"scale": 0.5}]}],
                  ["64x48", "32x32"])
    second = json.loads(json.dumps(first))
    second["camera"]["eye"] = [1, 0.5, 6]
    second["render"]["sizes"] = ["64x48", "48x64"]
    return first, second


@pytest.mark.gl
def test_stale_frames_of_an_earlier_version_are_refused(gpu: Any, tmp_path: Path) -> None:
    first, second = two_versions()
    other = scene({"eye": [0, 3, 6], "target": [0, 0, 0], "fov_y": 50},
                  [{"name": "ball", "mesh": "ball", "material": "shiny"}], ["32x24", "24x32"])
    out = tmp_path / "out"
    v1, v2 = api.load(first, tmp_path).digest, api.load(second, tmp_path).digest
    assert v1 != v2
    files = write_scenes(tmp_path, {"scene": first, "other": other})
    assert run_batch(files, out, gpu=gpu).ok
    files = write_scenes(tmp_path, {"scene": second})
    assert run_batch(files, out, gpu=gpu).ok  # this run's own frames agree
    # 32x32.json is left from the first version, 64x48 and 48x64 are the second's
    recs = gather(out)
    check_scenes(recs)
    by = {r.scene: r for r in recs}
    stale = by["scene"]
    assert stale.status == "failed" and stale.check is None
    err = stale.error or ""
    assert "scene/32x32.json" in err and v1 in err and v2 in err, err
    assert "scene/64x48.json" in err or "scene/48x64.json" in err, err
    assert by["other"].status == "ok" and by["other"].check is not None
    assert by["other"].check.status == "passed"
    proc = subprocess.run([sys.executable, "-m", "batchrender", "check", str(out)],
                          capture_output=True, text=True, cwd=ROOT, timeout=HANG_S)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    report = strict_outputs(out)
    (rep,) = [s for s in report["scenes"] if s["scene"] == "scene"]
    assert rep["status"] == "failed" and "32x32.json" in rep["error"]


@pytest.mark.gl
def test_merged_shards_give_the_verdicts_of_one_run(gpu: Any, tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    # scene files named relative to tmp_path: a pair's shard hashes the path as given, so
    # the split is the same on every run
    monkeypatch.chdir(tmp_path)
    sizes = ["16x16", "64x48", "48x64", "40x30"]
    files = shipped_copies(tmp_path, {"lecture_3_models_and_shaders": sizes,
                                      "lecture_1_four_spheres-43": ["64x48", "40x30"]})
    files += write_scenes(tmp_path, {k: v for k, v in sample_scenes(sizes).items()
                                     if k in ("sample1", "sample2")})
    merged, single = tmp_path / "merged", tmp_path / "single"
    args = ["-q", *(f.name for f in files)]
    with mutated("aspect-4:3"):  # failures to compare as well as passes
        # each shard checks only its own frames: its exit code depends on its share
        assert cli.main(["--out", "merged", "--shard", "1/2", *args]) in (0, 1)
        one = len(list(merged.glob("*/*x*.json")))
        assert cli.main(["--out", "merged", "--shard", "2/2", *args]) in (0, 1)
        assert cli.main(["--out", "single", *args]) == 1
    total = len(list(single.glob("*/*x*.json")))
    assert 0 < one < total == len(list(merged.glob("*/*x*.json"))) == 4 + 2 + 2 * 4
    a, b = gather(merged), gather(single)
    check_scenes(a)
    check_scenes(b)
    got = {r.scene: r.check.as_dict() for r in a if r.check is not None}
    want = {r.scene: r.check.as_dict() for r in b if r.check is not None}
    assert got == want and len(got) == 4
    assert got["lecture_1_four_spheres-43"]["status"] == "passed"  # 4:3 frames only
    assert all(got[s]["status"] == "failed" for s in got if s != "lecture_1_four_spheres-43")
    # and the single run's own report says the same
    report = strict_outputs(single)
    assert {s["scene"]: s["check"] for s in report["scenes"]} == json.loads(json.dumps(want))
    assert cli.main(["check", "-q", str(merged)]) == 1
    assert strict_outputs(merged)


@pytest.mark.gl
def test_reports_hold_no_nan_or_infinity(gpu: Any, tmp_path: Path) -> None:
    # a projection with its sign flipped draws every vertex "behind the eye" (clip w < 0,
    # so GL draws nothing): the worst a body can be, which must still be a finite number
    from batchrender.render import Camera

    true_set_frame = Camera.set_frame

    def flipped(self: Any, width: int, height: int) -> None:
        self.aspect = 0.0
        true_set_frame(self, width, height)
        self.projection = -self.projection
        for cb in self._subscribers:
            cb(self)

    scenes = {"flip": false_positives()["eye_inside"]}
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Camera, "set_frame", flipped)
        result = batch(gpu, tmp_path, scenes)
    (c,) = checks(result).values()
    assert c.status == "failed" and {f.object for f in c.failures} == {"dome", "inner"}
    # (and the pixels where they should be show the background: the pixel spot checks)
    assert all(f.measure in (POSITION, PIXEL) and math.isfinite(f.severity)
               for f in c.failures)
    assert {f.measure for f in c.failures} == {POSITION, PIXEL}
    assert not any(f.measure == EXTENT for f in c.failures)
    report = strict_outputs(tmp_path / "out")
    text = json.dumps(report)
    assert "NaN" not in text and "Infinity" not in text
    # and the worst is a number, not a null standing in for an infinity: the report says
    # how far out each body is, and the frame records read back into the same verdict
    (rep,) = report["scenes"]
    for size_of_body in rep["check"]["positions"].values():
        for v in size_of_body.values():
            assert isinstance(v["worst"], float) and v["worst"] > 1 and not v["ok"]
    for fr in rep["frames"]:
        assert all(isinstance(b["worst"], float) for b in fr["bodies"])
    back = gather(tmp_path / "out")
    check_scenes(back)
    (again,) = back
    assert again.check is not None and again.check.as_dict() == c.as_dict()


@pytest.mark.gl
def test_bodies_beyond_the_capture_budget_are_named_not_failed(
        gpu: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    # four spheres of 2880 vertices each, a budget of 6000 vertices: the first two are
    # captured and checked, the other two are drawn but not measured, and say why
    monkeypatch.setattr(gpu, "MAX_CAPTURE_BYTES", 16 * 6000)
    r = SceneRenderer(gpu, api.load(SCENES / "lecture_1_four_spheres.json"))
    frame = r.render(64, 48, capture=True)
    assert frame.capture is not None and len(frame.capture.draws) == 2
    bodies = FrameChecker(r.scene)(frame.capture, frame.supersample)
    assert [b.name for b in bodies] == ["east", "west", "north", "south"]
    assert all(b.ok and b.vertices > 0 for b in bodies[:2])
    assert [(b.vertices, b.note) for b in bodies[2:]] == [
        (0, "beyond the frame's capture budget")] * 2
    check = evaluate("s", {"64x48": bodies})
    assert check.measured == ["east", "west"] and not check.failures
    assert set(check.excluded) == {"north", "south"}
    r.close()
    assert gpu.ctx.error == "GL_NO_ERROR"
