"""What every executor shares: the protocol, the worker configuration, and why an executor
cannot run (:class:`ExecutorUnavailable`)."""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

from ..errors import BatchrenderError

if TYPE_CHECKING:
    from collections.abc import Iterator, Mapping, Sequence

    from ..gl.resources import Gpu
    from ..meshes import MeshLibrary
    from ..plan import Task
    from ..records import FrameRecord
    from ..resolve import ResolvedScene
    from ..worker import Worker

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
        from ..worker import Worker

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

    def stopped(self) -> list[FrameRecord]:
        """A stop (SIGINT, SIGTERM) ended :meth:`run` early: the frames finished and written
        that it had not yielded yet, so that the report holds them."""

    def close(self) -> None: ...


def dask_problem(scheduler: object | None) -> str | None:
    """Why the Dask executor cannot be used here, or None: the ``distributed`` package
    missing, or no scheduler named."""
    if importlib.util.find_spec("distributed") is None:
        return ("--executor dask needs the 'distributed' package: "
                "pip install 'batchrender[dask]'")
    if scheduler is None:
        return ("--executor dask needs --scheduler ADDRESS (the Dask scheduler, e.g. "
                "tcp://10.0.0.1:8786)")
    return None
