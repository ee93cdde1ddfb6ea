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

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .executors import Executor, make_executor
from .meshes import MeshLibrary
from .outdir import write_scene_record
from .output import DEFAULT_PNG_LEVEL, png_encoder
from .plan import plan
from .records import BatchResult, first_line, settle

if TYPE_CHECKING:
    from .gl.resources import Gpu

Progress = Callable[[str], None]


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
            write_scene_record(out_dir, rec)
            if rec.status != "ok":
                say(f"✗ {rec.scene}: {first_line(rec.error or '')}")
        n = len(p.tasks)
        for i, fr in enumerate(ex.run(p.tasks, p.resolved), start=1):
            by_name[fr.scene].frames.append(fr)
            detail = (f"{fr.render_ms:.1f} ms render, {fr.write_ms:.1f} ms write"
                      if fr.status == "ok" else first_line(fr.error or ""))
            say(f"[{i}/{n}] {'✓' if fr.status == 'ok' else '✗'} {fr.scene} {fr.size}: {detail}")
        gl_info, how = ex.gl_info(), ex.describe()
    finally:
        if not given:
            ex.close()
    from .publish import publish  # after the frames: the first PNG comes sooner
    from .resolution_check import check_scenes

    for rec in p.scenes:
        settle(rec)
    if check:
        check_scenes(p.scenes)
    encoders = sorted({f.png_encoder for rec in p.scenes for f in rec.frames if f.png_encoder})
    run = {**how, "png_encoder": ", ".join(encoders) or png_encoder(), "png_level": png_level,
           "check": check}
    result = BatchResult(p.scenes, gl_info, out_dir, run)
    publish(result, junit)
    return result
