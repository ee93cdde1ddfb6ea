"""Candidate levers for batchrender's throughput, each measured on its own.

    python bench/_levers.py [--quick] --out DIR SCENE...

Prototypes built from batchrender's public pieces (api, SceneRenderer, batch.Worker,
output.encode_png) without changing them, so phase 2 knows what pays:

- context creation; Python import time of the CLI and of what ``render`` pulls in;
- readback RGBA vs RGB, and the three ways from the framebuffer to PNG bytes (RGBA view
  as today, RGB readback + flipped view, RGB readback already top-first);
- the object-id pass (``render(..., ids=True)``);
- PNG encoding on a writer thread (bounded queue) while the main thread renders;
- two worker processes (spawn) against one, with and without ``LP_NUM_THREADS=1``.

Prints Markdown tables.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import queue
import re
import shutil
import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from _common import FOUR_SPHERES, ROOT, SIZES, median_ms, python_env, size_str, table

W, H = 1920, 1080


# ---- process start -------------------------------------------------------------------------
def import_times(scene: Path, reps: int) -> list[list[str]]:
    """Wall time of small commands (median of ``reps``) and ``-X importtime`` totals."""
    env = {**os.environ, **python_env()}
    py = sys.executable

    def wall(cmd: list[str]) -> float:
        ts = []
        for _ in range(reps):
            t0 = time.perf_counter()
            subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                           check=False)
            ts.append((time.perf_counter() - t0) * 1e3)
        return statistics.median(ts)

    def importtime(module: str) -> tuple[float, list[tuple[str, float]]]:
        """Cumulative import ms of ``module``, and of each package (a name without a dot,
        at any depth: its first import, with everything it pulls in) costing > 5 ms."""
        r = subprocess.run([py, "-X", "importtime", "-c", f"import {module}"], env=env,
                           capture_output=True, text=True, check=False)
        total, roots = 0.0, {}
        for line in r.stderr.splitlines():
            m = re.match(r"import time:\s+(\d+) \|\s+(\d+) \|\s*(\S+)", line)
            if not m:
                continue
            name, cum = m.group(3), int(m.group(2)) / 1e3
            if name == module:
                total = cum
            elif "." not in name and name != module.split(".")[0] and cum > 5:
                roots[name] = cum
        return total, sorted(roots.items(), key=lambda kv: -kv[1])[:7]

    rows = []
    for label, cmd in [
        ("python -c pass (interpreter)", [py, "-c", "pass"]),
        ("python -c 'import batchrender.cli'", [py, "-c", "import batchrender.cli"]),
        ("batchrender --help", [py, "-m", "batchrender", "--help"]),
        ("batchrender validate SCENE", [py, "-m", "batchrender", "validate", str(scene)]),
        ("python -c 'import batchrender.batch'", [py, "-c", "import batchrender.batch"]),
        ("python -c 'import batchrender.api'", [py, "-c", "import batchrender.api"]),
    ]:
        rows.append([label, f"{wall(cmd):.0f} ms", ""])
    for module in ("batchrender.cli", "batchrender.batch", "batchrender.api"):
        total, heavy = importtime(module)
        rows.append([f"-X importtime: import {module}", f"{total:.0f} ms",
                     ", ".join(f"{k} {v:.0f}" for k, v in heavy)])
    return rows


def context_times(reps: int) -> list[list[str]]:
    from batchrender import gl
    from batchrender.gpu import Gpu

    t0 = time.perf_counter()
    ctx = gl.create_context()
    first = (time.perf_counter() - t0) * 1e3
    ctx.release()
    again = []
    for _ in range(reps):
        t0 = time.perf_counter()
        g = Gpu()
        again.append((time.perf_counter() - t0) * 1e3)
        g.release()
    return [["first EGL context in a process (gl.create_context)", f"{first:.0f} ms", ""],
            ["another one, as Gpu() (context + limits)", f"{statistics.median(again):.0f} ms",
             ""]]


# ---- one frame -----------------------------------------------------------------------------
def frame_levers(reps: int) -> list[list[str]]:
    from batchrender import api
    from batchrender.gpu import Gpu
    from batchrender.output import encode_png
    from batchrender.render import SceneRenderer

    gpu = Gpu()
    ctx = gpu.ctx
    rows: list[list[str]] = []
    try:
        renderer = SceneRenderer(gpu, api.load(FOUR_SPHERES))
        frame = renderer.render(W, H)
        rgba_view = frame.rgba  # batchrender's frame: a flipped view of the readback buffer
        rgb_top = np.ascontiguousarray(rgba_view[..., :3])
        rgb_bottom = np.ascontiguousarray(rgb_top[::-1])  # RGB as glReadPixels leaves it

        fbo = ctx.framebuffer([ctx.renderbuffer((W, H), 4)], ctx.depth_renderbuffer((W, H)))
        fbo.use()
        fbo.clear(0.1, 0.2, 0.3, 1.0)
        ctx.finish()
        b4 = np.empty((H, W, 4), np.uint8)
        b3 = np.empty((H, W, 3), np.uint8)
        rb4 = median_ms(lambda: fbo.read_into(b4, components=4, alignment=1), reps)
        rb3 = median_ms(lambda: fbo.read_into(b3, components=3, alignment=1), reps)
        fbo.release()
        rows += [["readback RGBA8 into a reused buffer", f"{rb4:.2f} ms", ""],
                 ["readback RGB8 into a reused buffer", f"{rb3:.2f} ms", ""]]
        naive = median_ms(lambda: np.ascontiguousarray(frame.rgb), reps)
        enc_a = median_ms(lambda: encode_png(frame.rgb), reps)
        enc_b = median_ms(lambda: encode_png(rgb_bottom[::-1]), reps)
        enc_c = median_ms(lambda: encode_png(rgb_top), reps)
        rows += [
            ["np.ascontiguousarray(frame.rgb) (numpy's copy of the RGBA view)",
             f"{naive:.2f} ms", "what Pillow-based code pays first"],
            ["(a) today: RGBA readback, encode_png(frame.rgb) (flipped RGB view of RGBA)",
             f"{rb4 + enc_a:.2f} ms", f"readback {rb4:.2f} + encode {enc_a:.2f}"],
            ["(b) RGB readback, encode_png(buf[::-1]) (flip by view)",
             f"{rb3 + enc_b:.2f} ms", f"readback {rb3:.2f} + encode {enc_b:.2f}"],
            ["(c) RGB readback, top row first (flip by rendering), encode_png(buf)",
             f"{rb3 + enc_c:.2f} ms", f"readback {rb3:.2f} + encode {enc_c:.2f}"],
        ]
        for w, h in ((W, H), (640, 480)):
            plain = median_ms(lambda w=w, h=h: renderer.render(w, h), reps)  # type: ignore[misc]
            with_ids = median_ms(lambda w=w, h=h: renderer.render(w, h, ids=True), reps)  # type: ignore[misc]
            rows.append([f"render {w}x{h}: colour only vs + id pass (ids=True)",
                         f"{plain:.1f} → {with_ids:.1f} ms",
                         f"id pass +{with_ids - plain:.1f} ms ({with_ids / plain:.1f}×)"])
    finally:
        gpu.release()
    return rows


def buffer_levers(files: Sequence[Path]) -> list[list[str]]:
    """Readback of each new scene's first 1920×1080 frame: into the fresh numpy buffer every
    SceneRenderer allocates for itself (today; the Worker keeps up to 64 renderers alive),
    against one buffer per (kind, size) shared on the context (prototype: a patched
    ``SceneRenderer._buffer``). A fresh buffer is faulted in page by page during
    glReadPixels."""
    from batchrender import api
    from batchrender import render as render_mod
    from batchrender.gpu import Gpu

    gpu = Gpu()
    scenes = [api.load(f) for f in files] * 2
    original = render_mod.SceneRenderer._buffer
    shared: dict[tuple[str, int, int], Any] = {}

    def shared_buffer(self: Any, kind: str, w: int, h: int, dtype: type,
                      channels: int) -> Any:
        key = (kind, w, h)
        if key not in shared:
            shared[key] = np.empty((h, w, channels), dtype=dtype)
        return shared[key]

    def readbacks() -> list[float]:
        keep = [render_mod.SceneRenderer(gpu, s) for s in scenes]  # alive, as in the Worker
        return [r.render(W, H).readback_ms for r in keep]

    try:
        fresh = readbacks()
        render_mod.SceneRenderer._buffer = shared_buffer  # type: ignore[method-assign]
        reused = readbacks()
    finally:
        render_mod.SceneRenderer._buffer = original  # type: ignore[method-assign]
        gpu.release()
    return [["first readback of each new scene: per-renderer buffer → one per size on the "
             "context", f"{statistics.median(fresh):.1f} → {statistics.median(reused):.1f} ms",
             f"median of {len(fresh)} scenes at {W}x{H}"]]


# ---- encoding off the render thread --------------------------------------------------------
def pipeline(files: Sequence[Path], out: Path, threaded: bool, encoder: str | None,
             repeat: int) -> tuple[float, int]:
    """Render every (scene, size) ``repeat`` times and write PNGs; returns (wall s, frames).

    ``threaded``: the main thread renders and copies the frame (the readback buffer is
    reused), one writer thread encodes and writes; a queue of 2 bounds the frames in flight.
    """
    from batchrender import api
    from batchrender.gpu import Gpu
    from batchrender.output import DEFAULT_PNG_LEVEL, atomic_write, encode_png
    from batchrender.render import SceneRenderer

    gpu = Gpu()
    renderers = [(f.stem, SceneRenderer(gpu, api.load(f))) for f in files]
    for _, r in renderers:
        r.render(64, 64)  # compile programs outside the timing

    def write(name: str, w: int, h: int, rgb: Any) -> None:
        png = encode_png(rgb, DEFAULT_PNG_LEVEL, encoder=encoder)  # type: ignore[arg-type]
        atomic_write(out / name / f"{w}x{h}.png", png)

    q: queue.Queue[tuple[str, int, int, Any] | None] = queue.Queue(maxsize=2)

    def writer() -> None:
        while (job := q.get()) is not None:
            write(*job)

    th = threading.Thread(target=writer) if threaded else None
    frames = 0
    t0 = time.perf_counter()
    if th:
        th.start()
    for _ in range(repeat):
        for name, r in renderers:
            for w, h in SIZES:
                f = r.render(w, h)
                if th:
                    q.put((name, w, h, f.rgba.copy()[..., :3]))  # the buffer is reused
                else:
                    write(name, w, h, f.rgb)
                frames += 1
    if th:
        q.put(None)
        th.join()
    wall = time.perf_counter() - t0
    gpu.release()
    return wall, frames


def pipeline_rows(files: Sequence[Path], out: Path, reps: int) -> list[list[str]]:
    rows = []
    for encoder in ("zlib-ng", "pillow"):
        res: dict[bool, list[tuple[float, int]]] = {False: [], True: []}
        for _ in range(reps):  # interleaved, median of each
            for threaded in (False, True):
                shutil.rmtree(out, ignore_errors=True)
                res[threaded].append(pipeline(files, out, threaded, encoder, 1))
        (s, n), (t, _) = (sorted(res[k])[len(res[k]) // 2] for k in (False, True))
        rows.append([f"{encoder}: render → encode → write, serial vs writer thread",
                     f"{s * 1e3 / n:.1f} → {t * 1e3 / n:.1f} ms/frame",
                     f"{s / t:.2f}× ({n} frames)"])
    return rows


# ---- worker processes ----------------------------------------------------------------------
def _child(tasks: list[Any], out: str, lp_threads: int | None) -> tuple[int, float]:
    """A spawned worker: one context for its lifetime, its share of the tasks in order."""
    if lp_threads is not None:
        os.environ["LP_NUM_THREADS"] = str(lp_threads)  # read when the context is made
    from batchrender.batch import Worker

    t0 = time.perf_counter()
    worker = Worker(Path(out))
    try:
        ok = sum(worker.run(t).status == "ok" for t in tasks)
    finally:
        worker.close()
    return ok, time.perf_counter() - t0


def processes(files: Sequence[Path], out: Path, jobs: int, lp_threads: int | None) -> float:
    from batchrender.batch import plan
    from batchrender.meshes import MeshLibrary

    t0 = time.perf_counter()
    tasks = plan(files, [size_str(s) for s in SIZES], MeshLibrary()).tasks
    shares = [tasks[i::jobs] for i in range(jobs)]  # (scene, size) pairs dealt round robin
    with mp.get_context("spawn").Pool(jobs) as pool:
        results = pool.starmap(_child, [(s, str(out), lp_threads) for s in shares])
    wall = time.perf_counter() - t0
    assert sum(ok for ok, _ in results) == len(tasks), results
    return wall


def process_rows(files: Sequence[Path], out: Path, reps: int) -> list[list[str]]:
    n = len(files) * len(SIZES)
    configs = ((1, None), (1, 1), (2, None), (2, 1))
    runs: dict[tuple[int, int | None], list[float]] = {c: [] for c in configs}
    for _ in range(reps):  # interleaved, median of each
        for jobs, lp in configs:
            shutil.rmtree(out, ignore_errors=True)
            runs[(jobs, lp)].append(processes(files, out, jobs, lp))
    walls = {c: statistics.median(v) for c, v in runs.items()}
    base = walls[(1, None)]
    rows = []
    for (jobs, lp), wall in walls.items():
        rows.append([f"{jobs} spawned worker process{'es' if jobs > 1 else ''}, "
                     f"LP_NUM_THREADS={lp if lp else 'default (cores)'}",
                     f"{wall:.2f} s ({n / wall:.1f} frames/s)", f"{base / wall:.2f}× vs 1 process"])
    return rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("scenes", nargs="+", type=Path)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    reps = 5 if a.quick else 15
    sections: list[tuple[str, Callable[[], list[list[str]]]]] = [
        ("process start", lambda: import_times(FOUR_SPHERES, 3 if a.quick else 7)
         + context_times(3 if a.quick else 5)),
        ("one 1920×1080 frame (four spheres)", lambda: frame_levers(reps)),
        ("readback buffers (in-process prototype, SceneRenderer)",
         lambda: buffer_levers(a.scenes)),
        ("encoding off the render thread (in-process prototype, SceneRenderer)",
         lambda: pipeline_rows(a.scenes, a.out / "pipeline", 1 if a.quick else 3)),
        ("worker processes (spawn, batch.Worker, the workload at 5 sizes)",
         lambda: process_rows(a.scenes, a.out / "jobs", 1 if a.quick else 3)),
    ]
    for title, fn in sections:
        try:
            rows = fn()
        except Exception as e:  # one broken lever (an API in flux) must not hide the others
            rows = [["failed", f"{type(e).__name__}: {e}", ""]]
        print(f"\n#### Lever: {title}\n")
        print(table(["measurement", "result", "detail"], rows))
    sys.stdout.flush()


if __name__ == "__main__":
    os.chdir(ROOT)
    main()
