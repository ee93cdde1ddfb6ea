"""The parent: find the submissions, run each in its own worker process within the limits,
write every student's report as it finishes and the class's summary at the end.

Scheduling: up to ``workers`` processes at once (multiprocessing's *spawn* context; a fresh
process per submission, so nothing one student's shaders did reaches the next). A worker's
clock starts when it reports ready (its context made; ``limits.startup_seconds`` bounds
that); after ``limits.seconds`` more it is killed (SIGKILL) and the item it was grading gets a
``time_limit`` finding; the items after it are not run. Timings go to ``timing.json``, never
into a report, so two runs write identical reports.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import re
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from multiprocessing import resource_tracker
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess
from pathlib import Path

from .. import stop
from ..errors import ContextUnavailable
from ..output import write_json
from ..threads import lp_threads_for
from . import report
from .results import Finding, ItemResult, Origin, SubmissionResult
from .rubric import Rubric
from .worker import Job, main

_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]+")
Progress = Callable[[str], None]


def discover(root: Path) -> list[tuple[str, Path]]:
    """``(output name, folder)`` for each submission folder (each directory in ``root``
    not starting with '.': see :func:`skipped`), sorted by folder name; names made
    filesystem-safe and unique."""
    folders = sorted((p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".")),
                     key=lambda p: p.name)
    out: list[tuple[str, Path]] = []
    seen: set[str] = set()
    for p in folders:
        base = _UNSAFE.sub("_", p.name).strip("._") or "student"
        name, k = base, 2
        while name in seen or name in report.RESERVED:
            name, k = f"{base}-{k}", k + 1
        seen.add(name)
        out.append((name, p))
    return out


def skipped(root: Path) -> list[str]:
    """The folders in ``root`` that :func:`discover` does not grade (their names start with
    '.': ``.git``, an editor's or a hidden student's folder), sorted, so that the command
    can say so."""
    return sorted(p.name for p in root.iterdir() if p.is_dir() and p.name.startswith("."))


@dataclass
class _Run:
    job: Job
    process: BaseProcess
    conn: Connection
    started: float
    deadline: float
    ready_at: float | None = None
    current: str | None = None
    result: SubmissionResult = field(init=False)
    done: bool = False
    memory_item: str | None = None
    memory_hit: bool = False
    fatal: str | None = None
    memory_used: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.result = SubmissionResult(self.job.student, Path(self.job.folder).name)


@dataclass
class Timing:
    student: str
    startup_s: float  #: process start → context ready
    grading_s: float  #: ready → last message
    total_s: float
    outcome: str
    peak_mib: int | None = None  #: the worker's peak address space (what RLIMIT_AS bounds)
    rss_mib: int | None = None  #: its peak resident set


def default_workers() -> int:
    """Cores + 1: a worker spends part of its life starting up and waiting on the parent, so
    one more than the cores keeps them busy (docs/performance.md, grading)."""
    return (os.cpu_count() or 1) + 1


def grade_class(
    submissions: Sequence[tuple[str, Path]],
    rubric: Rubric,
    out_dir: Path,
    *,
    workers: int | None = None,
    progress: Progress | None = None,
    rubric_name: str = "",
    origins: Mapping[str, Origin] | None = None,
) -> tuple[list[SubmissionResult], list[Timing]]:
    """Grade every submission; write ``out_dir/<student>/``, ``summary.csv``,
    ``index.html`` and ``timing.json``. Raises :class:`ContextUnavailable` when the
    workers cannot make a context at all. ``origins``: per student, where the files came
    from (a repository's commit: :mod:`batchrender.grade.trees`); one that is not gradable
    is reported with its findings and no worker."""
    say = progress or (lambda _m: None)
    n_workers = max(1, workers or default_workers())
    spawn = mp.get_context("spawn")
    limits = rubric.limits
    origins = origins or {}
    pending = deque(Job(name, str(folder), rubric, limits.memory_mb, lp_threads_for(n_workers))
                    for name, folder in submissions
                    if name not in origins or origins[name].gradable)
    running: dict[Connection, _Run] = {}
    results: list[SubmissionResult] = []
    timings: list[Timing] = []
    out_dir.mkdir(parents=True, exist_ok=True)
    total = len(submissions)
    for name, folder in submissions:
        if name in origins and not origins[name].gradable:
            results.append(_ungradable(name, folder, origins[name], rubric))
            report.write_submission(out_dir, results[-1], rubric, rubric_name)
            say(f"[{len(results)}/{total}] {name}: not graded" + _codes(results[-1]))
    interrupted: stop.Stopped | None = None
    try:
        with stop.wakeup() as wake:  # a signal wakes the wait below; check() then stops
            while pending or running:
                stop.check()  # a SIGINT or SIGTERM: the submissions in progress are dropped
                while pending and len(running) < n_workers:
                    job = pending.popleft()
                    parent, child = spawn.Pipe(duplex=False)
                    proc = spawn.Process(target=main, args=(job, child), daemon=True,
                                         name=f"grade-{job.student}")
                    resource_tracker.ensure_running()  # it unblocks them: before ours
                    with stop.blocked():  # until the worker ignores them (its main)
                        proc.start()
                    child.close()  # the worker holds the only write end: its exit is our EOF
                    now = time.monotonic()
                    running[parent] = _Run(job, proc, parent, now,
                                           now + limits.startup_seconds)
                    if job.student in origins:
                        _with_origin(running[parent].result, origins[job.student])
                timeout = max(0.0, min(r.deadline for r in running.values()) - time.monotonic())
                for conn in wait([*running, *([] if wake is None else [wake])], timeout):
                    if not isinstance(conn, Connection):
                        continue  # the signal's wake-up: stop.check() stops the loop
                    run = running[conn]
                    if _drain(run, limits.seconds):
                        _finish(run, running, results, timings, out_dir, rubric, rubric_name,
                                say, total)
                now = time.monotonic()
                for run in [r for r in running.values() if now >= r.deadline]:
                    run.process.kill()
                    _finish(run, running, results, timings, out_dir, rubric, rubric_name, say,
                            total, timed_out=True)
    except stop.Stopped as e:
        interrupted = e
    finally:
        for run in running.values():
            run.process.kill()
            run.process.join(5)
    results.sort(key=lambda r: r.student)
    timings.sort(key=lambda t: t.student)
    report.write_class(out_dir, results, rubric, rubric_name)
    write_json(out_dir / "timing.json",
               {"workers": n_workers, "submissions": [t.__dict__ for t in timings]})
    if interrupted is not None:
        raise GradeInterrupted(len(results), total, interrupted.signum) from interrupted
    return results, timings


def _with_origin(res: SubmissionResult, origin: Origin) -> None:
    res.origin = origin.info
    res.folder = str(origin.info.get("folder", res.folder))
    res.findings += origin.findings


def _ungradable(name: str, folder: Path, origin: Origin, rubric: Rubric) -> SubmissionResult:
    """A submission with nothing to grade (its origin says why): every item not run."""
    res = SubmissionResult(name, folder.name)
    _with_origin(res, origin)
    codes = ", ".join(dict.fromkeys(f.code for f in origin.findings)) or "nothing to grade"
    for item in rubric.items:
        res.items.append(ItemResult(item.id, item.title, item.points, "not_run",
                                    reason=f"nothing to grade ({codes})"))
    return res


class GradeInterrupted(KeyboardInterrupt):
    """A signal stopped the grading; the class's files were written for the ``graded``
    submissions of ``total`` (those in progress were stopped, and are not in them)."""

    def __init__(self, graded: int, total: int, signum: int) -> None:
        super().__init__(signum)
        self.graded, self.total, self.signum = graded, total, signum


def _probe(conn: Connection) -> None:
    """A probe process: can a context be made here without the workers' limits?"""
    os.environ["MESA_SHADER_CACHE_DISABLE"] = "true"
    ok = False
    try:
        from ..gl.resources import Gpu

        Gpu(reversed_z=False).release()
        ok = True
    except Exception:  # any failure means no context
        pass
    conn.send(ok)


def _context_without_limit() -> bool:
    """Whether a process without the workers' memory limit makes a context (then the limit
    is why a worker could not)."""
    spawn = mp.get_context("spawn")
    parent, child = spawn.Pipe(duplex=False)
    proc = spawn.Process(target=_probe, args=(child,), daemon=True, name="grade-probe")
    proc.start()
    child.close()
    try:
        return bool(parent.poll(60) and parent.recv())
    except (EOFError, OSError):
        return False
    finally:
        parent.close()
        proc.join(10)
        if proc.is_alive():
            proc.kill()
            proc.join(5)


def _drain(run: _Run, seconds: float) -> bool:
    """Take every waiting message; True when the worker is finished (done, or gone)."""
    try:
        while run.conn.poll():
            msg = run.conn.recv()
            kind = msg[0]
            if kind == "ready":
                run.ready_at = time.monotonic()
                run.deadline = run.ready_at + seconds
            elif kind == "preflight":
                run.result.findings += msg[1]
                run.result.objects = msg[2]
            elif kind == "start":
                run.current = msg[1]
            elif kind == "item":
                run.result.items.append(msg[1])
                run.current = None
            elif kind == "thumbnail":
                run.result.thumbnail = msg[1]
            elif kind == "memory_used":
                run.memory_used = msg[1]
            elif kind == "memory":
                run.memory_hit, run.memory_item = True, msg[1]
                return True
            elif kind == "fatal":
                run.fatal = msg[1]
                return True
            elif kind == "done":
                run.done = True
                return True
    except (EOFError, OSError):
        return True  # the process ended without saying done
    return False


def _finish(run: _Run, running: dict[Connection, _Run], results: list[SubmissionResult],
            timings: list[Timing], out_dir: Path, rubric: Rubric, rubric_name: str,
            say: Progress, total: int, *, timed_out: bool = False) -> None:
    del running[run.conn]
    run.process.join(10)
    if run.process.is_alive():
        run.process.kill()
        run.process.join(5)
    run.conn.close()
    res = run.result
    lim = rubric.limits
    outcome = "graded"
    if run.fatal and run.fatal.startswith("no OpenGL context"):
        why = run.fatal.removeprefix("no OpenGL context: ")
        if _context_without_limit():  # the worker's address-space limit is what failed it
            raise ContextUnavailable(
                f"the memory limit of {lim.memory_mb} MiB is too low for an OpenGL context "
                "(a worker within it could not make one; without the limit one is made): raise "
                "the rubric's limits.memory_mb or --memory-mb")
        raise ContextUnavailable(why)
    if timed_out:
        outcome = "time_limit"
        if run.ready_at is None:
            res.findings.append(Finding("worker_crashed", None,
                                        f"the worker did not start within "
                                        f"{lim.startup_seconds:g} s (the grader's own start-up)"))
        else:
            where = f" while grading '{run.current}'" if run.current else ""
            res.findings.append(Finding(
                "time_limit", run.current,
                f"stopped after the wall-clock limit of {lim.seconds:g} s{where}: a shader that "
                "never finishes (an endless loop) or is far too slow; the worker was killed",
                {"seconds": lim.seconds}))
    elif run.memory_hit:
        outcome = "memory_limit"
        where = f" while grading '{run.memory_item}'" if run.memory_item else ""
        res.findings.append(Finding("memory_limit", run.memory_item,
                                    f"out of the memory limit of {lim.memory_mb} MiB{where}",
                                    {"memory_mb": lim.memory_mb}))
    elif run.fatal:
        outcome = "internal_error"
        res.findings.append(Finding("internal_error", run.current, run.fatal.splitlines()[0],
                                    {"trace": run.fatal}))
    elif not run.done:
        outcome = "crashed"
        code = run.process.exitcode
        how = f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"
        res.findings.append(Finding(
            "worker_crashed", run.current,
            f"the worker died ({how})" + (f" while grading '{run.current}'" if run.current
                                          else "") + f"; the memory limit is {lim.memory_mb} MiB",
            {"exit": code}))
    _complete_items(res, rubric, outcome)
    now = time.monotonic()
    ready = run.ready_at or now
    timings.append(Timing(res.student, ready - run.started, now - ready, now - run.started,
                          outcome, run.memory_used.get("VmPeak"), run.memory_used.get("VmHWM")))
    report.write_submission(out_dir, res, rubric, rubric_name)
    for it in res.items:  # the pixels are on disk now; keep the class's memory small
        it.images = {k: v[:0].copy() for k, v in it.images.items()}  # a view would keep all
    results.append(res)
    say(f"[{len(results)}/{total}] {res.student}: {res.score:g}/{res.max_points:g}"
        + (f" ({outcome})" if outcome != "graded" else "")
        + _codes(res) + f" — {now - run.started:.1f} s")


def _codes(res: SubmissionResult) -> str:
    codes = list(dict.fromkeys(f.code for f in res.all_findings()))
    return f" [{', '.join(codes)}]" if codes else ""


def _complete_items(res: SubmissionResult, rubric: Rubric, outcome: str) -> None:
    """Items the worker never reported: not run (because of the limit or the crash). Then
    the items in the rubric's order."""
    have = {i.id for i in res.items}
    why = {"time_limit": "the time limit was hit", "memory_limit": "the memory limit was hit",
           "crashed": "the worker died", "internal_error": "the grader failed"}.get(
        outcome, "not reached")
    for item in rubric.items:
        if item.id not in have:
            res.items.append(ItemResult(item.id, item.title, item.points, "not_run",
                                        reason=why))
    order = {item.id: k for k, item in enumerate(rubric.items)}
    res.items.sort(key=lambda i: order[i.id])
    by_id = {i.id: i for i in res.items}
    for f in [f for f in res.findings if f.item in by_id]:  # a limit hit inside an item
        res.findings.remove(f)
        by_id[str(f.item)].findings.append(f)

