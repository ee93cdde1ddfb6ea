"""Where a batch's (scene, size) tasks run: in this process, in worker processes, or on a
Dask cluster. Whichever runs them, every executor

- renders with :class:`batchrender.worker.Worker` — one GL context per worker for its
  lifetime, with the programs, buffers and framebuffers cached on it;
- writes each frame's PNG and record into the same ``out/`` folder;
- yields the records (:class:`~batchrender.records.FrameRecord`) in **plan order** (the
  progress lines and the report do not depend on which worker finished first), so a
  batch's outputs are the same, byte for byte, except the timing fields
  (``records.TIMING_FIELDS``), however it ran.

:class:`InProcess` (``--jobs 1``) runs the tasks in order on one worker and releases each
scene after its last size. :class:`ProcessPool` (``--jobs N``) renders in N processes, this
one and N − 1 spawned (multiprocessing *spawn*, never fork: a forked GL driver is
undefined), each with its own context; a dispatcher hands out one (scene, size) task at a
time, keeping a process on the scene it is on while that scene has sizes left (so its
renderer and caches are reused) and moving a free process to the next scene nobody is on —
or, at the end, to any scene with sizes left. Each process is sent a scene's resolved form
once (no mesh is loaded twice), told to release it when it moves on, and has
``LP_NUM_THREADS`` set so that N processes' llvmpipe threads do not oversubscribe the cores.
A process that dies fails the frame it was rendering (named in the record); the frames
queued behind it are rendered by a replacement. :class:`DaskExecutor` (``--executor dask
--scheduler ADDRESS``) submits the tasks to a Dask ``distributed`` cluster; each Dask worker
process keeps one GL context on one thread for its lifetime (:func:`dask_frame`).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from .base import EXECUTORS, Executor, ExecutorUnavailable, WorkerConfig, dask_problem

if TYPE_CHECKING:
    from ..gl.resources import Gpu
    from ..meshes import MeshLibrary

__all__ = ["EXECUTORS", "Executor", "ExecutorUnavailable", "WorkerConfig", "dask_problem",
           "make_executor"]


def make_executor(kind: str, out_dir: Path, *, png_level: int, check: bool, jobs: int = 1,
                  scheduler: str | Any | None = None, gpu: Gpu | None = None,
                  meshes: MeshLibrary | None = None) -> Executor:
    """The executor ``kind`` (``"local"`` or ``"dask"``). Worker processes are started here
    and get ready in the background (:meth:`Executor.wait_ready`) while the caller plans."""
    if jobs < 1:
        raise ValueError(f"jobs must be at least 1, got {jobs}")
    if kind == "local":
        if jobs == 1:
            from .inprocess import InProcess

            return InProcess(WorkerConfig(str(out_dir), png_level, check), gpu, meshes)
        from .pool import ProcessPool

        return ProcessPool(jobs, WorkerConfig(str(out_dir.resolve()), png_level, check),
                           gpu, meshes)
    if kind == "dask":
        problem = dask_problem(scheduler)
        if problem is not None:
            raise ExecutorUnavailable(problem)
        from .dask_cluster import DaskExecutor

        return DaskExecutor(scheduler, WorkerConfig(str(out_dir.resolve()), png_level, check))
    raise ValueError(f"unknown executor {kind!r}; expected one of {', '.join(EXECUTORS)}")
