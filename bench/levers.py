"""The levers of phase 2, each measured on its own; ``bench.throughput`` runs this last, in a
process of its own.

    python -m bench.levers [--quick] [--copies N] [--out DIR] [SCENE...]

SCENE...: the batch the whole-run levers render (default: the throughput workload, the
shipped scenes and N sphere variants, default 8, written under DIR; DIR defaults to a
temporary folder, removed afterwards).

- ``--jobs 2``: ``LP_NUM_THREADS`` for the two processes (whole command-line runs);
- the colour readback for the PNG: RGBA + an RGB view (phase 1) against an RGB readback;
- the 4× MSAA resolve: moderngl's ``copy_framebuffer`` against the colour-only blit;
- the framebuffer cache: phase 1's bound against today's, in-process;
- the garbage collector: the command against ``cli.main`` called as a library;
- what a process imports before its first frame (``-X importtime``).

Prints one Markdown table per lever; a lever that fails prints its error in its table and
the others still run.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bench.support.processes import python_env, run_child
from bench.support.report import median_ms, table
from bench.support.workload import FOUR_SPHERES, ROOT, SIZES, size_str, write_workload

W, H = 1920, 1080

# ---- jobs and LP_NUM_THREADS ---------------------------------------------------------------------
def jobs_levers(scenes: Sequence[Path], out: Path, reps: int, copies: int) -> list[list[str]]:
    """Whole ``batchrender --no-check`` runs: of the workload, 1 process and 2 with
    ``LP_NUM_THREADS`` unset (batchrender's choice for --jobs: the cores shared out, 0 for
    one core each), 1 and 2 for every process; and of a longer batch (``copies`` sphere
    variants), where the start of a second process weighs less."""
    sizes = [a for s in SIZES for a in ("--size", size_str(s))]
    long = write_workload(out / "long_scenes", copies, 0)
    configs: list[tuple[str, int, str | None]] = [
        ("workload", 1, None), ("workload", 2, None), ("workload", 2, "1"),
        ("workload", 2, "2"), ("long", 1, None), ("long", 2, None)]
    walls: dict[tuple[str, int, str | None], list[float]] = {c: [] for c in configs}
    cpu: dict[tuple[str, int, str | None], list[float]] = {c: [] for c in configs}
    for _ in range(reps):
        for which, jobs, lp in configs:
            shutil.rmtree(out / "frames", ignore_errors=True)
            env = python_env() | ({"LP_NUM_THREADS": lp} if lp is not None else {})
            run = run_child([sys.executable, "-m", "batchrender", "render", "-q", "--no-check",
                             "--jobs", str(jobs), "--out", str(out / "frames"), *sizes,
                             *map(str, scenes if which == "workload" else long)], env, ROOT)
            walls[(which, jobs, lp)].append(run.wall_s)
            cpu[(which, jobs, lp)].append(run.cpu_pct)
    rows = []
    for (which, jobs, lp), v in walls.items():
        wall = statistics.median(v)
        base = statistics.median(walls[(which, 1, None)])
        frames = len(scenes if which == "workload" else long) * len(SIZES)
        rows.append([f"{frames} frames, --jobs {jobs}, LP_NUM_THREADS "
                     f"{lp if lp is not None else 'unset'}",
                     f"{wall:.2f} s ({statistics.median(cpu[(which, jobs, lp)]):.0f} % CPU)",
                     f"{base / wall:.2f}× vs --jobs 1"])
    return rows


def gc_levers(scenes: Sequence[Path], out: Path, reps: int) -> list[list[str]]:
    """``python -m batchrender`` (the command: the collector off during the imports, their
    objects frozen, cli._render) against the same ``cli.main(argv)`` called as a library
    (the collector as Python has it), interleaved."""
    sizes = [a for s in SIZES for a in ("--size", size_str(s))]
    args = ["render", "-q", "--no-check", "--out", str(out), *sizes, *map(str, scenes)]
    cmds = {"python -m batchrender (the command)": [sys.executable, "-m", "batchrender", *args],
            "cli.main(argv) (as a library: no freezing)":
                [sys.executable, "-c", "import sys; from batchrender.cli import main; "
                 "sys.exit(main(sys.argv[1:]))", *args]}
    walls: dict[str, list[float]] = {k: [] for k in cmds}
    for _ in range(reps):
        for k, cmd in cmds.items():
            shutil.rmtree(out, ignore_errors=True)
            walls[k].append(run_child(cmd, python_env(), ROOT).wall_s)
    base = statistics.median(walls[next(iter(cmds))])
    return [[k, f"{statistics.median(v):.2f} s", f"{statistics.median(v) / base:.2f}× the command"]
            for k, v in walls.items()]


# ---- readback for the PNG ------------------------------------------------------------------------
def readback_levers(reps: int) -> list[list[str]]:
    from batchrender import api
    from batchrender.gl.resources import Gpu
    from batchrender.output import encode_png
    from batchrender.render import SceneRenderer

    gpu = Gpu()
    try:
        r = SceneRenderer(gpu, api.load(FOUR_SPHERES))
        r.render(W, H)
        fbo = gpu.framebuffer("color", W, H, 0)
        b4 = np.empty((H, W, 4), np.uint8)
        b3 = np.empty((H, W, 3), np.uint8)
        rgba = median_ms(lambda: fbo.read_into(b4, components=4, alignment=1), reps)
        rgb = median_ms(lambda: fbo.read_into(b3, components=3, alignment=1), reps)
        enc4 = median_ms(lambda: encode_png(b4[::-1, :, :3]), reps)
        enc3 = median_ms(lambda: encode_png(b3[::-1]), reps)
        r.close()
    finally:
        gpu.release()
    return [["RGBA readback + PNG of its flipped RGB view (phase 1)",
             f"{rgba + enc4:.2f} ms", f"readback {rgba:.2f} + encode {enc4:.2f}"],
            ["RGB readback + PNG of its flipped view (now: render(..., rgb=True))",
             f"{rgb + enc3:.2f} ms", f"readback {rgb:.2f} + encode {enc3:.2f}"]]


# ---- MSAA resolve and the caches --------------------------------------------------------------
def resolve_levers(reps: int) -> list[list[str]]:
    """Resolving a 4× MSAA 1920×1080 frame: moderngl's ``copy_framebuffer`` (colour and
    depth) against the colour-only ``Gpu.resolve``."""
    from batchrender.gl.resources import Gpu

    gpu = Gpu()
    try:
        ms, one = gpu.framebuffer("color", W, H, 4), gpu.framebuffer("color", W, H, 0)
        gpu.begin_pass(ms, (0.2, 0.3, 0.4, 1.0))

        def both() -> None:
            gpu.ctx.copy_framebuffer(one, ms)
            gpu.ctx.finish()

        def colour() -> None:
            gpu.resolve(one, ms)
            gpu.ctx.finish()

        a, b = median_ms(both, reps), median_ms(colour, reps)
    finally:
        gpu.release()
    return [["moderngl copy_framebuffer (colour + depth)", f"{a:.1f} ms", ""],
            ["Gpu.resolve (colour only, glBlitNamedFramebuffer)", f"{b:.1f} ms",
             f"{a / b:.2f}× faster"]]


def cache_levers(scenes: Sequence[Path], out: Path) -> list[list[str]]:
    """The workload with 4× MSAA and the check (every size: an MSAA and a resolved
    framebuffer) through one in-process worker, twice each: with phase 1's bound of
    6 framebuffers (each frame then makes its framebuffers afresh) and with today's."""
    import json

    from batchrender.executors import WorkerConfig
    from batchrender.executors.inprocess import InProcess
    from batchrender.gl.lru import LruCache
    from batchrender.gl.resources import Gpu
    from batchrender.meshes import MeshLibrary
    from batchrender.plan import plan

    msaa = write_workload(out / "msaa_scenes", len(scenes) - 4, 4)
    rows = []
    for label, kept in (("6 framebuffers kept (phase 1's bound)", 6),
                        (f"{Gpu.FRAMEBUFFERS_KEPT} framebuffers, {Gpu.FRAMEBUFFER_BYTES >> 20} MB "
                         "(now)", None)):
        gpu = Gpu()
        if kept is not None:
            gpu._fbos = LruCache(kept, 1 << 40, gpu._release_framebuffer)
        try:
            walls = []
            for _ in range(2):
                meshes = MeshLibrary()
                p = plan(msaa, [size_str(s) for s in SIZES], meshes)
                ex = InProcess(WorkerConfig(str(out / "cache_frames"), 2, True), gpu, meshes)
                t0 = time.perf_counter()
                frames = list(ex.run(p.tasks, p.resolved))
                walls.append(time.perf_counter() - t0)
                ex.close()
            made = gpu.resources["framebuffers"]
        finally:
            gpu.release()
        assert all(f.status == "ok" for f in frames), json.dumps([f.error for f in frames])
        rows.append([label, f"{1e3 * min(walls) / len(frames):.1f} ms a frame",
                     f"{len(frames)} frames; {made} framebuffers alive at the end"])
    return rows


