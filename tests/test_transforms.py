"""batchrender.transforms against pyglm (the course's glm, from Python) and hand arithmetic."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from batchrender import transforms as T

try:  # PyGLM ≥ 2.8 prefers this spelling; "import glm" still works but warns
    from pyglm import glm
except ImportError:  # pragma: no cover - older PyGLM
    import glm  # type: ignore[no-redef]


def from_glm(m: Any) -> np.ndarray:
    """A glm matrix → math-order (row, column) float64; glm stores and lists columns."""
    return np.array(m.to_list(), dtype=np.float64).T


def close(a: np.ndarray, b: np.ndarray, rel: float = 1e-6) -> None:
    """Equal to ``rel`` relative to the larger matrix's largest entry."""
    scale = max(float(np.abs(a).max()), float(np.abs(b).max()), 1e-300)
    np.testing.assert_allclose(a, b, rtol=rel, atol=rel * scale)


def point(m: np.ndarray, p: tuple[float, float, float]) -> np.ndarray:
    h = m @ np.array([*p, 1.0])
    return h[:3] / h[3]


# ---- one function at a time against glm -----------------------------------------------------
@pytest.mark.parametrize("t", [(0, 0, 0), (1, -2, 3.5), (1e6, -1e-6, 7)], ids=str)
def test_translate_matches_glm(t: tuple[float, float, float]) -> None:
    close(T.translate(t), from_glm(glm.translate(glm.dvec3(*t))))


@pytest.mark.parametrize(("angle", "axis"), [
    (90, (0, 0, 1)), (30, (1, 2, 3)), (-45, (0, 1, 0)), (720.5, (-1, 0.2, 5)), (0, (1, 0, 0)),
    (180, (1, 1, 0)), (1e-4, (0, 0, 2)),
], ids=lambda v: str(v).replace(" ", ""))
def test_rotate_matches_glm(angle: float, axis: tuple[float, float, float]) -> None:
    ours = T.rotate(angle, axis)
    theirs = from_glm(glm.rotate(math.radians(angle), glm.dvec3(*axis)))
    close(ours, theirs)
    np.testing.assert_allclose(ours[:3, :3] @ ours[:3, :3].T, np.eye(3), atol=1e-12)
    assert np.linalg.det(ours[:3, :3]) == pytest.approx(1.0)


def test_rotate_is_right_handed_in_degrees() -> None:
    """90° about +z takes +x to +y (counter-clockwise seen from +z), as glm::rotate."""
    np.testing.assert_allclose(point(T.rotate(90, (0, 0, 1)), (1, 0, 0)), (0, 1, 0), atol=1e-15)
    np.testing.assert_allclose(point(T.rotate(90, (1, 0, 0)), (0, 1, 0)), (0, 0, 1), atol=1e-15)


def test_rotate_refuses_a_zero_axis() -> None:
    with pytest.raises(ValueError, match="axis"):
        T.rotate(10, (0, 0, 0))


@pytest.mark.parametrize("s", [2.0, -1.0, (1, 2, 3), (-1e-3, 1e3, 0.5)], ids=str)
def test_scale_matches_glm(s: float | tuple[float, float, float]) -> None:
    v = glm.dvec3(s) if isinstance(s, float) else glm.dvec3(*s)
    close(T.scale(s), from_glm(glm.scale(v)))


@pytest.mark.parametrize(("eye", "target", "up"), [
    ((0, 0, 5), (0, 0, 0), (0, 1, 0)),
    ((0, 9, 0), (0, 0, 0), (0, 0, -1)),  # the first lecture scene: looking straight down
    ((3, -2, 7), (1, 1, 1), (0.3, 1, -0.2)),
    ((1e3, 5, -2e3), (0, 0, 0), (0, 1, 0)),
], ids=["front", "top-down", "oblique", "far"])
def test_look_at_matches_glm(eye: Any, target: Any, up: Any) -> None:
    view, fallback = T.look_at(eye, target, up)
    assert fallback is False
    close(view, from_glm(glm.lookAt(glm.dvec3(*eye), glm.dvec3(*target), glm.dvec3(*up))))
    # the eye goes to the origin, the target onto -z at its distance
    np.testing.assert_allclose(point(view, eye), 0, atol=1e-9 * max(map(abs, eye)))
    d = math.dist(eye, target)
    np.testing.assert_allclose(point(view, target), (0, 0, -d), atol=1e-9 * d)


