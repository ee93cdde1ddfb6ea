"""Where a batch's (scene, size) tasks run: in this process, in worker processes, or on a
Dask cluster. Whichever runs them, every executor

- renders with :class:`batchrender.batch.Worker` — one GL context per worker for its
  lifetime, with the programs, buffers and framebuffers cached on it;
- writes each frame's PNG and record into the same ``out/`` folder;
- yields the records (:class:`~batchrender.batch.FrameRecord`) in **plan order** (the
  progress lines and the report do not depend on which worker finished first), so a
  batch's outputs are the same, byte for byte, except the timing fields
  (``batch.TIMING_FIELDS``), however it ran.

:class:`InProcess` (``--jobs 1``) runs the tasks in order on one worker and releases each
scene after its last size. :class:`ProcessPool` (``--jobs N``) spawns N processes
(multiprocessing *spawn*, never fork: a forked GL driver is undefined), each with its own
context; a dispatcher hands out one (scene, size) task at a time, keeping a process on the
scene it is on while that scene has sizes left (so its renderer and caches are reused) and
moving a free process to the next scene nobody is on — or, at the end, to any scene with
sizes left. Each process is sent a scene's resolved form once (no mesh is loaded twice),
told to release it when it moves on, and has ``LP_NUM_THREADS`` set so that N processes'
llvmpipe threads do not oversubscribe the cores. A process that dies fails the frame it was
rendering (named in the record); the frames queued behind it are rendered by a replacement.
:class:`DaskExecutor` (``--executor dask --scheduler ADDRESS``) submits the tasks to a Dask
``distributed`` cluster; each Dask worker process keeps one GL context on one thread for its
lifetime (:func:`dask_frame`).
"""

from __future__ import annotations

import contextlib
import os
import queue
import threading
from collections import OrderedDict, deque
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from .errors import BatchrenderError, ContextUnavailable

if TYPE_CHECKING:
    from multiprocessing.connection import Connection

    from .batch import FrameRecord, Task, Worker
    from .gpu import Gpu
    from .meshes import MeshLibrary
    from .resolve import ResolvedScene

EXECUTORS = ("local", "dask")


class ExecutorUnavailable(BatchrenderError):
    """The executor asked for cannot run here (Dask not installed, no scheduler there)."""


@dataclass(frozen=True)
class WorkerConfig:
    """What every worker of a batch needs to render its tasks (picklable)."""

    out_dir: str
    png_level: int
    check: bool

    def worker(self, gpu: Gpu | None = None, meshes: MeshLibrary | None = None) -> Worker:
        from .batch import Worker

        return Worker(Path(self.out_dir), png_level=self.png_level, check=self.check,
                      gpu=gpu, meshes=meshes)


class Executor(Protocol):
    @property
    def meshes(self) -> MeshLibrary | None:
        """The mesh library of this process's own worker, if it has one (the plan uses it
        too, so no mesh is loaded twice here)."""

    def wait_ready(self) -> None:
        """Block until the workers can render (raises ContextUnavailable when they cannot)."""

    def run(self, tasks: Sequence[Task],
            resolved: Mapping[str, ResolvedScene]) -> Iterator[FrameRecord]:
        """Render ``tasks`` (in plan order: scene by scene); records in the same order."""

    def gl_info(self) -> dict[str, object]:
        """The GL context's description (the first worker's), for the report."""

    def describe(self) -> dict[str, object]:
        """How this executor runs, for the report's ``run`` section."""

    def close(self) -> None: ...


def make_executor(kind: str, out_dir: Path, *, png_level: int, check: bool, jobs: int = 1,
                  scheduler: str | Any | None = None, gpu: Gpu | None = None,
                  meshes: MeshLibrary | None = None) -> Executor:
    """The executor ``kind`` (``"local"`` or ``"dask"``). Worker processes are started here
    and get ready in the background (:meth:`Executor.wait_ready`) while the caller plans."""
    if jobs < 1:
        raise ValueError(f"jobs must be at least 1, got {jobs}")
    if kind == "local":
        if jobs == 1:
            return InProcess(WorkerConfig(str(out_dir), png_level, check), gpu, meshes)
        return ProcessPool(jobs, WorkerConfig(str(out_dir.resolve()), png_level, check),
                           gpu, meshes)
    if kind == "dask":
        if scheduler is None:
            raise ExecutorUnavailable("--executor dask needs --scheduler ADDRESS (the "
                                      "Dask scheduler, e.g. tcp://10.0.0.1:8786)")
        return DaskExecutor(scheduler, WorkerConfig(str(out_dir.resolve()), png_level, check))
    raise ValueError(f"unknown executor {kind!r}; expected one of {', '.join(EXECUTORS)}")


