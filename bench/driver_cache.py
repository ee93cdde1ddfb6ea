"""What Mesa's shader cache is worth to the default command, against a baseline commit.

    python -m bench.driver_cache [--baseline REV] [--rounds N]

The shipped scenes with the default command (``batchrender -q --out DIR scenes/*.json``),
each run a process of its own into a fresh output folder, in interleaved rounds after one
warm-up run each, for this checkout and REV (default f93a2cd, whose Mesa cache was
``~/.cache``; checked out with ``git worktree`` into a temporary folder, removed):

- REV as it runs (its cache in ``~/.cache``, warm after the warm-up);
- REV and this checkout with ``MESA_SHADER_CACHE_DIR`` one warm folder (the code alone);
- this checkout as it runs (its cache in the fresh ``--out``: cold every run);
- this checkout with ``MESA_SHADER_CACHE_DISABLE=true``.

Prints a Markdown table: the median wall seconds of the rounds and their range.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.support.report import machine_line, table
from bench.support.workload import ROOT, SCENES

BASELINE = "f93a2cd"


def run(tree: Path, env_extra: dict[str, str], scenes: list[str]) -> float:
    """One default run of ``scenes`` from ``tree`` into a fresh folder: wall seconds."""
    out = tempfile.mkdtemp(prefix="driver-cache-out-")
    env = {k: v for k, v in os.environ.items() if not k.startswith("MESA_")}
    env.update(PYTHONPATH=str(tree), **env_extra)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "batchrender", "-q", "--out", out, *scenes],
                   cwd=tree, env=env, capture_output=True, check=False)
    wall = time.perf_counter() - t0
    shutil.rmtree(out, ignore_errors=True)
    return wall


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default=BASELINE, help=f"git revision (default {BASELINE})")
    ap.add_argument("--rounds", type=int, default=9, help="timed rounds (default 9)")
    args = ap.parse_args(argv)
    scenes = sorted(str(p) for p in SCENES.glob("*.json"))
    with tempfile.TemporaryDirectory(prefix="driver-cache-") as t:
        tmp = Path(t)
        base, warm = tmp / "baseline", tmp / "mesa-cache"
        subprocess.run(["git", "worktree", "add", "--detach", "-q", str(base), args.baseline],
                       cwd=ROOT, check=True)
        try:
            rev = args.baseline
            cases = {
                f"{rev}, its default (Mesa's cache in ~/.cache, warm)": (base, {}),
                f"{rev}, MESA_SHADER_CACHE_DIR a warm folder": (
                    base, {"MESA_SHADER_CACHE_DIR": str(warm)}),
                "this checkout, MESA_SHADER_CACHE_DIR the same warm folder": (
                    ROOT, {"MESA_SHADER_CACHE_DIR": str(warm)}),
                "this checkout, its default (the cache in the fresh --out: cold)": (ROOT, {}),
                "this checkout, MESA_SHADER_CACHE_DISABLE=true": (
                    ROOT, {"MESA_SHADER_CACHE_DISABLE": "true"}),
            }
            for tree, extra in cases.values():
                run(tree, extra, scenes)  # the file cache, bytecode, the warm Mesa caches
            walls: dict[str, list[float]] = {k: [] for k in cases}
            for _ in range(args.rounds):
                for k, (tree, extra) in cases.items():
                    walls[k].append(run(tree, extra, scenes))
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base)], cwd=ROOT,
                           check=False)
    print(f"# Mesa's shader cache and the default command\n\n{machine_line()}\n")
    print(f"`batchrender -q --out DIR scenes/*.json` ({len(scenes)} scenes), a fresh DIR each "
          f"run, median of {args.rounds} interleaved rounds:\n")
    print(table(["", "median s", "range s"],
                [[k, f"{statistics.median(v):.2f}", f"{min(v):.2f}–{max(v):.2f}"]
                 for k, v in walls.items()]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
