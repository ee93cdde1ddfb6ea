"""The main job: scene files × sizes → PNGs, per-frame records and a report.

Data flow, one way::

    files ──plan()──▶ SceneRecord per file (validated + resolved, no GL) + Task per (scene, size)
          ──Worker.run(task)──▶ frame: PNG + out/<scene>/<W>x<H>.json (the FrameRecord)
          ──▶ out/report.json

:func:`plan` needs no GL, so a scene that does not validate or resolve fails there, named,
and never reaches a worker. A :class:`Worker` owns one :class:`~batchrender.gpu.Gpu` and
caches resolved scenes and meshes for its lifetime; the local run uses one in-process
worker. Everything a frame produces lands in its own files, so runs split across processes
or CI jobs gather by reading ``out/`` back.

A failure is contained where it happens: a bad scene fails that scene, a failing size fails
that frame, and the rest of the batch goes on.
"""

from __future__ import annotations

import re
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from . import __version__
from .errors import BatchrenderError
from .meshes import MeshLibrary
from .output import DEFAULT_PNG_LEVEL, write_json, write_png
from .scene import load_scene, parse_size

if TYPE_CHECKING:
    from .gpu import Gpu
    from .render import SceneRenderer
    from .resolve import ResolvedScene

Progress = Callable[[str], None]


@dataclass
class FrameRecord:
    """One (scene, size): what happened and what it cost. Written as ``<W>x<H>.json``."""

    scene: str
    size: str
    status: str = "pending"  #: "ok" | "failed"
    error: str | None = None
    png: str | None = None  #: relative to the output folder
    render_ms: float | None = None  #: draw, including MSAA resolve and glFinish
    readback_ms: float | None = None  #: glReadPixels (+ supersample filter)
    write_ms: float | None = None  #: PNG encode + atomic write
    samples: int = 0  #: MSAA samples used
    supersample: int = 1
    gl_renderer: str | None = None


@dataclass
class SceneRecord:
    """One scene file. Written as ``out/<scene>/scene.json`` by :func:`plan`."""

    scene: str  #: output folder name
    file: str
    status: str = "pending"  #: "ok" | "failed"
    error: str | None = None
    sizes: list[str] = field(default_factory=list)
    effects: dict[str, Any] = field(default_factory=dict)
    programs: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    frames: list[FrameRecord] = field(default_factory=list)


@dataclass(frozen=True)
class Task:
    """One unit of work: render ``scene`` (from ``file``) at ``size``. Picklable."""

    file: str
    scene: str
    size: str


@dataclass
class Plan:
    scenes: list[SceneRecord]
    tasks: list[Task]
    resolved: dict[str, ResolvedScene]  #: by scene name, for an in-process worker


@dataclass
class BatchResult:
    scenes: list[SceneRecord]
    gl: dict[str, object]
    out_dir: Path

    @property
    def frames(self) -> list[FrameRecord]:
        return [f for s in self.scenes for f in s.frames]

    @property
    def ok(self) -> bool:
        return all(s.status == "ok" for s in self.scenes)

    def summary(self) -> dict[str, int]:
        frames = self.frames
        return {
            "scenes": len(self.scenes),
            "scenes_failed": sum(s.status != "ok" for s in self.scenes),
            "frames": len(frames),
            "frames_ok": sum(f.status == "ok" for f in frames),
            "frames_failed": sum(f.status != "ok" for f in frames),
        }

    def as_dict(self) -> dict[str, Any]:
        return {"batchrender": __version__, "gl": self.gl, "summary": self.summary(),
                "scenes": [asdict(s) for s in self.scenes]}


_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]+")


def scene_names(files: Sequence[Path]) -> list[str]:
    """Output folder per scene file: its stem, made filesystem-safe; clashing stems get the
    parent folder's name too (``a/x.json``, ``b/x.json`` → ``a-x``, ``b-x``), then a number."""
    stems = [_UNSAFE.sub("_", f.stem).strip("._") or "scene" for f in files]
    out = []
    for f, s in zip(files, stems, strict=True):
        if stems.count(s) > 1:
            parent = _UNSAFE.sub("_", f.resolve().parent.name).strip("._") or "root"
            s = f"{parent}-{s}"
        out.append(s)
    seen: dict[str, int] = {}
    for i, s in enumerate(out):
        n = seen.get(s, 0)
        seen[s] = n + 1
        if n:
            out[i] = f"{s}-{n + 1}"
    return out


def plan(files: Sequence[Path], sizes: Sequence[str] | None, meshes: MeshLibrary) -> Plan:
    """Validate and resolve every scene (no GL) and list its (scene, size) tasks in order."""
    from .resolve import resolve

    override = [f"{w}x{h}" for w, h in (parse_size(s) for s in sizes)] if sizes else None
    scenes, tasks, resolved = [], [], {}
    for file, name in zip(files, scene_names(files), strict=True):
        rec = SceneRecord(name, str(file))
        scenes.append(rec)
        try:
            r = resolve(load_scene(file), file, meshes, name)
        except BatchrenderError as e:
            rec.status, rec.error = "failed", str(e)
            continue
        rec.status = "ok"
        rec.sizes = override or list(r.scene.render.sizes)
        rec.effects = r.effects.as_dict()
        rec.programs = [p.label for p in r.programs]
        rec.notes = list(r.notes)
        resolved[name] = r
        tasks += [Task(str(file), name, s) for s in rec.sizes]
    return Plan(scenes, tasks, resolved)