# ---- in this process ---------------------------------------------------------------------------
class InProcess:
    """One worker in this process: tasks in order; a scene released after its last size."""

    def __init__(self, config: WorkerConfig, gpu: Gpu | None = None,
                 meshes: MeshLibrary | None = None) -> None:
        self.worker = config.worker(gpu, meshes)

    @property
    def meshes(self) -> MeshLibrary | None:
        return self.worker.meshes

    def wait_ready(self) -> None:
        pass

    def run(self, tasks: Sequence[Task],
            resolved: Mapping[str, ResolvedScene]) -> Iterator[FrameRecord]:
        for name, r in resolved.items():
            self.worker.add_scene(name, r)
        current: str | None = None
        for t in tasks:
            if current is not None and t.scene != current:
                self.worker.release(current)  # plan order: its sizes are all done
            current = t.scene
            yield self.worker.run(t)
        if current is not None:
            self.worker.release(current)

    def gl_info(self) -> dict[str, object]:
        return self.worker.gpu.describe()

    def describe(self) -> dict[str, object]:
        return {"executor": "local", "jobs": 1}

    def close(self) -> None:
        self.worker.close()


# ---- worker processes ----------------------------------------------------------------------------
def lp_threads_for(jobs: int) -> str:
    """``LP_NUM_THREADS`` for each of ``jobs`` rendering processes: the cores shared out;
    where that is one core each, 0 — llvmpipe then rasterises in the calling thread, with
    no hand-off to a thread of its own (on 2 cores with 2 processes, 0, 1 and 2 measured the
    same within the noise: bench/_levers.py). A value already in the environment wins."""
    share = (os.cpu_count() or 1) // jobs
    return os.environ.get("LP_NUM_THREADS") or str(share if share > 1 else 0)


