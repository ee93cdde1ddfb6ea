"""Records: what a run did, per frame, per scene and for the whole batch.

Typed all the way through: a frame's measures are
:class:`~batchrender.frame_check.BodyMeasure` values, a scene's resolution check a
:class:`SceneCheck`. They become JSON only at the file boundary
(:meth:`FrameRecord.as_dict`, :meth:`SceneRecord.as_dict`, :meth:`BatchResult.as_dict`,
and :mod:`batchrender.outdir`, which writes and reads them). Everything that reports reads
these and never the runner.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from . import __version__
from .errors import json_path
from .frame_check import BodyMeasure
from .pixel_check import PixelSpots
from .sizes import is_size

#: the resolution check's two kinds of failure: a frame whose vertices are not where the
#: geometry puts them, and a body whose extent differs between two sizes
#: the status of a frame (and a scene) a stopped run did not get to
INTERRUPTED = "interrupted"

POSITION = "position"
EXTENT = "extent"
#: the pixel spot checks: a pixel whose nearest body (an independent float64 ray cast) is
#: not the body whose id the colour pass wrote there
PIXEL = "pixel"
#: the severity of a failure that is not a distance (``Failure.reason``): beyond measure
BEYOND_MEASURE = 1e12


@dataclass
class FrameRecord:
    """One (scene, size): what happened and what it cost. Written as ``<W>x<H>.json``."""

    scene: str
    size: str
    #: "ok" | "failed" | "interrupted" (the run was stopped before this frame was rendered)
    status: str = "pending"
    error: str | None = None
    png: str | None = None  #: relative to the output folder
    render_ms: float | None = None  #: draw (with the capture of gl_Position), MSAA resolve
    readback_ms: float | None = None  #: glReadPixels (+ supersample filter)
    write_ms: float | None = None  #: PNG encode + atomic write
    samples: int = 0  #: MSAA samples used
    supersample: int = 1
    gl_renderer: str | None = None
    measure_ms: float | None = None  #: the projection check (None: --no-check)
    #: every drawn body's measures (batchrender.frame_check), or None (--no-check)
    bodies: list[BodyMeasure] | None = None
    png_encoder: str | None = None  #: batchrender.output.png_encoder() where it was written
    scene_digest: str | None = None  #: the version of the scene it shows (ResolvedScene.digest)
    #: the pixel spot checks of the frame's body ids (batchrender.pixel_check), or None
    pixels: PixelSpots | None = None

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> FrameRecord:
        """Inverse of :meth:`as_dict`; keys it does not know are ignored. ValueError saying
        which key and what was expected for a record it cannot read."""
        _check_fields(d, "a frame record", _FRAME_FIELDS)
        known = {f.name for f in fields(cls)}
        rec = cls(**{k: v for k, v in d.items() if k in known and k not in ("bodies", "pixels")})
        if d.get("pixels") is not None:
            try:
                rec.pixels = PixelSpots.from_dict(d["pixels"])
            except ValueError as e:
                raise ValueError(f"'pixels': {e}") from None
        bodies = d.get("bodies")
        if bodies is not None:
            if not isinstance(bodies, list):
                raise ValueError(f"'bodies': expected null or a list of body measures, got "
                                 f"{_kind(bodies)}")
            out = []
            for i, b in enumerate(bodies):
                try:
                    out.append(BodyMeasure.from_dict(b))
                except ValueError as e:
                    raise ValueError(f"'bodies[{i}]': {e}") from None
            rec.bodies = out
        return rec


def _kind(v: Any) -> str:
    """What a JSON value is, for a message."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return f"{str(v).lower()}"
    if isinstance(v, (int, float)):
        return f"the number {v!r:.40}"
    if isinstance(v, str):
        return f"the string {v!r:.40}"
    return "a list" if isinstance(v, list) else f"a {type(v).__name__}"


def _is_number(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)


def _is_count(v: Any, least: int = 0) -> bool:
    return not isinstance(v, bool) and isinstance(v, int) and v >= least


def _is_strings(v: Any) -> bool:
    return isinstance(v, list) and all(isinstance(x, str) for x in v)


def _is_sizes(v: Any) -> bool:
    return isinstance(v, list) and all(isinstance(x, str) and is_size(x) for x in v)


