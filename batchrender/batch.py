"""The main job: many scene files × their sizes → PNGs, per-frame records and a report.

Data flow, one way: file → :func:`~batchrender.scene.load_scene` (validated, frozen) →
:func:`~batchrender.resolve.resolve` (meshes loaded once per batch, world matrices composed) →
:class:`~batchrender.render.SceneRenderer` on the batch's one :class:`~batchrender.gpu.Gpu`
→ frames → ``out/<scene>/<W>x<H>.png`` + ``out/<scene>/<W>x<H>.json`` → ``out/report.json``.

A failure is contained where it happens: a bad scene fails that scene, a failing size fails
that frame, and the rest of the batch goes on.
"""

from __future__ import annotations

import re
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from . import __version__
from .errors import BatchrenderError
from .meshes import MeshLibrary
from .output import DEFAULT_PNG_LEVEL, write_json, write_png
from .scene import Scene, load_scene, parse_size

Progress = Callable[[str], None]


@dataclass
class FrameRecord:
    """One (scene, size): what happened and what it cost."""

    scene: str
    size: str
    status: str = "pending"  #: "ok" | "failed"
    error: str | None = None
    png: str | None = None  #: relative to the output folder
    render_ms: float | None = None
    readback_ms: float | None = None
    write_ms: float | None = None
    samples: int = 0
    supersample: int = 1
    gl_renderer: str | None = None


@dataclass
class SceneRecord:
    scene: str  #: output folder name
    file: str
    status: str = "pending"
    error: str | None = None
    effects: dict[str, Any] = field(default_factory=dict)
    programs: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    frames: list[FrameRecord] = field(default_factory=list)


@dataclass
class BatchResult:
    scenes: list[SceneRecord]
    gl: dict[str, object]
    out_dir: Path

    @property
    def frames(self) -> list[FrameRecord]:
        return [f for s in self.scenes for f in s.frames]

    @property
    def ok(self) -> bool:
        return all(s.status == "ok" for s in self.scenes) and all(
            f.status == "ok" for f in self.frames)

    def summary(self) -> dict[str, int]:
        frames = self.frames
        return {
            "scenes": len(self.scenes),
            "scenes_failed": sum(s.status != "ok" for s in self.scenes),
            "frames": len(frames),
            "frames_ok": sum(f.status == "ok" for f in frames),
            "frames_failed": sum(f.status != "ok" for f in frames),
        }

    def as_dict(self) -> dict[str, Any]:
        return {"batchrender": __version__, "gl": self.gl, "summary": self.summary(),
                "scenes": [asdict(s) for s in self.scenes]}


_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]+")


def scene_names(files: Sequence[Path]) -> list[str]:
    """Output folder per scene file: its stem, made filesystem-safe; clashing stems get the
    parent folder's name too (``a/x.json``, ``b/x.json`` → ``a-x``, ``b-x``)."""
    stems = [_UNSAFE.sub("_", f.stem).strip(".") or "scene" for f in files]
    out = []
    for f, s in zip(files, stems, strict=True):
        if stems.count(s) > 1:
            s = f"{_UNSAFE.sub('_', f.resolve().parent.name).strip('.')}-{s}"
        out.append(s)
    seen: dict[str, int] = {}
    for i, s in enumerate(out):  # still clashing: number them, in argument order
        n = seen.get(s, 0)
        seen[s] = n + 1
        if n:
            out[i] = f"{s}-{n + 1}"
    return out


def sizes_for(scene: Scene, override: Sequence[str] | None) -> list[str]:
    if override:
        return [f"{w}x{h}" for w, h in (parse_size(s) for s in override)]
    return list(scene.render.sizes)


def run_batch(
    files: Sequence[Path],
    out_dir: Path,
    *,
    sizes: Sequence[str] | None = None,
    png_level: int = DEFAULT_PNG_LEVEL,
    progress: Progress | None = None,
    gpu: Any = None,
) -> BatchResult:
    """Render every scene at every size. ``gpu``: an existing :class:`~batchrender.gpu.Gpu`
    (else one is created here; :class:`~batchrender.errors.ContextUnavailable` propagates).
    """
    from .gpu import Gpu  # GL only when something is rendered
    from .render import SceneRenderer
    from .resolve import resolve

    say = progress or (lambda _m: None)
    own_gpu = gpu is None
    g: Gpu = gpu or Gpu()
    meshes = MeshLibrary()
    gl_info = g.info.as_dict()
    names = scene_names(files)
    records: list[SceneRecord] = []
    total = 0
    try:
        for file, name in zip(files, names, strict=True):
            rec = SceneRecord(name, str(file))
            records.append(rec)
            try:
                scene = load_scene(file)
                size_list = sizes_for(scene, sizes)
                resolved = resolve(scene, file, meshes, name)
                rec.effects = resolved.effects.as_dict()
                rec.notes = list(resolved.notes)
                renderer = SceneRenderer(g, resolved)
                before = len(g.compiled)
                renderer.programs()
                rec.programs = [p.label for p in resolved.programs]
                rec.notes += [f"compiled {c}" for c in g.compiled[before:]]
            except BatchrenderError as e:
                rec.status, rec.error = "failed", str(e)
                say(f"✗ {name}: {_first_line(e)}")
                continue
            rec.status = "ok"
            for size in size_list:
                total += 1
                fr = FrameRecord(name, size, gl_renderer=g.info.renderer)
                rec.frames.append(fr)
                _render_frame(renderer, fr, out_dir, png_level)
                mark = "✓" if fr.status == "ok" else "✗"
                detail = (f"{fr.render_ms:.1f} ms render, {fr.write_ms:.1f} ms write"
                          if fr.status == "ok" else _first_line(fr.error or ""))
                say(f"{mark} {name} {size}: {detail}")
                write_json(out_dir / name / f"{size}.json", asdict(fr))
            if any(f.status != "ok" for f in rec.frames):
                rec.status = "failed"
                rec.error = f"{sum(f.status != 'ok' for f in rec.frames)} size(s) failed"
    finally:
        if own_gpu:
            g.release()
    result = BatchResult(records, gl_info, out_dir)
    write_json(out_dir / "report.json", result.as_dict())
    return result


def _render_frame(renderer: Any, fr: FrameRecord, out_dir: Path, png_level: int) -> None:
    w, h = parse_size(fr.size)
    try:
        frame = renderer.render(w, h)
        t0 = time.perf_counter()
        rel = f"{fr.scene}/{fr.size}.png"
        write_png(out_dir / rel, frame.rgb, png_level)
        fr.write_ms = (time.perf_counter() - t0) * 1e3
        fr.png, fr.status = rel, "ok"
        fr.render_ms, fr.readback_ms = frame.draw_ms, frame.readback_ms
        fr.samples, fr.supersample = frame.samples, frame.supersample
    except BatchrenderError as e:
        fr.status, fr.error = "failed", str(e)
    except Exception as e:  # a bug or a driver failure: contain it to this frame, keep the trace
        fr.status = "failed"
        fr.error = f"internal error: {type(e).__name__}: {e}\n{traceback.format_exc(limit=6)}"


def _first_line(e: BaseException | str) -> str:
    text = str(e)
    lines = text.splitlines()
    return lines[0] + (f" (+{len(lines) - 1} more)" if len(lines) > 1 else "") if lines else text
