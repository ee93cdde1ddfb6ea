"""A worker: renders tasks on one GL context, writes each frame's PNG and record, and
measures where the frame's own draws put every body (for the resolution check).

It owns one :class:`~batchrender.gl.resources.Gpu` (one context for its lifetime, with the
programs, buffers and framebuffers cached on it) and the renderers of the scenes it is on.
A failure is contained where it happens: a scene that cannot be rendered fails its
frames, a failing size fails that frame, and the worker goes on.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

from .errors import BatchrenderError, OutputError
from .frame_check import FrameChecker
from .gl.resources import Gpu
from .meshes import MeshLibrary
from .outdir import frame_png, write_frame_record
from .output import DEFAULT_PNG_LEVEL, png_encoder, write_error, write_png
from .plan import Task
from .records import FrameRecord
from .render import SceneRenderer
from .resolve import ResolvedScene, resolve
from .scene import load_scene
from .sizes import parse_size


@dataclass
class _SceneState:
    """What a worker holds for one scene: its renderer (or why it cannot have one) and the
    measurer of its frames."""

    renderer: SceneRenderer | BatchrenderError
    checker: FrameChecker | None = None


class Worker:
    """Renders tasks on one GL context, caching GPU resources for its life and the scenes it
    is on until they are released.

    ``resolved`` seeds the scene cache (the in-process worker reuses the plan's work; a
    worker process is sent each scene once); a scene not in it is loaded from its file.
    ``check``: also capture every vertex's ``gl_Position`` in the colour pass and store each
    body's projection measures in the frame's record (:mod:`batchrender.frame_check`), for
    the resolution check.
    """

    #: scenes whose renderers stay when nobody releases them (e.g. a Dask worker, which
    #: gets tasks in any order): the least recently used beyond this are released
    SCENES_KEPT = 4

    def __init__(self, out_dir: Path, *, png_level: int = DEFAULT_PNG_LEVEL,
                 gpu: Gpu | None = None, resolved: dict[str, ResolvedScene] | None = None,
                 meshes: MeshLibrary | None = None, check: bool = True) -> None:
        self.out_dir = out_dir
        self.png_level = png_level
        self.check = check
        self.own_gpu = gpu is None
        self.gpu = gpu or Gpu()
        self.meshes = meshes or MeshLibrary()
        self.encoder = png_encoder()
        self._resolved: dict[str, ResolvedScene] = dict(resolved or {})
        self._scenes: OrderedDict[str, _SceneState] = OrderedDict()

    def add_scene(self, name: str, resolved: ResolvedScene) -> None:
        """Use this resolved scene for the tasks named ``name`` (instead of its file)."""
        self._resolved[name] = resolved

    @property
    def scenes(self) -> list[str]:
        """The scenes this worker holds renderers for, least recently used first."""
        return list(self._scenes)

    def release(self, name: str) -> None:
        """Done with scene ``name``: drop its renderer, checker and resolved scene, and
        let the context release what no remaining scene uses beyond its bounds
        (:meth:`Gpu.trim`). Rendering it again later loads it again (from its file, unless
        it is added again)."""
        state = self._scenes.pop(name, None)
        self._resolved.pop(name, None)
        if state is None:
            return
        if not isinstance(state.renderer, BatchrenderError):
            state.renderer.close()
        self.gpu.trim()

    def _state(self, task: Task) -> _SceneState:
        hit = self._scenes.get(task.scene)
        if hit is not None:
            self._scenes.move_to_end(task.scene)
            return hit
        while len(self._scenes) >= self.SCENES_KEPT:
            self.release(next(iter(self._scenes)))
        try:
            r = self._resolved.get(task.scene)
            if r is None:
                file = Path(task.file)
                r = resolve(load_scene(file), file, self.meshes, task.scene)
            made = SceneRenderer(self.gpu, r)
            try:
                made.programs()  # compile errors fail every size of the scene, reported once
            except BatchrenderError:
                made.close()
                raise
            renderer: SceneRenderer | BatchrenderError = made
        except BatchrenderError as e:
            renderer = e
        hit = self._scenes[task.scene] = _SceneState(renderer)
        return hit

    def run(self, task: Task) -> FrameRecord:
        fr = FrameRecord(task.scene, task.size, gl_renderer=self.gpu.info.renderer)
        try:
            state = self._state(task)
            if isinstance(state.renderer, BatchrenderError):
                raise state.renderer
            renderer = state.renderer
            w, h = parse_size(task.size)
            frame = renderer.render(w, h, rgb=True, capture=self.check)
            fr.scene_digest = renderer.scene.digest
            if frame.capture is not None:
                t_start = time.perf_counter()
                if state.checker is None:
                    state.checker = FrameChecker(renderer.scene)
                fr.bodies, fr.pixels = state.checker.measure(frame.capture, frame.supersample)
                fr.measure_ms = (time.perf_counter() - t_start) * 1e3
            t0 = time.perf_counter()
            rel = frame_png(task.scene, task.size)
            try:
                write_png(self.out_dir / rel, frame.rgb, self.png_level)
            except OSError as e:  # a full disk, a folder in the way: this frame fails
                raise OutputError(write_error(e)) from None
            fr.write_ms = (time.perf_counter() - t0) * 1e3
            fr.png, fr.status, fr.png_encoder = rel, "ok", self.encoder
            fr.render_ms, fr.readback_ms = frame.draw_ms, frame.readback_ms
            fr.samples, fr.supersample = frame.samples, frame.supersample
        except BatchrenderError as e:
            fr.status, fr.error = "failed", str(e)
        except Exception as e:  # a bug or a driver failure: contained to this frame, with trace
            import traceback

            fr.status = "failed"
            fr.error = f"internal error: {type(e).__name__}: {e}\n{traceback.format_exc(limit=8)}"
        try:
            write_frame_record(self.out_dir, fr)
        except OSError as e:  # the PNG may be there, but the frame cannot be gathered
            fr.status, fr.png = "failed", None
            fr.error = "\n".join(filter(None, (write_error(e), fr.error)))
        return fr

    def close(self) -> None:
        """Release every scene, then the context if this worker made it."""
        for name in list(self._scenes):
            self.release(name)
        if self.own_gpu:
            self.gpu.release()