def _process_main(conn: Connection, config: WorkerConfig, lp_threads: str) -> None:
    """A worker process: one context for its life; messages in order from the parent."""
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
        while (msg := conn.recv()) is not None:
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
        silhouettes the other)."""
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
    has already paid for its imports and plan, where a spawned worker costs ≈ 230 ms of CPU
    to start (bench/throughput.py)."""

    #: tasks handed to a spawned worker ahead: one rendering and two waiting, so it does not
    #: idle while this process renders a frame of its own (moderngl holds the GIL while it
    #: draws, so a dispatching thread would not help). With 220 frames (the benchmark's
    #: workload, --copies 40) 2, 3 and 4 all took 2.1–2.4 s: no measurable difference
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
        process.start()
        child.close()
        p = _Proc(process=process, conn=parent)
        p.start_sender()
        return p

    def wait_ready(self) -> None:
        """This process has its context (made in ``__init__``); the spawned workers join as
        they get theirs — tasks queue for them meanwhile — so rendering starts at once."""

    @staticmethod
    def _recv(p: _Proc) -> Any:
        try:
            return p.conn.recv()
        except (EOFError, OSError):
            return None

    def run(self, tasks: Sequence[Task],
            resolved: Mapping[str, ResolvedScene]) -> Iterator[FrameRecord]:
        from multiprocessing.connection import wait

        from .batch import FrameRecord

        pending: OrderedDict[str, deque[int]] = OrderedDict()  # scene → its task numbers
        for i, t in enumerate(tasks):
            pending.setdefault(t.scene, deque()).append(i)
        results: dict[int, FrameRecord] = {}
        done = 0
        local = self._slot

        def slots() -> list[_Slot]:
            return [local, *self._procs]

        def give_scene(s: _Slot, scene: str) -> None:
            if isinstance(s, _Proc):
                s.send("scene", scene, resolved[scene])
            else:
                self.local.add_scene(scene, resolved[scene])

        def release(s: _Slot, scene: str) -> None:
            if isinstance(s, _Proc):
                s.send("release", scene)  # after its queued tasks: messages keep their order
            else:
                self.local.release(scene)

        def take(s: _Slot) -> int | None:
            """The next task for ``s``: more of its scene, else a scene nobody is on, else
            any scene with sizes left."""
            scene = s.current if s.current in pending else None
            if scene is None:
                others = {q.current for q in slots() if q is not s and q.alive}
                scene = next((c for c in pending if c not in others), None)
                scene = scene if scene is not None else next(iter(pending), None)
            if scene is None:
                return None
            if s.current is not None and s.current != scene and s.current in s.holds:
                release(s, s.current)
                s.holds.discard(s.current)
            s.current = scene
            if scene not in s.holds and scene in resolved:
                give_scene(s, scene)
                s.holds.add(scene)
            q = pending[scene]
            i = q.popleft()
            if not q:
                del pending[scene]
            return i

        def fill() -> None:
            for p in self._procs:
                while p.alive and len(p.inflight) < self.DEPTH and pending:
                    i = take(p)
                    if i is None:
                        break
                    p.inflight.append(i)
                    p.send("task", i, tasks[i])

        def died(p: _Proc) -> None:
            """The oldest task given was being rendered (if the process had started): it
            fails; the rest are requeued."""
            p.alive = False
            p.process.join(timeout=5)
            code = p.process.exitcode
            if p.inflight and p.ready:
                i = p.inflight.popleft()
                results[i] = FrameRecord(
                    tasks[i].scene, tasks[i].size, status="failed",
                    error=f"internal error: the worker process died (exit code {code}) "
                          "while rendering this frame")
            if p.inflight:
                for j in reversed(p.inflight):
                    pending.setdefault(tasks[j].scene, deque()).appendleft(j)
                    pending.move_to_end(tasks[j].scene, last=False)
                p.inflight.clear()
            p.holds.clear()
            p.outbox.put(_STOP)
            if p.ready:  # it crashed rendering, not starting: a replacement takes its place
                self.restarts += 1
                self._procs[self._procs.index(p)] = self._spawn()

        def receive(timeout: float | None) -> None:
            live = [p for p in self._procs if p.alive]
            if not live:
                return
            ready = wait([p.conn for p in live] + [p.process.sentinel for p in live], timeout)
            for p in live:
                if p.conn in ready:
                    msg = self._recv(p)
                    if msg is None:
                        died(p)
                    elif msg[0] == "frame":
                        p.inflight.remove(msg[1])
                        results[msg[1]] = msg[2]
                    elif msg[0] == "ready":
                        p.ready = True
                    elif msg[0] == "error":  # it could not make its context: we go on without
                        p.alive = False
                        for j in p.inflight:
                            pending.setdefault(tasks[j].scene, deque()).append(j)
                        p.inflight.clear()
                        p.holds.clear()
                        p.outbox.put(_STOP)
                elif p.process.sentinel in ready:
                    died(p)

        fill()
        while done < len(tasks):
            mine = take(local) if pending else None
            # with a frame of our own to render, only collect what has arrived
            receive(0 if mine is not None else None)
            fill()
            if mine is not None:
                results[mine] = self.local.run(tasks[mine])
            while done in results:
                yield results.pop(done)
                done += 1
        if local.current is not None:
            self.local.release(local.current)
            local.current = None
            local.holds.clear()

    def gl_info(self) -> dict[str, object]:
        return self._gl

    def describe(self) -> dict[str, object]:
        return {"executor": "local", "jobs": self.jobs, "lp_num_threads": self.lp_threads,
                "worker_restarts": self.restarts}

    def _stop_all(self) -> None:
        for p in self._procs:
            if p.alive:
                p.outbox.put(_STOP)
        for p in self._procs:
            p.process.join(timeout=10)
            if p.process.is_alive():  # pragma: no cover - a hung driver
                p.process.kill()
                p.process.join()
            p.conn.close()

    def close(self) -> None:
        self._stop_all()
        self.local.close()