_STR = ("a string", lambda v: isinstance(v, str))
_OPT_STR = ("null or a string", lambda v: v is None or isinstance(v, str))
_OPT_MS = ("null or a finite number", lambda v: v is None or _is_number(v))
_SIZE = ("a size such as 640x480", lambda v: isinstance(v, str) and is_size(v))
#: key → (what is expected, test, required)
_FRAME_FIELDS: dict[str, tuple[str, Any, bool]] = {
    "scene": (*_STR, True), "size": (*_SIZE, True), "status": (*_STR, False),
    "error": (*_OPT_STR, False), "png": (*_OPT_STR, False),
    "render_ms": (*_OPT_MS, False), "readback_ms": (*_OPT_MS, False),
    "write_ms": (*_OPT_MS, False), "measure_ms": (*_OPT_MS, False),
    "samples": ("a whole number ≥ 0", _is_count, False),
    "supersample": ("a whole number ≥ 1", lambda v: _is_count(v, 1), False),
    "gl_renderer": (*_OPT_STR, False), "png_encoder": (*_OPT_STR, False),
    "scene_digest": (*_OPT_STR, False),
}
_SCENE_FIELDS: dict[str, tuple[str, Any, bool]] = {
    "scene": (*_STR, True), "file": (*_STR, True), "status": (*_STR, False),
    "error": (*_OPT_STR, False),
    "sizes": ("a list of sizes such as 640x480", _is_sizes, False),
    "effects": ("a JSON object", lambda v: isinstance(v, dict), False),
    "programs": ("a list of strings", _is_strings, False),
    "notes": ("a list of strings", _is_strings, False),
    "digest": (*_OPT_STR, False),
}


#: how deep a record may nest (as written: 4 levels, a body's extent in a frame record);
#: refused deeper, before anything recursive (dataclasses.asdict, the report's JSON) meets it
MAX_RECORD_DEPTH = 32


def _check_values(d: Any) -> None:
    """ValueError naming the JSON path of the first integer no double can hold (which
    ``math.isfinite`` and ``float`` refuse with an OverflowError), or of a value nested
    deeper than :data:`MAX_RECORD_DEPTH` (iterative: any depth)."""
    stack: list[tuple[tuple[int | str, ...], Any]] = [((), d)]
    while stack:
        loc, v = stack.pop()
        if len(loc) > MAX_RECORD_DEPTH:
            raise ValueError(f"'{json_path(loc)}': nested too deep (at most "
                             f"{MAX_RECORD_DEPTH} levels)")
        if isinstance(v, int) and not isinstance(v, bool):
            try:
                float(v)
            except OverflowError:
                raise ValueError(f"'{json_path(loc)}': an integer of {len(str(abs(v)))} digits "
                                 "is out of range (expected a number a double can hold)") from None
        elif isinstance(v, Mapping):
            stack.extend(((*loc, str(k)), x) for k, x in reversed(list(v.items())))
        elif isinstance(v, list):
            stack.extend(((*loc, i), x) for i, x in reversed(list(enumerate(v))))


def _check_fields(d: Any, what: str, spec: Mapping[str, tuple[str, Any, bool]]) -> None:
    """ValueError unless ``d`` is a JSON object whose known keys hold what ``spec`` says,
    with every number one a double can hold, nested at most :data:`MAX_RECORD_DEPTH` deep."""
    if not isinstance(d, Mapping):
        raise ValueError(f"expected {what} (a JSON object), got {_kind(d)}")
    _check_values(d)
    for key, (expected, ok, required) in spec.items():
        if key not in d:
            if required:
                raise ValueError(f"'{key}': missing (expected {expected})")
            continue
        if not ok(d[key]):
            raise ValueError(f"'{key}': expected {expected}, got {_kind(d[key])}")


#: the FrameRecord fields that are measured durations: they differ between two runs of the
#: same batch, everything else is the same (tests compare runs without them)
TIMING_FIELDS = ("render_ms", "readback_ms", "write_ms", "measure_ms")


