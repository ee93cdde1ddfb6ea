"""Checks of the analytic reference renderer (tests/reference.py) against hand-derived values.

The reference is the truth the OpenGL renderer is compared against, so it is tested here
against arithmetic done by hand (in the comments) and against independent geometry.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

try:
    from reference import (
        Reference,
        camera_rays,
        node_names,
        render_reference,
        shade,
        world_matrices,
    )
except ImportError:  # pragma: no cover - e.g. when tests/ becomes a package
    from tests.reference import (
        Reference,
        camera_rays,
        node_names,
        render_reference,
        shade,
        world_matrices,
    )


def make_scene(
    *,
    eye=(0.0, 0.0, 5.0),
    target=(0.0, 0.0, 0.0),
    lights=(),
    material=None,
    objects=None,
    **camera,
) -> dict:
    """One unit sphere at the origin seen from +z unless told otherwise."""
    if material is None:
        material = {"shader": "lambert"}
    if objects is None:
        objects = [{"name": "ball", "mesh": "ball", "material": "m"}]
    return {
        "version": 1,
        "camera": {"eye": list(eye), "target": list(target), **camera},
        "lights": [dict(light) for light in lights],
        "meshes": {"ball": {"builtin": "sphere"}},
        "materials": {"m": dict(material)},
        "objects": objects,
        "render": {"sizes": ["32x32"], "background": [0, 0, 0]},
    }


def hit_points(scene: dict, ref: Reference) -> np.ndarray:
    """World hit points P = eye + t dir reconstructed from the view depth (NaN where none)."""
    h, w = ref.ids.shape
    eye, dirs, f = camera_rays(scene, w, h)
    t = ref.depth / (dirs @ f)
    with np.errstate(invalid="ignore"):
        return np.where(np.isfinite(t)[..., None], eye + t[..., None] * dirs, np.nan)


def project(scene: dict, point, width: int, height: int) -> tuple[int, int]:
    """Pixel (i, j) whose centre is nearest to the projection of a world point."""
    cam = scene["camera"]
    eye = np.asarray(cam["eye"], float)
    f = np.asarray(cam["target"], float) - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, cam.get("up", [0, 1, 0]))
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    rel = np.asarray(point, float) - eye
    tan_half = math.tan(math.radians(cam.get("fov_y", 60)) / 2)
    x = (rel @ s) / (rel @ f) / (tan_half * width / height)
    y = (rel @ u) / (rel @ f) / tan_half
    return round((x + 1) * width / 2 - 0.5), round((1 - y) * height / 2 - 0.5)


# The light and material of the hand-computed centre-pixel cases (1) and (8).
#   camera eye E = (0, 0, 5) looking at the unit sphere at the origin, 33x33 pixels: the
#   centre pixel (16, 16) has NDC (0, 0), so its ray is exactly f = (0, 0, -1) and hits
#   P = (0, 0, 1) with N = (0, 0, 1), V = (0, 0, 1), view depth 4.
#   light S = (0, 4, 4): S - P = (0, 4, 3), d = 5, L = (0, 0.8, 0.6), N.L = 0.6
#   attenuation (1, 0.1, 0.01): 1 + 0.1*5 + 0.01*25 = 1.75, att = 1/1.75 = 4/7
HAND_LIGHT = {
    "type": "point",
    "position": [0, 4, 4],
    "color": [1, 1, 0.5],
    "attenuation": [1, 0.1, 0.01],
}
HAND_MATERIAL = {
    "color": [0.2, 0.6, 1.0],
    "ambient": 0.1,
    "diffuse": 0.8,
    "specular": 0.5,
    "shininess": 2,
}
ATT = 4 / 7
COLOR = np.array([0.2, 0.6, 1.0])
LC = np.array([1.0, 1.0, 0.5])
# ambient = 0.1 * (0.2, 0.6, 1.0)                   = (0.02, 0.06, 0.1)
AMBIENT = np.array([0.02, 0.06, 0.1])
# diff = 0.8 * 0.6 * (4/7) * color * Lc = (1.92/7) * (0.2, 0.6, 0.5)
#      = (0.384/7, 1.152/7, 0.96/7)                 = (0.054857, 0.164571, 0.137143)
DIFF = np.array([0.384, 1.152, 0.96]) / 7
# phong: R = 2 (N.L) N - L = (0, -0.8, 0.6), R.V = 0.6, f = 0.6^2 = 0.36
#   spec = 0.5 * 0.36 * (4/7) * Lc = (0.72/7) * (1, 1, 0.5) = (0.102857, 0.102857, 0.051429)
PHONG_SPEC = np.array([0.72, 0.72, 0.36]) / 7
# blinn: L + V = (0, 0.8, 1.6) -> H = (0, 1, 2)/sqrt(5), N.H = 2/sqrt(5), f = 4/5
#   spec = 0.5 * 0.8 * (4/7) * Lc = (1.6/7) * (1, 1, 0.5) = (0.228571, 0.228571, 0.114286)
BLINN_SPEC = np.array([1.6, 1.6, 0.8]) / 7


def render_centre(shader: str, **material) -> tuple[Reference, np.ndarray]:
    scene = make_scene(
        lights=[HAND_LIGHT], material={**HAND_MATERIAL, "shader": shader, **material}
    )
    ref = render_reference(scene, 33, 33)
    return ref, ref.color[16, 16]


# --------------------------------------------------------------------------------------
# (1) centre pixel of a unit sphere, all four shaders


@pytest.mark.parametrize(
    ("shader", "expected"),
    [
        ("constant", COLOR),  # (0.2, 0.6, 1.0): lights are ignored
        ("lambert", AMBIENT + DIFF),  # (0.074857, 0.224571, 0.237143)
        ("phong", AMBIENT + DIFF + PHONG_SPEC),  # (0.177714, 0.327429, 0.288571)
        ("blinn", AMBIENT + DIFF + BLINN_SPEC),  # (0.303429, 0.453143, 0.351429)
    ],
)
def test_centre_pixel_hand_computed(shader: str, expected: np.ndarray) -> None:
    ref, centre = render_centre(shader)
    np.testing.assert_allclose(centre, expected, rtol=0, atol=1e-12)
    assert ref.ids[16, 16] == 0
    assert ref.depth[16, 16] == pytest.approx(4.0, abs=1e-12)
    np.testing.assert_allclose(ref.normal[16, 16], [0, 0, 1], atol=1e-12)
    # 8 bit: round(255 * value), e.g. phong red 255 * 0.177714 = 45.32 -> 45
    assert ref.to_8bit()[16, 16].tolist() == np.floor(255 * expected + 0.5).tolist()


def test_hand_numbers_spelled_out() -> None:
    # The same arithmetic as the constants above, written as plain decimals.
    np.testing.assert_allclose(AMBIENT + DIFF, [0.0748571429, 0.2245714286, 0.2371428571])
    np.testing.assert_allclose(
        AMBIENT + DIFF + PHONG_SPEC, [0.1777142857, 0.3274285714, 0.2885714286]
    )
    np.testing.assert_allclose(
        AMBIENT + DIFF + BLINN_SPEC, [0.3034285714, 0.4531428571, 0.3514285714]
    )


def test_ambient_added_once_with_two_lights() -> None:
    # A mirror-image light at (0, -4, 4) contributes the same diffuse term again, while the
    # ambient term is added only once: lambert = ambient + 2 diff.
    mirrored = {**HAND_LIGHT, "position": [0, -4, 4]}
    scene = make_scene(
        lights=[HAND_LIGHT, mirrored], material={**HAND_MATERIAL, "shader": "lambert"}
    )
    centre = render_reference(scene, 33, 33).color[16, 16]
    np.testing.assert_allclose(centre, AMBIENT + 2 * DIFF, atol=1e-12)


def test_no_lights_gives_ambient_and_clamping() -> None:
    scene = make_scene(material={"shader": "phong", "color": [0.5, 1.0, 0.25]})
    centre = render_reference(scene, 33, 33).color[16, 16]
    np.testing.assert_allclose(centre, [0.05, 0.1, 0.025], atol=1e-15)  # 0.1 * color
    bright = {"type": "point", "position": [0, 0, 3], "color": [10, 10, 10]}
    scene = make_scene(lights=[bright], material={"shader": "lambert", "color": [1, 0.5, 0]})
    ref = render_reference(scene, 33, 33)
    # 0.1 + 10 > 1 -> 1; 0.05 + 5 > 1 -> 1; 0 stays 0
    np.testing.assert_array_equal(ref.color[16, 16], [1.0, 1.0, 0.0])
    assert ref.color.min() >= 0.0 and ref.color.max() <= 1.0


# --------------------------------------------------------------------------------------
# (2) silhouette radius and pixel-centre convention


@pytest.mark.parametrize(("width", "height"), [(101, 101), (160, 90), (90, 120)])
def test_silhouette_matches_angular_radius(width: int, height: int) -> None:
    distance, fov = 4.0, 60.0
    scene = make_scene(eye=(0, 0, distance), fov_y=fov)
    ref = render_reference(scene, width, height)
    alpha = math.asin(1 / distance)  # angular radius of a unit sphere at distance D
    r_px = math.tan(alpha) / math.tan(math.radians(fov / 2)) * height / 2
    hit = ref.ids >= 0

    # widths of the silhouette through the centre row / column, halved
    row = height // 2 if height % 2 else height // 2 - 1
    col = width // 2 if width % 2 else width // 2 - 1
    assert abs(hit[row].sum() / 2 - r_px) <= 1.0
    assert abs(hit[:, col].sum() / 2 - r_px) <= 1.0
    # the disc area
    assert abs(hit.sum() - math.pi * r_px**2) <= 2 * math.pi * r_px

    # and exactly: a pixel is covered iff its ray is within alpha of the view axis
    _, dirs, f = camera_rays(scene, width, height)
    angle = np.arccos(np.clip(dirs @ f, -1, 1))
    clear = np.abs(angle - alpha) > 1e-9
    np.testing.assert_array_equal(hit[clear], (angle < alpha)[clear])


def test_pixel_centres_and_orientation() -> None:
    # 4x2 frame, fov 90 -> tan(fov/2) = 1, aspect 2.
    # pixel (0, 0): NDC x = 2*0.5/4 - 1 = -0.75, y = 1 - 2*0.5/2 = 0.5
    # camera at the origin looking down -z with up +y: s = (1, 0, 0), u = (0, 1, 0)
    # direction = normalize((0, 0, -1) + (-0.75 * 1 * 2) s + 0.5 u) = normalize(-1.5, 0.5, -1)
    scene = make_scene(eye=(0, 0, 0), target=(0, 0, -1), fov_y=90)
    eye, dirs, f = camera_rays(scene, 4, 2)
    np.testing.assert_array_equal(eye, [0, 0, 0])
    np.testing.assert_allclose(f, [0, 0, -1])
    np.testing.assert_allclose(dirs[0, 0], np.array([-1.5, 0.5, -1]) / math.sqrt(3.5))
    np.testing.assert_allclose(dirs[1, 3], np.array([1.5, -0.5, -1]) / math.sqrt(3.5))

    # a sphere to the right (+x) and up (+y) appears right of centre and in the top half
    scene = make_scene(
        objects=[
            {
                "mesh": "ball",
                "material": "m",
                "transform": [{"translate": [1.5, 1.0, 0]}, {"scale": 0.5}],
            }
        ]
    )
    ids = render_reference(scene, 40, 30).ids
    rows, cols = np.nonzero(ids == 0)
    assert cols.min() > 20 and rows.max() < 15


# --------------------------------------------------------------------------------------
# (3) ids, pre-order and the object tree


def tree_scene() -> dict:
    objects = [
        {"name": "A", "mesh": "ball", "material": "m", "transform": [{"translate": [-3, 0, 0]}]},
        {
            "name": "grp",
            "transform": [{"translate": [3, 0, 0]}],
            "children": [
                {"mesh": "ball", "material": "m", "transform": [{"translate": [0, 2, 0]}]},
                {
                    "name": "C",
                    "mesh": "ball",
                    "material": "m",
                    "transform": [{"translate": [0, -2, 0]}, {"scale": 0.5}],
                    "children": [
                        {"mesh": "ball", "material": "m", "transform": [{"translate": [3, 0, 0]}]},
                    ],
                },
            ],
        },
        {"mesh": "ball", "material": "m", "transform": [{"translate": [0, -3, 0]}]},
    ]
    return make_scene(eye=(0, 0, 10), objects=objects)


def test_pre_order_names_and_world_matrices() -> None:
    scene = tree_scene()
    names = [
        "A",
        "grp",
        "objects[1].children[0]",
        "C",
        "objects[1].children[1].children[0]",
        "objects[2]",
    ]
    assert node_names(scene) == names
    mats = world_matrices(scene)
    assert len(mats) == 6 and all(m.shape == (4, 4) and m.dtype == np.float64 for m in mats)
    # world centres: A (-3, 0, 0); grp (3, 0, 0); B = (3, 0, 0) + (0, 2, 0);
    # C = (3, -2, 0) with scale 0.5; D = C @ T(3, 0, 0) -> (3, -2, 0) + 0.5*(3, 0, 0)
    centres = [m[:3, 3].tolist() for m in mats]
    assert centres == [[-3, 0, 0], [3, 0, 0], [3, 2, 0], [3, -2, 0], [4.5, -2, 0], [0, -3, 0]]
    np.testing.assert_array_equal(mats[4][:3, :3], 0.5 * np.eye(3))
    np.testing.assert_array_equal(mats[1][:3, :3], np.eye(3))


def test_ids_follow_pre_order_and_group_translate() -> None:
    scene = tree_scene()
    ref = render_reference(scene, 96, 96)
    assert ref.names == node_names(scene)
    assert ref.ids.dtype == np.int32
    # projected centre of each sphere shows its own pre-order id (the group never shows)
    for index, centre in [
        (0, (-3, 0, 0)),
        (2, (3, 2, 0)),
        (3, (3, -2, 0)),
        (4, (4.5, -2, 0)),
        (5, (0, -3, 0)),
    ]:
        i, j = project(scene, centre, 96, 96)
        assert ref.ids[j, i] == index, ref.names[index]
    assert set(np.unique(ref.ids).tolist()) == {-1, 0, 2, 3, 4, 5}
    # the group's own translate moved its children: nothing sits where (0, 2, 0) would be
    i, j = project(scene, (0, 2, 0), 96, 96)
    assert ref.ids[j, i] == -1


def test_transform_composition_order_matches_glm() -> None:
    glm = pytest.importorskip("glm")
    steps = [{"translate": [3, 0, 0]}, {"rotate": {"angle": 90, "axis": [0, 1, 0]}}, {"scale": 0.5}]
    scene = make_scene(objects=[{"mesh": "ball", "material": "m", "transform": steps}])
    (m,) = world_matrices(scene)
    # (1, 0, 0): scale -> (0.5, 0, 0); rotate +90 about y -> (0, 0, -0.5); translate
    np.testing.assert_allclose(m @ [1, 0, 0, 1], [3, 0, -0.5, 1], atol=1e-15)
    g = glm.translate(glm.dmat4(1.0), glm.dvec3(3, 0, 0))
    g = glm.rotate(g, math.radians(90), glm.dvec3(0, 1, 0))
    g = glm.scale(g, glm.dvec3(0.5))
    np.testing.assert_allclose(m, np.array(g.to_list()).T, atol=1e-15)  # glm is column-major

    axis = [1.0, -2.0, 0.5]
    rot = [
        {"rotate": {"angle": 37.5, "axis": axis}},
        {"scale": [1, -2, 3]},
        {"matrix": [[1, 0.5, 0, 7], [0, 1, 0, 8], [0, 0, 1, 9], [0, 0, 0, 1]]},
    ]
    scene = make_scene(objects=[{"mesh": "ball", "material": "m", "transform": rot}])
    (m,) = world_matrices(scene)
    g = glm.rotate(glm.dmat4(1.0), math.radians(37.5), glm.normalize(glm.dvec3(*axis)))
    g = glm.scale(g, glm.dvec3(1, -2, 3))
    shear = glm.dmat4(1.0)
    shear[1][0] = 0.5  # column 1, row 0
    shear[3] = glm.dvec4(7, 8, 9, 1)
    g = g * shear
    np.testing.assert_allclose(m, np.array(g.to_list()).T, atol=1e-14)


def test_nearest_object_wins_and_ties_go_to_earlier_node() -> None:
    objects = [
        {
            "name": "far",
            "mesh": "ball",
            "material": "m",
            "transform": [{"translate": [0, 0, -4]}, {"scale": 2}],
        },
        {"name": "near", "mesh": "ball", "material": "m", "transform": [{"scale": 0.5}]},
        {"name": "twin", "mesh": "ball", "material": "m", "transform": [{"scale": 0.5}]},
    ]
    ref = render_reference(make_scene(objects=objects), 33, 33)
    assert ref.ids[16, 16] == 1  # "near" hides "far", and beats its identical twin
    assert ref.depth[16, 16] == pytest.approx(4.5)  # 5 - 0.5
    assert 2 not in ref.ids
    # 5 px off centre (~9.9 deg) is outside the small sphere (5.7 deg) and inside the far
    # one (asin(2/9) = 12.8 deg)
    assert ref.ids[16, 11] == 0 and ref.ids[11, 16] == 0
    assert ref.depth[16, 11] > 6


# --------------------------------------------------------------------------------------
# (4) light on the wrong side


@pytest.mark.parametrize("shader", ["phong", "blinn"])
@pytest.mark.parametrize("shininess", [1, 0])
def test_no_specular_where_light_is_behind(shader: str, shininess: float) -> None:
    # Camera at +5 z, light at -5 z behind the sphere. A visible point has N_z > 1/5, so
    # N.L = (S.N - 1)/d = (-5 N_z - 1)/d < 0 everywhere: the visible disc is pure ambient.
    color = [0.2, 0.6, 1.0]
    ambient = 0.1 * np.array(color)
    light = {"type": "point", "position": [0, 0, -5]}
    scene = make_scene(
        lights=[light], material={"shader": shader, "color": color, "shininess": shininess}
    )
    ref = render_reference(scene, 48, 48)
    hit = ref.ids >= 0
    assert hit.sum() > 200
    assert np.all(ref.color[hit] == ambient)

    # Off-axis light behind (3, 2, -4): wherever N.L < 0 the colour is exactly ambient,
    # and the guard matters there: unguarded R.V (phong) or N.H (blinn) would be > 0.
    position = np.array([3.0, 2.0, -4.0])
    scene["lights"] = [{"type": "point", "position": position.tolist()}]
    ref = render_reference(scene, 48, 48)
    hit = ref.ids >= 0
    P, N = hit_points(scene, ref)[hit], ref.normal[hit]
    L = position - P
    L /= np.linalg.norm(L, axis=-1, keepdims=True)
    V = np.array([0, 0, 5]) - P
    V /= np.linalg.norm(V, axis=-1, keepdims=True)
    n_dot_l = np.sum(N * L, axis=-1)
    dark = n_dot_l < 0
    assert dark.sum() > 200
    assert np.all(ref.color[hit][dark] == ambient)
    if shader == "phong":
        unguarded = np.sum((2 * n_dot_l[:, None] * N - L) * V, axis=-1)
    else:
        H = L + V
        unguarded = np.sum(N * H, axis=-1) / np.linalg.norm(H, axis=-1)
    assert np.sum(unguarded[dark] > 0.05) > 30


def test_terminator_side_light() -> None:
    # Light far to the right: the left part of the visible disc has N.L < 0 -> ambient only.
    color = np.array([0.5, 0.5, 0.5])
    light = {"type": "point", "position": [20, 0, 0]}
    scene = make_scene(
        lights=[light], material={"shader": "phong", "color": color.tolist(), "shininess": 1}
    )
    ref = render_reference(scene, 64, 64)
    hit = ref.ids >= 0
    P = hit_points(scene, ref)
    L = np.array([20, 0, 0]) - P
    n_dot_l = np.sum(ref.normal * L, axis=-1) / np.linalg.norm(L, axis=-1)
    dark = hit & (n_dot_l < 0)
    lit = hit & (n_dot_l > 1e-3)
    assert dark.sum() > 50 and lit.sum() > 50
    assert np.all(ref.color[dark] == 0.1 * color)
    assert np.all(ref.color[lit] > 0.1 * color)


# --------------------------------------------------------------------------------------
# (5) non-uniform scale: normals perpendicular to the surface


def ellipsoid_tangents(p_obj: np.ndarray, axes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two tangents at P = diag(axes) p_obj of the ellipsoid, from its parametrisation.

    p_obj = (sin t cos u, cos t, sin t sin u) on the unit sphere; the world surface is
    diag(axes) p_obj, so dP/du and dP/dt are diag(axes) applied to the sphere's tangents
    (-p_z, 0, p_x) and (p_x p_y, -(p_x^2 + p_z^2), p_z p_y) (both orthogonal to p_obj).
    """
    x, y, z = p_obj[..., 0], p_obj[..., 1], p_obj[..., 2]
    t_u = np.stack([-z, np.zeros_like(x), x], axis=-1) * axes
    t_t = np.stack([x * y, -(x * x + z * z), z * y], axis=-1) * axes
    return t_u, t_t