# ---- Dask --------------------------------------------------------------------------------------
class DaskExecutor:
    """Tasks on a Dask ``distributed`` cluster, records gathered in plan order.

    Scene files are loaded by the workers (from their absolute paths) and frames written to
    the absolute ``out/``: scheduler, workers and client share that filesystem (an NFS home
    or project folder on a cluster). ``scheduler``: its address, or a ``distributed``
    cluster or client object (tests pass a ``LocalCluster``).
    """

    def __init__(self, scheduler: str | Any, config: WorkerConfig) -> None:
        try:
            from distributed import Client
        except ImportError:
            raise ExecutorUnavailable(
                "--executor dask needs the 'distributed' package: "
                "pip install 'batchrender[dask]'") from None
        import uuid

        self.config = config
        self.batch = uuid.uuid4().hex  # a worker keeps one Worker per batch it renders
        self._own = not isinstance(scheduler, Client)
        try:
            client: Any = (Client(scheduler, timeout="10s")  # type: ignore[no-untyped-call]
                           if self._own else scheduler)
        except OSError as e:
            raise ExecutorUnavailable(f"no Dask scheduler at {scheduler}: {e}") from None
        self.client = client
        self.address = str(client.scheduler.address)
        self._gl: dict[str, object] = {}

    @property
    def meshes(self) -> MeshLibrary | None:
        return None  # the Dask workers load their scenes themselves

    def wait_ready(self) -> None:
        pass

    def run(self, tasks: Sequence[Task],
            resolved: Mapping[str, ResolvedScene]) -> Iterator[FrameRecord]:
        from .batch import FrameRecord

        remote = [replace(t, file=str(Path(t.file).absolute())) for t in tasks]
        futures = self.client.map(dask_frame, remote, config=self.config, batch=self.batch,
                                  key=[f"batchrender-{self.batch}-{i}"
                                       for i in range(len(remote))], pure=False)
        for t, fut in zip(tasks, futures, strict=True):
            try:
                fr, gl_info = fut.result()
            except Exception as e:  # a worker lost for good (KilledWorker), a broken install
                fr, gl_info = FrameRecord(t.scene, t.size, status="failed",
                                          error=f"internal error: {type(e).__name__}: {e}"), {}
            self._gl = self._gl or gl_info
            yield fr

    def gl_info(self) -> dict[str, object]:
        return self._gl

    def describe(self) -> dict[str, object]:
        workers = self.client.scheduler_info().get("workers", {})
        return {"executor": "dask", "scheduler": self.address, "dask_workers": len(workers)}

    def close(self) -> None:
        if self._own:
            self.client.close()


class _DaskWorkerState:
    """Per Dask worker process: one Gpu, used only from its own thread (a GL context is
    current on one thread; Dask runs tasks on a pool of them), and a batch Worker per
    batch (the two most recent kept: a long-lived Dask worker renders many batches)."""

    BATCHES_KEPT = 2

    def __init__(self) -> None:
        from concurrent.futures import ThreadPoolExecutor

        self.thread = ThreadPoolExecutor(1, thread_name_prefix="batchrender-gl")
        self.gpu: Gpu | None = None
        self.error: str | None = None
        self.workers: OrderedDict[tuple[str, WorkerConfig], Worker] = OrderedDict()

    def render(self, task: Task, config: WorkerConfig,
               batch: str) -> tuple[FrameRecord, dict[str, object]]:
        from .batch import FrameRecord
        from .gpu import Gpu

        if self.gpu is None and self.error is None:
            try:
                self.gpu = Gpu()
            except ContextUnavailable as e:
                self.error = str(e)
        if self.gpu is None:
            return FrameRecord(task.scene, task.size, status="failed",
                               error=self.error), {}
        key = (batch, config)
        worker = self.workers.get(key)
        if worker is None:
            while len(self.workers) >= self.BATCHES_KEPT:
                self.workers.popitem(last=False)[1].close()  # shares the Gpu: kept
            worker = self.workers[key] = config.worker(self.gpu)
        return worker.run(task), self.gpu.describe()


_dask_state: _DaskWorkerState | None = None
_dask_lock = threading.Lock()


def dask_frame(task: Task, config: WorkerConfig,
               batch: str) -> tuple[FrameRecord, dict[str, object]]:
    """A Dask task: render one (scene, size) on this worker process's GL thread; returns the
    record and the GL description. Never raises for a frame's failure (it is in the record)."""
    global _dask_state
    with _dask_lock:
        if _dask_state is None:
            _dask_state = _DaskWorkerState()
        state = _dask_state
    try:
        return state.thread.submit(state.render, task, config, batch).result()
    except Exception as e:  # pragma: no cover - contained like Worker.run does
        import traceback

        from .batch import FrameRecord

        return FrameRecord(task.scene, task.size, status="failed",
                           error=f"internal error: {type(e).__name__}: {e}\n"
                                 f"{traceback.format_exc(limit=8)}"), {}
