"""``--executor dask``: tasks on a Dask ``distributed`` cluster."""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import ContextUnavailable
from ..records import FrameRecord
from .base import ExecutorUnavailable, WorkerConfig

if TYPE_CHECKING:
    from ..gl.resources import Gpu
    from ..meshes import MeshLibrary
    from ..plan import Task
    from ..resolve import ResolvedScene
    from ..worker import Worker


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

    def stopped(self) -> list[FrameRecord]:
        return []  # every frame was yielded as it was finished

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
        from ..gl.resources import Gpu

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

        return FrameRecord(task.scene, task.size, status="failed",
                           error=f"internal error: {type(e).__name__}: {e}\n"
                                 f"{traceback.format_exc(limit=8)}"), {}
