"""A long batch keeps its memory bounded: what a worker and its context hold stays within
the stated bounds however many distinct scenes pass through (a class of submissions, each
with its own shaders and meshes), and nothing of a released scene stays alive.

Counts, not timings or RSS (bench/throughput.py measures RSS over 2000 frames): renderers
alive, programs, vertex buffers and arrays, framebuffers and readback buffers on the Gpu.
"""

from __future__ import annotations

import gc
import json
import weakref
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import ROOT, SCENES, minimal_scene

from batchrender import render as render_mod
from batchrender.gl.lru import LruCache
from batchrender.plan import Task
from batchrender.worker import Worker

pytestmark = pytest.mark.gl


def distinct_scene(folder: Path, i: int) -> Path:
    """Submission ``i``: its own copy of the built-in Phong shaders (a program of its own)
    and its own mesh file (a vertex buffer of its own)."""
    folder.mkdir(parents=True)
    for name in ("lit.vert", "lit.frag", "lighting.glsl"):
        (folder / name).write_text((ROOT / "shaders" / name).read_text())
    (folder / "ico.h").write_text((SCENES / "models" / "icosahedron.h").read_text())
    scene = minimal_scene(
        meshes={"ico": {"file": "ico.h", "decimals": 1 + i % 5}, "ball": {"builtin": "sphere"}},
        materials={"own": {"shader": {"vertex": "lit.vert", "fragment": "lit.frag"}},
                   "m": {"shader": "phong", "color": [0.2, 0.6, 1.0]}},
        objects=[{"name": "ico", "mesh": "ico", "material": "own",
                  "transform": [{"translate": [-1, 0, 0]}]},
                 {"name": "ball", "mesh": "ball", "material": "m",
                  "transform": [{"translate": [1, 0, 0]}, {"scale": 0.5}]}])
    path = folder / "scene.json"
    path.write_text(json.dumps(scene))
    return path


def test_many_distinct_scenes_stay_within_the_bounds(gpu: Any, tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(gpu, "PROGRAMS_KEPT", 3)
    monkeypatch.setattr(gpu, "MESHES_KEPT", 1)
    monkeypatch.setattr(Worker, "SCENES_KEPT", 2)
    alive: list[weakref.ref[Any]] = []
    real_init = render_mod.SceneRenderer.__init__

    def tracked(self: Any, *a: Any, **k: Any) -> None:
        real_init(self, *a, **k)
        alive.append(weakref.ref(self))

    monkeypatch.setattr(render_mod.SceneRenderer, "__init__", tracked)
    worker = Worker(tmp_path / "out", gpu=gpu)
    files = [distinct_scene(tmp_path / f"s{i}", i) for i in range(12)]
    sizes = ["40x30", "30x40", "50x50"]
    before = dict(gpu.resources)
    peak: dict[str, int] = {}
    first = None
    try:
        for i, f in enumerate(files):
            for size in sizes:
                fr = worker.run(Task(str(f), f"s{i}", size))
                assert fr.status == "ok", fr.error
                if first is None:
                    first = (tmp_path / "out" / fr.png).read_bytes()  # type: ignore[operator]
            if i % 3 != 2:
                worker.release(f"s{i}")  # as an executor does after a scene's last size
            # ... and every third scene is left for the worker's own bound (SCENES_KEPT)
            for k, v in gpu.resources.items():
                peak[k] = max(peak.get(k, 0), v)
            assert len(worker.scenes) <= Worker.SCENES_KEPT
        # programs: the live scenes' (one each, plus the shared Phong pair; the bound has
        # room for the id pass's, which a batch no longer draws)
        # and at most PROGRAMS_KEPT idle ones, whatever came before the test
        assert peak["programs"] <= before["programs"] + 2 * 2 + 2 + 3
        assert peak["vertex_buffers"] <= before["vertex_buffers"] + 2 * 2 + 1
        assert peak["framebuffers"] <= gpu.FRAMEBUFFERS_KEPT
        assert peak["buffers"] <= gpu.BUFFERS_KEPT
        assert peak["buffer_bytes"] <= gpu.BUFFER_BYTES
        # a scene released long ago renders again, compiled afresh, to the same pixels
        fr = worker.run(Task(str(files[0]), "s0", sizes[0]))
        assert fr.status == "ok" and (tmp_path / "out" / "s0" / "40x30.png").read_bytes() == first
    finally:
        worker.close()
    gc.collect()
    assert not [r for r in alive if r() is not None], "a released scene's renderer lives on"


def test_released_programs_are_gone_from_the_context(gpu: Any, tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(gpu, "PROGRAMS_KEPT", 0)
    worker = Worker(tmp_path / "out", gpu=gpu)
    f = distinct_scene(tmp_path / "s", 0)
    worker.run(Task(str(f), "s", "40x30"))
    own = [p for p in gpu._programs.values() if getattr(p, "spec", None) is not None
           and p.spec.vertex.parent == f.parent.resolve()]
    assert len(own) == 1  # the colour pass (the check measures its own draws: no id pass)
    worker.release("s")
    for p in own:
        assert p not in gpu._programs.values() and p.owner is None
    worker.close()


def test_lru_cache_bounds_count_and_bytes() -> None:
    released: list[str] = []
    c: LruCache[str] = LruCache(3, 100, released.append)
    for k, size in (("a", 10), ("b", 10), ("c", 10)):
        c.put(k, k, size)
    assert c.get("a") == "a"  # now the most recent
    c.put("d", "d", 10)  # four entries: b, the least recent, goes
    assert released == ["b"] and c.keys() == ["c", "a", "d"]
    c.put("big", "big", 95)  # over the bytes: the others go; the newest always stays
    assert c.keys() == ["big"] and c.bytes == 95
    c.put("huge", "huge", 1000)
    assert c.keys() == ["huge"] and released[-1] == "big"
    c.clear()
    assert len(c) == 0 and c.bytes == 0 and released[-1] == "huge"


def test_readback_buffers_are_shared_per_size(gpu: Any) -> None:
    a = gpu.scratch("rgba", (30, 40, 4), np.uint8)
    assert gpu.scratch("rgba", (30, 40, 4), np.uint8) is a
    assert gpu.scratch("rgba", (40, 30, 4), np.uint8) is not a
    assert gpu.scratch("id", (30, 40), np.uint16).dtype == np.uint16
