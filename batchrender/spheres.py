"""Roundness expectations: which bodies are spheres, and how round each must look in a
frame, from the scene's camera and geometry alone (no projection matrix). Derivations:
docs/resolution-check.md.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from .meshes import MeshData
    from .resolve import ResolvedScene

#: a centred sphere's analytic elongation must stay below this many pixels to count as round
CENTRED_PX = 0.25
#: meshes whose faces stray further than this (relative) from their sphere are not spheres
MAX_FACETING = 0.05


@dataclass(frozen=True)
class Sphere:
    """A node whose mesh is a sphere and whose world matrix keeps it one (a similarity)."""

    index: int
    centre: NDArray[np.float64]  #: (3,) world
    radius: float  #: world units
    faceting: float  #: 1 − (nearest face plane distance) / radius: how far the mesh is inside


def mesh_sphere(mesh: MeshData) -> tuple[NDArray[np.float64], float, float] | None:
    """``(centre (3,), radius, faceting)`` when every vertex of ``mesh`` lies on one sphere
    (relative spread ≤ 1e-4, centred on its bounding box) and no face plane strays more than
    :data:`MAX_FACETING` inside it; else None. The faceting ε bounds the outline: a convex
    polyhedron inscribed in a sphere of radius R contains the ball of radius (1 − ε)·R."""
    lo, hi = mesh.bounds
    ext = hi - lo
    if not ext.max() > 0.0 or ext.max() - ext.min() > 1e-4 * ext.max():
        return None
    centre = (lo + hi) / 2.0
    p = mesh.vertices[:, :3].astype(np.float64) - centre
    r = np.linalg.norm(p, axis=1)
    radius = float(r.max())
    if float(r.min()) < radius * (1.0 - 1e-4):
        return None
    tri = p.reshape(-1, 3, 3)
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(normal, axis=1)
    keep = length > 1e-12 * radius * radius
    if not keep.any():
        return None
    plane = np.abs(np.einsum("ij,ij->i", normal[keep], tri[keep, 0])) / length[keep]
    faceting = 1.0 - float(plane.min()) / radius
    return (centre, radius, faceting) if faceting <= MAX_FACETING else None


def scene_spheres(scene: ResolvedScene) -> list[Sphere]:
    """The scene's spheres: sphere meshes (:func:`mesh_sphere`) under similarity transforms."""
    fits: dict[int, tuple[NDArray[np.float64], float, float] | None] = {}
    out = []
    for it in scene.items:
        key = id(it.mesh)
        if key not in fits:
            fits[key] = mesh_sphere(it.mesh)
        fit = fits[key]
        if fit is None:
            continue
        m3 = it.world[:3, :3]
        gram = m3.T @ m3  # = s²·I for a rotation times a uniform scale s
        s2 = float(np.trace(gram)) / 3.0
        if not s2 > 0.0 or float(np.abs(gram - s2 * np.eye(3)).max()) > 1e-6 * s2:
            continue
        centre, radius, faceting = fit
        world_centre = (it.world @ np.append(centre, 1.0))[:3]
        out.append(Sphere(it.index, world_centre, radius * math.sqrt(s2), faceting))
    return out


def sphere_ellipse(theta: float, alpha: float) -> tuple[float, float]:
    """Semi-axes ``(a, b)`` of a sphere's silhouette on the image plane at unit distance, for
    a sphere whose centre is ``theta`` radians off the view axis and which subtends the
    half-angle ``alpha`` (sin α = radius / distance); requires θ + α < 90°.

    The tangent cone's generators in the plane of the axis and the centre reach the image
    plane at tan(θ ± α): a = (tan(θ+α) − tan(θ−α)) / 2. Across, at the ellipse's centre,
    the section of the cone gives b = sin α / √(cos²θ − sin²α). At θ = 0 both are tan α.
    """
    a = (math.tan(theta + alpha) - math.tan(theta - alpha)) / 2.0
    b = math.sin(alpha) / math.sqrt(math.cos(theta) ** 2 - math.sin(alpha) ** 2)
    return a, b


def sphere_expectations(scene: ResolvedScene, width: int, height: int,
                        spheres: Sequence[Sphere] | None = None) -> dict[int, float]:
    """Node index → roundness allowance (units of H) for each sphere centred in view in a
    ``width`` × ``height`` frame, from the scene's camera and geometry alone (no projection
    matrix): a sphere is *centred* when its analytic elongation ``a − b``
    (:func:`sphere_ellipse`) is below :data:`CENTRED_PX` of this frame. Allowance = that
    elongation + 3·ε·a for the mesh's faceting ε: an outline between the circles of radii
    (1 − ε)·R and R has equivalent-ellipse axes between (1 − ε)²·R and R / (1 − ε), so
    they differ by at most ≈ 3·ε·R. Spheres cut by the near or far plane are left out.
    """
    cam = scene.scene.camera
    eye = np.asarray(cam.eye, np.float64)
    forward = np.asarray(cam.target, np.float64) - eye
    forward /= np.linalg.norm(forward)
    to_h = 1.0 / (2.0 * math.tan(math.radians(cam.fov_y) / 2.0))  # image plane → units of H
    out = {}
    for s in scene_spheres(scene) if spheres is None else spheres:
        v = s.centre - eye
        d = float(np.linalg.norm(v))
        depth = float(v @ forward)
        if not (d > s.radius and depth - s.radius > cam.near and depth + s.radius < cam.far):
            continue
        theta = math.acos(min(1.0, max(-1.0, depth / d)))
        alpha = math.asin(s.radius / d)
        if theta + alpha >= math.radians(89.0):
            continue
        a, b = (v * to_h for v in sphere_ellipse(theta, alpha))
        if (a - b) * height < CENTRED_PX:
            out[s.index] = (a - b) + 3.0 * s.faceting * a
    return out