# ---- imports -------------------------------------------------------------------------------------
def import_levers(reps: int) -> list[list[str]]:
    env = {**os.environ, **python_env()}
    py = sys.executable

    def wall(code: str) -> float:
        ts = []
        for _ in range(reps):
            t0 = time.perf_counter()
            subprocess.run([py, "-c", code], env=env, check=True)
            ts.append((time.perf_counter() - t0) * 1e3)
        return statistics.median(ts)

    def heavy(code: str) -> str:
        """Packages (a name without a dot, at any depth: its first import, with everything
        it pulls in) costing most, and batchrender's own modules."""
        r = subprocess.run([py, "-X", "importtime", "-c", code], env=env,
                           capture_output=True, text=True, check=False)
        roots: dict[str, float] = {}
        own = 0.0
        for line in r.stderr.splitlines():
            m = re.match(r"import time:\s+(\d+) \|\s+(\d+) \|\s*(\S+)", line)
            if not m:
                continue
            name = m.group(3)
            if name.startswith("batchrender"):
                own += int(m.group(1)) / 1e3
            elif "." not in name:
                roots.setdefault(name, int(m.group(2)) / 1e3)
        top = sorted(roots.items(), key=lambda kv: -kv[1])[:6]
        return ", ".join(f"{k} {v:.0f}" for k, v in top) + (
            f"; batchrender's own modules {own:.0f}" if own else "")

    rows = [["python -c pass", f"{wall('pass'):.0f} ms", ""]]
    for label, code in (
            ("the floor's imports (numpy, moderngl, zlib_ng)",
             "import numpy, moderngl; from zlib_ng import zlib_ng"),
            # what `batchrender render` has imported when it draws its first frame (the
            # executor and the worker are imported when the batch makes them)
            ("batchrender's before its first frame (batch, executors.inprocess, worker, "
             "gl.resources, render, resolve)",
             "import batchrender.batch, batchrender.executors.inprocess, batchrender.worker, "
             "batchrender.gl.resources, batchrender.render, batchrender.resolve; "
             "from zlib_ng import zlib_ng"),
            ("batchrender.cli (--help, validate start here)", "import batchrender.cli")):
        rows.append([label, f"{wall(code):.0f} ms", heavy(code)])
    return rows


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenes", nargs="*", type=Path,
                    help="the batch of the whole-run levers (default: the throughput workload)")
    ap.add_argument("--out", type=Path,
                    help="work folder (default: a temporary one, removed after)")
    ap.add_argument("--copies", type=int, default=8,
                    help="sphere variants in the default workload (default 8)")
    ap.add_argument("--quick", action="store_true", help="fewer repetitions")
    a = ap.parse_args(argv)
    out = a.out or Path(tempfile.mkdtemp(prefix="batchrender-levers-"))
    scenes = a.scenes or write_workload(out / "scenes", a.copies, 0)
    try:
        run(scenes, out, a.quick)
    finally:
        if a.out is None:
            shutil.rmtree(out, ignore_errors=True)


