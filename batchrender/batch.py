"""The main job: scene files × sizes → PNGs, per-frame records and a report.

Data flow, one way::

    files ──plan()──▶ SceneRecord per file (validated + resolved, no GL) + Task per (scene, size)
          ──executor──▶ Worker.run(task)──▶ frame: PNG + out/<scene>/<W>x<H>.json (FrameRecord)
          ──▶ FrameRecords in plan order ──▶ check ──▶ out/report.json

:func:`plan` needs no GL, so a scene that does not validate or resolve fails there, named,
and never reaches a worker. Its tasks come **scene by scene** (every size of a scene, then
the next scene), and a shard keeps that order. A :class:`Worker` owns one
:class:`~batchrender.gpu.Gpu` (one context for its lifetime, with the programs, buffers and
framebuffers cached on it) and the renderers of the scenes it is on: an executor releases
a scene (:meth:`~Worker.release`) once the worker has rendered its last task of it, and
whatever the order of tasks, at most :attr:`Worker.SCENES_KEPT` scenes stay. The
executors (:mod:`batchrender.executors`): one in-process worker (``--jobs 1``), worker
processes (``--jobs N``) or a Dask cluster (``--executor dask``); each yields the records in
plan order. Everything a frame produces lands in its own files, so runs split across
processes, machines or CI jobs gather by reading ``out/`` back.

A failure is contained where it happens: a bad scene fails that scene, a failing size fails
that frame, and the rest of the batch goes on.
"""

from __future__ import annotations

import os
import re
import time
import zlib
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from . import __version__
from .errors import BatchrenderError
from .meshes import MeshLibrary
from .output import DEFAULT_PNG_LEVEL, png_encoder, write_json, write_png
from .scene import load_scene, parse_size

if TYPE_CHECKING:
    from .check import FrameMeasurer
    from .executors import Executor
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
    measure_ms: float | None = None  #: id pass + silhouette measures (None: --no-check)
    #: every visible object's silhouette (batchrender.check.Silhouette as a dict), or None
    silhouettes: list[dict[str, Any]] | None = None
    png_encoder: str | None = None  #: batchrender.output.png_encoder() where it was written

#: the FrameRecord fields that are measured durations: they differ between two runs of the
#: same batch, everything else is the same (tests compare runs without them)
TIMING_FIELDS = ("render_ms", "readback_ms", "write_ms", "measure_ms")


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
    check: dict[str, Any] | None = None  #: the resolution check (batchrender.check.SceneCheck)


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
    #: how the batch ran: executor, jobs, scheduler, PNG encoder and level, check on/off
    run: dict[str, object] = field(default_factory=dict)

    @property
    def frames(self) -> list[FrameRecord]:
        return [f for s in self.scenes for f in s.frames]

    @property
    def ok(self) -> bool:
        """Every scene rendered at every size, and no resolution check failed."""
        return all(s.status == "ok" and (s.check is None or s.check["status"] != "failed")
                   for s in self.scenes)

    def summary(self) -> dict[str, int]:
        frames = self.frames
        checked = [s.check for s in self.scenes if s.check is not None]
        return {
            "scenes": len(self.scenes),
            "scenes_failed": sum(s.status != "ok" for s in self.scenes),
            "frames": len(frames),
            "frames_ok": sum(f.status == "ok" for f in frames),
            "frames_failed": sum(f.status != "ok" for f in frames),
            "scenes_checked": len(checked),
            "checks_failed": sum(len(c["failures"]) for c in checked),
        }

    def as_dict(self) -> dict[str, Any]:
        return {"batchrender": __version__, "gl": self.gl, "run": self.run,
                "summary": self.summary(), "scenes": [asdict(s) for s in self.scenes]}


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


def shard_of(file: str | Path, size: str, shards: int) -> int:
    """The shard, 1 … ``shards``, that renders (``file``, ``size``): a hash of the pair alone
    (the file's normalised path as given, and the size), so a pair's shard never depends on
    which other pairs the batch holds. Every job of a split run must name the files alike."""
    key = f"{os.path.normpath(file)}\0{size}".replace(os.sep, "/")
    return zlib.crc32(key.encode()) % shards + 1


def parse_shard(text: str) -> tuple[int, int]:
    """``"K/N"`` with 1 ≤ K ≤ N → ``(K, N)``; raises ValueError saying what was expected."""
    m = re.fullmatch(r"\s*(\d+)\s*/\s*(\d+)\s*", text)
    if not m or not 1 <= int(m.group(1)) <= int(m.group(2)) <= 10_000:
        raise ValueError(f"expected K/N with 1 ≤ K ≤ N ≤ 10000, such as 2/4, got {text!r}")
    return int(m.group(1)), int(m.group(2))