@pytest.mark.parametrize(
    ("axes", "eye"),
    [
        ((1.0, 0.01, 1.0), (0.0, 3.0, 4.0)),
        ((1.0, 0.01, 1.0), (4.0, 0.3, 1.0)),
        ((1e-4, 1.0, 1.0), (5.0, 0.5, 3.0)),
        ((1e-4, 1.0, 1.0), (10.0, 0.0, 0.0)),
    ],
)
def test_flat_ellipsoid_normals_and_hits(axes, eye) -> None:
    axes = np.array(axes)
    obj = {"mesh": "ball", "material": "m", "transform": [{"scale": axes.tolist()}]}
    scene = make_scene(eye=eye, objects=[obj], fov_y=30 if eye[0] == 10 else 60)
    ref = render_reference(scene, 64, 48)
    hit = ref.ids >= 0
    assert hit.sum() > 20
    P = hit_points(scene, ref)[hit]
    N = ref.normal[hit]
    p_obj = P / axes
    # the hit lies on the surface (robust quadratic: good to ~1e-12 even for 1e-4 scales)
    np.testing.assert_allclose(np.linalg.norm(p_obj, axis=-1), 1.0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(N, axis=-1), 1.0, atol=1e-12)
    for tangent in ellipsoid_tangents(p_obj, axes):
        length = np.linalg.norm(tangent, axis=-1)
        ok = length > 1e-6 * axes.min()
        cos = np.sum(N[ok] * tangent[ok], axis=-1) / length[ok]
        assert np.max(np.abs(cos)) < 1e-9
    # and the normal is the (outward) gradient of x^2/a^2 + y^2/b^2 + z^2/c^2
    grad = P / axes**2
    grad /= np.linalg.norm(grad, axis=-1, keepdims=True)
    np.testing.assert_allclose(N, grad, atol=1e-9)


