"""``--jobs N``: this process and N − 1 spawned worker processes, each with its own context.

Processes are multiprocessing's *spawn*, never fork (a forked GL driver is undefined). A
dispatcher hands out one (scene, size) task at a time, keeping a process on the scene it is
on while that scene has sizes left (so its renderer and caches are reused) and moving a free
process to the next scene nobody is on — or, at the end, to any scene with sizes left. Each
process is sent a scene's resolved form once (no mesh is loaded twice), told to release it
when it moves on, and gets its share of the cores (:mod:`batchrender.threads`). A process
that dies fails the frame it was rendering (named in the record); the frames queued behind
it are rendered by a replacement.
"""

from __future__ import annotations

import contextlib
import os
import queue
from collections import OrderedDict, deque
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .. import stop
from ..errors import ContextUnavailable
from ..records import FrameRecord
from ..threads import lp_threads_for
from .base import WorkerConfig

if TYPE_CHECKING:
    from multiprocessing.connection import Connection

    from ..gl.resources import Gpu
    from ..meshes import MeshLibrary
    from ..plan import Task
    from ..resolve import ResolvedScene


def _process_main(conn: Connection, config: WorkerConfig, lp_threads: str) -> None:
    """A worker process: one context for its life; messages in order from the parent. It
    starts with SIGINT and SIGTERM blocked (:meth:`ProcessPool._spawn`), then holds them:
    either one ends it quietly after the frame it is on (the parent, which a Ctrl-C reaches
    too, reports)."""
    stop.unblock_into()
    _serve(conn, config, lp_threads)


def _serve(conn: Connection, config: WorkerConfig, lp_threads: str) -> None:
    import gc

    os.environ["LP_NUM_THREADS"] = lp_threads  # read by llvmpipe when the context is made
    gc.disable()  # as the command does (cli._render): the imports' objects, then frozen
    try:
        worker = config.worker()
        gc.freeze()
        gc.enable()
    except ContextUnavailable as e:
        conn.send(("error", str(e)))
        return
    except Exception as e:  # pragma: no cover - a broken installation
        conn.send(("error", f"worker process failed to start: {type(e).__name__}: {e}"))
        return
    conn.send(("ready", worker.gpu.describe()))
    try:
        while (msg := conn.recv()) is not None and stop.held() is None:
            if msg[0] == "task":
                conn.send(("frame", msg[1], worker.run(msg[2])))
            elif msg[0] == "scene":
                worker.add_scene(msg[1], msg[2])
            elif msg[0] == "release":
                worker.release(msg[1])
    except (EOFError, KeyboardInterrupt):
        pass  # the parent went away or was interrupted: nothing left to do
    finally:
        worker.close()


_STOP = object()


@dataclass(eq=False)
class _Slot:
    """A rendering process as the dispatcher sees it: this one or a spawned worker."""

    inflight: deque[int] = field(default_factory=deque)  #: task numbers given, oldest first
    current: str | None = None  #: the scene it was last given
    holds: set[str] = field(default_factory=set)  #: scenes it was given and not released
    alive: bool = True
    ready: bool = False  #: has its context (a spawned worker says so when it starts)


@dataclass(eq=False)
class _Proc(_Slot):
    """The parent's side of one spawned worker process."""

    process: Any = None  #: multiprocessing.process.BaseProcess
    conn: Any = None  #: multiprocessing.connection.Connection
    outbox: queue.Queue[Any] = field(default_factory=queue.Queue)

    def start_sender(self) -> None:
        """Sends go through a thread, so the dispatcher never blocks on a full pipe while
        the process is blocked sending a record back (a large scene one way, many
        measures the other)."""
        import threading

        def send() -> None:
            while (item := self.outbox.get()) is not _STOP:
                try:
                    self.conn.send(item)
                except (OSError, ValueError):
                    return  # the process is gone; its sentinel tells the dispatcher
            with contextlib.suppress(OSError, ValueError):
                self.conn.send(None)

        threading.Thread(target=send, daemon=True, name="batchrender-send").start()

    def send(self, *msg: Any) -> None:
        self.outbox.put(msg)