class Worker:
    """Renders tasks on one GL context, caching scenes, meshes and GPU resources for its life.

    ``resolved`` seeds the scene cache (the in-process worker reuses the plan's work).
    """

    def __init__(self, out_dir: Path, *, png_level: int = DEFAULT_PNG_LEVEL,
                 gpu: Gpu | None = None, resolved: dict[str, ResolvedScene] | None = None,
                 meshes: MeshLibrary | None = None) -> None:
        from .gpu import Gpu

        self.out_dir = out_dir
        self.png_level = png_level
        self.own_gpu = gpu is None
        self.gpu = gpu or Gpu()
        self.meshes = meshes or MeshLibrary()
        self._resolved: dict[str, ResolvedScene] = dict(resolved or {})
        self._renderers: dict[str, SceneRenderer | BatchrenderError] = {}

    def _renderer(self, task: Task) -> SceneRenderer:
        from .render import SceneRenderer
        from .resolve import resolve

        hit = self._renderers.get(task.scene)
        if hit is None:
            try:
                r = self._resolved.get(task.scene)
                if r is None:
                    file = Path(task.file)
                    r = resolve(load_scene(file), file, self.meshes, task.scene)
                hit = SceneRenderer(self.gpu, r)
                hit.programs()  # compile errors fail every size of the scene, reported once
            except BatchrenderError as e:
                hit = e
            if len(self._renderers) > 64:  # keep the cache bounded over a long batch
                self._renderers.pop(next(iter(self._renderers)))
            self._renderers[task.scene] = hit
        if isinstance(hit, BatchrenderError):
            raise hit
        return hit

    def run(self, task: Task) -> FrameRecord:
        fr = FrameRecord(task.scene, task.size, gl_renderer=self.gpu.info.renderer)
        try:
            renderer = self._renderer(task)
            w, h = parse_size(task.size)
            frame = renderer.render(w, h)
            t0 = time.perf_counter()
            rel = f"{task.scene}/{task.size}.png"
            write_png(self.out_dir / rel, frame.rgb, self.png_level)
            fr.write_ms = (time.perf_counter() - t0) * 1e3
            fr.png, fr.status = rel, "ok"
            fr.render_ms, fr.readback_ms = frame.draw_ms, frame.readback_ms
            fr.samples, fr.supersample = frame.samples, frame.supersample
        except BatchrenderError as e:
            fr.status, fr.error = "failed", str(e)
        except Exception as e:  # a bug or a driver failure: contained to this frame, with trace
            fr.status = "failed"
            fr.error = f"internal error: {type(e).__name__}: {e}\n{traceback.format_exc(limit=8)}"
        write_json(self.out_dir / task.scene / f"{task.size}.json", asdict(fr))
        return fr

    def close(self) -> None:
        if self.own_gpu:
            self.gpu.release()


def run_local(tasks: Sequence[Task], worker: Worker) -> Iterator[FrameRecord]:
    """The in-process executor: tasks in order on one worker."""
    for t in tasks:
        yield worker.run(t)


def run_batch(
    files: Sequence[Path],
    out_dir: Path,
    *,
    sizes: Sequence[str] | None = None,
    png_level: int = DEFAULT_PNG_LEVEL,
    progress: Progress | None = None,
    gpu: Gpu | None = None,
) -> BatchResult:
    """Render every scene at every size and write ``out_dir/report.json``.

    ``gpu``: reuse an existing context (tests); otherwise one is made here, and
    :class:`~batchrender.errors.ContextUnavailable` propagates before anything is written.
    """
    say = progress or (lambda _m: None)
    meshes = MeshLibrary()
    p = plan(files, sizes, meshes)
    worker = Worker(out_dir, png_level=png_level, gpu=gpu, resolved=p.resolved, meshes=meshes)
    by_name = {s.scene: s for s in p.scenes}
    try:
        for rec in p.scenes:
            if rec.status == "ok":
                write_json(out_dir / rec.scene / "scene.json",
                           {k: v for k, v in asdict(rec).items() if k != "frames"})
            else:
                say(f"✗ {rec.scene}: {_first_line(rec.error or '')}")
        n = len(p.tasks)
        for i, fr in enumerate(run_local(p.tasks, worker), start=1):
            by_name[fr.scene].frames.append(fr)
            detail = (f"{fr.render_ms:.1f} ms render, {fr.write_ms:.1f} ms write"
                      if fr.status == "ok" else _first_line(fr.error or ""))
            say(f"[{i}/{n}] {'✓' if fr.status == 'ok' else '✗'} {fr.scene} {fr.size}: {detail}")
        gl_info = worker.gpu.info.as_dict()
    finally:
        worker.close()
    for rec in p.scenes:
        failed = [f for f in rec.frames if f.status != "ok"]
        if failed and rec.status == "ok":
            rec.status = "failed"
            errors = dict.fromkeys(f.error or "" for f in failed)
            rec.error = "\n".join(errors) if len(errors) == 1 else (
                f"{len(failed)} of {len(rec.frames)} sizes failed: " + "; ".join(
                    f"{f.size}: {_first_line(f.error or '')}" for f in failed))
    result = BatchResult(p.scenes, gl_info, out_dir)
    write_json(out_dir / "report.json", result.as_dict())
    return result


def _first_line(text: str) -> str:
    lines = text.splitlines()
    return lines[0] + (f" (+{len(lines) - 1} more lines)" if len(lines) > 1 else "") if lines \
        else text