def test_sheared_ellipsoid_normal_is_implicit_gradient() -> None:
    rows = [[1, 0.7, 0, 0.2], [0, 0.3, 0, -0.1], [0.4, 0, 1.5, 0.3], [0, 0, 0, 1]]
    obj = {"mesh": "ball", "material": "m", "transform": [{"matrix": rows}]}
    scene = make_scene(eye=(1, 2, 6), objects=[obj])
    ref = render_reference(scene, 48, 48)
    hit = ref.ids >= 0
    M = np.array(rows, float)
    A_inv = np.linalg.inv(M[:3, :3])
    rel = hit_points(scene, ref)[hit] - M[:3, 3]
    p = rel @ A_inv.T
    np.testing.assert_allclose(np.linalg.norm(p, axis=-1), 1.0, atol=1e-10)
    grad = p @ A_inv  # gradient of |A^-1 (x - t)|^2 / 2
    grad /= np.linalg.norm(grad, axis=-1, keepdims=True)
    np.testing.assert_allclose(ref.normal[hit], grad, atol=1e-10)


# --------------------------------------------------------------------------------------
# (6) a light exactly on the surface with pure quadratic attenuation


@pytest.mark.parametrize("shader", ["lambert", "phong", "blinn"])
def test_light_on_surface_is_finite(shader: str) -> None:
    # Light at (0, 0, 1) = the centre pixel's hit point exactly: d = 0 -> L = N, and
    # att = 1 / max(0 + 0*d + 1*d^2, 1e-6) = 1e6, so everything clamps.
    light = {"type": "point", "position": [0, 0, 1], "attenuation": [0, 0, 1]}
    scene = make_scene(lights=[light], material={"shader": shader, "color": [1, 0.5, 0]})
    ref = render_reference(scene, 33, 33)
    assert np.all(np.isfinite(ref.color)) and np.all(np.isfinite(ref.normal))
    assert ref.color.min() >= 0 and ref.color.max() <= 1
    # lambert: 0.1*color + 1e6 * color -> (1, 1, 0); phong/blinn add a white 1e6 highlight
    expected = [1, 1, 0] if shader == "lambert" else [1, 1, 1]
    np.testing.assert_array_equal(ref.color[16, 16], expected)