class ProcessPool:
    """``jobs`` rendering processes: this one (its own worker, on ``gpu`` when given) and
    ``jobs − 1`` spawned workers (see the module docstring). This process renders too: it
    has already paid for its imports and plan, which a spawned worker pays again to start."""

    #: tasks handed to a spawned worker ahead: one rendering and two waiting, so it does not
    #: idle while this process renders a frame of its own (moderngl holds the GIL while it
    #: draws, so a dispatching thread would not help; docs/performance.md compares depths)
    DEPTH = 3

    def __init__(self, jobs: int, config: WorkerConfig, gpu: Gpu | None = None,
                 meshes: MeshLibrary | None = None) -> None:
        import multiprocessing as mp

        self.jobs, self.config = jobs, config
        self.lp_threads = lp_threads_for(jobs)
        self._mp = mp.get_context("spawn")
        self._procs = [self._spawn() for _ in range(jobs - 1)]  # they start while we plan
        saved = os.environ.get("LP_NUM_THREADS")
        try:
            if gpu is None:  # our own context: with the same share of the cores
                os.environ["LP_NUM_THREADS"] = self.lp_threads
            self.local = config.worker(gpu, meshes)
        except BaseException:
            self._stop_all()
            raise
        finally:
            if gpu is None and saved is None:
                os.environ.pop("LP_NUM_THREADS", None)
            elif gpu is None and saved is not None:
                os.environ["LP_NUM_THREADS"] = saved
        self._slot = _Slot()
        self._dispatch: _Dispatch | None = None
        self._gl: dict[str, object] = self.local.gpu.describe()
        self.restarts = 0

    @property
    def meshes(self) -> MeshLibrary | None:
        return self.local.meshes

    def _spawn(self) -> _Proc:
        parent, child = self._mp.Pipe()
        process = self._mp.Process(target=_process_main, args=(child, self.config,
                                                               self.lp_threads),
                                   name="batchrender-worker", daemon=True)
        from multiprocessing import resource_tracker

        resource_tracker.ensure_running()  # its start unblocks the signals: before ours
        with stop.blocked():  # until it has its handlers: no traceback from its imports
            process.start()
        child.close()
        p = _Proc(process=process, conn=parent)
        p.start_sender()
        return p

    def wait_ready(self) -> None:
        """This process has its context (made in ``__init__``); the spawned workers join as
        they get theirs — tasks queue for them meanwhile — so rendering starts at once."""

    def run(self, tasks: Sequence[Task],
            resolved: Mapping[str, ResolvedScene]) -> Iterator[FrameRecord]:
        """Render ``tasks`` on every process; the records in plan order."""
        self._dispatch = _Dispatch(self, tasks, resolved)
        yield from self._dispatch.run()

    def stopped(self) -> list[FrameRecord]:
        dispatch, self._dispatch = self._dispatch, None
        return dispatch.collect() if dispatch is not None else []

    def gl_info(self) -> dict[str, object]:
        return self._gl

    def describe(self) -> dict[str, object]:
        return {"executor": "local", "jobs": self.jobs, "lp_num_threads": self.lp_threads,
                "worker_restarts": self.restarts}

    def _stop_all(self) -> None:
        stopping = stop.held() is not None  # a signal stopped the run: no frame is awaited
        for p in self._procs:
            if p.alive:
                p.outbox.put(_STOP)
            if stopping and p.process.is_alive():
                p.process.terminate()  # SIGTERM: it ends quietly, even while it starts
        for p in self._procs:
            p.process.join(timeout=10)
            if p.process.is_alive():  # pragma: no cover - a hung driver
                p.process.kill()
                p.process.join()
            p.conn.close()

    def close(self) -> None:
        self._stop_all()
        self.local.close()


