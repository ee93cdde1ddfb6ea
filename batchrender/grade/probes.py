"""Probe scenes and the image measures the graders decide with (no GL here but the render).

Images are ``(H, W, 3) uint8`` top row first; coverage masks ``(H, W) bool`` come from the
object-id pass (each body drawn by the shader's own vertex stage), so "where a body is"
never depends on how it is shaded. Pixel positions in the evidence are ``[column, row]``
from the top-left corner; boxes are ``[x0, y0, x1, y1]`` inclusive.
"""

from __future__ import annotations

import copy
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..gl.resources import Gpu
from ..meshes import MeshLibrary
from ..render import SceneRenderer
from ..resolve import resolve
from ..scene import parse_scene
from ..sizes import parse_size
from .rubric import MaterialVariant, Rubric, Tolerance

Image = NDArray[np.uint8]
Mask = NDArray[np.bool_]

#: pixels around the bodies' bounding box that FLIP sees (its widest filter, at 67 pixels
#: per degree, reaches less than this far)
FLIP_MARGIN = 32
#: colours of the evidence overlays
FAIL_RGB = (255, 40, 40)
UNLIT_RGB = (40, 70, 160)


@dataclass
class Shot:
    """One probe render: colour and the coverage of the bodies."""

    rgb: Image
    covered: Mask


def probe_dict(rubric: Rubric, probe: str, shader: str | dict[str, str],
               variant: MaterialVariant) -> dict[str, Any]:
    """The probe scene with every material's shader replaced by ``shader`` (a built-in
    name or the student's ``{"vertex", "fragment"}`` files) and ``variant`` applied."""
    data = copy.deepcopy(rubric.probes[probe])
    for m in data.get("materials", {}).values():
        m.update(variant.overrides())
        m["shader"] = copy.deepcopy(shader)
    return data


def uniform_scales(data: dict[str, Any]) -> dict[str, Any] | None:
    """The probe scene with every non-uniform ``scale`` step made uniform (the cube root of
    its product, so the volume stays), or None when it has none.

    Under a uniform scale s, ``mat3(model)`` is s times a rotation and the normal matrix
    ``transpose(inverse(mat3(model)))`` is 1/s times the same rotation: once normalised,
    the normals agree. So a shader that fails a probe but passes this variant of it
    transforms its normals with the model matrix instead of the normal matrix."""
    out = copy.deepcopy(data)
    changed = False

    def walk(nodes: list[Any]) -> None:
        nonlocal changed
        for node in nodes:
            for step in node.get("transform", []):
                s = step.get("scale")
                if isinstance(s, list) and len(set(s)) > 1:
                    prod = float(np.prod(s))
                    step["scale"] = float(np.copysign(abs(prod) ** (1.0 / 3.0), prod))
                    changed = True
            walk(node.get("children", []))

    walk(out.get("objects", []))
    return out if changed else None


#: the rim probe's field of view (degrees): the camera close on the sphere's rim
RIM_FOV = 10.0


def light_behind(data: dict[str, Any]) -> dict[str, Any]:
    """The probe scene seen close on its first body's rim (a unit sphere under a translate
    and a uniform scale), with its first light on the line from the camera past the rim
    point, as far from it as the light was from the body.

    A specular term without the N·L guard lights the unlit side where R·V > 0. There
    R·V = 2(N·L)(N·V) − L·V < −L·V: it nears 1 only where the light is nearly opposite the
    view and N·V or N·L nearly 0 — at the rim, seen from this light. The band where an
    unguarded highlight of shininess h shows is thin (R·V ≈ 1 − 2(N·V)²), so the camera
    looks at the rim through a narrow field of view: at h = 60 the leak covers hundreds of
    pixels, where the rubric's own view (L·V ≈ −0.64 at the centre) shows it only at a low
    h (docs/grading.md). The scene unchanged when its body is not such a sphere."""
    out = copy.deepcopy(data)
    cam, lights, objs = out.get("camera", {}), out.get("lights", []), out.get("objects", [])
    if not lights or not objs:
        return out
    centre, radius = np.zeros(3), 1.0
    for step in objs[0].get("transform", []):
        if "translate" in step:
            centre = centre + np.asarray(step["translate"], np.float64)
        elif "scale" in step and isinstance(step["scale"], int | float):
            radius *= float(step["scale"])
        else:
            return out
    eye = np.asarray(cam.get("eye", [0, 0, 0]), np.float64)
    up = np.asarray(cam.get("up", [0, 1, 0]), np.float64)
    to_eye = eye - centre
    dist = float(np.linalg.norm(to_eye))
    if dist <= radius:
        return out
    e = to_eye / dist
    u = up - e * float(up @ e)
    if float(np.linalg.norm(u)) == 0.0:
        return out
    u /= float(np.linalg.norm(u))
    k = radius / dist  # the tangent point from the eye, towards the camera's up
    rim = centre + radius * (k * e + np.sqrt(1.0 - k * k) * u)
    ray = rim - eye
    ray /= float(np.linalg.norm(ray))
    far = float(np.linalg.norm(np.asarray(lights[0]["position"], np.float64) - centre))
    lights[0]["position"] = [float(x) for x in rim + ray * max(far, radius)]
    cam["target"] = [float(x) for x in rim]
    cam["fov_y"] = RIM_FOV
    return out