def test_shade_guards_directly() -> None:
    material = {"shader": "blinn", "color": [1, 1, 1], "diffuse": 1e-7, "specular": 1e-7}
    light = [{"type": "point", "position": [0, 0, 0], "attenuation": [0, 0, 1]}]
    P = np.array([[0, 0, 0], [0, 0, 5e-7], [0, 0, 2e-6]], float)
    N = np.array([[0, 0, 1]] * 3, float)
    out = shade(P, N, [0, 0, 5], material, light, clamp=False)
    assert np.all(np.isfinite(out))
    # d = 0 and d = 5e-7 <= 1e-6: L = N, N.L = 1, att = 1/max(d^2, 1e-6) = 1e6,
    # blinn H = normalize(N + V) = N -> f = 1: 0.1 + 1e-7 * 1e6 + 1e-7 * 1e6 = 0.3
    np.testing.assert_allclose(out[0], [0.3] * 3, rtol=1e-12)
    np.testing.assert_allclose(out[1], [0.3] * 3, rtol=1e-12)
    # d = 2e-6 > 1e-6: L = (0, 0, -1) (light below the surface) -> N.L = -1: ambient only
    np.testing.assert_allclose(out[2], [0.1] * 3, rtol=1e-12)
    # all-zero attenuation is also finite (att = 1e6)
    light = [{"type": "point", "position": [0, 0, 3], "attenuation": [0, 0, 0]}]
    out = shade(P[:1], N[:1], [0, 0, 5], {**material, "shader": "phong"}, light, clamp=False)
    np.testing.assert_allclose(out[0], [0.3] * 3, rtol=1e-12)