@pytest.mark.parametrize(("fov", "aspect", "near", "far"), [
    (60, 4 / 3, 0.1, 100), (45, 16 / 9, 1, 1e4), (90, 1, 0.5, 2), (120, 9 / 16, 0.01, 50),
    (1, 2, 0.1, 1e6),
])
def test_perspective_matches_glm(fov: float, aspect: float, near: float, far: float) -> None:
    ours = T.perspective(fov, aspect, near, far)
    # pyglm's perspective is float32 only: 1e-6 relative is still well above its rounding
    close(ours, from_glm(glm.perspective(math.radians(fov), aspect, near, far)))
    # depth: view z = -near → -1 and z = -far → +1 after the divide
    assert point(ours, (0, 0, -near))[2] == pytest.approx(-1.0, abs=1e-9)
    assert point(ours, (0, 0, -far))[2] == pytest.approx(1.0, abs=1e-6)
    # the top edge of the frustum at depth 1 maps to y = 1
    assert point(ours, (0, math.tan(math.radians(fov) / 2), -1))[1] == pytest.approx(1.0)


@pytest.mark.parametrize(("fov", "aspect", "near", "far"), [
    (0, 1, 0.1, 10), (180, 1, 0.1, 10), (-30, 1, 0.1, 10), (60, 0, 0.1, 10), (60, -1, 0.1, 10),
    (60, 1, 0, 10), (60, 1, -1, 10), (60, 1, 1, 1), (60, 1, 2, 1), (math.nan, 1, 0.1, 10),
    (60, 1, 0.1, math.nan),
], ids=["fov0", "fov180", "fov-neg", "aspect0", "aspect-neg", "near0", "near-neg",
        "far=near", "far<near", "fov-nan", "far-nan"])
def test_perspective_refuses_bad_arguments(fov: float, aspect: float, near: float,
                                           far: float) -> None:
    with pytest.raises(ValueError, match="bad perspective"):
        T.perspective(fov, aspect, near, far)


# ---- composition order ----------------------------------------------------------------------
def test_compose_last_step_acts_first_by_hand() -> None:
    """[translate(1,0,0), scale(2)] on (1,1,1): scale first → (2,2,2), then move → (3,2,2).
    The other order would give 2·((1,1,1) + (1,0,0)) = (4,2,2)."""
    m = T.compose([T.translate((1, 0, 0)), T.scale(2)])
    np.testing.assert_allclose(point(m, (1, 1, 1)), (3, 2, 2))
    m2 = T.compose([T.scale(2), T.translate((1, 0, 0))])
    np.testing.assert_allclose(point(m2, (1, 1, 1)), (4, 2, 2))
    # [translate(1,0,0), rotate(90° about z)] on (1,0,0): rotate → (0,1,0), move → (1,1,0)
    m3 = T.compose([T.translate((1, 0, 0)), T.rotate(90, (0, 0, 1))])
    np.testing.assert_allclose(point(m3, (1, 0, 0)), (1, 1, 0), atol=1e-15)
    np.testing.assert_array_equal(T.compose([]), np.eye(4))


# ---- the normal matrix ----------------------------------------------------------------------
def test_normal_matrix_under_translation_by_hand() -> None:
    """The lecture's case: T(2,0,0) must leave the normal (0,1,0) as it is, whereas pushing
    (0,1,0,1) through the model matrix moves it to (2,1,0)."""
    model = T.translate((2, 0, 0))
    n = np.array([0.0, 1.0, 0.0])
    np.testing.assert_array_equal(T.normal_matrix(model) @ n, (0, 1, 0))
    np.testing.assert_array_equal((model @ np.array([*n, 1.0]))[:3], (2, 1, 0))


def test_normal_matrix_under_non_uniform_scale_by_hand() -> None:
    """scale(2,1,1) on the plane x + y = 0: normal n = (1,1,0), tangent t = (1,-1,0).
    M t = (2,-1,0); M n = (2,1,0) is not perpendicular to it (2·2 - 1 = 3), but
    N n = M⁻ᵀ n = (0.5,1,0) is (0.5·2 - 1 = 0)."""
    model = T.scale((2, 1, 1))
    n, t = np.array([1.0, 1.0, 0.0]), np.array([1.0, -1.0, 0.0])
    mt = model[:3, :3] @ t
    np.testing.assert_array_equal(mt, (2, -1, 0))
    assert float((model[:3, :3] @ n) @ mt) == 3.0
    nn = T.normal_matrix(model) @ n
    np.testing.assert_allclose(nn, (0.5, 1, 0))
    assert float(nn @ mt) == 0.0