def render_probe(gpu: Gpu, meshes: MeshLibrary, data: dict[str, Any], base_dir: Path,
                 size: str) -> Shot:
    """Render a probe scene dict whose relative shader paths are inside ``base_dir``."""
    w, h = parse_size(size)
    file = base_dir / "scene.json"
    resolved = resolve(parse_scene(json.dumps(data), str(file)), file, meshes)
    frame = SceneRenderer(gpu, resolved).render(w, h, ids=True)
    assert frame.ids is not None
    return Shot(np.ascontiguousarray(frame.rgb), frame.ids >= 0)


def render_probe_float(gpu: Gpu, meshes: MeshLibrary, data: dict[str, Any], base_dir: Path,
                       size: str) -> NDArray[np.float32]:
    """The probe's colour before 8-bit rounding, ``(H, W, 3) float32`` top row first (the
    bases of :mod:`batchrender.grade.fit`)."""
    w, h = parse_size(size)
    file = base_dir / "scene.json"
    resolved = resolve(parse_scene(json.dumps(data), str(file)), file, meshes)
    out: NDArray[np.float32] = np.ascontiguousarray(
        SceneRenderer(gpu, resolved).render_float(w, h)[..., :3])
    return out


@dataclass(frozen=True)
class Bases:
    """A probe's per-term images from the reference shader, before 8-bit rounding:
    ``diffuse : (H, W, 3)`` (diffuse 1, nothing else; the colour included), ``specular :
    (H, W)`` (the specular base max(R·V, 0) or max(N·H, 0) where the light falls: specular 1
    at shininess 1 under the probe's white, unattenuated light), ``unlit`` (covered, and no
    light falls there) and the probe material's ``colour``."""

    diffuse: NDArray[np.float32]
    specular: NDArray[np.float32]
    unlit: Mask
    colour: NDArray[np.float64]


def bases(gpu: Gpu, meshes: MeshLibrary, rubric: Rubric, probe: str, shader: str,
          base_dir: Path, size: str, uniform: bool = False) -> Bases:
    """The probe's :class:`Bases` from the reference ``shader`` (a built-in name);
    ``uniform``: of its :func:`uniform_scales` variant."""

    def scene(variant: MaterialVariant) -> dict[str, Any]:
        data = probe_dict(rubric, probe, shader, variant)
        return (uniform_scales(data) or data) if uniform else data

    dif = render_probe_float(gpu, meshes, scene(
        MaterialVariant(ambient=0.0, diffuse=1.0, specular=0.0)), base_dir, size)
    spec = render_probe_float(gpu, meshes, scene(
        MaterialVariant(ambient=0.0, diffuse=0.0, specular=1.0, shininess=1.0)),
        base_dir, size)[..., 0]
    shot = render_probe(gpu, meshes, scene(MaterialVariant()), base_dir, size)
    materials: dict[str, Any] = rubric.probes[probe].get("materials", {})
    first: dict[str, Any] = next(iter(materials.values()), {})
    colour = first.get("color", [1.0, 1.0, 1.0])
    return Bases(dif, np.ascontiguousarray(spec), shot.covered & (dif.max(axis=2) <= 0.0),
                 np.asarray(colour, np.float64))