# --------------------------------------------------------------------------------------
# (7) translation invariance far from the origin


# Eye, target, light and child offset relative to the sphere's group: dyadic numbers (exact
# at 1e5, so the placement is bit-for-bit identical) and decimals (rounded at 1e5 to
# ~1.5e-11, which is then the only difference).
RELATIVE = {
    "dyadic": ([0.75, 0.375, 0.5], [0.0625, 0.0, 0.0], [1.5, 2.0, 1.0], [0.125, 0, 0]),
    "decimal": ([0.7, 0.3, 0.45], [0.05, 0.01, 0.0], [1.3, 2.1, 0.9], [0.1, 0.02, 0]),
}


@pytest.mark.parametrize(
    "offset", [(1e5, 0.0, 0.0), (1e5, -1e5, 1e5), (-123456.7, 98765.4, 100000.3)]
)
@pytest.mark.parametrize("shape", ["round", "flat"])
@pytest.mark.parametrize("placement", sorted(RELATIVE))
def test_far_from_origin_renders_identically(offset, shape: str, placement: str) -> None:
    offset = np.array(offset)
    scale = [0.25, 0.25, 0.25] if shape == "round" else [1e-4, 0.25, 0.25]
    own = [{"rotate": {"angle": 30, "axis": [1, 1, 0]}}, {"scale": scale}]
    rel_eye, rel_target, rel_light, child = (np.array(v) for v in RELATIVE[placement])

    def scene_at(origin: np.ndarray) -> dict:
        objects = [
            {
                "name": "group",
                "transform": [{"translate": origin.tolist()}],
                "children": [
                    {
                        "name": "s",
                        "mesh": "ball",
                        "material": "m",
                        "transform": [{"translate": child.tolist()}, *own],
                    }
                ],
            }
        ]
        return make_scene(
            eye=(origin + rel_eye).tolist(),
            target=(origin + rel_target).tolist(),
            near=0.01,
            far=10.0,
            objects=objects,
            lights=[
                {
                    "type": "point",
                    "position": (origin + rel_light).tolist(),
                    "attenuation": [1, 0.5, 0.25],
                }
            ],
            material={"shader": "phong", "color": [0.2, 0.6, 1.0], "shininess": 40},
        )

    near = render_reference(scene_at(np.zeros(3)), 48, 36)
    far = render_reference(scene_at(offset), 48, 36)
    hit = near.ids >= 0
    assert hit.sum() > 100
    np.testing.assert_array_equal(far.ids, near.ids)
    np.testing.assert_allclose(far.color, near.color, rtol=0, atol=1e-9)
    np.testing.assert_allclose(far.normal, near.normal, rtol=0, atol=1e-9)
    np.testing.assert_allclose(far.depth[hit], near.depth[hit], rtol=0, atol=1e-9)