def test_normal_matrix_matches_glm_inverse_transpose() -> None:
    m = T.compose([T.translate((1, 2, 3)), T.rotate(40, (1, 1, 0)), T.scale((3, -0.5, 2))])
    close(T.normal_matrix(m), from_glm(glm.inverseTranspose(glm.dmat3(glm.dmat4(*m.T.ravel())))))


@pytest.mark.parametrize("s", [(0, 1, 1), (1, 1e-300, 1)], ids=["zero", "denormal"])
def test_normal_matrix_refuses_a_singular_model(s: tuple[float, float, float]) -> None:
    with pytest.raises(ValueError, match="singular"):
        T.normal_matrix(T.scale(s))


# ---- property tests over random compositions ------------------------------------------------
coord = st.floats(-100, 100, allow_nan=False)
magnitude = st.floats(-3, 3).map(lambda e: 10.0**e)  # |s| in [1e-3, 1e3], never 0
signed_scale = st.tuples(magnitude, st.sampled_from([1.0, -1.0])).map(lambda p: p[0] * p[1])
axis = st.tuples(coord, coord, coord).filter(lambda v: math.hypot(*v) > 1e-3)
step = st.one_of(
    st.tuples(st.just("translate"), st.tuples(coord, coord, coord)),
    st.tuples(st.just("rotate"), st.tuples(st.floats(-720, 720), axis)),
    st.tuples(st.just("scale"), st.tuples(signed_scale, signed_scale, signed_scale)),
    st.tuples(st.just("scale"), signed_scale),
)
steps = st.lists(step, min_size=1, max_size=5)
unit = st.tuples(coord, coord, coord).filter(lambda v: math.hypot(*v) > 1e-3)


def ours_of(s: list[Any]) -> np.ndarray:
    mats = []
    for kind, arg in s:
        if kind == "translate":
            mats.append(T.translate(arg))
        elif kind == "rotate":
            mats.append(T.rotate(arg[0], arg[1]))
        else:
            mats.append(T.scale(arg))
    return T.compose(mats)


def glm_of(s: list[Any]) -> np.ndarray:
    """The course's way: m = glm::translate(m, ...), glm::rotate(m, ...), ... in call order."""
    m = glm.dmat4(1.0)
    for kind, arg in s:
        if kind == "translate":
            m = glm.translate(m, glm.dvec3(*arg))
        elif kind == "rotate":
            m = glm.rotate(m, math.radians(arg[0]), glm.dvec3(*arg[1]))
        else:
            m = glm.scale(m, glm.dvec3(arg) if isinstance(arg, float) else glm.dvec3(*arg))
    return from_glm(m)


@settings(max_examples=150, deadline=None)
@given(steps)
def test_composition_matches_glm(s: list[Any]) -> None:
    ours, theirs = ours_of(s), glm_of(s)
    close(ours[:3, :3], theirs[:3, :3], rel=1e-9)
    close(ours[:3, 3], theirs[:3, 3], rel=1e-9)
    np.testing.assert_array_equal(ours[3], (0, 0, 0, 1))


@settings(max_examples=150, deadline=None)
@given(steps, unit, unit)
def test_normal_matrix_keeps_normals_perpendicular(s: list[Any], n0: Any, r: Any) -> None:
    """For every tangent t ⟂ n: (N n)·(M t) = 0, relative to |N|·|M| (the rounding scale)."""
    model = ours_of(s)
    m3 = model[:3, :3]
    n = np.array(n0) / np.linalg.norm(n0)
    t = np.cross(n, r)
    assume(np.linalg.norm(t) > 1e-3)
    t /= np.linalg.norm(t)
    if T.degeneracy(m3) < T.DEGENERACY_TOL:  # too close to singular: refused, not garbage
        with pytest.raises(ValueError, match="singular"):
            T.normal_matrix(model)
        return
    nm = T.normal_matrix(model)
    bound = np.linalg.norm(nm, 2) * np.linalg.norm(m3, 2)
    assert abs(float((nm @ n) @ (m3 @ t))) <= 1e-9 * bound
    # and it is what glm computes
    close(nm, from_glm(glm.inverseTranspose(glm.dmat3(*m3.T.ravel()))), rel=1e-6)


