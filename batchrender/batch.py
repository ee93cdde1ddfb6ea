"""The main job: scene files × sizes → PNGs, per-frame records, the check and a report.

Data flow, one way::

    files ──plan()──▶ SceneRecord per file (validated + resolved, no GL) + Task per (scene, size)
          ──executor──▶ Worker.run(task)──▶ frame: PNG + out/<scene>/<W>x<H>.json (FrameRecord)
          ──▶ FrameRecords in plan order ──▶ resolution check ──▶ out/report.json, index.html

The executors (:mod:`batchrender.executors`): one in-process worker (``--jobs 1``), worker
processes (``--jobs N``) or a Dask cluster (``--executor dask``); each yields the records in
plan order. Everything a frame produces lands in its own files, so runs split across
processes, machines or CI jobs gather by reading ``out/`` back (:mod:`batchrender.outdir`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from . import stop
from .executors import Executor, make_executor
from .meshes import MeshLibrary
from .outdir import INDEX, REPORT, SCENE_RECORD, frame_png, write_frame_record, write_scene_record
from .output import DEFAULT_PNG_LEVEL, png_encoder, remove_stale_temps
from .plan import Plan, Task, plan
from .records import INTERRUPTED, BatchResult, FrameRecord, first_line, settle

if TYPE_CHECKING:
    from .gl.resources import Gpu

Progress = Callable[[str], None]

#: names in the output folder that belong to the run, not to a scene
RUN_FILES = (REPORT, INDEX)


class BatchInterrupted(KeyboardInterrupt):
    """SIGINT (or a signal the caller turned into KeyboardInterrupt) stopped the batch after
    its report of what was rendered so far was written (``result``)."""

    def __init__(self, result: BatchResult, signum: int) -> None:
        super().__init__(signum)
        self.result, self.signum = result, signum


def _own_names(p: Plan) -> None:
    """A scene whose output folder would be one of the run's own files (``report.json``,
    ``index.html``: from ``report.json.json``) gets its folder renamed, and a note."""
    taken = {s.scene for s in p.scenes}
    renamed: dict[str, str] = {}
    for rec in p.scenes:
        if rec.scene not in RUN_FILES:
            continue
        new, n = f"{rec.scene}-scene", 1
        while new in taken or new in RUN_FILES:
            n += 1
            new = f"{rec.scene}-scene-{n}"
        taken.add(new)
        renamed[rec.scene] = new
        rec.notes.append(f"output folder renamed to {new!r}: {rec.scene!r} is the run's own "
                         "file in the output folder")
        rec.scene = new
    if renamed:
        p.tasks[:] = [dataclasses.replace(t, scene=renamed.get(t.scene, t.scene))
                      for t in p.tasks]
        p.resolved = {renamed.get(k, k): dataclasses.replace(r, name=renamed.get(k, k))
                      for k, r in p.resolved.items()}


def _scene_folder_problem(out_dir: Path, name: str) -> str | None:
    """What is in the way of ``out_dir/name`` being the scene's folder, if anything."""
    folder = out_dir / name
    if folder.is_symlink():
        target = os.path.realpath(folder)
        root = os.path.realpath(out_dir)
        if os.path.commonpath([root, target]) != root:
            return (f"{folder}: expected the scene's output folder, found a symbolic link to "
                    f"{target}, outside {out_dir}: refusing to write through it")
    if folder.exists() and not folder.is_dir():
        return f"{folder}: expected the scene's output folder, found a file in the way"
    if (folder / SCENE_RECORD).is_dir():
        return f"{folder / SCENE_RECORD}: expected the scene's record, found a folder in the way"
    return None


def _frame_problem(out_dir: Path, t: Task) -> str | None:
    for path in (out_dir / frame_png(t.scene, t.size), out_dir / t.scene / f"{t.size}.json"):
        if path.is_dir():
            return f"{path}: expected the frame's file, found a folder in the way"
    return None


