"""The output folder's layout: ``out/<scene>/scene.json`` (the scene's record),
``out/<scene>/<W>x<H>.png`` and ``<W>x<H>.json`` (a frame and its record), ``out/report.json``
and ``out/index.html``. Written here, and read back by :func:`gather` — the frames of any
number of runs (CI jobs, shards) written into one folder.
"""

from __future__ import annotations

import json
from pathlib import Path

from .output import write_json
from .records import FrameRecord, SceneRecord, settle
from .sizes import is_size, size_key

REPORT = "report.json"
INDEX = "index.html"
SCENE_RECORD = "scene.json"


def frame_png(scene: str, size: str) -> str:
    """The frame's PNG, relative to the output folder (as its record names it)."""
    return f"{scene}/{size}.png"


def write_scene_record(out_dir: Path, rec: SceneRecord) -> None:
    write_json(out_dir / rec.scene / SCENE_RECORD, rec.meta_dict())


def write_frame_record(out_dir: Path, fr: FrameRecord) -> None:
    write_json(out_dir / fr.scene / f"{fr.size}.json", fr.as_dict())


def _is_frame_record(name: str) -> bool:
    return name.endswith(".json") and is_size(name.removesuffix(".json"))


def gather(out_dir: Path) -> list[SceneRecord]:
    """Read ``out_dir/<scene>/scene.json`` and every ``<W>x<H>.json`` back into records:
    the frames of any number of runs (CI jobs, shards) written into one folder."""
    out = []
    for d in sorted(p for p in out_dir.iterdir() if p.is_dir()):
        frame_files = sorted((p for p in d.iterdir() if _is_frame_record(p.name)),
                             key=lambda p: size_key(p.stem))
        meta = d / SCENE_RECORD
        if not meta.is_file() and not frame_files:
            continue
        rec = SceneRecord(d.name, "")
        if meta.is_file():
            try:
                data = json.loads(meta.read_text())
                rec = SceneRecord.from_meta(data)
            except (ValueError, TypeError, KeyError, AttributeError) as e:
                rec.status, rec.error = "failed", f"{meta}: unreadable scene record: {e}"
        else:
            rec.status = "ok"
        rec.check = None
        for f in frame_files:
            try:
                data = json.loads(f.read_text())
                fr = FrameRecord.from_dict(data)
            except (ValueError, TypeError, KeyError, AttributeError) as e:
                fr = FrameRecord(d.name, f.stem, status="failed",
                                 error=f"{f}: unreadable frame record: {e}")
            rec.frames.append(fr)
        rec.sizes = [fr.size for fr in rec.frames] or rec.sizes
        settle(rec)
        out.append(rec)
    return out