# ---- look_at fallback and refusals ----------------------------------------------------------
@pytest.mark.parametrize(("eye", "target", "up"), [
    ((0, 0, 0), (0, 5, 0), (0, 1, 0)),
    ((0, 0, 0), (0, 5, 0), (0, -3, 0)),
    ((1, 2, 3), (1, 2, -7), (0, 0, 2)),
    ((0, 9, 0), (0, 0, 0), (0, 1, 0)),  # the lecture scene with the default up
    ((0, 0, 0), (1, 1, 1), (2, 2, 2)),
], ids=["up=view", "up=-view", "z", "lecture-default-up", "diagonal"])
def test_look_at_falls_back_when_up_is_parallel(eye: Any, target: Any, up: Any) -> None:
    view, fallback = T.look_at(eye, target, up)
    assert fallback is True
    r = view[:3, :3]
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)
    d = math.dist(eye, target)
    np.testing.assert_allclose(point(view, target), (0, 0, -d), atol=1e-12 * max(d, 1))
    again, _ = T.look_at(eye, target, up)
    np.testing.assert_array_equal(view, again)  # deterministic
    # the replacement does not depend on which parallel up was given
    flipped, _ = T.look_at(eye, target, tuple(-x for x in up))
    np.testing.assert_array_equal(view, flipped)


def test_look_at_fallback_axis_by_hand() -> None:
    """Looking along +y: the world axis least aligned with f = (0,1,0) is x (first of the
    tie x, z), so s = f × x = (0,0,-1) and the true up u = s × f = (1,0,0)."""
    view, fallback = T.look_at((0, 0, 0), (0, 5, 0), (0, 1, 0))
    assert fallback
    np.testing.assert_array_equal(view[0, :3], (0, 0, -1))  # side
    np.testing.assert_array_equal(view[1, :3], (1, 0, 0))  # true up
    np.testing.assert_array_equal(view[2, :3], (0, -1, 0))  # -forward


def test_look_at_refuses_eye_equal_target() -> None:
    with pytest.raises(ValueError, match="eye equals target"):
        T.look_at((1, 2, 3), (1, 2, 3), (0, 1, 0))


# ---- upload to GL ---------------------------------------------------------------------------
def gl_memory(m: Any) -> bytes:
    """The bytes ``glUniformMatrix*fv(loc, 1, GL_FALSE, glm::value_ptr(m))`` uploads.

    Not ``bytes(m)``: PyGLM's buffer protocol presents the matrix in math (row, column)
    order, so ``bytes(m)`` is row-major, the transpose of what GL receives."""
    n = len(m) * len(m[0])
    data = np.ctypeslib.as_array(glm.value_ptr(m), shape=(n,)).tobytes()
    assert data == m.to_bytes()
    return data


def test_to_gl_is_column_major_float32_like_glm() -> None:
    a = np.arange(16, dtype=np.float64).reshape(4, 4) + 0.5  # every entry distinct, exact
    g = glm.mat4()
    for r in range(4):
        for c in range(4):
            g[c][r] = float(a[r, c])  # glm: m[column][row]
    data = T.to_gl(a)
    assert len(data) == 64
    assert data == gl_memory(g)
    np.testing.assert_array_equal(np.frombuffer(data, np.float32)[:4], a[:, 0])  # column 0
    # a real model matrix, built by glm in float32 the way the course uploads it
    m = glm.translate(glm.vec3(1, 2, 3)) * glm.scale(glm.vec3(4, 5, 6))
    ours = T.to_gl(T.compose([T.translate((1, 2, 3)), T.scale((4, 5, 6))]))
    assert ours == gl_memory(m)
    np.testing.assert_array_equal(np.frombuffer(ours, np.float32)[12:15], (1, 2, 3))  # column 3


def test_to_gl_mat3() -> None:
    a = np.arange(9, dtype=np.float64).reshape(3, 3) - 4.25
    g = glm.mat3()
    for r in range(3):
        for c in range(3):
            g[c][r] = float(a[r, c])
    assert T.to_gl(a) == gl_memory(g) and len(T.to_gl(a)) == 36


def test_to_gl_rounds_to_float32() -> None:
    data = T.to_gl(T.translate((0.1, 1e-40, 3e38)))
    col3 = np.frombuffer(data, np.float32)[12:15]
    assert col3.dtype == np.float32
    np.testing.assert_array_equal(col3, np.array([0.1, 1e-40, 3e38], dtype=np.float32))


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf], ids=["nan", "inf", "-inf"])
def test_to_gl_refuses_non_finite(bad: float) -> None:
    m = np.eye(4)
    m[1, 3] = bad
    with pytest.raises(ValueError, match="non-finite"):
        T.to_gl(m)
