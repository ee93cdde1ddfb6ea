"""Memory over a long run: RSS of one batchrender worker after 100 … N frames.

    python bench/_memory.py --frames 2000 --out DIR SCENE...

Plans the scenes at the benchmark's five sizes and runs the plan's tasks round and round
through the in-process executor (``batchrender.executors.InProcess``, as ``batchrender``
runs a batch: one Worker, each scene released after its last size, so a scene coming round
again is loaded again), with the check on (the id pass and its buffers too). Every frame
size and framebuffer kind keeps cycling through the context's caches. Prints one JSON line:
RSS (MB, from /proc/self/statm) at each mark, failures, the Gpu's resource counts at the
end, peak RSS.
"""

from __future__ import annotations

import argparse
import itertools
import json
import resource
import time
from pathlib import Path

from _common import SIZES, rss_mb, size_str


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("scenes", nargs="+", type=Path)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--frames", type=int, default=2000)
    a = ap.parse_args()
    from batchrender.batch import plan
    from batchrender.executors import InProcess, WorkerConfig
    from batchrender.meshes import MeshLibrary

    meshes = MeshLibrary()
    p = plan(a.scenes, [size_str(s) for s in SIZES], meshes)
    ex = InProcess(WorkerConfig(str(a.out), 2, True), meshes=meshes)
    marks = sorted({m for m in (100, 250, 500, 1000, 2000, a.frames) if m <= a.frames})
    rss: dict[int, float] = {}
    failed = 0
    t0 = time.perf_counter()
    tasks = list(itertools.islice(itertools.cycle(p.tasks), a.frames))
    try:
        for i, fr in enumerate(ex.run(tasks, p.resolved), 1):
            failed += fr.status != "ok"
            if i in marks:
                rss[i] = rss_mb()
        resources = ex.worker.gpu.resources
    finally:
        ex.close()
    print(json.dumps({"rss_mb": rss, "failed": failed, "tasks_per_cycle": len(p.tasks),
                      "wall_s": time.perf_counter() - t0, "gpu": resources,
                      "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))


if __name__ == "__main__":
    main()