class _Dispatch:
    """One batch on a :class:`ProcessPool`: which process renders which task, and the records
    put back in plan order. A process stays on its scene while the scene has sizes left,
    then moves to a scene nobody is on, or at the end to any scene with sizes left."""

    def __init__(self, pool: ProcessPool, tasks: Sequence[Task],
                 resolved: Mapping[str, ResolvedScene]) -> None:
        self.pool, self.tasks, self.resolved = pool, tasks, resolved
        self.pending: OrderedDict[str, deque[int]] = OrderedDict()  # scene → its task numbers
        for i, t in enumerate(tasks):
            self.pending.setdefault(t.scene, deque()).append(i)
        self.results: dict[int, FrameRecord] = {}
        self.local = pool._slot

    def slots(self) -> list[_Slot]:
        return [self.local, *self.pool._procs]

    def give_scene(self, s: _Slot, scene: str) -> None:
        if isinstance(s, _Proc):
            s.send("scene", scene, self.resolved[scene])
        else:
            self.pool.local.add_scene(scene, self.resolved[scene])

    def release(self, s: _Slot, scene: str) -> None:
        if isinstance(s, _Proc):
            s.send("release", scene)  # after its queued tasks: messages keep their order
        else:
            self.pool.local.release(scene)

    def take(self, s: _Slot) -> int | None:
        """The next task for ``s``: more of its scene, else a scene nobody is on, else any
        scene with sizes left."""
        pending = self.pending
        scene = s.current if s.current in pending else None
        if scene is None:
            others = {q.current for q in self.slots() if q is not s and q.alive}
            scene = next((c for c in pending if c not in others), None)
        if scene is None:
            scene = next(iter(pending), None)
        if scene is None:
            return None
        if s.current is not None and s.current != scene and s.current in s.holds:
            self.release(s, s.current)
            s.holds.discard(s.current)
        s.current = scene
        if scene not in s.holds and scene in self.resolved:
            self.give_scene(s, scene)
            s.holds.add(scene)
        q = pending[scene]
        i = q.popleft()
        if not q:
            del pending[scene]
        return i

    def fill(self) -> None:
        """Top every live spawned process up to :attr:`ProcessPool.DEPTH` tasks."""
        for p in self.pool._procs:
            while p.alive and len(p.inflight) < self.pool.DEPTH and self.pending:
                i = self.take(p)
                if i is None:
                    break
                p.inflight.append(i)
                p.send("task", i, self.tasks[i])

    def requeue(self, p: _Proc, *, front: bool) -> None:
        """Give ``p``'s unfinished tasks back: at the front of the queue (a crash: they were
        next) or at the back (a process that never started)."""
        if front:
            for j in reversed(p.inflight):
                self.pending.setdefault(self.tasks[j].scene, deque()).appendleft(j)
                self.pending.move_to_end(self.tasks[j].scene, last=False)
        else:
            for j in p.inflight:
                self.pending.setdefault(self.tasks[j].scene, deque()).append(j)
        p.inflight.clear()
        p.holds.clear()
        p.outbox.put(_STOP)

    def died(self, p: _Proc) -> None:
        """The oldest task given was being rendered (if the process had started): it fails;
        the rest are requeued, and a replacement takes the process's place."""
        p.alive = False
        p.process.join(timeout=5)
        code = p.process.exitcode
        if p.inflight and p.ready:
            i = p.inflight.popleft()
            self.results[i] = FrameRecord(
                self.tasks[i].scene, self.tasks[i].size, status="failed",
                error=f"internal error: the worker process died (exit code {code}) "
                      "while rendering this frame")
        self.requeue(p, front=True)
        if p.ready:  # it crashed rendering, not starting
            self.pool.restarts += 1
            procs = self.pool._procs
            procs[procs.index(p)] = self.pool._spawn()

    def receive(self, timeout: float | None) -> None:
        """Collect what the spawned processes sent (waiting up to ``timeout``)."""
        from multiprocessing.connection import wait

        live = [p for p in self.pool._procs if p.alive]
        if not live:
            return
        ready = wait([p.conn for p in live] + [p.process.sentinel for p in live], timeout)
        stop.check()  # a Ctrl-C stops the workers too: their ends are not failures
        for p in live:
            if p.conn in ready:
                msg = _recv(p)
                if msg is None:
                    self.died(p)
                elif msg[0] == "frame":
                    p.inflight.remove(msg[1])
                    self.results[msg[1]] = msg[2]
                elif msg[0] == "ready":
                    p.ready = True
                elif msg[0] == "error":  # it could not make its context: we go on without
                    p.alive = False
                    self.requeue(p, front=False)
            elif p.process.sentinel in ready:
                self.died(p)

    def collect(self) -> list[FrameRecord]:
        """After a stop: each spawned process is told (SIGTERM, held there) and finishes the
        frame it is on; its record and those that had come in out of order are returned
        (their files are written: the report holds them). The tasks queued behind are not
        started."""
        live = [p for p in self.pool._procs if p.alive and p.inflight]
        for p in live:
            with contextlib.suppress(OSError):
                p.process.terminate()
        from multiprocessing.connection import wait

        while live:
            ready = wait([p.conn for p in live] + [p.process.sentinel for p in live])
            for p in list(live):
                msg = _recv(p) if p.conn in ready else None
                if msg is not None and msg[0] == "frame":
                    p.inflight.remove(msg[1])
                    self.results[msg[1]] = msg[2]
                if (msg is None and (p.conn in ready or p.process.sentinel in ready)) \
                        or not p.inflight:
                    live.remove(p)  # ended, or nothing more it will render
        return [self.results.pop(i) for i in sorted(self.results)]

    def run(self) -> Iterator[FrameRecord]:
        done = 0
        self.fill()
        while done < len(self.tasks):
            stop.check()
            mine = self.take(self.local) if self.pending else None
            # with a frame of our own to render, only collect what has arrived
            self.receive(0 if mine is not None else None)
            self.fill()
            if mine is not None:
                self.results[mine] = self.pool.local.run(self.tasks[mine])
            while done in self.results:
                yield self.results.pop(done)
                done += 1
        local = self.local
        if local.current is not None:
            self.pool.local.release(local.current)
            local.current = None
            local.holds.clear()


def _recv(p: _Proc) -> Any:
    try:
        return p.conn.recv()
    except (EOFError, OSError):
        return None