def residual_image(residual: NDArray[np.float32], bad: Mask) -> Image:
    """What a fit leaves: |residual| ×4 in grey, the pixels beyond the tolerance in red."""
    mag = np.clip(np.abs(residual).max(axis=2) * 4.0, 0, 255).astype(np.uint8)
    out: Image = np.repeat(mag[..., None], 3, axis=2)
    out[bad] = FAIL_RGB
    return out


def region(mask: Mask) -> dict[str, Any]:
    """Where a set of pixels is: count, bounding box and centroid ([column, row])."""
    rows, cols = np.nonzero(mask)
    if not rows.size:
        return {"pixels": 0}
    return {"pixels": int(rows.size),
            "bbox": [int(cols.min()), int(rows.min()), int(cols.max()), int(rows.max())],
            "centroid": [round(float(cols.mean()), 1), round(float(rows.mean()), 1)]}


def erode(mask: Mask, k: int) -> Mask:
    """Binary erosion by a (2k + 1)² square: a pixel stays when all its neighbours within
    ``k`` (in x and y) are set; the frame's outside counts as unset."""
    out = mask.copy()
    for _ in range(k):
        p = np.pad(out, 1, constant_values=False)
        acc = np.ones_like(out)
        for dy in (0, 1, 2):
            for dx in (0, 1, 2):
                acc &= p[dy:dy + out.shape[0], dx:dx + out.shape[1]]
        out = acc
    return out


def channel_difference(a: Image, b: Image) -> NDArray[np.int16]:
    """Per pixel, the largest absolute difference over R, G, B in 8-bit levels."""
    d: NDArray[np.int16] = np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=2)
    return d


def flip_map(reference: Image, test: Image) -> NDArray[np.float32]:
    """The FLIP error per pixel (NVIDIA's ꟻLIP, LDR, default 67 pixels per degree), in
    [0, 1]; from the ``flip-evaluator`` package."""
    import flip_evaluator

    ref = np.ascontiguousarray(reference, dtype=np.float32) / 255.0
    tst = np.ascontiguousarray(test, dtype=np.float32) / 255.0
    err = flip_evaluator.evaluate(ref, tst, "LDR", applyMagma=False)[0]
    out: NDArray[np.float32] = np.asarray(err, dtype=np.float32).reshape(reference.shape[:2])
    return out


@dataclass
class Comparison:
    """The student's probe image against the reference's (see :class:`Tolerance`)."""

    covered: int  #: pixels both cover
    coverage_diff: int  #: pixels only one covers
    coverage_fraction: float  #: coverage_diff / pixels either covers
    signal: int  #: covered pixels where either image is brighter than the threshold
    failing: int  #: covered pixels whose difference exceeds the threshold
    failing_fraction: float  #: failing / signal
    max_difference: int  #: 8-bit levels
    mean_difference: float  #: over the signal pixels, 8-bit levels
    flip_mean: float  #: FLIP over the signal pixels
    geometry_ok: bool
    shading_ok: bool
    fail_mask: Mask
    only_one: Mask
    diff: NDArray[np.int16]

    @property
    def ok(self) -> bool:
        return self.geometry_ok and self.shading_ok

    def measures(self, tol: Tolerance) -> dict[str, Any]:
        return {
            "covered_pixels": self.covered,
            "signal_pixels": self.signal,
            "coverage_differs_pixels": self.coverage_diff,
            "coverage_differs_fraction": self.coverage_fraction,
            "failing_pixels": self.failing,
            "failing_fraction": self.failing_fraction,
            "max_difference": self.max_difference,
            "mean_difference": self.mean_difference,
            "flip_mean": self.flip_mean,
            "tolerance": tol.model_dump(),
        }


