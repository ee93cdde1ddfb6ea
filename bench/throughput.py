"""Throughput of batchrender against the floor and pyrender, side by side in one run.

    python bench/throughput.py [--quick] [--copies N] [--reps R] [--no-pyrender] [--keep DIR]

Workload: the shipped scenes plus N copies of the four-spheres scene with varied materials
(generated into a temporary folder), at 640×480, 1280×720, 1920×1080, 1080×1920 and
800×800; once with MSAA off everywhere and once with ``render.msaa: 4`` everywhere.

Every contender runs as whole processes on the same frames, R times, interleaved; the run
with the median wall time is reported:

- **floor** (``bench/_floor.py``): the leanest moderngl draw + RGB readback + fastest
  lossless encode (zlib-ng level 1; fpng too when installed) + plain write;
- **batchrender**: the CLI (``python -m batchrender render -q --size … SCENES``), with
  ``--no-check`` when the CLI has it (and without, to show what the check costs);
- **pyrender 0.1.45** (``bench/_pyrender_run.py``) offscreen with EGL, in its own venv
  ``bench/.venv-pyrender`` (made on first use: ``pip install pyrender==0.1.45 zlib-ng``),
  writing PNGs as its users do (Pillow defaults) and with batchrender's encoder. pyrender
  always renders with 4× MSAA; a patched run with 0 samples is the like-for-like row for
  the MSAA-off workload.

Per run: wall time, frames/s, ms per frame in draw / readback / encode / write (from each
program's own timers; batchrender's report has encode+write as one number) and the rest
(process start, imports, context, scene loading, the check), the child's peak RSS and CPU
utilisation (user+sys over wall; 200 % is both cores). Then cold start, memory over a long
run (bench/_memory.py) and the levers for phase 2 (bench/_levers.py).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from _common import (
    FOUR_SPHERES,
    ROOT,
    SIZES,
    Background,
    ChildRun,
    busy_cpu_s,
    export_drawlist,
    machine_line,
    own_cpu_s,
    python_env,
    run_child,
    size_str,
    table,
    write_workload,
)

BENCH = Path(__file__).resolve().parent
PYRENDER_VENV = BENCH / ".venv-pyrender"
PYRENDER_PY = PYRENDER_VENV / "bin" / "python"
PYRENDER_REQS = ["pyrender==0.1.45", "zlib-ng"]


@dataclass
class Contender:
    """One way of producing the frames: a command line given (drawlists|scenes, out dir)."""

    name: str
    kind: str  #: "floor" | "batchrender" | "pyrender"
    argv: list[str]
    env: dict[str, str] = field(default_factory=dict)

    def command(self, inputs: Sequence[Path], out: Path, sizes: Sequence[str]) -> list[str]:
        size_args = [a for s in sizes for a in ("--size", s)]
        return [*self.argv, "--out", str(out), *size_args, *map(str, inputs)]


@dataclass
class Result:
    contender: Contender
    run: ChildRun
    frames: int
    ms: dict[str, float]  #: summed per phase over the run
    check_ms: float = 0.0


def ensure_pyrender_venv() -> str | None:
    """Create bench/.venv-pyrender on first use; returns a versions line or None (+ why)."""
    if not PYRENDER_PY.exists():
        print(f"# creating {PYRENDER_VENV.relative_to(ROOT)} ({' '.join(PYRENDER_REQS)}) …",
              flush=True)
        subprocess.run([sys.executable, "-m", "venv", str(PYRENDER_VENV)], check=True)
        r = subprocess.run([str(PYRENDER_PY), "-m", "pip", "install", "-q", *PYRENDER_REQS],
                           capture_output=True, text=True, check=False)
        if r.returncode:
            shutil.rmtree(PYRENDER_VENV, ignore_errors=True)
            print(f"# pyrender venv failed: {r.stderr[-2000:]}")
            return None
    r = subprocess.run([str(PYRENDER_PY), "-m", "pip", "list", "--format=json"],
                       capture_output=True, text=True, check=True)
    have = {p["name"].lower(): p["version"] for p in json.loads(r.stdout)}
    return ", ".join(f"{k} {have[k]}" for k in ("pyrender", "pyopengl", "numpy", "pillow",
                                                 "zlib-ng") if k in have)


def batchrender_flags() -> set[str]:
    r = subprocess.run([sys.executable, "-m", "batchrender", "render", "--help"],
                       capture_output=True, text=True, env={**os.environ, **python_env()},
                       check=False)
    return {w.strip("[],") for w in r.stdout.split() if w.startswith(("--", "[--"))}


def contenders(pyrender: bool, flags: set[str], msaa: bool) -> list[Contender]:
    py = sys.executable
    out = [Contender("floor (zlib-ng level 1)", "floor", [py, str(BENCH / "_floor.py")])]
    try:
        import fpng  # noqa: F401

        out.append(Contender("floor (fpng)", "floor",
                             [py, str(BENCH / "_floor.py"), "--encoder", "fpng"]))
    except ImportError:
        pass
    cli = [py, "-m", "batchrender", "render", "-q"]
    if "--no-check" in flags:
        out.append(Contender("batchrender --no-check", "batchrender", [*cli, "--no-check"],
                             python_env()))
    out.append(Contender("batchrender (defaults)", "batchrender", cli, python_env()))
    if pyrender:
        pr = [str(PYRENDER_PY), str(BENCH / "_pyrender_run.py")]
        out += [Contender("pyrender, Pillow default PNG", "pyrender", pr),
                Contender("pyrender, batchrender's encoder", "pyrender",
                          [*pr, "--encoder", "zlib-ng", "--repo", str(ROOT)])]
        if not msaa:
            out.append(Contender("pyrender, 0 samples (patched), batchrender's encoder",
                                 "pyrender", [*pr, "--encoder", "zlib-ng", "--repo", str(ROOT),
                                              "--no-msaa"]))
    return out


def summarise(c: Contender, run: ChildRun, out: Path) -> Result:
    if run.returncode not in (0, 1) or (c.kind != "batchrender" and run.returncode):
        raise RuntimeError(f"{c.name} exited {run.returncode}:\n{run.stderr[-3000:]}")
    if c.kind == "batchrender":
        report = json.loads((out / "report.json").read_text())
        frames = [f for s in report["scenes"] for f in s["frames"] if f["status"] == "ok"]
        ms = {"draw": sum(f["render_ms"] or 0 for f in frames),
              "readback": sum(f["readback_ms"] or 0 for f in frames),
              "encode": sum(f["write_ms"] or 0 for f in frames), "write": 0.0}
        check = sum(f.get("measure_ms") or 0 for f in frames)
        return Result(c, run, len(frames), ms, check)
    doc = run.json()
    return Result(c, run, doc["frames"], doc["ms"])


def run_all(cs: Sequence[Contender], inputs: dict[str, list[Path]], work: Path, reps: int,
            sizes: Sequence[str]) -> dict[str, Result]:
    """Each contender ``reps`` times, interleaved; the median-wall run of each."""
    runs: dict[str, list[Result]] = {c.name: [] for c in cs}
    for _ in range(reps):
        for c in cs:
            out = work / "out" / c.name.replace(" ", "_")
            shutil.rmtree(out, ignore_errors=True)
            key = "scenes" if c.kind == "batchrender" else "drawlists"
            run = run_child(c.command(inputs[key], out, sizes), c.env, ROOT)
            runs[c.name].append(summarise(c, run, out))
    return {k: sorted(v, key=lambda r: r.run.wall_s)[len(v) // 2] for k, v in runs.items()}


def throughput_table(results: dict[str, Result]) -> str:
    rows = []
    for r in results.values():
        n = r.frames
        per = {k: v / n for k, v in r.ms.items()}
        rest = r.run.wall_s * 1e3 / n - sum(per.values())
        is_br = r.contender.kind == "batchrender"
        rows.append([r.contender.name, f"{r.run.wall_s:.2f}", n, f"{n / r.run.wall_s:.1f}",
                     f"{per['draw']:.1f}", f"{per['readback']:.1f}",
                     f"{per['encode']:.1f}" + (" (enc+write)" if is_br else ""),
                     "incl." if is_br else f"{per['write']:.1f}",
                     f"{rest:.1f}" + (f" (check {r.check_ms / n:.1f})" if r.check_ms else ""),
                     f"{r.run.peak_rss_mb:.0f}", f"{r.run.cpu_pct:.0f} %"])
    return table(["run", "wall s", "frames", "frames/s", "draw", "readback", "encode", "write",
                  "rest", "peak RSS MB", "CPU"], rows)


def ratios(results: dict[str, Result]) -> list[str]:
    floor = min((r for r in results.values() if r.contender.kind == "floor"),
                key=lambda r: r.run.wall_s)
    lines = []
    brs = [r for r in results.values() if r.contender.kind == "batchrender"]
    for b in brs:
        lines.append(f"- {b.contender.name} / {floor.contender.name}: "
                     f"**{b.run.wall_s / floor.run.wall_s:.2f}×** the floor's wall time "
                     "(target ≤ 1.3)")
    for br in brs:
        for p in (r for r in results.values() if r.contender.kind == "pyrender"):
            lines.append(f"- {p.contender.name} / {br.contender.name}: batchrender has "
                         f"**{p.run.wall_s / br.run.wall_s:.2f}×** pyrender's throughput")
    return lines


def same_frames(a: Path, b: Path) -> str:
    """Largest per-frame mean |Δ| (8-bit) between two output folders, over common PNGs."""
    from PIL import Image

    worst, n = 0.0, 0
    for pa in sorted(a.glob("*/*.png")):
        pb = b / pa.parent.name / pa.name
        if pb.exists():
            x = np.asarray(Image.open(pa).convert("RGB"), dtype=np.int16)
            y = np.asarray(Image.open(pb).convert("RGB"), dtype=np.int16)
            worst, n = max(worst, float(np.abs(x - y).mean())), n + 1
    return f"{n} frames compared, worst frame's mean |Δ| = {worst:.3f} of 255"


# ---- cold start ----------------------------------------------------------------------------
def cold_start(cs: Sequence[Contender], scene: Path, drawlist: Path, work: Path,
               reps: int) -> str:
    """Process start → first PNG on disk (its mtime) and → exit, one scene at 1920×1080."""
    rows = []
    base = [run_child([sys.executable, "-c", "pass"]).wall_s for _ in range(reps)]
    rows.append(["python -c pass", "", f"{statistics.median(base) * 1e3:.0f}", ""])
    meds: dict[str, float] = {}
    per: dict[str, list[tuple[float, float, float]]] = {c.name: [] for c in cs}
    for _ in range(reps):
        for c in cs:
            out = work / "cold" / c.name.replace(" ", "_")
            shutil.rmtree(out, ignore_errors=True)
            inp = scene if c.kind == "batchrender" else drawlist
            run = run_child(c.command([inp], out, ["1920x1080"]), c.env, ROOT)
            png = next(out.glob("*/1920x1080.png"), None)
            if png is None:
                raise RuntimeError(f"{c.name}: no PNG; {run.stderr[-2000:]}")
            first = (png.stat().st_mtime_ns - run.spawn_ns) / 1e6
            per[c.name].append((first, run.wall_s * 1e3, run.peak_rss_mb))
    for c in cs:
        first, wall, rss = (statistics.median(v) for v in zip(*per[c.name], strict=True))
        meds[c.name] = first
        rows.append([c.name, f"{first:.0f}", f"{wall:.0f}", f"{rss:.0f}"])
    floor = min(v for k, v in meds.items() if k.startswith("floor"))
    text = table(["process", "to first PNG ms", "to exit ms", "peak RSS MB"], rows)
    for k, v in meds.items():
        if not k.startswith("floor"):
            text += f"\n- {k}: **{v / floor:.2f}×** the floor's cold start" + (
                " (target ≤ 1.5)" if k.startswith("batchrender") else "")
    return text


def wait_quiet(limit_s: float) -> None:
    """Wait (up to ``limit_s``) until other processes use < 10 % of a core for 5 s."""
    deadline = time.perf_counter() + limit_s
    while time.perf_counter() < deadline:
        b = Background()
        time.sleep(5)
        if "quiet" in b.line():
            return
    print(f"# still busy after waiting {limit_s:.0f} s; measuring anyway")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="a fast smoke run")
    ap.add_argument("--copies", type=int, help="sphere variants (default 8, quick 1)")
    ap.add_argument("--reps", type=int, help="runs per contender (default 3, quick 1)")
    ap.add_argument("--no-pyrender", action="store_true", help="skip pyrender")
    ap.add_argument("--long-frames", type=int, help="frames of the memory run (default 2000)")
    ap.add_argument("--keep", type=Path, help="keep the work folder here (else a temp dir)")
    ap.add_argument("--wait-quiet", type=float, default=0, metavar="S",
                    help="first wait up to S seconds for the machine to be idle")
    a = ap.parse_args(argv)
    copies = a.copies if a.copies is not None else (1 if a.quick else 8)
    reps = a.reps or (1 if a.quick else 3)
    long_frames = a.long_frames or (300 if a.quick else 2000)
    work = a.keep or Path(tempfile.mkdtemp(prefix="batchrender-bench-"))
    sizes = [size_str(s) for s in SIZES]
    t_start, busy0, own0 = time.perf_counter(), busy_cpu_s(), own_cpu_s()

    print(f"# batchrender throughput ({machine_line()})")
    rev = subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"],
                         capture_output=True, text=True, check=False).stdout.strip()
    print(f"# checkout {rev or '?'}; command: python bench/throughput.py"
          + (" --quick" if a.quick else "") + f"; copies={copies}, reps={reps}")
    pyr = None if a.no_pyrender else ensure_pyrender_venv()
    if pyr:
        print(f"# pyrender venv: {pyr}")
    flags = batchrender_flags()

    workloads = {}
    for msaa in (0, 4):
        scenes = write_workload(work / f"scenes_msaa{msaa}", copies, msaa)
        dls = [export_drawlist(f, work / f"drawlists_msaa{msaa}" / f"{f.stem}.npz")
               for f in scenes]
        workloads[msaa] = {"scenes": scenes, "drawlists": dls}
    n_frames = len(workloads[0]["scenes"]) * len(sizes)
    print(f"# workload: {len(workloads[0]['scenes'])} scenes ({copies} sphere variants) × "
          f"{len(sizes)} sizes = {n_frames} frames: {', '.join(sizes)}")

    if a.wait_quiet:
        wait_quiet(a.wait_quiet)
    for msaa in (0, 4):
        bg = Background()
        cs = contenders(pyr is not None, flags, bool(msaa))
        res = run_all(cs, workloads[msaa], work / f"run_msaa{msaa}", reps, sizes)
        title = "MSAA off" if not msaa else "4× MSAA (render.msaa: 4; pyrender's own 4×)"
        print(f"\n### Throughput, {title}, whole processes\n")
        print(throughput_table(res))
        print()
        print("\n".join(ratios(res)))
        if not msaa:
            print("- pyrender's stock rows render with 4× MSAA (it always does); the "
                  "'0 samples' row is the like-for-like one")
        outs = work / f"run_msaa{msaa}" / "out"
        floor_out = outs / cs[0].name.replace(" ", "_")
        br_out = outs / next(c.name for c in cs if c.kind == "batchrender").replace(" ", "_")
        print(f"- same frames: floor vs batchrender, {same_frames(floor_out, br_out)}")
        print(bg.line())

    cold = [c for c in contenders(pyr is not None, flags, True)
            if c.name != "pyrender, batchrender's encoder"]
    i = [f.name for f in workloads[0]["scenes"]].index(FOUR_SPHERES.name)
    print("\n### Cold start: one scene (four spheres), 1920×1080, process start → first PNG\n")
    bg = Background()
    print(cold_start(cold, workloads[0]["scenes"][i], workloads[0]["drawlists"][i], work,
                     2 if a.quick else 5))
    print(bg.line())

    print(f"\n### Memory over a long run (one in-process batch.Worker, {long_frames} frames)\n")
    bg = Background()
    distinct = write_workload(work / "scenes_distinct", 100 if not a.quick else 30, 0)
    rows, notes = [], []
    for label, files in ((f"the workload ({len(workloads[0]['scenes'])} scenes)",
                          workloads[0]["scenes"]),
                         (f"{len(distinct)} distinct scenes", distinct)):
        mem = run_child([sys.executable, str(BENCH / "_memory.py"), "--frames",
                         str(long_frames), "--out", str(work / "memory"), *map(str, files)],
                        python_env(), ROOT)
        try:
            doc = mem.json()
        except RuntimeError as e:
            notes.append(f"- {label}: memory run failed: {e}")
            continue
        rss = {int(k): v for k, v in doc["rss_mb"].items()}
        first, last = rss[min(rss)], rss[max(rss)]
        marks = list(rss)
        rows.append([label, *(f"{v:.0f}" for v in rss.values())])
        notes.append(f"- {label}: RSS after {max(rss)} frames / after {min(rss)}: "
                     f"**{last / first:.3f}** ({'flat' if last <= 1.1 * first else 'NOT flat'}"
                     f" within 10 %); {doc['failed']} failed frames, {doc['wall_s']:.1f} s")
    if rows:
        print(table(["RSS MB after … frames", *map(str, marks)], rows))
    print("\n" + "\n".join(notes))
    print(bg.line())

    print("\n### Levers for phase 2")
    bg = Background()
    lev = run_child([sys.executable, str(BENCH / "_levers.py"), "--out", str(work / "levers"),
                     *(["--quick"] if a.quick else []), *map(str, workloads[0]["scenes"])],
                    python_env(), ROOT)
    print(lev.stdout.strip() or lev.stderr[-3000:])
    print(bg.line())
    wall = time.perf_counter() - t_start
    others = max(0.0, (busy_cpu_s() - busy0) - (own_cpu_s() - own0))
    print(f"\n# total {wall:.0f} s; other processes on this machine used {others:.1f} CPU s "
          f"meanwhile ({100 * others / wall:.0f} % of one core: the numbers above are "
          f"{'clean' if others < 0.05 * wall else 'disturbed by that load'}); "
          f"work folder {work}")
    if not a.keep:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
