"""Grading time: per submission, and for a class of 100 on this machine.

    python -m bench.grading [--copies 100] [--workers 1 2] [--time-limit 10] [--class DIR]

The class is a synthetic one (default tests/submissions: correct, model_normals, leak,
aspect43, broken, secret, endless; tests/submissions_styles: shaders in the styles students
write) cycled to ``--copies`` submissions, graded with the
default rubric (rubrics/lecture6.json) except for the wall-clock limit, which the endless
loop always runs into: ``--time-limit`` seconds (the rubric's own limit would make every
endless copy cost that much worker time and say nothing about grading).

Printed: one table per worker count — per kind of submission the mean start-up, grading
and total seconds and the worker's peak address space / resident set (MiB, what the
rubric's memory limit must leave room for) — and the class's wall-clock time, all in one
run so the worker counts compare on the same machine state. Not a test: numbers vary.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from batchrender.grade.rubric import default_rubric_path, load_rubric, with_limits
from batchrender.grade.runner import discover, grade_class
from bench.support.workload import ROOT

CLASS = ROOT / "tests" / "submissions"


def make_class(folder: Path, copies: int, source: Path = CLASS) -> None:
    kinds = sorted(p.name for p in source.iterdir() if p.is_dir())
    folder.mkdir(parents=True)
    (folder.parent / "secret").write_text("not for students\n")
    for i in range(copies):
        kind = kinds[i % len(kinds)]
        shutil.copytree(source / kind, folder / f"{i:03d}_{kind}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--copies", type=int, default=100,
                    help="submissions in the class (default 100)")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2],
                    help="worker counts to grade the class with, one after the other "
                         "(default 1 2)")
    ap.add_argument("--time-limit", type=float, default=10.0,
                    help="the rubric's wall-clock limit per submission, s (default 10)")
    ap.add_argument("--class", dest="klass", type=Path, default=CLASS,
                    help="the class to cycle (default tests/submissions)")
    args = ap.parse_args(argv)
    rubric = with_limits(load_rubric(default_rubric_path()), seconds=args.time_limit)
    print(f"{os.cpu_count()} cores; {args.copies} submissions (the class "
          f"{args.klass.name} cycled); "
          f"time limit {args.time_limit:g} s")
    summary = []
    with tempfile.TemporaryDirectory(prefix="bench-grading-") as tmp:
        subs = Path(tmp) / "base" / "class"
        make_class(subs, args.copies, args.klass)
        for workers in args.workers:
            out = Path(tmp) / f"out{workers}"
            t0 = time.perf_counter()
            results, timings = grade_class(discover(subs), rubric, out, workers=workers)
            wall = time.perf_counter() - t0
            kinds: dict[str, list[object]] = {}
            for t in timings:
                kinds.setdefault(t.student.split("_", 1)[1], []).append(t)
            print(f"\nworkers = {workers}: {len(results)} submissions in {wall:.1f} s "
                  f"= {wall / len(results):.2f} s per submission")
            print(f"{'submission':<14} {'n':>3} {'start s':>8} {'grade s':>8} {'total s':>8} "
                  f"{'peak MiB':>9} {'RSS MiB':>8}  outcome")
            for kind, ts in sorted(kinds.items()):
                def mean(attr: str, ts: list[object] = ts) -> float:
                    return statistics.fmean(getattr(t, attr) for t in ts)

                peaks = [t.peak_mib for t in ts if t.peak_mib]  # type: ignore[attr-defined]
                rss = [t.rss_mib for t in ts if t.rss_mib]  # type: ignore[attr-defined]
                print(f"{kind:<14} {len(ts):>3} {mean('startup_s'):>8.2f} "
                      f"{mean('grading_s'):>8.2f} {mean('total_s'):>8.2f} "
                      f"{max(peaks) if peaks else '–':>9} {max(rss) if rss else '–':>8}  "
                      f"{ts[0].outcome}")  # type: ignore[attr-defined]
            scores = json.loads((out / results[0].student / "report.json").read_text())
            summary.append((workers, wall, wall / len(results), scores["max"]))
    print("\nworkers  wall s  s/submission  vs 1 worker")
    base = summary[0][1]
    for workers, wall, per, _ in summary:
        print(f"{workers:>7} {wall:>7.1f} {per:>13.2f} {base / wall:>11.2f}×")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