@dataclass(frozen=True)
class Failure:
    """A failed check. ``position`` (one size: ``size_a == size_b``): a vertex of
    ``object`` was drawn ``value_a`` pixels from where the geometry puts it, more than its
    float32 allowance ``tolerance``; ``detail`` says where. ``extent`` (two sizes): an
    edge (``detail``: x0, y0, x1 or y1) of the body's extent, in units of the frame height,
    is ``value_a`` at ``size_a`` and ``value_b`` at ``size_b``, more than ``tolerance``
    apart."""

    scene: str
    object: str
    size_a: str
    size_b: str
    measure: str
    value_a: float
    value_b: float
    tolerance: float
    detail: str = ""
    #: when set, what went wrong in words, in place of a distance and its allowance: a
    #: vertex in front of the eye drawn behind it, gl_Position not written (``value_a`` and
    #: ``tolerance`` are then 0), a pixel showing the wrong body (``pixel``: ``value_a``
    #: the frame's wrong pixels of ``value_b`` judged)
    reason: str = ""

    def __str__(self) -> str:
        if self.reason:
            return f"{self.scene}: {self.object} at {self.size_a}: {self.reason}"
        if self.measure == POSITION:
            return (f"{self.scene}: {self.object} at {self.size_a}: drawn {self.value_a:.3g} px "
                    f"from where the geometry puts it (allowed {self.tolerance:.2g} px"
                    + (f"; {self.detail}" if self.detail else "") + ")")
        d = abs(self.value_a - self.value_b)
        return (f"{self.scene}: {self.object}: extent {self.detail} {self.size_a} = "
                f"{self.value_a:.5g} vs {self.size_b} = {self.value_b:.5g}, |Δ| {d:.3g} > "
                f"tolerance {self.tolerance:.3g} (units of H)")

    @property
    def severity(self) -> float:
        """How far out of tolerance, in units of the tolerance (> 1 for every failure)."""
        if self.measure == PIXEL:  # just past: a wrong share of the judged pixels
            return 1.0 + self.value_a / max(self.value_b, 1.0)
        if self.reason:
            return BEYOND_MEASURE
        d = self.value_a if self.measure == POSITION else abs(self.value_a - self.value_b)
        return d / self.tolerance if self.tolerance > 0 else math.inf

    def as_dict(self) -> dict[str, Any]:
        return {**asdict(self), "text": str(self)}


@dataclass
class SceneCheck:
    """Everything the check found for one scene, as kept in the report."""

    scene: str
    sizes: list[str]  #: sizes with measures, in size order
    measured: list[str] = field(default_factory=list)  #: bodies measured at some size
    compared: list[str] = field(default_factory=list)  #: bodies whose extents were compared
    excluded: dict[str, str] = field(default_factory=dict)  #: body → why not measured
    #: body → size → {"error_px", "slack_px", "worst", "ok"}: the frame check
    positions: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)
    #: body → edge → the worst pair: {"sizes", "values", "difference", "tolerance", "ok"}
    agreement: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)
    failures: list[Failure] = field(default_factory=list)
    unmeasured: dict[str, str] = field(default_factory=dict)  #: size → why it has no measures
    note: str = ""  #: why nothing could be checked, when so
    digest: str | None = None  #: the scene version its frames show
    #: size → the pixel spot checks: {"cast", "judged", "wrong"}
    spots: dict[str, dict[str, int]] = field(default_factory=dict)

    @property
    def status(self) -> str:
        if self.failures:
            return "failed"
        return "passed" if self.measured else "vacuous"

    def failed_at(self, size: str) -> list[Failure]:
        """The failures involving ``size``, in their order (indexed once per list of
        failures: a page or table asks per size, and a scene may have hundreds)."""
        index = self.__dict__.get("_by_size")
        if index is None or index[0] != len(self.failures):
            by: dict[str, list[Failure]] = {}
            for f in self.failures:
                by.setdefault(f.size_a, []).append(f)
                if f.size_b != f.size_a:
                    by.setdefault(f.size_b, []).append(f)
            index = self.__dict__["_by_size"] = (len(self.failures), by)
        return list(index[1].get(size, []))

    def as_dict(self) -> dict[str, Any]:
        return {"status": self.status, "digest": self.digest, "sizes": self.sizes,
                "measured": self.measured, "compared": self.compared,
                "excluded": self.excluded, "positions": self.positions,
                "agreement": self.agreement, "unmeasured": self.unmeasured, "note": self.note,
                "spots": self.spots,
                "failures": [f.as_dict() for f in self.failures]}

    @classmethod
    def from_dict(cls, scene: str, d: Mapping[str, Any]) -> SceneCheck:
        """Inverse of :meth:`as_dict`."""
        fails = [Failure(**{k: v for k, v in f.items() if k != "text"})
                 for f in d.get("failures", [])]
        return cls(scene, list(d.get("sizes", [])), list(d.get("measured", [])),
                   list(d.get("compared", [])), dict(d.get("excluded", {})),
                   dict(d.get("positions", {})), dict(d.get("agreement", {})), fails,
                   dict(d.get("unmeasured", {})), str(d.get("note", "")), d.get("digest"),
                   dict(d.get("spots", {})))