def plan(files: Sequence[Path], sizes: Sequence[str] | None, meshes: MeshLibrary,
         shard: tuple[int, int] | None = None) -> Plan:
    """Validate and resolve every scene (no GL) and list its (scene, size) tasks in order:
    scene by scene, each scene's sizes together (the workers rely on it to drop a scene's
    renderer after its last size).

    ``shard = (k, n)`` keeps only the pairs :func:`shard_of` assigns to shard k of n.
    """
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
        tasks += [Task(str(file), name, s) for s in rec.sizes
                  if shard is None or shard_of(file, s, shard[1]) == shard[0]]
    return Plan(scenes, tasks, resolved)


@dataclass
class _SceneState:
    """What a worker holds for one scene: its renderer (or why it cannot have one) and the
    measurer of its frames."""

    renderer: SceneRenderer | BatchrenderError
    measurer: FrameMeasurer | None = None


class Worker:
    """Renders tasks on one GL context, caching GPU resources for its life and the scenes it
    is on until they are released.

    ``resolved`` seeds the scene cache (the in-process worker reuses the plan's work; a
    worker process is sent each scene once); a scene not in it is loaded from its file.
    ``check``: also draw the object-id pass and store every object's silhouette measures in
    the frame's record (:mod:`batchrender.check`), for the cross-size check.
    """

    #: scenes whose renderers stay when nobody releases them (e.g. a Dask worker, which
    #: gets tasks in any order): the least recently used beyond this are released
    SCENES_KEPT = 4

    def __init__(self, out_dir: Path, *, png_level: int = DEFAULT_PNG_LEVEL,
                 gpu: Gpu | None = None, resolved: dict[str, ResolvedScene] | None = None,
                 meshes: MeshLibrary | None = None, check: bool = True) -> None:
        from .gpu import Gpu

        self.out_dir = out_dir
        self.png_level = png_level
        self.check = check
        self.own_gpu = gpu is None
        self.gpu = gpu or Gpu()
        self.meshes = meshes or MeshLibrary()
        self.encoder = png_encoder()
        self._resolved: dict[str, ResolvedScene] = dict(resolved or {})
        self._scenes: OrderedDict[str, _SceneState] = OrderedDict()

    def add_scene(self, name: str, resolved: ResolvedScene) -> None:
        """Use this resolved scene for the tasks named ``name`` (instead of its file)."""
        self._resolved[name] = resolved

    @property
    def scenes(self) -> list[str]:
        """The scenes this worker holds renderers for, least recently used first."""
        return list(self._scenes)

    def release(self, name: str) -> None:
        """Done with scene ``name``: drop its renderer, measurer and resolved scene, and
        let the context release what no remaining scene uses beyond its bounds
        (:meth:`Gpu.trim`). Rendering it again later loads it again (from its file, unless
        it is added again)."""
        state = self._scenes.pop(name, None)
        self._resolved.pop(name, None)
        if state is None:
            return
        if not isinstance(state.renderer, BatchrenderError):
            state.renderer.close()
        self.gpu.trim()

    def _state(self, task: Task) -> _SceneState:
        from .render import SceneRenderer
        from .resolve import resolve

        hit = self._scenes.get(task.scene)
        if hit is not None:
            self._scenes.move_to_end(task.scene)
            return hit
        while len(self._scenes) >= self.SCENES_KEPT:
            self.release(next(iter(self._scenes)))
        try:
            r = self._resolved.get(task.scene)
            if r is None:
                file = Path(task.file)
                r = resolve(load_scene(file), file, self.meshes, task.scene)
            made = SceneRenderer(self.gpu, r)
            try:
                made.programs()  # compile errors fail every size of the scene, reported once
            except BatchrenderError:
                made.close()
                raise
            renderer: SceneRenderer | BatchrenderError = made
        except BatchrenderError as e:
            renderer = e
        hit = self._scenes[task.scene] = _SceneState(renderer)
        return hit

    def run(self, task: Task) -> FrameRecord:
        fr = FrameRecord(task.scene, task.size, gl_renderer=self.gpu.info.renderer)
        try:
            state = self._state(task)
            if isinstance(state.renderer, BatchrenderError):
                raise state.renderer
            renderer = state.renderer
            w, h = parse_size(task.size)
            t_start = time.perf_counter()
            frame = renderer.render(w, h, labels=self.check, rgb=True)
            if frame.labels is not None:
                if state.measurer is None:
                    from .check import FrameMeasurer

                    state.measurer = FrameMeasurer(renderer.scene)
                fr.silhouettes = [s.as_dict() for s in state.measurer(frame.labels)]
                # the id pass (render() minus the colour pass and its readback) + measuring
                fr.measure_ms = ((time.perf_counter() - t_start) * 1e3
                                 - frame.draw_ms - frame.readback_ms)
            t0 = time.perf_counter()
            rel = f"{task.scene}/{task.size}.png"
            write_png(self.out_dir / rel, frame.rgb, self.png_level)
            fr.write_ms = (time.perf_counter() - t0) * 1e3
            fr.png, fr.status, fr.png_encoder = rel, "ok", self.encoder
            fr.render_ms, fr.readback_ms = frame.draw_ms, frame.readback_ms
            fr.samples, fr.supersample = frame.samples, frame.supersample
        except BatchrenderError as e:
            fr.status, fr.error = "failed", str(e)
        except Exception as e:  # a bug or a driver failure: contained to this frame, with trace
            import traceback

            fr.status = "failed"
            fr.error = f"internal error: {type(e).__name__}: {e}\n{traceback.format_exc(limit=8)}"
        write_json(self.out_dir / task.scene / f"{task.size}.json", asdict(fr))
        return fr

    def close(self) -> None:
        """Release every scene, then the context if this worker made it."""
        for name in list(self._scenes):
            self.release(name)
        if self.own_gpu:
            self.gpu.release()


