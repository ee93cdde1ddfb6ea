"""Memory over a long run: RSS of one batchrender worker after 100 … N frames.

    python bench/_memory.py --frames 2000 --out DIR SCENE...

Plans the scenes at the benchmark's five sizes and runs the tasks round and round on one
in-process :class:`batchrender.batch.Worker` (its defaults, as ``batchrender`` uses it), so
every frame size and framebuffer kind keeps cycling through the context's caches. Prints
one JSON line: RSS (MB, from /proc/self/statm) at each mark, failures, peak RSS.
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
    from batchrender.batch import Worker, plan
    from batchrender.meshes import MeshLibrary

    meshes = MeshLibrary()
    p = plan(a.scenes, [size_str(s) for s in SIZES], meshes)
    worker = Worker(a.out, resolved=p.resolved, meshes=meshes)
    marks = sorted({m for m in (100, 250, 500, 1000, 2000, a.frames) if m <= a.frames})
    rss: dict[int, float] = {}
    failed = 0
    t0 = time.perf_counter()
    try:
        for i, task in enumerate(itertools.islice(itertools.cycle(p.tasks), a.frames), 1):
            failed += worker.run(task).status != "ok"
            if i in marks:
                rss[i] = rss_mb()
    finally:
        worker.close()
    print(json.dumps({"rss_mb": rss, "failed": failed, "tasks_per_cycle": len(p.tasks),
                      "wall_s": time.perf_counter() - t0,
                      "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))


if __name__ == "__main__":
    main()