# --------------------------------------------------------------------------------------
# (8) shininess 0


@pytest.mark.parametrize(("shader", "spec_f"), [("phong", 1.0), ("blinn", 1.0)])
def test_shininess_zero_centre(shader: str, spec_f: float) -> None:
    # f(s) = 1 when shininess == 0: spec = 0.5 * 1 * (4/7) * Lc = (2/7) * (1, 1, 0.5)
    _, centre = render_centre(shader, shininess=0)
    expected = AMBIENT + DIFF + 0.5 * spec_f * ATT * LC
    np.testing.assert_allclose(centre, expected, atol=1e-12)


def test_shininess_zero_defines_pow_zero_zero_as_one() -> None:
    # P = 0, N = +z, light at (1, 0, 1): L = (1, 0, 1)/sqrt2, N.L = 1/sqrt2 (lit side).
    # Phong R = 2 (N.L) N - L = (-1, 0, 1)/sqrt2; eye at (1, 0, 0.1): R.V < 0 -> s = 0.
    # shininess 0: f(0) = 1 (the limit), spec = specular * 1 * Lc; shininess 5: f(0) = 0.
    base = {"shader": "phong", "color": [0, 0, 0], "ambient": 0, "specular": 0.25}
    light = [{"type": "point", "position": [1, 0, 1], "attenuation": [1, 0, 0]}]
    args = (np.zeros((1, 3)), np.array([[0.0, 0, 1]]), [1, 0, 0.1])
    assert shade(*args, {**base, "shininess": 0}, light)[0].tolist() == [0.25] * 3
    assert shade(*args, {**base, "shininess": 5}, light)[0].tolist() == [0.0] * 3
    # wrong side still has no specular with shininess 0
    below = [{"type": "point", "position": [1, 0, -1]}]
    assert shade(*args, {**base, "shininess": 0}, below)[0].tolist() == [0.0] * 3


