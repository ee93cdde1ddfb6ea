"""Throughput of batchrender against the floor and pyrender, side by side in one run.

    python -m bench.throughput [--quick] [--copies N] [--reps R] [--no-pyrender]
                               [--wait-quiet S] [--keep DIR] [--baseline REV]
                               [--throughput-only]

Workload: the shipped scenes plus N copies of the four-spheres scene with varied materials
(generated into a temporary folder), at 640×480, 1280×720, 1920×1080, 1080×1920 and
800×800; once with MSAA off everywhere and once with ``render.msaa: 4`` everywhere.

Every contender runs as whole processes on the same frames, R times, interleaved; the run
with the median wall time is reported:

- **floor** (``bench/support/children/floor.py``): the leanest moderngl draw + RGB
  readback + fastest lossless encode (zlib-ng level 1; fpng too when installed) + plain
  write;
- **batchrender**: the CLI (``python -m batchrender render -q --size … SCENES``): with
  ``--no-check`` (the same work as the floor and pyrender: draw, readback, PNG — what the
  targets are about), with ``--no-check --jobs 2``, and with its defaults (the resolution
  check on: the id pass, the measures, the cross-size check) alone and with ``--jobs 2``;
- **pyrender 0.1.45** (``bench/support/children/pyrender_run.py``) offscreen with EGL, in
  its own venv ``bench/.venv-pyrender`` (made on first use: ``pip install pyrender==0.1.45
  zlib-ng``),
  writing PNGs as its users do (Pillow defaults) and with batchrender's encoder. pyrender
  always renders with 4× MSAA; a patched run with 0 samples is the like-for-like row for
  the MSAA-off workload.

Every child Python caches its bytecode (``bench.support.processes.BYTECODE_ENV``), as an
installed package does. Per run: wall time, frames/s, ms per frame in draw / readback /
encode / write (from each program's own timers; batchrender's report has encode+write as
one number) and the rest (process start, imports, context, scene loading, the check,
reports), the child's peak RSS (of the parent process: with --jobs 2, one of the two) and
CPU utilisation (user+sys over wall, children included; 200 % is both cores). Then the
targets (met or not), cold start, memory over a long run (``bench.memory``) and the levers
(``bench.levers``), each of those two in a process of its own.

``--baseline REV`` adds the four batchrender rows run from REV (checked out with ``git
worktree`` into the work folder) to the same rounds, and a table of this checkout's wall
time over REV's per row, paired per round: "unchanged" is a ratio within 5 % of 1.
``--throughput-only`` stops after the two throughput sections.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bench.support import processes
from bench.support.background import Background, busy_cpu_s, own_cpu_s, wait_quiet
from bench.support.processes import CHILDREN, ChildRun, python_env, run_child
from bench.support.report import machine_line, table
from bench.support.workload import (
    FOUR_SPHERES,
    ROOT,
    SIZES,
    export_drawlist,
    size_str,
    write_class_workload,
    write_workload,
)

#: pyrender and its dependencies, apart from the project's venv (bench/.venv-* is ignored)
PYRENDER_VENV = ROOT / "bench" / ".venv-pyrender"
PYRENDER_PY = PYRENDER_VENV / "bin" / "python"
PYRENDER_REQS = ["pyrender==0.1.45", "zlib-ng"]

NO_CHECK = "batchrender --no-check"
NO_CHECK_J2 = "batchrender --no-check --jobs 2"
CHECKED = "batchrender (defaults: with the check)"
CHECKED_J2 = "batchrender --jobs 2 (with the check)"
PYR_PILLOW = "pyrender, Pillow default PNG"
PYR_ZLIB = "pyrender, batchrender's encoder"
PYR_0 = "pyrender, 0 samples (patched), batchrender's encoder"


@dataclass
class Contender:
    """One way of producing the frames: a command line given (drawlists|scenes, out dir)."""

    name: str
    kind: str  #: "floor" | "batchrender" | "pyrender"
    argv: list[str]
    env: dict[str, str] = field(default_factory=dict)
    cwd: Path = ROOT  #: a baseline's checkout (``python -m`` imports from the cwd first)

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


def contenders(pyrender: bool, msaa: bool) -> list[Contender]:
    py = sys.executable
    floor = [py, str(CHILDREN / "floor.py")]
    out = [Contender("floor (zlib-ng level 1)", "floor", floor)]
    try:
        import fpng  # noqa: F401

        out.append(Contender("floor (fpng)", "floor", [*floor, "--encoder", "fpng"]))
    except ImportError:
        pass
    cli = [py, "-m", "batchrender", "render", "-q"]
    out += [Contender(NO_CHECK, "batchrender", [*cli, "--no-check"], python_env()),
            Contender(NO_CHECK_J2, "batchrender", [*cli, "--no-check", "--jobs", "2"],
                      python_env()),
            Contender(CHECKED, "batchrender", cli, python_env()),
            Contender(CHECKED_J2, "batchrender", [*cli, "--jobs", "2"], python_env())]
    if pyrender:
        pr = [str(PYRENDER_PY), str(CHILDREN / "pyrender_run.py")]
        # batchrender's encoder is imported from this checkout (PYTHONPATH); the Pillow run
        # gets no PYTHONPATH, as a pyrender user's process has none
        out += [Contender(PYR_PILLOW, "pyrender", pr),
                Contender(PYR_ZLIB, "pyrender", [*pr, "--encoder", "zlib-ng"], python_env())]
        if not msaa:
            out.append(Contender(PYR_0, "pyrender", [*pr, "--encoder", "zlib-ng", "--no-msaa"],
                                 python_env()))
    return out


def baseline_contenders(cs: Sequence[Contender], rev: str, tree: Path) -> list[Contender]:
    """The batchrender contenders again, importing batchrender from ``tree`` (REV)."""
    env = {"PYTHONPATH": str(tree)}
    return [Contender(f"{c.name} @ {rev}", c.kind, c.argv, env, tree)
            for c in cs if c.kind == "batchrender"]


def against_baseline(runs: dict[str, list[Result]], rev: str) -> list[list[str]]:
    """Each batchrender row's wall time over the same row at ``rev``, paired per round."""
    rows = []
    for name in (NO_CHECK, NO_CHECK_J2, CHECKED, CHECKED_J2):
        ratio = paired(runs, name, f"{name} @ {rev}")
        if ratio is not None:
            med, lo, hi = ratio
            rows.append([name, f"{med:.3f}× ({lo:.3f}–{hi:.3f})", "0.95–1.05",
                         "unchanged" if 0.95 <= med <= 1.05 else
                         ("faster" if med < 0.95 else "SLOWER")])
    return rows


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
            sizes: Sequence[str]) -> dict[str, list[Result]]:
    """Each contender ``reps`` times, interleaved: round r runs every contender once."""
    runs: dict[str, list[Result]] = {c.name: [] for c in cs}
    for _ in range(reps):
        for c in cs:
            out = work / "out" / c.name.replace(" ", "_")
            shutil.rmtree(out, ignore_errors=True)
            key = "scenes" if c.kind == "batchrender" else "drawlists"
            run = run_child(c.command(inputs[key], out, sizes), c.env, c.cwd)
            runs[c.name].append(summarise(c, run, out))
    return runs