@dataclass
class SceneRecord:
    """One scene file. Written as ``out/<scene>/scene.json`` (without its frames and check)
    before its frames are rendered."""

    scene: str  #: output folder name
    file: str
    #: "ok" | "failed" | "interrupted" (loaded, some sizes not rendered: the run was stopped)
    status: str = "pending"
    error: str | None = None
    sizes: list[str] = field(default_factory=list)
    effects: dict[str, Any] = field(default_factory=dict)
    programs: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    frames: list[FrameRecord] = field(default_factory=list)
    check: SceneCheck | None = None  #: the resolution check, once run
    digest: str | None = None  #: the scene version it was planned at (ResolvedScene.digest)

    def as_dict(self) -> dict[str, Any]:
        d = asdict(replace(self, frames=[], check=None))
        d["frames"] = [f.as_dict() for f in self.frames]
        d["check"] = self.check.as_dict() if self.check is not None else None
        return d

    def meta_dict(self) -> dict[str, Any]:
        """What ``scene.json`` holds: the record without its frames and check."""
        return {k: v for k, v in asdict(replace(self, frames=[], check=None)).items()
                if k not in ("frames", "check")}

    @classmethod
    def from_meta(cls, d: Mapping[str, Any]) -> SceneRecord:
        """Inverse of :meth:`meta_dict`; ValueError saying which key and what was expected
        for one it cannot read."""
        _check_fields(d, "a scene record", _SCENE_FIELDS)
        known = {f.name for f in fields(cls)} - {"frames", "check"}
        return cls(**{k: v for k, v in d.items() if k in known})


@dataclass
class BatchResult:
    scenes: list[SceneRecord]
    gl: dict[str, object]
    out_dir: Path
    #: how the batch ran: executor, jobs, scheduler, PNG encoder and level, check on/off
    run: dict[str, object] = field(default_factory=dict)

    @property
    def frames(self) -> list[FrameRecord]:
        return [f for s in self.scenes for f in s.frames]

    @property
    def ok(self) -> bool:
        """Every scene rendered at every size, and no resolution check failed."""
        return all(s.status == "ok" and (s.check is None or s.check.status != "failed")
                   for s in self.scenes)

    def summary(self) -> dict[str, int]:
        frames = self.frames
        checked = [s.check for s in self.scenes if s.check is not None]
        return {
            "scenes": len(self.scenes),
            "scenes_failed": sum(s.status not in ("ok", INTERRUPTED) for s in self.scenes),
            "scenes_interrupted": sum(s.status == INTERRUPTED for s in self.scenes),
            "frames": len(frames),
            "frames_ok": sum(f.status == "ok" for f in frames),
            "frames_failed": sum(f.status not in ("ok", INTERRUPTED) for f in frames),
            "frames_interrupted": sum(f.status == INTERRUPTED for f in frames),
            "scenes_checked": len(checked),
            "checks_failed": sum(len(c.failures) for c in checked),
        }

    def as_dict(self) -> dict[str, Any]:
        return {"batchrender": __version__, "gl": self.gl, "run": self.run,
                "summary": self.summary(), "scenes": [s.as_dict() for s in self.scenes]}


def checks_of(scenes: Iterable[SceneRecord]) -> dict[str, SceneCheck]:
    """The checks the records hold, by scene."""
    return {rec.scene: rec.check for rec in scenes if rec.check is not None}


def settle(rec: SceneRecord) -> None:
    """A loaded scene fails when any of its frames failed; its error then says which. One
    with no failed frame but frames an interrupted run never rendered is "interrupted"."""
    failed = [f for f in rec.frames if f.status not in ("ok", INTERRUPTED)]
    stopped = [f for f in rec.frames if f.status == INTERRUPTED]
    if failed and rec.status == "ok":
        rec.status = "failed"
        errors = dict.fromkeys(f.error or "" for f in failed)
        rec.error = "\n".join(errors) if len(errors) == 1 else (
            f"{len(failed)} of {len(rec.frames)} sizes failed: " + "; ".join(
                f"{f.size}: {first_line(f.error or '')}" for f in failed))
    elif stopped and rec.status == "ok":
        rec.status = INTERRUPTED
        rec.error = (f"{len(stopped)} of {len(rec.frames)} sizes not rendered "
                     f"({', '.join(f.size for f in stopped)}): {stopped[0].error}")


def first_line(text: str) -> str:
    """The first line of ``text``, and how many more there are."""
    lines = text.splitlines()
    return lines[0] + (f" (+{len(lines) - 1} more lines)" if len(lines) > 1 else "") if lines \
        else text