def run_batch(
    files: Sequence[Path],
    out_dir: Path,
    *,
    sizes: Sequence[str] | None = None,
    png_level: int = DEFAULT_PNG_LEVEL,
    progress: Progress | None = None,
    gpu: Gpu | None = None,
    shard: tuple[int, int] | None = None,
    check: bool = True,
    jobs: int = 1,
    executor: str | Executor = "local",
    scheduler: str | Any | None = None,
) -> BatchResult:
    """Render every scene at every size (or this ``shard``'s share of the pairs, see
    :func:`shard_of`), run the resolution check over what was rendered (unless ``check`` is
    False: no id pass, no measures) and write ``out_dir/report.json`` and ``index.html``.

    Where the frames are rendered (:mod:`batchrender.executors`): ``executor="local"`` with
    ``jobs=1`` in this process, with ``jobs=N`` in N spawned worker processes;
    ``executor="dask"`` on the Dask cluster whose scheduler is at ``scheduler`` (an address,
    or a ``distributed`` cluster or client object); or an executor made beforehand (the CLI
    spawns its worker processes before it imports this module; it closes it). Either way
    the records come back in plan order and the outputs are the same, byte for byte.

    ``gpu``: reuse an existing context (tests; in-process only); otherwise one is made here,
    and :class:`~batchrender.errors.ContextUnavailable` propagates before anything is
    written (likewise from worker processes). A Dask cluster cannot be reached:
    :class:`~batchrender.executors.ExecutorUnavailable`.
    """
    from .executors import make_executor

    say = progress or (lambda _m: None)
    given = not isinstance(executor, str)
    meshes = MeshLibrary()
    # worker processes start first: their imports and contexts overlap with the planning
    ex = executor if not isinstance(executor, str) else make_executor(
        executor, out_dir, png_level=png_level, check=check, jobs=jobs, scheduler=scheduler,
        gpu=gpu, meshes=meshes)
    try:
        p = plan(files, sizes, ex.meshes or meshes, shard)
        ex.wait_ready()
    except BaseException:
        if not given:
            ex.close()
        raise
    by_name = {s.scene: s for s in p.scenes}
    try:
        for rec in p.scenes:
            # every scene, failed ones too, so that `batchrender check` gathers them from out/
            write_json(out_dir / rec.scene / "scene.json",
                       {k: v for k, v in asdict(rec).items() if k not in ("frames", "check")})
            if rec.status != "ok":
                say(f"✗ {rec.scene}: {_first_line(rec.error or '')}")
        n = len(p.tasks)
        for i, fr in enumerate(ex.run(p.tasks, p.resolved), start=1):
            by_name[fr.scene].frames.append(fr)
            detail = (f"{fr.render_ms:.1f} ms render, {fr.write_ms:.1f} ms write"
                      if fr.status == "ok" else _first_line(fr.error or ""))
            say(f"[{i}/{n}] {'✓' if fr.status == 'ok' else '✗'} {fr.scene} {fr.size}: {detail}")
        gl_info, how = ex.gl_info(), ex.describe()
    finally:
        if not given:
            ex.close()
    from .check import check_scenes  # after the frames: the first PNG comes sooner
    from .contact_sheet import write_index

    for rec in p.scenes:
        settle(rec)
    if check:
        check_scenes(p.scenes)
    encoders = sorted({f.png_encoder for rec in p.scenes for f in rec.frames if f.png_encoder})
    run = {**how, "png_encoder": ", ".join(encoders) or png_encoder(), "png_level": png_level,
           "check": check}
    result = BatchResult(p.scenes, gl_info, out_dir, run)
    write_json(out_dir / "report.json", result.as_dict())
    write_index(out_dir, p.scenes)
    return result


def settle(rec: SceneRecord) -> None:
    """A loaded scene fails when any of its frames failed; its error then says which."""
    failed = [f for f in rec.frames if f.status != "ok"]
    if failed and rec.status == "ok":
        rec.status = "failed"
        errors = dict.fromkeys(f.error or "" for f in failed)
        rec.error = "\n".join(errors) if len(errors) == 1 else (
            f"{len(failed)} of {len(rec.frames)} sizes failed: " + "; ".join(
                f"{f.size}: {_first_line(f.error or '')}" for f in failed))


def _first_line(text: str) -> str:
    lines = text.splitlines()
    return lines[0] + (f" (+{len(lines) - 1} more lines)" if len(lines) > 1 else "") if lines \
        else text