def test_blinn_degenerate_half_vector_and_grazing_light() -> None:
    # L = (1, 0, 0), V = (-1, 0, 0): N.L = 0 is not "< 0", so the guard does not apply;
    # blinn: |L + V| = 0 < 1e-6 -> no specular; phong: R = -L = V, R.V = 1 -> full specular.
    base = {"color": [1, 1, 1], "ambient": 0, "specular": 0.5, "shininess": 0}
    light = [{"type": "point", "position": [2, 0, 0]}]
    args = (np.zeros((1, 3)), np.array([[0.0, 0, 1]]), [-3, 0, 0])
    assert shade(*args, {**base, "shader": "blinn"}, light)[0].tolist() == [0.0] * 3
    assert shade(*args, {**base, "shader": "phong"}, light)[0].tolist() == [0.5] * 3


# --------------------------------------------------------------------------------------
# clipping, culling, defaults, errors


def test_near_plane_reveals_inside() -> None:
    # eye 5 units from the centre, near = 4.5 clips the front cap (depth 4) at the centre
    # pixel: the back hit at depth 6 is visible, its normal (0, 0, -1) faces away.
    scene = make_scene(near=4.5, far=100)
    ref = render_reference(scene, 33, 33)
    assert ref.depth[16, 16] == pytest.approx(6.0, abs=1e-12)
    np.testing.assert_allclose(ref.normal[16, 16], [0, 0, -1], atol=1e-12)
    assert np.all(ref.depth[ref.ids >= 0] >= 4.5)
    # far = 3.9 clips everything; far = 4.5 keeps only the front cap (z >= 0.5)
    assert np.all(render_reference(make_scene(far=3.9), 33, 33).ids == -1)
    full = (render_reference(make_scene(), 33, 33).ids >= 0).sum()
    ref = render_reference(make_scene(far=4.5), 33, 33)
    assert 0 < (ref.ids >= 0).sum() < full
    assert np.all(ref.depth[ref.ids >= 0] <= 4.5)
    assert np.all(ref.normal[ref.ids >= 0][:, 2] >= 0.5 - 1e-12)


