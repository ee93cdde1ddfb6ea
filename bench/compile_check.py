"""What the compile-check (a program with shaders of a scene's own compiled, linked and drawn
once in a child process first) costs a whole batch, against a baseline commit, in one run.

    python -m bench.compile_check [--baseline REV] [--runs N]

Two scene sets, each rendered by the default command (``batchrender -q --out DIR …``, the
frame check on) with this checkout and with REV (default HEAD, checked out with ``git
worktree`` into a temporary folder), interleaved, ``--runs`` times each:

- the shipped scenes (``scenes/*.json``): batchrender's own shaders only, never checked;
- the course submissions in ``tests/submissions_styles`` and ``tests/submissions/correct``
  (each its own vertex and fragment shaders), copied into one folder.

Prints the median wall time of each and the ratio, then how many programs the check saw,
sent to a child and how many children it started (one in-process run of the custom set).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from bench.support.processes import run_child
from bench.support.report import machine_line, table
from bench.support.workload import ROOT


def custom_set(into: Path) -> list[str]:
    """The submissions' scenes, each in a folder of its own as ``<name>.json``."""
    folders = [*sorted((ROOT / "tests" / "submissions_styles").iterdir()),
               ROOT / "tests" / "submissions" / "correct"]
    scenes = []
    for folder in folders:
        if not (folder / "scene.json").is_file():
            continue
        shutil.copytree(folder, into / folder.name)
        scene = into / folder.name / f"{folder.name}.json"
        (into / folder.name / "scene.json").rename(scene)
        scenes.append(str(scene))
    return scenes


def batch_s(checkout: Path, scenes: list[str], out: Path) -> float:
    shutil.rmtree(out, ignore_errors=True)
    run = run_child([sys.executable, "-m", "batchrender", "-q", "--out", str(out), *scenes],
                    env={"PYTHONPATH": str(checkout)}, cwd=checkout)
    if run.returncode != 0:
        raise SystemExit(f"batchrender exited {run.returncode} in {checkout}: {run.stderr}")
    return run.wall_s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", default="HEAD", help="the commit without the check")
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-cc-") as tmp:
        t = Path(tmp)
        base = t / "baseline"
        subprocess.run(["git", "worktree", "add", "--detach", str(base), args.baseline],
                       cwd=ROOT, check=True, capture_output=True)
        try:
            sets = {"shipped scenes": [str(p) for p in sorted((ROOT / "scenes").glob("*.json"))],
                    "course submissions": custom_set(t / "custom")}
            times: dict[tuple[str, str], list[float]] = {}
            for _ in range(args.runs):
                for name, scenes in sets.items():
                    for label, checkout in (("baseline", base), ("check", ROOT)):
                        times.setdefault((name, label), []).append(
                            batch_s(checkout, scenes, t / "out"))
            rows = []
            for name, scenes in sets.items():
                b = statistics.median(times[(name, "baseline")])
                c = statistics.median(times[(name, "check")])
                rows.append([name, len(scenes), f"{b:.2f}", f"{c:.2f}", f"{c / b:.2f}×"])
            print(f"{machine_line()}; baseline {args.baseline}; median of {args.runs} "
                  "interleaved runs\n")
            print(table(["scene set", "scenes", f"{args.baseline} s", "with the check s",
                         "ratio"], rows))
            from batchrender import cli
            from batchrender.gl.compile_check import counts

            with contextlib.redirect_stdout(io.StringIO()):  # its summary lines
                cli.main(["-q", "--out", str(t / "counted"), *sets["course submissions"]])
            print()
            print(table(["course submissions", "programs asked", "sent to a child",
                         "children started"],
                        [["one run", counts.asked, counts.checks, counts.processes]]))
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base)], cwd=ROOT,
                           capture_output=True)


if __name__ == "__main__":
    main()
