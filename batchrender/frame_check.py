"""One frame's projection check: every vertex the colour pass drew landed where the geometry
says it must (:mod:`batchrender.expectation`), through the viewport the draw used.

The positions are the colour pass's own ``gl_Position`` (captured by transform feedback in
the draws that wrote the colour, :class:`batchrender.render.Capture`), mapped to the window
by GL's rule and the viewport read back from GL. So a wrong projection, aspect or field of
view, a viewport left from another size or a pixel short, or a shifted image shows in
every frame on its own, whatever else is in the scene: each body is measured whole,
occluded or not, inside the frame or not. Pure numpy (no GL). Why it holds:
docs/resolution-check.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .expectation import Basis, CameraCoords, Expected, basis, camera_coords, project, to_window
from .pixel_check import Body, PixelChecker, PixelSpots

if TYPE_CHECKING:
    from .capture import Capture
    from .resolve import ResolvedScene


#: ``worst`` of a body drawn wrong beyond measure (not written, or behind the eye): finite,
#: so that no infinity reaches a report
NOT_DRAWN = 1e12


@dataclass(frozen=True)
class BodyMeasure:
    """One body in one frame.

    ``vertices``: how many of its vertices were compared (those in front of the eye);
    ``error_px``: the largest distance, in pixels of the frame, between where a vertex was
    drawn and where the geometry puts it, and ``slack_px`` the float32 allowance at that
    vertex (``worst``: the largest error / allowance over the body's vertices: above 1
    fails); ``drawn_at`` and ``expected_at``: that vertex's two window positions (pixels,
    from the bottom-left corner). ``extent``: ``x0, y0, x1, y1`` of the drawn vertices in
    front of the eye, in units of the frame height from the frame centre, y up — the same
    at every size when the projection is right; ``inside``: the extent lies within the
    frame. ``note``: why the body was not measured, when so."""

    index: int
    name: str
    vertices: int
    error_px: float
    slack_px: float
    worst: float
    extent: tuple[float, float, float, float] | None
    inside: bool
    drawn_at: tuple[float, float] | None = None
    expected_at: tuple[float, float] | None = None
    note: str = ""
    extent_slack_px: float = 0.0

    @property
    def ok(self) -> bool:
        return self.worst <= 1.0

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> BodyMeasure:
        """Inverse of :meth:`as_dict` (as read back from a frame's JSON); ValueError saying
        which key and what was expected for anything else."""
        if not isinstance(d, Mapping):
            raise ValueError(f"expected a body's measures (a JSON object), got "
                             f"{type(d).__name__ if d is not None else 'null'}")
        name = d.get("name", "?")

        def bad(key: str, what: str) -> ValueError:
            got = "missing" if key not in d else f"got {d[key]!r:.40}"
            return ValueError(f"body {name!r:.40}: '{key}': expected {what}, {got}")

        def number(key: str, default: float | None = None) -> float:
            v = d.get(key, default)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise bad(key, "a finite number")
            return float(v)

        def count(key: str) -> int:
            v = d.get(key)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise bad(key, "a whole number ≥ 0")
            return v

        def point(key: str, n: int, required: bool = False) -> Any:
            if required and key not in d:
                raise bad(key, f"null or {n} finite numbers")
            v = d.get(key)
            if v is None:
                return None
            if (not isinstance(v, (list, tuple)) or len(v) != n
                    or any(isinstance(x, bool) or not isinstance(x, (int, float))
                           or not math.isfinite(x) for x in v)):
                raise bad(key, f"null or {n} finite numbers")
            return tuple(float(x) for x in v)

        if not isinstance(name, str):
            raise bad("name", "a string")
        if not isinstance(d.get("inside"), bool):
            raise bad("inside", "true or false")
        note = d.get("note", "")
        if not isinstance(note, str):
            raise bad("note", "a string")
        return cls(count("index"), name, count("vertices"), number("error_px"),
                   number("slack_px"), number("worst"), point("extent", 4, required=True),
                   d["inside"], point("drawn_at", 2), point("expected_at", 2), note,
                   number("extent_slack_px", 0.0))


class FrameChecker:
    """Checks one resolved scene's frames; the camera basis is worked out once."""

    def __init__(self, scene: ResolvedScene) -> None:
        self.scene = scene
        self.basis: Basis = basis(scene.scene.camera)
        self.eye_relative = scene.scene.render.precision == "float64"
        self.items = {it.index: it for it in scene.items}
        self._coords: dict[int, CameraCoords] = {}  # per body: the same at every size
        cam = scene.scene.camera
        self.depth_range = (cam.near, cam.far)
        self._pixel_checker: tuple[tuple[int, ...], PixelChecker] | None = None

    def __call__(self, capture: Capture, supersample: int = 1) -> list[BodyMeasure]:
        """Every captured body of ``capture`` (drawn at ``supersample`` × the frame size),
        in draw order; errors and allowances in pixels of the final frame."""
        return self.measure(capture, supersample)[0]

    def measure(self, capture: Capture, supersample: int = 1
                ) -> tuple[list[BodyMeasure], PixelSpots | None]:
        """:meth:`__call__`'s measures, and the pixel spot checks of the frame's body ids
        (:mod:`batchrender.pixel_check`; None when the capture holds no ids)."""
        out = []
        w, h, k = capture.width, capture.height, max(1, supersample)
        exps: dict[int, Expected] = {}
        for draw in capture.draws:
            it = self.items[draw.index]
            clip = capture.positions[draw.first:draw.first + draw.count]
            exp = exps[it.index] = project(self.basis, self._coords_of(it.index), w, h)
            out.append(_measure(it.index, it.name, clip, draw.viewport, exp, w, h, k,
                                self.depth_range))
        for index in capture.skipped:
            out.append(BodyMeasure(index, self.items[index].name, 0, 0.0, 0.0, 0.0, None, False,
                                   note="beyond the frame's capture budget"))
        if capture.ids is None:
            return out, None
        drawn = [d.index for d in capture.draws] + list(capture.skipped)
        return out, self._pixels(drawn)(capture.ids, w, h, k, capture.sample_positions,
                                        capture.reversed_z, exps)

    def _coords_of(self, index: int) -> CameraCoords:
        cc = self._coords.get(index)
        if cc is None:
            it = self.items[index]
            cc = self._coords[index] = camera_coords(
                self.basis, it.world, it.mesh.vertices[:, :3], eye_relative=self.eye_relative)
        return cc

    def _pixels(self, drawn: list[int]) -> PixelChecker:
        key = tuple(drawn)
        if self._pixel_checker is None or self._pixel_checker[0] != key:
            bodies = []
            for index in drawn:
                it = self.items[index]
                sphere = it.world if it.program.exact_sphere else None
                bodies.append(Body(index, it.name, not it.program.writes_body, sphere))
            coords = {b.index: self._coords_of(b.index) for b in bodies if b.sphere is None}
            near, far = self.depth_range
            seed = int(self.scene.digest[:12], 16)
            self._pixel_checker = (key, PixelChecker(self.basis, bodies, coords, near, far,
                                                     seed))
        return self._pixel_checker[1]


def _measure(index: int, name: str, clip: Any, viewport: tuple[float, float, float, float],
             exp: Any, w: int, h: int, k: int, depth_range: tuple[float, float]) -> BodyMeasure:
    if not np.isfinite(clip).all():  # a vertex the draw did not write (or wrote as NaN)
        return BodyMeasure(index, name, 0, 0.0, 0.0, NOT_DRAWN, None, False,
                           note="gl_Position was not written for every vertex")
    win, cw = to_window(clip, viewport)
    # compare the vertices the geometry puts in front of the eye by more than the float32
    # bound on w (closer, GL may draw it on either side); one of those drawn behind it
    # (w ≤ 0) is as wrong as it gets
    front = exp.depth > exp.depth_slack
    if not front.any():
        return BodyMeasure(index, name, 0, 0.0, 0.0, 0.0, None, False,
                           note="no vertex in front of the eye beyond float32's bound")
    flipped = front & ~(cw > 0.0)
    if flipped.any():
        f = int(np.argmax(flipped))
        return BodyMeasure(
            index, name, int(front.sum()), 0.0, 0.0, NOT_DRAWN, None, False, None,
            (float(exp.window[f, 0]) / k, float(exp.window[f, 1]) / k),
            f"vertex {f} is {exp.depth[f]:.3g} in front of the eye (float32 can move it by "
            f"{exp.depth_slack[f]:.2g}) but was drawn behind it (clip w {cw[f]:.3g})")
    err = np.hypot(*(win[front] - exp.window[front]).T) / k
    slack = exp.slack[front] / k
    ratio = err / slack
    j = int(np.argmax(ratio))
    # the extent: the vertices the geometry puts between the near and far planes (the ones
    # that can be seen; a vertex next to the eye plane lands arbitrarily far off the frame)
    near, far = depth_range
    seen = front & (exp.depth >= near) & (exp.depth <= far) & (cw > 0.0)
    xs, ys = win[seen, 0], win[seen, 1]
    extent = None
    inside = False
    extent_slack = float(exp.slack[seen].max()) / k if xs.size else 0.0
    if xs.size:
        extent = (float((xs.min() - w / 2) / h), float((ys.min() - h / 2) / h),
                  float((xs.max() - w / 2) / h), float((ys.max() - h / 2) / h))
        inside = bool(xs.min() >= 0 and ys.min() >= 0 and xs.max() <= w and ys.max() <= h)
    fw = win[front][j]
    ew = exp.window[front][j]
    finite = bool(np.isfinite(fw).all() and np.isfinite(err[j]))
    return BodyMeasure(
        index, name, int(front.sum()),
        float(err[j]) if finite else 0.0, float(slack[j]),
        min(float(ratio[j]), NOT_DRAWN) if finite else NOT_DRAWN, extent, inside,
        (float(fw[0]) / k, float(fw[1]) / k) if finite else None,
        (float(ew[0]) / k, float(ew[1]) / k),
        "" if finite else "a vertex in front of the eye was drawn at no finite position",
        extent_slack)
