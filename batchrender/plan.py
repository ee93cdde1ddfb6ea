"""The plan of a batch: scene files × sizes → one :class:`Task` per (scene, size), with no GL.

Every scene is validated and resolved here, so a scene that does not validate or resolve
fails in planning, named, and never reaches a worker. Tasks come **scene by scene** (every
size of a scene, then the next), which lets a worker drop a scene's renderer after its last
size; a shard (``--shard K/N``) keeps that order.
"""

from __future__ import annotations

import os
import re
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from .errors import BatchrenderError
from .meshes import MeshLibrary
from .records import SceneRecord
from .resolve import ResolvedScene, resolve
from .scene import load_scene
from .sizes import parse_size, size_text


@dataclass(frozen=True)
class Task:
    """One unit of work: render ``scene`` (from ``file``) at ``size``. Picklable."""

    file: str
    scene: str
    size: str


@dataclass
class Plan:
    scenes: list[SceneRecord]
    tasks: list[Task]
    resolved: dict[str, ResolvedScene]  #: by scene name, for an in-process worker


_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]+")
#: the longest output folder name (a file system allows 255 bytes; a PNG's name is added
#: to it in messages); a longer one keeps its start and a hash of the whole
MAX_NAME = 100


def _short(name: str) -> str:
    if len(name) <= MAX_NAME:
        return name
    return f"{name[:MAX_NAME - 9]}-{zlib.crc32(name.encode()):08x}"


def scene_names(files: Sequence[Path]) -> list[str]:
    """Output folder per scene file: its stem, made filesystem-safe; clashing stems get the
    parent folder's name too (``a/x.json``, ``b/x.json`` → ``a-x``, ``b-x``), then a number;
    at most :data:`MAX_NAME` characters."""
    stems = [_UNSAFE.sub("_", f.stem).strip("._") or "scene" for f in files]
    out = []
    for f, s in zip(files, stems, strict=True):
        if stems.count(s) > 1:
            parent = _UNSAFE.sub("_", f.resolve().parent.name).strip("._") or "root"
            s = f"{parent}-{s}"
        out.append(_short(s))
    seen: dict[str, int] = {}
    for i, s in enumerate(out):
        n = seen.get(s, 0)
        seen[s] = n + 1
        if n:
            out[i] = f"{s}-{n + 1}"
    return out


def shard_of(file: str | Path, size: str, shards: int) -> int:
    """The shard, 1 … ``shards``, that renders (``file``, ``size``): a hash of the pair alone
    (the file's normalised path as given, and the size), so a pair's shard never depends on
    which other pairs the batch holds. Every job of a split run must name the files alike."""
    key = f"{os.path.normpath(file)}\0{size}".replace(os.sep, "/")
    return zlib.crc32(key.encode("utf-8", "surrogateescape")) % shards + 1


def parse_shard(text: str) -> tuple[int, int]:
    """``"K/N"`` with 1 ≤ K ≤ N → ``(K, N)``; raises ValueError saying what was expected."""
    m = re.fullmatch(r"\s*(\d+)\s*/\s*(\d+)\s*", text)
    if not m or not 1 <= int(m.group(1)) <= int(m.group(2)) <= 10_000:
        raise ValueError(f"expected K/N with 1 ≤ K ≤ N ≤ 10000, such as 2/4, got {text!r}")
    return int(m.group(1)), int(m.group(2))


def plan(files: Sequence[Path], sizes: Sequence[str] | None, meshes: MeshLibrary,
         shard: tuple[int, int] | None = None) -> Plan:
    """Validate and resolve every scene (no GL) and list its (scene, size) tasks in order:
    scene by scene, each scene's sizes together (the workers rely on it to drop a scene's
    renderer after its last size).

    ``shard = (k, n)`` keeps only the pairs :func:`shard_of` assigns to shard k of n.
    """
    override = [size_text(*parse_size(s)) for s in sizes] if sizes else None
    scenes, tasks, resolved = [], [], {}
    for file, name in zip(files, scene_names(files), strict=True):
        rec = SceneRecord(name, str(file))
        scenes.append(rec)
        try:
            r = resolve(load_scene(file), file, meshes, name)
        except BatchrenderError as e:
            rec.status, rec.error = "failed", str(e)
            continue
        rec.status = "ok"
        rec.sizes = override or list(r.scene.render.sizes)
        rec.effects = r.effects.as_dict()
        rec.programs = [p.label for p in r.programs]
        rec.notes = list(r.notes)
        rec.digest = r.digest
        resolved[name] = r
        tasks += [Task(str(file), name, s) for s in rec.sizes
                  if shard is None or shard_of(file, s, shard[1]) == shard[0]]
    return Plan(scenes, tasks, resolved)
