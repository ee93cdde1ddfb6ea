"""The worker process: one submission, its own process (multiprocessing *spawn*, never
fork) and its own GL context, confined before it touches anything the student wrote.

Confinement (:func:`confine`): an address-space limit (``RLIMIT_AS``, the rubric's
``memory_mb``), no file may grow (``RLIMIT_FSIZE`` = 0: the worker writes no file at all —
the parent writes the outputs), no core dumps, Mesa's on-disk shader cache off. The
wall-clock limit is the parent's: it kills the process (an endless shader loop blocks inside
the driver, where nothing in the process could stop it).

Messages to the parent, in order: ``("ready",)`` once the context exists;
``("preflight", findings, bodies)``; per item ``("start", id)`` then ``("item", result)``;
``("thumbnail", image | None)``; ``("memory_used", {"VmPeak": MiB, "VmHWM": MiB})``;
``("done",)``. A fatal problem is ``("fatal", text)``; an
exhausted memory limit ``("memory", item_id | None)``.
"""

from __future__ import annotations

import contextlib
import os
import resource
import traceback
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path

from .. import stop
from .rubric import Rubric


@dataclass(frozen=True)
class Job:
    """What a worker needs (picklable)."""

    student: str
    folder: str
    rubric: Rubric
    memory_mb: int
    lp_threads: str  #: llvmpipe's rasteriser threads in this worker (batchrender.threads)


def confine(memory_mb: int, lp_threads: str) -> None:
    """Limits and environment for a worker, applied before the context is made."""
    os.environ["MESA_SHADER_CACHE_DISABLE"] = "true"  # no writes under ~/.cache
    os.environ["LP_NUM_THREADS"] = lp_threads
    os.environ["OMP_NUM_THREADS"] = "1"  # FLIP's threads: one worker, one core's share
    limit = memory_mb * 1024 * 1024
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    resource.setrlimit(resource.RLIMIT_FSIZE, (0, 0))  # no file may be written or grown
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


def main(job: Job, conn: Connection) -> None:
    """The worker's entry point (the target of the spawned process). Started with SIGINT and
    SIGTERM blocked, it ignores them: the parent stops it (a Ctrl-C reaches both)."""
    stop.unblock_into(ignore=True)
    try:
        confine(job.memory_mb, job.lp_threads)
        from ..errors import ContextUnavailable
        from ..gl.resources import Gpu

        try:
            # no compile-check: this process is the submission's own, confined, and a crash
            # in it is already a finding of its own (runner: worker_crashed)
            gpu = Gpu(aliases=job.rubric.alias_table(), reversed_z=False, compile_check=False)
        except ContextUnavailable as e:
            conn.send(("fatal", f"no OpenGL context: {e}"))
            return
        conn.send(("ready",))
        _grade(job, gpu, conn)
    except MemoryError:
        _send(conn, ("memory", None))
    except Exception as e:  # a grader bug: the parent reports it for this submission
        _send(conn, ("fatal", f"internal error: {type(e).__name__}: {e}\n"
                              f"{traceback.format_exc(limit=6)}"))


def _send(conn: Connection, msg: tuple[object, ...]) -> None:
    with contextlib.suppress(OSError, ValueError):  # the parent is gone
        conn.send(msg)


def _grade(job: Job, gpu: object, conn: Connection) -> None:
    from ..errors import BatchrenderError
    from ..gl.resources import Gpu
    from ..meshes import MeshLibrary
    from .graders import GRADERS, Context, needs_gl, not_run, preflight, thumbnail
    from .results import Finding, one_line

    assert isinstance(gpu, Gpu)
    folder = Path(job.folder)
    ctx = Context(job.rubric, gpu, MeshLibrary(), folder)
    sub, findings = preflight(ctx, folder)
    conn.send(("preflight", findings, [b.as_dict() for b in sub.bodies] if sub else []))
    # items that need no rendering first: a limit hit while rendering spares them
    order = sorted(job.rubric.items, key=needs_gl)
    results = []
    for item in order:
        conn.send(("start", item.id))
        if sub is None:
            code = findings[0].code if findings else "scene_error"
            result = not_run(item, f"the submission could not be loaded ({code})")
        else:
            try:
                result = GRADERS[item.check](ctx, sub, item)  # type: ignore[operator]
            except MemoryError:
                _send(conn, ("memory", item.id))
                return
            except BatchrenderError as e:
                result = not_run(item, "render failed")
                result.status = "fail"
                result.findings.append(Finding("render_error", item.id,
                                               one_line(ctx.text(str(e)))))
            except Exception as e:
                result = not_run(item, "internal error")
                result.status = "fail"
                result.findings.append(Finding(
                    "internal_error", item.id,
                    f"{type(e).__name__}: {one_line(ctx.text(str(e)))}",
                    {"trace": ctx.text(traceback.format_exc(limit=6))}))
        results.append(result)
        conn.send(("item", result))
    conn.send(("thumbnail", thumbnail(results)))
    conn.send(("memory_used", _memory_used()))
    conn.send(("done",))


def _memory_used() -> dict[str, int]:
    """This process's peak address space and resident set, MiB (for timing.json)."""
    out = {}
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            key, _, value = line.partition(":")
            if key in ("VmPeak", "VmHWM"):
                out[key] = int(value.split()[0]) // 1024
    except OSError:
        pass
    return out