def test_camera_inside_sphere_sees_inside_everywhere() -> None:
    scene = make_scene(eye=(0, 0, 0.25), target=(0, 0, -1))
    ref = render_reference(scene, 16, 12)
    assert np.all(ref.ids == 0)
    P = hit_points(scene, ref)
    np.testing.assert_allclose(np.linalg.norm(P, axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(ref.normal, P, atol=1e-12)  # outward, not flipped


def test_mirrored_sphere_looks_the_same() -> None:
    light = [{"type": "point", "position": [2, 3, 4]}]
    plain = make_scene(lights=light, material={"shader": "phong"})
    mirrored = copy.deepcopy(plain)
    mirrored["objects"][0]["transform"] = [{"scale": [-1, 1, 1]}]
    a = render_reference(plain, 32, 24)
    b = render_reference(mirrored, 32, 24)
    np.testing.assert_array_equal(a.ids, b.ids)
    np.testing.assert_allclose(a.color, b.color, atol=1e-12)
    np.testing.assert_allclose(a.normal, b.normal, atol=1e-12)


def test_defaults_and_ignored_keys() -> None:
    light = {"position": [2, 3, 4]}
    lean = make_scene(lights=[light], material={"shader": "phong"})
    del lean["render"]
    full = make_scene(
        lights=[{**light, "type": "point", "color": [1, 1, 1], "attenuation": [1, 0, 0]}],
        material={
            "shader": "phong",
            "color": [1, 1, 1],
            "ambient": 0.1,
            "diffuse": 1.0,
            "specular": 1.0,
            "shininess": 32,
            "shading": "vertex",
        },
        up=[0, 1, 0],
        fov_y=60,
        near=0.1,
        far=100,
    )
    full["$schema"] = "whatever"
    full["meshes"]["ball"].update(bands=8, segments=16, decimals=3)
    full["objects"][0].update(transform=[], children=[])
    full["render"].update(msaa=4, supersample=2, precision="float32", background=[0, 0, 0])
    a, b = render_reference(lean, 24, 18), render_reference(full, 24, 18)
    np.testing.assert_array_equal(a.color, b.color)
    np.testing.assert_array_equal(a.ids, b.ids)


def test_background_and_output_types() -> None:
    scene = make_scene()
    scene["render"]["background"] = [0.25, 0.5, 1.0]
    ref = render_reference(scene, 20, 10)
    assert ref.color.shape == (10, 20, 3) and ref.color.dtype == np.float64
    assert ref.ids.shape == (10, 20) and ref.ids.dtype == np.int32
    assert ref.depth.shape == (10, 20) and ref.normal.shape == (10, 20, 3)
    none = ref.ids == -1
    np.testing.assert_array_equal(
        ref.color[none], np.broadcast_to([0.25, 0.5, 1.0], (none.sum(), 3))
    )
    assert np.all(np.isinf(ref.depth[none])) and np.all(ref.normal[none] == 0)
    assert np.all(np.isfinite(ref.depth[~none]))
    # round(255 * 0.25) = round(63.75) = 64, 0.5 -> 127.5 -> 128, 1.0 -> 255
    assert ref.to_8bit()[0, 0].tolist() == [64, 128, 255]
    assert ref.to_8bit().dtype == np.uint8


def test_errors_name_the_object() -> None:
    scene = make_scene()
    scene["meshes"]["ball"] = {"file": "teapot.obj"}
    with pytest.raises(ValueError, match="ball"):
        render_reference(scene, 8, 8)
    scene = make_scene(material={"shader": {"vertex": "v.glsl", "fragment": "f.glsl"}})
    with pytest.raises(ValueError, match="ball"):
        render_reference(scene, 8, 8)
    scene = make_scene(objects=[{"mesh": "nope", "material": "m"}])
    with pytest.raises(ValueError, match=r"objects\[0\]"):
        render_reference(scene, 8, 8)
    with pytest.raises(ValueError):
        world_matrices(make_scene(objects=[{"transform": [{"scale": 0}]}]))
    # a group node may carry anything unusual as long as it has no mesh
    group = make_scene(
        objects=[{"name": "g", "children": [{"name": "ball", "mesh": "ball", "material": "m"}]}]
    )
    assert render_reference(group, 8, 8).names == ["g", "ball"]


# --------------------------------------------------------------------------------------
# property: uniform spheres anywhere agree with a plain world-space computation


@settings(max_examples=25, deadline=None)
@given(
    centre=st.tuples(*[st.floats(-3, 3)] * 2, st.floats(-8, -2)),
    radius=st.floats(0.05, 1.5),
)
def test_uniform_spheres_match_world_space_geometry(centre, radius) -> None:
    obj = {
        "mesh": "ball",
        "material": "m",
        "transform": [{"translate": list(centre)}, {"scale": radius}],
    }
    scene = make_scene(eye=(0, 0, 0), target=(0, 0, -1), objects=[obj])
    ref = render_reference(scene, 24, 18)
    _, dirs, _ = camera_rays(scene, 24, 18)
    c = np.array(centre)
    # world-space ray/sphere: |t d - c|^2 = r^2, t = d.c - sqrt((d.c)^2 - |c|^2 + r^2)
    b = dirs @ c
    disc = b * b - c @ c + radius**2
    expect_hit = disc > 1e-9
    clear = np.abs(disc) > 1e-9
    np.testing.assert_array_equal((ref.ids == 0)[clear], expect_hit[clear])
    t = b[expect_hit] - np.sqrt(disc[expect_hit])
    P = hit_points(scene, ref)[expect_hit]
    np.testing.assert_allclose(P, t[:, None] * dirs[expect_hit], atol=1e-9)
    np.testing.assert_allclose(ref.normal[expect_hit], (P - c) / radius, atol=1e-7)