def _clear_the_way(p: Plan, out_dir: Path, say: Progress) -> list[FrameRecord]:
    """Fail the scenes and frames whose files something in ``out_dir`` stands in the way of
    (a file or a folder where the other is expected, a link leading out of ``out_dir``), and
    remove what interrupted runs left (``atomic_write``'s temp files) from the run's folders.
    Returns the failed frames (their tasks are dropped from the plan)."""
    remove_stale_temps(out_dir)
    blocked: set[str] = set()
    for rec in p.scenes:
        problem = _scene_folder_problem(out_dir, rec.scene)
        if problem is not None:
            rec.error = problem if rec.status == "ok" else f"{rec.error}\n{problem}"
            rec.status = "failed"
            blocked.add(rec.scene)
            p.resolved.pop(rec.scene, None)
        elif (out_dir / rec.scene).is_dir():
            remove_stale_temps(out_dir / rec.scene)
    failed, keep = [], []
    for t in p.tasks:
        if t.scene in blocked:
            continue
        problem = _frame_problem(out_dir, t)
        if problem is None:
            keep.append(t)
            continue
        fr = FrameRecord(t.scene, t.size, status="failed", error=problem)
        with contextlib.suppress(OSError):  # its record may be what is in the way
            write_frame_record(out_dir, fr)
        failed.append(fr)
        say(f"✗ {t.scene} {t.size}: {problem}")
    p.tasks[:] = keep
    return failed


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
    junit: Path | None = None,
) -> BatchResult:
    """Render every scene at every size (or this ``shard``'s share of the pairs, see
    :func:`~batchrender.plan.shard_of`), run the resolution check over what was rendered
    (unless ``check`` is False: no id pass, no measures) and write ``out_dir/report.json``,
    ``index.html`` and, when ``junit`` names a file, JUnit XML.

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
    say = progress or (lambda _m: None)
    given = not isinstance(executor, str)
    meshes = MeshLibrary()
    stop.check()  # a signal held since the start: nothing rendered (the caller reports that)
    # worker processes start first: their imports and contexts overlap with the planning
    ex = executor if not isinstance(executor, str) else make_executor(
        executor, out_dir, png_level=png_level, check=check, jobs=jobs, scheduler=scheduler,
        gpu=gpu, meshes=meshes)
    try:
        stop.check()
        p = plan(files, sizes, ex.meshes or meshes, shard)
        ex.wait_ready()
    except BaseException:
        if not given:
            ex.close()
        raise
    interrupted: KeyboardInterrupt | None = None
    try:
        _own_names(p)
        by_name = {s.scene: s for s in p.scenes}
        blocked = _clear_the_way(p, out_dir, say)
        for rec in p.scenes:
            # every scene, failed ones too, so that `batchrender check` gathers them from out/
            if _scene_folder_problem(out_dir, rec.scene) is None:
                write_scene_record(out_dir, rec)
            if rec.status != "ok":
                say(f"✗ {rec.scene}: {first_line(rec.error or '')}")
        for fr in blocked:
            by_name[fr.scene].frames.append(fr)
        n = len(p.tasks)
        try:
            stop.check()  # planned: from here a stop reports every frame it did not render
            for i, fr in enumerate(ex.run(p.tasks, p.resolved), start=1):
                by_name[fr.scene].frames.append(fr)
                detail = (f"{fr.render_ms:.1f} ms render, {fr.write_ms:.1f} ms write"
                          if fr.status == "ok" else first_line(fr.error or ""))
                say(f"[{i}/{n}] {'✓' if fr.status == 'ok' else '✗'} {fr.scene} {fr.size}: "
                    f"{detail}")
                stop.check()
        except KeyboardInterrupt as e:  # report what was rendered, then stop (see below)
            interrupted = e
            for fr in ex.stopped():  # finished in another process as the stop came
                by_name[fr.scene].frames.append(fr)
        gl_info, how = ex.gl_info(), ex.describe()
    finally:
        if not given:
            ex.close()
    from .publish import publish  # after the frames: the first PNG comes sooner
    from .resolution_check import check_scenes

    signum = int(getattr(interrupted, "signum", 2))
    signame = {2: "SIGINT", 15: "SIGTERM"}.get(signum, f"signal {signum}")
    if interrupted is not None:  # what the run did not get to says so (no record is written)
        done = {(f.scene, f.size) for rec in p.scenes for f in rec.frames}
        for t in p.tasks:
            if (t.scene, t.size) not in done:
                by_name[t.scene].frames.append(FrameRecord(
                    t.scene, t.size, status=INTERRUPTED,
                    error=f"not rendered: the run was interrupted by {signame}"))
    for rec in p.scenes:
        if blocked or interrupted is not None:  # back in plan order
            order = {size: i for i, size in enumerate(rec.sizes)}
            rec.frames.sort(key=lambda f: order.get(f.size, len(order)))
        settle(rec)
    if check:
        check_scenes(p.scenes)
    encoders = sorted({f.png_encoder for rec in p.scenes for f in rec.frames if f.png_encoder})
    run = {**how, "png_encoder": ", ".join(encoders) or png_encoder(), "png_level": png_level,
           "check": check}
    if interrupted is not None:
        run["interrupted"] = signame
    result = BatchResult(p.scenes, gl_info, out_dir, run)
    publish(result, junit)
    if interrupted is not None:
        raise BatchInterrupted(result, signum) from interrupted
    return result
