"""Grading time: per submission, and for a class of 100 on this machine.

    python -m bench.grading [--copies 100] [--workers 1 2] [--time-limit 10] [--class DIR]
                            [--repos]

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

``--repos``: the same class also as git repositories (each submission one commit, a later
commit after the deadline breaking its Phong), graded with ``--at`` (the commit read from
git, extracted under the output, then graded) right after the folders, per worker count:
the ratio of the two wall-clock times is what reading the class from git costs.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

from batchrender.grade.files import SHADER_EXTENSIONS
from batchrender.grade.rubric import Rubric, default_rubric_path, load_rubric, with_limits
from batchrender.grade.runner import discover, grade_class
from batchrender.grade.trees import at_deadline, remove_trees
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
    ap.add_argument("--repos", action="store_true",
                    help="also grade the class as git repositories at a deadline (--at)")
    args = ap.parse_args(argv)
    rubric = with_limits(load_rubric(default_rubric_path()), seconds=args.time_limit)
    print(f"{os.cpu_count()} cores; {args.copies} submissions (the class "
          f"{args.klass.name} cycled); "
          f"time limit {args.time_limit:g} s")
    summary = []
    ratios: list[tuple[int, float, float, bool]] = []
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
            if args.repos:
                parent = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024
                repos_wall, same = _grade_repos(subs, Path(tmp) / f"repos{workers}", rubric,
                                                workers, out)
                ratios.append((workers, wall, repos_wall, same))
                print(f"the parent's peak RSS: {parent} MiB after the folders, "
                      f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024} MiB "
                      "after the repositories")
    print("\nworkers  wall s  s/submission  vs 1 worker")
    base = summary[0][1]
    for workers, wall, per, _ in summary:
        print(f"{workers:>7} {wall:>7.1f} {per:>13.2f} {base / wall:>11.2f}×")
    if ratios:
        print("\nworkers  folders s  repos (--at) s  repos / folders  same scores")
        for workers, folders, at, same in ratios:
            print(f"{workers:>7} {folders:>10.1f} {at:>14.1f} {at / folders:>16.2f}  {same}")
    return 0


def _grade_repos(subs: Path, base: Path, rubric: Rubric, workers: int, folders_out: Path
                 ) -> tuple[float, bool]:
    """The class as repositories (made once, outside the timing), graded at the deadline:
    the wall-clock seconds from reading git to the class page, and whether every student's
    score equals the folders' run."""
    klass = base / "class"
    if not klass.exists():
        for folder in sorted(p for p in subs.iterdir() if p.is_dir()):
            _repo_of(folder, klass / folder.name)
    out = base / "out"
    deadline = datetime(2024, 11, 5, 23, 59, tzinfo=UTC)
    t0 = time.perf_counter()
    ready, origins = at_deadline(discover(klass), deadline, rubric, out)
    extract = time.perf_counter() - t0
    results, _ = grade_class(ready, rubric, out, workers=workers, origins=origins)
    remove_trees(out)
    wall = time.perf_counter() - t0
    print(f"reading the {len(ready)} repositories at the deadline (git, pairing, extraction):"
          f" {extract:.2f} s of the {wall:.1f} s")
    same = all(json.loads((out / r.student / "report.json").read_text())["score"]
               == json.loads((folders_out / r.student / "report.json").read_text())["score"]
               for r in results)
    return wall, same


def _repo_of(folder: Path, repo: Path) -> None:
    env = {"PATH": os.environ["PATH"], "HOME": str(repo.parent), "GIT_CONFIG_NOSYSTEM": "1",
           "GIT_CONFIG_GLOBAL": "/dev/null", "GIT_AUTHOR_NAME": "s", "GIT_AUTHOR_EMAIL": "s@x",
           "GIT_COMMITTER_NAME": "s", "GIT_COMMITTER_EMAIL": "s@x"}

    def git(*a: str, date: str) -> None:
        subprocess.run(["git", *a], cwd=repo, check=True, capture_output=True,
                       env={**env, "GIT_AUTHOR_DATE": date, "GIT_COMMITTER_DATE": date})

    shutil.copytree(folder, repo)
    git("init", "-q", "-b", "main", date="2024-11-01T10:00:00Z")
    git("add", "-A", date="2024-11-01T10:00:00Z")
    git("commit", "-qm", "submission", date="2024-11-05T20:00:00Z")
    for p in repo.rglob("*"):
        if p.suffix.lower() in SHADER_EXTENSIONS and ".git" not in p.parts:
            p.write_text("// after the deadline\n")
    git("commit", "-q", "--allow-empty", "-am", "late", date="2024-11-06T08:00:00Z")


if __name__ == "__main__":
    raise SystemExit(main())
