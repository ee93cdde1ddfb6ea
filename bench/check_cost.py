"""What the resolution check costs, against a baseline commit, in one run.

    python -m bench.check_cost [--baseline REV] [--repeat N] [--runs N]

For this checkout and for REV (default: the commit before the check measured the colour
pass's own draws, f654641; checked out with ``git worktree`` into a temporary folder), each
in a process of its own, one after the other:

- per shipped scene at 1920×1080: the median frame without the check (draw + readback +
  PNG write) and with it — today: the colour pass with transform feedback and the body-id
  attachment, the frame check against the expectation and the pixel spot checks (where
  the checkout has them); at REV: the id pass and the silhouette measures — and the
  check's cost (with − without) as a share of the frame without;
- the default command on the shipped scenes (``batchrender -q --out DIR scenes/*.json``,
  the check on): the median wall time of ``--runs`` whole runs.

Prints two Markdown tables with this checkout's figures beside REV's and their ratios.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.support.report import machine_line, table
from bench.support.workload import ROOT, SCENES

W, H = 1920, 1080
BASELINE = "f654641"

#: run in a child with the checkout to measure first on sys.path; works with both APIs
CHILD = r'''
import json, statistics, sys, time
from pathlib import Path
from batchrender import api
from batchrender.gl.resources import Gpu
from batchrender.output import write_png
from batchrender.render import SceneRenderer
try:
    from batchrender.frame_check import FrameChecker
    NEW = True
except ImportError:
    from batchrender.worker import FrameMeasurer
    NEW = False
W, H, reps, out = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), Path(sys.argv[4])
gpu = Gpu()
rows = {}
for scene in sys.argv[5:]:
    r = SceneRenderer(gpu, api.load(scene))
    check = FrameChecker(r.scene) if NEW else FrameMeasurer(r.scene)
    def plain():
        f = r.render(W, H, rgb=True)
        write_png(out, f.rgb, 2)
    def checked():
        if NEW:
            f = r.render(W, H, rgb=True, capture=True)
            if hasattr(check, "measure"):  # the projection and the pixel spot checks
                check.measure(f.capture, f.supersample)
            else:
                check(f.capture, f.supersample)
        else:
            f = r.render(W, H, rgb=True, labels=True)
            check(f.labels)
        write_png(out, f.rgb, 2)
    for fn in (plain, checked):
        fn()
    times = {"plain": [], "checked": []}
    for _ in range(reps):  # interleaved, so drifts of the machine hit both alike
        for name, fn in (("plain", plain), ("checked", checked)):
            t0 = time.perf_counter()
            fn()
            times[name].append((time.perf_counter() - t0) * 1e3)
    rows[Path(scene).stem] = {k: statistics.median(v) for k, v in times.items()}
    r.close()
print(json.dumps({"new": NEW, "rows": rows}))
'''


def tree_env(tree: Path) -> dict[str, str]:
    """This environment, importing batchrender from ``tree`` (before any installed copy)."""
    return {**os.environ, "PYTHONPATH": str(tree)}


def frames(tree: Path, repeat: int, tmp: Path) -> dict[str, object]:
    scenes = [str(p) for p in sorted(SCENES.glob("*.json"))]
    p = subprocess.run([sys.executable, "-c", CHILD, str(W), str(H), str(repeat),
                        str(tmp / "frame.png"), *scenes], capture_output=True, text=True,
                       env=tree_env(tree), cwd=tree, check=False)
    if p.returncode:
        raise RuntimeError(f"{tree}: {p.stderr[-3000:]}")
    out: dict[str, object] = json.loads(p.stdout.strip().splitlines()[-1])
    return out


def whole_runs(tree: Path, runs: int, tmp: Path) -> float:
    scenes = [str(p) for p in sorted(SCENES.glob("*.json"))]
    times = []
    for i in range(runs + 1):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "batchrender", "-q", "--out",
                        str(tmp / f"run{i}"), *scenes], capture_output=True, check=True,
                       env=tree_env(tree), cwd=tree)
        if i:  # the first run warms the file cache
            times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default=BASELINE, help=f"git revision (default {BASELINE})")
    ap.add_argument("--repeat", type=int, default=15, help="frames per median (default 15)")
    ap.add_argument("--runs", type=int, default=5, help="whole runs per median (default 5)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="check-cost-") as t:
        tmp = Path(t)
        base = tmp / "baseline"
        subprocess.run(["git", "worktree", "add", "--detach", "-q", str(base), args.baseline],
                       cwd=ROOT, check=True)
        try:
            trees = {"this checkout": ROOT, f"baseline {args.baseline}": base}
            measured = {k: frames(tree, args.repeat, tmp) for k, tree in trees.items()}
            runs = {k: whole_runs(tree, args.runs, tmp) for k, tree in trees.items()}
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base)], cwd=ROOT,
                           check=False)
    print(f"# The resolution check's cost\n\n{machine_line()}\n")
    now, old = measured.values()
    rows = []
    for scene, a in now["rows"].items():  # type: ignore[attr-defined]
        b = old["rows"][scene]  # type: ignore[index]
        ca, cb = a["checked"] - a["plain"], b["checked"] - b["plain"]
        rows.append([scene, f"{a['plain']:.1f}", f"{ca:.1f} ({100 * ca / a['plain']:.0f} %)",
                     f"{b['plain']:.1f}", f"{cb:.1f} ({100 * cb / b['plain']:.0f} %)",
                     f"{ca / cb:.2f}" if cb > 0 else "–"])
    print(f"Per frame at {W}×{H}, median of {args.repeat} (ms): the frame without the check "
          "(draw, readback, PNG write) and what the check adds.\n")
    print(table(["scene", "frame, now", "check, now", f"frame, {args.baseline}",
                 f"check, {args.baseline}", "check now / then"], rows))
    (ra, rb) = runs.values()
    print(f"\n`batchrender -q scenes/*.json` (the check on), median of {args.runs} runs:\n")
    print(table(["", "this checkout", f"baseline {args.baseline}", "now / then"],
                [["wall s", f"{ra:.2f}", f"{rb:.2f}", f"{ra / rb:.2f}"]]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