def compare(student: Shot, reference: Shot, tol: Tolerance) -> Comparison:
    """Geometry first (coverage), then shading over the *signal*: the pixels both images
    cover where either is brighter than the threshold — where the term being checked shows
    (a specular-only probe's highlights are a few dozen pixels of thousands covered; a
    budget over all covered pixels would let a missing highlight pass)."""
    both = student.covered & reference.covered
    either = student.covered | reference.covered
    only_one = either & ~both
    n_either = int(either.sum())
    cov_frac = only_one.sum() / n_either if n_either else 0.0
    diff = channel_difference(student.rgb, reference.rgb)
    bright = np.maximum(student.rgb.max(axis=2), reference.rgb.max(axis=2)) > tol.pixel
    signal = both & bright
    fail = both & (diff > tol.pixel)  # a failing pixel is always a signal pixel
    n_fail, n_signal = int(fail.sum()), int(signal.sum())
    fail_frac = n_fail / n_signal if n_signal else 0.0
    flip_mean = 0.0
    if n_signal:  # FLIP on the bodies' box plus the reach of its filters: the rest is 0
        rows, cols = np.nonzero(either)
        y0, y1 = max(0, rows.min() - FLIP_MARGIN), rows.max() + FLIP_MARGIN + 1
        x0, x1 = max(0, cols.min() - FLIP_MARGIN), cols.max() + FLIP_MARGIN + 1
        flip = flip_map(reference.rgb[y0:y1, x0:x1], student.rgb[y0:y1, x0:x1])
        flip_mean = float(flip[signal[y0:y1, x0:x1]].mean())
    d_sig = diff[signal]
    return Comparison(
        covered=int(both.sum()), coverage_diff=int(only_one.sum()),
        coverage_fraction=float(cov_frac), signal=n_signal, failing=n_fail,
        failing_fraction=float(fail_frac),
        max_difference=int(diff[both].max()) if both.any() else 0,
        mean_difference=float(d_sig.mean()) if n_signal else 0.0, flip_mean=flip_mean,
        geometry_ok=bool(cov_frac <= tol.coverage and both.any()),
        shading_ok=bool(fail_frac <= tol.budget and flip_mean <= tol.flip_mean),
        fail_mask=fail, only_one=only_one, diff=diff,
    )


def difference_image(c: Comparison) -> Image:
    """The difference made visible: grey = 4 × the largest channel difference, red = a pixel
    beyond the threshold, yellow = covered by only one of the two images."""
    g = np.clip(c.diff.astype(np.int32) * 4, 0, 255).astype(np.uint8)
    out = np.repeat(g[:, :, None], 3, axis=2)
    out[c.fail_mask] = FAIL_RGB
    out[c.only_one] = (255, 220, 0)
    return out


def leak_image(student: Image, unlit: Mask, leak: Mask) -> Image:
    """Where the light leaks: the unlit region tinted blue, leaking pixels red (brighter
    where the leak is brighter), the rest of the student's image dimmed."""
    base = (student.astype(np.float32) * 0.5).astype(np.uint8)
    out = base.copy()
    out[unlit] = (0.5 * base[unlit] + 0.5 * np.array(UNLIT_RGB)).astype(np.uint8)
    level = student.max(axis=2).astype(np.float32) / 255.0
    red = np.stack([128 + 127 * level, 20 * level, 20 * level], axis=-1).astype(np.uint8)
    out[leak] = red[leak]
    return out


def shrink(img: Image, max_side: int) -> Image:
    """Downscale (box filter through Pillow, deterministic) so the longer side ≤ max_side."""
    h, w = img.shape[:2]
    if max(h, w) <= max_side:
        return img
    from PIL import Image as PILImage

    k = max_side / max(h, w)
    size = (max(1, round(w * k)), max(1, round(h * k)))
    out: Image = np.asarray(PILImage.fromarray(np.ascontiguousarray(img)).resize(
        size, PILImage.Resampling.BOX))
    return out


def to_height(img: Image, height: int) -> Image:
    """Scale (box filter) to ``height`` rows, keeping the aspect: frames of different sizes
    shown at one height show an undeformed body at one size (lengths are in units of H)."""
    h, w = img.shape[:2]
    if h <= height:
        return img
    from PIL import Image as PILImage

    size = (max(1, round(w * height / h)), height)
    out: Image = np.asarray(PILImage.fromarray(np.ascontiguousarray(img)).resize(
        size, PILImage.Resampling.BOX))
    return out