def run(scenes: Sequence[Path], out: Path, quick: bool) -> None:
    reps = 5 if quick else 15
    sections: list[tuple[str, list[str], Callable[[], list[list[str]]]]] = [
        ("--jobs 2 and LP_NUM_THREADS (whole runs, --no-check, median; the longer batch: "
         f"the shipped scenes and {4 if quick else 40} sphere variants)",
         ["run", "wall", "vs 1 process"],
         lambda: jobs_levers(scenes, out / "jobs", 1 if quick else 3, 4 if quick else 40)),
        ("the colour readback for the PNG (four spheres, 1920×1080)",
         ["path", "ms", "detail"], lambda: readback_levers(reps)),
        ("the 4× MSAA resolve at 1920×1080", ["path", "ms", ""],
         lambda: resolve_levers(reps)),
        ("the framebuffer cache (in-process, the best of 2 runs)", ["bound", "time", "detail"],
         lambda: cache_levers(scenes, out / "cache")),
        ("the garbage collector (whole runs of the workload, --no-check, median)",
         ["run", "wall", "detail"], lambda: gc_levers(scenes, out / "gc", 1 if quick else 5)),
        ("process start: imports", ["what", "wall (whole process)", "detail (ms)"],
         lambda: import_levers(3 if quick else 7)),
    ]
    for title, headers, fn in sections:
        try:
            rows: list[list[Any]] = fn()
        except Exception as e:  # one broken lever must not hide the others
            rows = [["failed", f"{type(e).__name__}: {e}", *[""] * (len(headers) - 2)]]
        print(f"\n#### Lever: {title}\n")
        print(table(headers, rows))
        sys.stdout.flush()


if __name__ == "__main__":
    os.chdir(ROOT)
    main()
