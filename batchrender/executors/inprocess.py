"""``--jobs 1``: one worker in this process."""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from typing import TYPE_CHECKING

from .base import WorkerConfig

if TYPE_CHECKING:
    from ..gl.resources import Gpu
    from ..meshes import MeshLibrary
    from ..plan import Task
    from ..records import FrameRecord
    from ..resolve import ResolvedScene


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

    def stopped(self) -> list[FrameRecord]:
        return []  # every frame was yielded as it was finished

    def describe(self) -> dict[str, object]:
        return {"executor": "local", "jobs": 1}

    def close(self) -> None:
        self.worker.close()
