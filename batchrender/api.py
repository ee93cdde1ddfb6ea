"""A small Python API over the pipeline, for tests, notebooks and the benchmarks."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .gl.resources import Gpu
from .meshes import MeshLibrary
from .render import Frame, SceneRenderer
from .resolve import ResolvedScene, resolve
from .scene import Scene, load_scene, parse_scene


def load(scene: Scene | dict[str, Any] | str | Path, base_dir: Path | None = None,
         meshes: MeshLibrary | None = None) -> ResolvedScene:
    """A scene file, a parsed JSON dict, or a validated Scene → resolved scene.

    For a dict or a Scene, ``base_dir`` is the folder its relative paths are inside.
    """
    lib = meshes or MeshLibrary()
    if isinstance(scene, str | Path):
        file = Path(scene)
        return resolve(load_scene(file), file, lib)
    base = (base_dir or Path.cwd()) / "scene.json"
    if isinstance(scene, dict):
        scene = parse_scene(json.dumps(scene), str(base))
    return resolve(scene, base, lib)


def render(scene: Scene | dict[str, Any] | str | Path | ResolvedScene,
           sizes: Sequence[tuple[int, int]] | None = None, *, gpu: Gpu | None = None,
           base_dir: Path | None = None, ids: bool = False) -> list[Frame]:
    """Render at ``sizes`` (default: the scene's own). Frames own their arrays (copies)."""
    r = scene if isinstance(scene, ResolvedScene) else load(scene, base_dir)
    g = gpu or Gpu()
    try:
        renderer = SceneRenderer(g, r)
        out = []
        for w, h in sizes or r.scene.render.size_tuples:
            f = renderer.render(w, h, ids=ids)
            f.rgba = f.rgba.copy()
            out.append(f)
        return out
    finally:
        if gpu is None:
            g.release()
