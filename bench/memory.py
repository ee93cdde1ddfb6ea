"""Memory over a long run: RSS of one batchrender worker after 100 … N frames.

    python -m bench.memory [--frames N] [--copies C | --distinct D] [--json] [--out DIR]
                           [SCENE...]

Plans the scenes at the benchmark's five sizes and runs the plan's tasks round and round
through the in-process executor (``batchrender.executors.inprocess.InProcess``, as ``batchrender``
runs a batch: one Worker, each scene released after its last size, so a scene coming round
again is loaded again), with the check on (the id pass and its buffers too). Every frame
size and framebuffer kind keeps cycling through the context's caches.

SCENE...: default the throughput workload (the shipped scenes and C sphere variants,
default 8); ``--distinct D``: D distinct scenes instead, each with its own copy of the
shaders and its own mesh file, as a class of submissions would be. ``bench.throughput``
runs it once for each, each in a fresh process.

Prints a table (RSS MB after each mark) and a line with the failed frames, the wall time,
the resources the context holds at the end and the peak RSS; ``--json`` prints those as one
JSON line instead (what ``bench.throughput`` reads).
"""

from __future__ import annotations

import argparse
import itertools
import json
import resource
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

from bench.support.processes import rss_mb
from bench.support.report import table
from bench.support.workload import SIZES, size_str, write_class_workload, write_workload


def measure(scenes: list[Path], out: Path, frames: int) -> dict[str, Any]:
    """Run ``frames`` tasks of the scenes' plan through one in-process worker."""
    from batchrender.executors import WorkerConfig
    from batchrender.executors.inprocess import InProcess
    from batchrender.meshes import MeshLibrary
    from batchrender.plan import plan

    meshes = MeshLibrary()
    p = plan(scenes, [size_str(s) for s in SIZES], meshes)
    ex = InProcess(WorkerConfig(str(out), 2, True), meshes=meshes)
    marks = sorted({m for m in (100, 250, 500, 1000, 2000, frames) if m <= frames})
    rss: dict[int, float] = {}
    failed = 0
    t0 = time.perf_counter()
    tasks = list(itertools.islice(itertools.cycle(p.tasks), frames))
    try:
        for i, fr in enumerate(ex.run(tasks, p.resolved), 1):
            failed += fr.status != "ok"
            if i in marks:
                rss[i] = rss_mb()
        resources = ex.worker.gpu.resources
    finally:
        ex.close()
    return {"rss_mb": rss, "failed": failed, "tasks_per_cycle": len(p.tasks),
            "wall_s": time.perf_counter() - t0, "gpu": resources,
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenes", nargs="*", type=Path, help="default: the throughput workload")
    ap.add_argument("--out", type=Path, help="where the frames go (default: a temporary folder)")
    ap.add_argument("--frames", type=int, default=2000, help="frames in all (default 2000)")
    ap.add_argument("--copies", type=int, default=8,
                    help="sphere variants in the default workload (default 8)")
    ap.add_argument("--distinct", type=int, metavar="D",
                    help="D distinct scenes, each with its own shaders and mesh, instead")
    ap.add_argument("--json", action="store_true", help="print one JSON line")
    a = ap.parse_args(argv)
    out = a.out or Path(tempfile.mkdtemp(prefix="batchrender-memory-"))
    try:
        if a.scenes:
            scenes, what = list(a.scenes), f"{len(a.scenes)} scenes"
        elif a.distinct:
            scenes = write_class_workload(out / "class", a.distinct)
            what = f"{a.distinct} distinct scenes, each with its own shaders and mesh"
        else:
            scenes = write_workload(out / "scenes", a.copies)
            what = f"the workload ({len(scenes)} scenes)"
        doc = measure(scenes, out / "frames", a.frames)
    finally:
        if a.out is None:
            shutil.rmtree(out, ignore_errors=True)
    if a.json:
        print(json.dumps(doc))
        return
    rss = doc["rss_mb"]
    print(f"# memory over a long run: {what}, {a.frames} frames, one in-process worker, the "
          "check on")
    print(table(["RSS MB after … frames", *map(str, rss)],
                [[what, *(f"{v:.0f}" for v in rss.values())]]))
    first, last = rss[min(rss)], rss[max(rss)]
    print(f"- RSS after {max(rss)} frames / after {min(rss)}: {last / first:.3f}; "
          f"{doc['failed']} failed frames, {doc['wall_s']:.1f} s; peak RSS "
          f"{doc['peak_rss_mb']:.0f} MB; the context holds at the end: {doc['gpu']}")


if __name__ == "__main__":
    main()
