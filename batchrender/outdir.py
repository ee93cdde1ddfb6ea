"""The output folder's layout: ``out/<scene>/scene.json`` (the scene's record),
``out/<scene>/<W>x<H>.png`` and ``<W>x<H>.json`` (a frame and its record), ``out/report.json``
and ``out/index.html``. Written here, and read back by :func:`gather` — the frames of any
number of runs (CI jobs, shards) written into one folder.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path
from typing import Any

from .output import write_json
from .records import FrameRecord, SceneRecord, settle
from .sandbox import read_limited
from .sizes import is_size, size_key
from .validation import strict_json

REPORT = "report.json"
INDEX = "index.html"
SCENE_RECORD = "scene.json"
#: the most a record file may hold: far above any real one (a few hundred bytes a body),
#: so that only a hostile or corrupt file is refused, by its size and unread
MAX_RECORD_BYTES = 64 << 20
#: the most frame records (sizes) of one scene that are checked: a scene has at most 32
#: sizes (and --size adds some), and the check compares every pair of them, so a scene of
#: more is refused unread: the check's work stays linear in the records, 256 pairs each
MAX_CHECKED_SIZES = 256


def frame_png(scene: str, size: str) -> str:
    """The frame's PNG, relative to the output folder (as its record names it)."""
    return f"{scene}/{size}.png"


def write_scene_record(out_dir: Path, rec: SceneRecord) -> None:
    write_json(out_dir / rec.scene / SCENE_RECORD, rec.meta_dict())


def write_frame_record(out_dir: Path, fr: FrameRecord) -> None:
    write_json(out_dir / fr.scene / f"{fr.size}.json", fr.as_dict())


def _is_frame_record(name: str) -> bool:
    return name.endswith(".json") and is_size(name.removesuffix(".json"))


def read_record(path: Path, root: Path | None = None) -> Any:
    """The JSON of a record file, read as strictly as a scene: a regular file of at most
    :data:`MAX_RECORD_BYTES` (inside ``root``, links resolved, when given), no duplicate
    keys, ``NaN``, ``Infinity`` or overflowing numbers. ValueError saying what was wrong
    (each problem with its JSON path)."""
    try:
        if root is not None and not Path(os.path.realpath(path)).is_relative_to(
                os.path.realpath(root)):
            raise ValueError(f"leads outside {root} (through a link): not read")
        if not stat.S_ISREG(path.stat().st_mode):  # read_limited checks again, on the open file
            raise ValueError("not a regular file (a folder, FIFO or device cannot be a record)")
        raw = read_limited(path, MAX_RECORD_BYTES)
    except OSError as e:  # missing, a dangling link, a link loop, no permission, a name too long
        raise ValueError(f"cannot read: {e.strerror or e}") from None
    try:
        data, bad = strict_json(raw)
    except json.JSONDecodeError as e:
        raise ValueError(f"line {e.lineno}, column {e.colno}: invalid JSON: {e.msg}") from None
    except RecursionError:  # the C parser recurses per level of nesting
        raise ValueError("invalid JSON: nested too deep") from None
    except ValueError as e:  # not UTF-8, the reader's own limits
        raise ValueError(f"invalid JSON: {e}") from None
    if bad:
        more = f" (+{len(bad) - 3} more)" if len(bad) > 3 else ""
        raise ValueError("; ".join(f"'{i.path}': {i.message}" if i.path else i.message
                                   for i in bad[:3]) + more)
    return data


def gather(out_dir: Path) -> list[SceneRecord]:
    """Read ``out_dir/<scene>/scene.json`` and every ``<W>x<H>.json`` back into records:
    the frames of any number of runs (CI jobs, shards) written into one folder. A record
    that cannot be read is a failed scene or frame whose error names the file."""
    out = []
    for d in sorted(p for p in out_dir.iterdir() if p.is_dir()):
        frame_files = sorted((p for p in d.iterdir() if _is_frame_record(p.name)),
                             key=lambda p: size_key(p.stem))
        meta = d / SCENE_RECORD
        has_meta = os.path.lexists(meta)  # a folder, FIFO or broken link there is reported
        if not has_meta and not frame_files:
            continue
        rec = SceneRecord(d.name, "")
        if has_meta:
            try:
                rec = SceneRecord.from_meta(read_record(meta, out_dir))
            except (ValueError, TypeError, KeyError, AttributeError, RecursionError) as e:
                rec.status, rec.error = "failed", f"{meta}: unreadable scene record: {e}"
        else:
            rec.status = "ok"
        rec.check = None
        if len(frame_files) > MAX_CHECKED_SIZES:  # none read: the scene fails in one line
            rec.status = "failed"
            rec.error = (f"{d}: unreadable scene record: {len(frame_files)} frame records; "
                         f"at most {MAX_CHECKED_SIZES} sizes a scene are checked")
            frame_files = []
        for f in frame_files:
            try:
                fr = FrameRecord.from_dict(read_record(f, out_dir))
                if fr.size != f.stem:  # the file's name is the size: a record says the same
                    raise ValueError(f"'size': {fr.size!r} in a record named {f.name}: "
                                     f"expected {f.stem!r}")
            except (ValueError, TypeError, KeyError, AttributeError, RecursionError) as e:
                fr = FrameRecord(d.name, f.stem, status="failed",
                                 error=f"{f}: unreadable frame record: {e}")
            rec.frames.append(fr)
        rec.sizes = [fr.size for fr in rec.frames] or rec.sizes
        settle(rec)
        out.append(rec)
    return out