def median_run(runs: dict[str, list[Result]]) -> dict[str, Result]:
    """The run with the median wall time of each contender."""
    return {k: sorted(v, key=lambda r: r.run.wall_s)[len(v) // 2] for k, v in runs.items()}


def paired(runs: dict[str, list[Result]], a: str, b: str) -> tuple[float, float, float] | None:
    """wall(a) / wall(b) in each round (run minutes apart, the machine's speed drifts; within
    a round they run seconds apart): (median, min, max) over the rounds."""
    if a not in runs or b not in runs:
        return None
    r = [x.run.wall_s / y.run.wall_s for x, y in zip(runs[a], runs[b], strict=True)]
    return statistics.median(r), min(r), max(r)


def throughput_table(runs: dict[str, list[Result]]) -> str:
    rows = []
    for name, r in median_run(runs).items():
        walls = sorted(x.run.wall_s for x in runs[name])
        n = r.frames
        per = {k: v / n for k, v in r.ms.items()}
        is_br = r.contender.kind == "batchrender"
        jobs2 = "--jobs 2" in r.contender.name
        # with --jobs 2 the phases add up over two processes: per frame they are CPU time
        rest = r.run.wall_s * 1e3 / n - (0 if jobs2 else sum(per.values()))
        rows.append([r.contender.name, f"{r.run.wall_s:.2f} ({walls[0]:.2f}–{walls[-1]:.2f})",
                     n, f"{n / r.run.wall_s:.1f}",
                     f"{per['draw']:.1f}", f"{per['readback']:.1f}",
                     f"{per['encode']:.1f}" + (" (+write)" if is_br else ""),
                     "" if is_br else f"{per['write']:.1f}",
                     ("(2 processes)" if jobs2 else f"{rest:.1f}")
                     + (f" (check {r.check_ms / n:.1f})" if r.check_ms else ""),
                     f"{r.run.peak_rss_mb:.0f}", f"{r.run.cpu_pct:.0f} %"])
    return table(["run", "wall s (min–max)", "frames", "frames/s", "draw", "readback",
                  "encode", "write", "rest", "peak RSS MB", "CPU"], rows)


def floor_name(runs: dict[str, list[Result]]) -> str:
    """The fastest floor (median wall)."""
    return min((k for k, v in runs.items() if v[0].contender.kind == "floor"),
               key=lambda k: statistics.median(x.run.wall_s for x in runs[k]))


def targets(runs: dict[str, list[Result]], msaa: bool) -> list[list[str]]:
    """The issue's throughput targets on this workload, as ratios of wall times paired per
    round (:func:`paired`): median (min–max), target, met or not."""
    fl = floor_name(runs)
    rows: list[list[str]] = []

    def row(what: str, ratio: tuple[float, float, float] | None, target: str,
            ok: Callable[[float], bool] | None) -> None:
        if ratio is not None:
            med, lo, hi = ratio
            rows.append([what, f"{med:.2f}× ({lo:.2f}–{hi:.2f})", target,
                         "—" if ok is None else ("met" if ok(med) else "NOT met")])

    row(f"{NO_CHECK} / {fl}, wall", paired(runs, NO_CHECK, fl), "≤ 1.3", lambda v: v <= 1.3)
    row(f"{CHECKED} / {fl}, wall", paired(runs, CHECKED, fl), "(none)", None)
    goal = 3.0 if msaa else 6.0
    row(f"{NO_CHECK}: throughput / pyrender's (Pillow PNGs)", paired(runs, PYR_PILLOW, NO_CHECK),
        f"≥ {goal:g}", lambda v: v >= goal)
    row(f"{NO_CHECK_J2}: throughput / pyrender's", paired(runs, PYR_PILLOW, NO_CHECK_J2),
        "(none)", None)
    row(f"{CHECKED}: throughput / pyrender's", paired(runs, PYR_PILLOW, CHECKED), "(none)", None)
    row(f"{NO_CHECK}: throughput / pyrender's with batchrender's encoder",
        paired(runs, PYR_ZLIB, NO_CHECK), "(none)", None)
    row(f"{NO_CHECK}: throughput / pyrender's patched to 0 samples", paired(runs, PYR_0, NO_CHECK),
        "(none)", None)
    row("the floor's throughput / pyrender's (the ceiling of that ratio)",
        paired(runs, PYR_PILLOW, fl), "(none)", None)
    row("--jobs 2 / --jobs 1, --no-check: throughput", paired(runs, NO_CHECK, NO_CHECK_J2),
        "≥ 1.7", lambda v: v >= 1.7)
    row("--jobs 2 / --jobs 1, with the check: throughput", paired(runs, CHECKED, CHECKED_J2),
        "(none)", None)
    return rows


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


def identical_pngs(a: Path, b: Path) -> str:
    pa = sorted(p.relative_to(a) for p in a.glob("*/*.png"))
    same = sum((a / p).read_bytes() == (b / p).read_bytes() for p in pa
               if (b / p).is_file())
    return f"{same} of {len(pa)} PNGs byte-identical"


# ---- cold start ----------------------------------------------------------------------------
def cold_start(cs: Sequence[Contender], scene: Path, drawlist: Path, work: Path,
               reps: int) -> tuple[str, dict[str, list[float]]]:
    """Process start → first PNG on disk (its mtime) and → exit, one scene at 1920×1080;
    returns the table and each contender's times to the first PNG, per round."""
    rows = []
    base = [run_child([sys.executable, "-c", "pass"]).wall_s for _ in range(reps)]
    rows.append(["python -c pass", "", f"{statistics.median(base) * 1e3:.0f}", ""])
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
        first, whole, rss = (statistics.median(v) for v in zip(*per[c.name], strict=True))
        rows.append([c.name, f"{first:.0f}", f"{whole:.0f}", f"{rss:.0f}"])
    return (table(["process", "to first PNG ms (median)", "to exit ms", "peak RSS MB"], rows),
            {k: [f for f, _, _ in v] for k, v in per.items()})


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="a fast smoke run")
    ap.add_argument("--copies", type=int, help="sphere variants (default 8, quick 1)")
    ap.add_argument("--reps", type=int, help="runs per contender (default 5, quick 1)")
    ap.add_argument("--no-pyrender", action="store_true", help="skip pyrender")
    ap.add_argument("--long-frames", type=int, help="frames of the memory run (default 2000)")
    ap.add_argument("--keep", type=Path, help="keep the work folder here (else a temp dir)")
    ap.add_argument("--wait-quiet", type=float, default=0, metavar="S",
                    help="first wait up to S seconds for the machine to be idle")
    ap.add_argument("--baseline", metavar="REV",
                    help="also run the batchrender rows from this git revision, paired")
    ap.add_argument("--throughput-only", action="store_true",
                    help="only the two throughput sections (no cold start, memory, levers)")
    a = ap.parse_args(argv)
    copies = a.copies if a.copies is not None else (1 if a.quick else 8)
    reps = a.reps or (1 if a.quick else 5)
    long_frames = a.long_frames or (300 if a.quick else 2000)
    work = a.keep or Path(tempfile.mkdtemp(prefix="batchrender-bench-"))
    processes.BYTECODE_ENV.update(PYTHONDONTWRITEBYTECODE="",
                                PYTHONPYCACHEPREFIX=str(work / "pycache"),
                                MESA_SHADER_CACHE_DIR=str(work / "mesa-cache"))
    t_start, busy0, own0 = time.perf_counter(), busy_cpu_s(), own_cpu_s()

    print(f"# batchrender throughput ({machine_line()})")
    rev = subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"],
                         capture_output=True, text=True, check=False).stdout.strip()
    command = " ".join(["python -m bench.throughput", *(argv if argv is not None
                                                          else sys.argv[1:])])
    print(f"# checkout {rev or '?'}; command: {command}; copies={copies}, reps={reps}")
    base_tree = Path(tempfile.mkdtemp(prefix="throughput-baseline-")) / "tree"
    if a.baseline:
        subprocess.run(["git", "worktree", "add", "--detach", "-q", str(base_tree), a.baseline],
                       cwd=ROOT, check=True)
    try:
        return _run(a, work, copies, reps, long_frames, argv, t_start, busy0, own0, base_tree)
    finally:
        if a.baseline:
            subprocess.run(["git", "worktree", "remove", "--force", str(base_tree)], cwd=ROOT,
                           check=False)
        shutil.rmtree(base_tree.parent, ignore_errors=True)


def _run(a: argparse.Namespace, work: Path, copies: int, reps: int, long_frames: int,
         argv: list[str] | None, t_start: float, busy0: float, own0: float,
         base_tree: Path) -> int:
    sizes = [size_str(s) for s in SIZES]
    pyr = None if a.no_pyrender else ensure_pyrender_venv()
    if pyr:
        print(f"# pyrender venv: {pyr}")

    workloads = {}
    for msaa in (0, 4):
        scenes = write_workload(work / f"scenes_msaa{msaa}", copies, msaa)
        dls = [export_drawlist(f, work / f"drawlists_msaa{msaa}" / f"{f.stem}.npz")
               for f in scenes]
        workloads[msaa] = {"scenes": scenes, "drawlists": dls}
    n_frames = len(workloads[0]["scenes"]) * len(sizes)
    print(f"# workload: {len(workloads[0]['scenes'])} scenes ({copies} sphere variants) × "
          f"{len(sizes)} sizes = {n_frames} frames: {', '.join(sizes)}")
    warm = run_child([sys.executable, "-m", "batchrender", "render", "-q", "--size", "64x48",
                      "--out", str(work / "warm"), *map(str, workloads[0]["scenes"])],
                     python_env(), ROOT)  # writes the bytecode caches before timing
    if warm.returncode not in (0, 1):
        raise RuntimeError(warm.stderr[-3000:])

    if a.wait_quiet and (state := wait_quiet(a.wait_quiet)) != "quiet":
        print(f"# {state}")
    summary: list[list[str]] = []
    for msaa in (0, 4):
        bg = Background()
        cs = contenders(pyr is not None, bool(msaa))
        if a.baseline:
            cs += baseline_contenders(cs, a.baseline, base_tree)
        res = run_all(cs, workloads[msaa], work / f"run_msaa{msaa}", reps, sizes)
        title = "MSAA off" if not msaa else "4× MSAA (render.msaa: 4; pyrender's own 4×)"
        print(f"\n### Throughput, {title}, whole processes (the median of {reps} rounds)\n")
        print(throughput_table(res))
        print()
        rows = targets(res, bool(msaa))
        print(table(["ratio (wall times paired per round)", "median (min–max)", "target", ""],
                    rows))
        summary += [[f"{r[0]} ({'4× MSAA' if msaa else 'MSAA off'})", *r[1:]]
                    for r in rows if r[2] != "(none)"]
        if not msaa:
            print("- pyrender's stock rows render with 4× MSAA (it always does); the "
                  "'0 samples' row is the like-for-like one")
        outs = work / f"run_msaa{msaa}" / "out"
        floor_out = outs / floor_name(res).replace(" ", "_")
        br_out = outs / NO_CHECK.replace(" ", "_")
        print(f"- same frames: floor vs batchrender, {same_frames(floor_out, br_out)}")
        j2_out = outs / NO_CHECK_J2.replace(" ", "_")
        print(f"- --jobs 2 vs --jobs 1: {identical_pngs(br_out, j2_out)}")
        if a.baseline:
            print(f"\nThis checkout's wall time / {a.baseline}'s, paired per round:\n")
            print(table(["batchrender row", "median (min–max)", "unchanged", ""],
                        against_baseline(res, a.baseline)))
        print(f"- {bg.line('during this section')}")

    if a.throughput_only:
        print(f"\n# total {time.perf_counter() - t_start:.0f} s; work folder {work}")
        if not a.keep:
            shutil.rmtree(work, ignore_errors=True)
        return 0
    cold = [c for c in contenders(pyr is not None, True)
            if c.name not in (PYR_ZLIB, NO_CHECK_J2, CHECKED_J2)]
    i = [f.name for f in workloads[0]["scenes"]].index(FOUR_SPHERES.name)
    print("\n### Cold start: one scene (four spheres), 1920×1080, process start → first PNG\n")
    bg = Background()
    text, firsts = cold_start(cold, workloads[0]["scenes"][i], workloads[0]["drawlists"][i],
                              work, 2 if a.quick else 9)
    print(text)
    fl = min((k for k in firsts if k.startswith("floor")),
             key=lambda k: statistics.median(firsts[k]))
    cold_ratio = (0.0, 0.0, 0.0)
    for k, v in firsts.items():
        if not k.startswith("floor"):
            r = [x / y for x, y in zip(v, firsts[fl], strict=True)]
            ratio = statistics.median(r), min(r), max(r)
            print(f"- {k} / {fl}, to the first PNG, paired per round: **{ratio[0]:.2f}×** "
                  f"({ratio[1]:.2f}–{ratio[2]:.2f})")
            if k == NO_CHECK:
                cold_ratio = ratio
    summary.append([f"cold start, {NO_CHECK} / {fl}",
                    f"{cold_ratio[0]:.2f}× ({cold_ratio[1]:.2f}–{cold_ratio[2]:.2f})", "≤ 1.5",
                    "met" if cold_ratio[0] <= 1.5 else "NOT met"])
    print(f"- {bg.line('during this section')}")

    print(f"\n### Memory over a long run (one in-process worker, the check on, "
          f"{long_frames} frames)\n")
    bg = Background()
    distinct = write_class_workload(work / "class", 100 if not a.quick else 30)
    rows, notes = [], []
    marks: list[int] = []
    for label, files in ((f"the workload ({len(workloads[0]['scenes'])} scenes)",
                          workloads[0]["scenes"]),
                         (f"{len(distinct)} distinct scenes, each with its own shaders and "
                          "mesh", distinct)):
        mem = run_child([sys.executable, "-m", "bench.memory", "--json", "--frames",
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
        flat = last <= 1.1 * first
        notes.append(f"- {label}: RSS after {max(rss)} frames / after {min(rss)}: "
                     f"**{last / first:.3f}** ({'flat' if flat else 'NOT flat'} within 10 %); "
                     f"{doc['failed']} failed frames, {doc['wall_s']:.1f} s; the context "
                     f"holds at the end: {doc['gpu']}")
        summary.append([f"memory, {label}: RSS after {max(rss)} / after {min(rss)} frames",
                        f"{last / first:.3f}", "≤ 1.10", "met" if flat else "NOT met"])
    if rows:
        print(table(["RSS MB after … frames", *map(str, marks)], rows))
    print("\n" + "\n".join(notes))
    print(f"- {bg.line('during this section')}")

    print("\n### Targets\n")
    print(table(["target", "value", "wanted", ""], summary))

    print("\n### Levers")
    bg = Background()
    lev = run_child([sys.executable, "-m", "bench.levers", "--out", str(work / "levers"),
                     *(["--quick"] if a.quick else []), *map(str, workloads[0]["scenes"])],
                    python_env(), ROOT)
    print(lev.stdout.strip() or lev.stderr[-3000:])
    print(f"- {bg.line('during this section')}")
    total = time.perf_counter() - t_start
    others = max(0.0, (busy_cpu_s() - busy0) - (own_cpu_s() - own0))
    print(f"\n# total {total:.0f} s; other processes on this machine used {others:.1f} CPU s "
          f"meanwhile ({100 * others / total:.0f} % of one core: the numbers above are "
          f"{'clean' if others < 0.05 * total else 'disturbed by that load'}); "
          f"work folder {work}")
    if not a.keep:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
