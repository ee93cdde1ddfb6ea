"""batchrender against the floor (the leanest moderngl program drawing the same frames),
side by side in one run: every row as a ratio to the floor in the same rounds.

    python -m bench.throughput [--quick] [--copies N] [--reps R] [--no-pyrender]
                               [--wait-quiet S] [--keep DIR] [--baseline REV]
                               [--throughput-only]

Two batches, each at 640×480, 1920×1080, 1080×1920 and 800×800 (the four-spheres scene's
own sizes): **spheres**, N scenes (default 8) of four Phong spheres of the course mesh
around a light at the origin (variants of ``scenes/lecture_1_four_spheres.json``: colours
and shininess), and **shipped**, the shipped scenes (as they are: two with MSAA).

Every contender runs as whole processes on the same frames, R rounds (default 7),
interleaved (a round runs each contender once, seconds apart):

- **floor** (``bench/support/children/floor.py``): one EGL context, one program per shading
  mode, one VBO per mesh, RGB read into a reused buffer, zlib-ng at batchrender's default
  level 2, a plain write; its draw lists are exported from the scenes beforehand (not timed);
- **batchrender** (``python -m batchrender -q --size … SCENES``), always into a fresh
  ``--out`` (its shader cache is kept there, so every round compiles cold, as a user's first
  run does): the default command (the check, the records, the report and the page), the
  same with Mesa's cache warm (``MESA_SHADER_CACHE_DIR``, the floor's condition),
  ``--no-check`` and ``--jobs 2``;
- **pyrender 0.1.45** (``bench/support/children/pyrender_run.py``, spheres batch only), in its
  own venv ``bench/.venv-pyrender`` made on first use (``pip install pyrender==0.1.45
  zlib-ng``), its MSAA patched to 0 samples (the same frames), PNGs with Pillow's defaults
  as its users write them.

The floor and pyrender get Mesa's warm shader cache (their users' ``~/.cache``). Ratios: each
row's wall time over the floor's in the same round; printed over the quieter half of the
rounds (the least CPU used by other processes meanwhile: this machine is shared) and over
all of them, and the same for CPU time (user + sys of the process and its threads, less
sensitive to other load than wall time). Then: the cold start (one scene, one frame, to the
first PNG and to exit), memory over a long run (``bench.memory``), the targets, the levers
(``bench.levers``), each of the last in a process of its own.

``--baseline REV`` adds the batchrender rows run from REV (checked out with ``git
worktree`` into a temporary folder) to the same rounds, and their ratios to the floor.
``--throughput-only`` stops after the two batches.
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
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bench.support import processes
from bench.support.background import Background, busy_cpu_s, own_cpu_s, wait_quiet
from bench.support.processes import CHILDREN, ChildRun, python_env, run_child
from bench.support.report import machine_line, table
from bench.support.workload import (
    BATCH_SIZES,
    ROOT,
    export_drawlist,
    size_str,
    write_class_workload,
    write_spheres,
    write_workload,
)

#: pyrender and its dependencies, apart from the project's venv (bench/.venv-* is ignored)
PYRENDER_VENV = ROOT / "bench" / ".venv-pyrender"
PYRENDER_PY = PYRENDER_VENV / "bin" / "python"
PYRENDER_REQS = ["pyrender==0.1.45", "zlib-ng"]

FLOOR = "the floor"
DEFAULT = "batchrender (the default command)"
WARM = "batchrender, Mesa's cache warm"
NO_CHECK = "batchrender --no-check"
JOBS2 = "batchrender --jobs 2"
PYRENDER = "pyrender 0.1.45, 0 samples, Pillow PNGs"
#: the issue's targets: row → the largest median ratio to the floor
TARGETS = {DEFAULT: 1.15, NO_CHECK: 1.08}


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


def contenders(pyrender: bool, warm_cache: Path) -> list[Contender]:
    py = sys.executable
    warm = {"MESA_SHADER_CACHE_DIR": str(warm_cache)}
    cli = [py, "-m", "batchrender", "-q"]
    out = [Contender(FLOOR, "floor", [py, str(CHILDREN / "floor.py")], warm),
           Contender(DEFAULT, "batchrender", cli, python_env()),
           Contender(WARM, "batchrender", cli, {**python_env(), **warm}),
           Contender(NO_CHECK, "batchrender", [*cli, "--no-check"], python_env()),
           Contender(JOBS2, "batchrender", [*cli, "--jobs", "2"], python_env())]
    if pyrender:
        out.append(Contender(PYRENDER, "pyrender", [str(PYRENDER_PY), str(
            CHILDREN / "pyrender_run.py"), "--no-msaa"], warm))
    return out


def baseline_contenders(cs: Sequence[Contender], rev: str, tree: Path) -> list[Contender]:
    """The batchrender contenders again, importing batchrender from ``tree`` (REV)."""
    return [Contender(f"{c.name} @ {rev}", c.kind, c.argv, {**c.env, "PYTHONPATH": str(tree)},
                      tree) for c in cs if c.kind == "batchrender"]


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


@dataclass
class Rounds:
    """Each contender's results, one per round, and the other processes' CPU (% of one core)
    during each round."""

    runs: dict[str, list[Result]]
    background: list[float]

    def quieter(self) -> list[int]:
        """The rounds of the quieter half (at least one): the least background load."""
        order = sorted(range(len(self.background)), key=self.background.__getitem__)
        return sorted(order[:max(1, (len(order) + 1) // 2)])


def run_all(cs: Sequence[Contender], inputs: dict[str, list[Path]], work: Path, reps: int,
            sizes: Sequence[str]) -> Rounds:
    """Each contender ``reps`` times, interleaved: round r runs every contender once, each
    into a fresh output folder."""
    runs: dict[str, list[Result]] = {c.name: [] for c in cs}
    background = []
    for _ in range(reps):
        bg = Background()
        for c in cs:
            out = work / "out" / c.name.replace(" ", "_")
            shutil.rmtree(out, ignore_errors=True)
            key = "scenes" if c.kind == "batchrender" else "drawlists"
            run = run_child(c.command(inputs[key], out, sizes), c.env, c.cwd)
            runs[c.name].append(summarise(c, run, out))
        background.append(bg.percent())
    return Rounds(runs, background)


def ratios(rounds: Rounds, name: str, cpu: bool = False,
           which: Sequence[int] | None = None) -> tuple[float, float, float]:
    """``name``'s wall (or CPU) time over the floor's in the same round: (median, min, max)
    over the rounds ``which`` (default all)."""
    idx = range(len(rounds.background)) if which is None else which
    def t(r: Result) -> float:
        return r.run.cpu_s if cpu else r.run.wall_s
    r = [t(rounds.runs[name][i]) / t(rounds.runs[FLOOR][i]) for i in idx]
    return statistics.median(r), min(r), max(r)


def fmt_ratio(r: tuple[float, float, float]) -> str:
    return f"{r[0]:.2f}× ({r[1]:.2f}–{r[2]:.2f})"


def throughput_table(rounds: Rounds) -> str:
    """Per contender, over the quieter rounds: wall (median, range), the wall ratio to the
    floor (quieter rounds; all rounds), CPU and its ratio, ms per frame by phase (each
    program's own timers; batchrender's encode includes the write) and the rest (start,
    imports, context, scene loading, the check, records and reports), peak RSS."""
    q = rounds.quieter()
    rows = []
    for name, results in rounds.runs.items():
        kept = [results[i] for i in q]
        r = sorted(kept, key=lambda x: x.run.wall_s)[len(kept) // 2]
        walls = sorted(x.run.wall_s for x in kept)
        n = r.frames
        per = {k: v / n for k, v in r.ms.items()}
        jobs2 = "--jobs 2" in name
        # with --jobs 2 the phases add up over two processes: per frame they are CPU time
        rest = r.run.wall_s * 1e3 / n - (0 if jobs2 else sum(per.values()))
        is_br = r.contender.kind == "batchrender"
        rows.append([name, f"{statistics.median(walls):.3f} ({walls[0]:.2f}–{walls[-1]:.2f})",
                     "1" if name == FLOOR else fmt_ratio(ratios(rounds, name, which=q)),
                     "1" if name == FLOOR else f"{ratios(rounds, name)[0]:.2f}×",
                     f"{statistics.median(x.run.cpu_s for x in kept):.2f}",
                     "1" if name == FLOOR else f"{ratios(rounds, name, True, q)[0]:.2f}×",
                     n, f"{per['draw']:.1f}", f"{per['readback']:.1f}",
                     f"{per['encode'] + per['write']:.1f}",
                     ("(2 processes)" if jobs2 else f"{rest:.1f}")
                     + (f" (check {r.check_ms / n:.1f})" if is_br and r.check_ms else ""),
                     f"{r.run.peak_rss_mb:.0f}"])
    return table(["run", "wall s (range)", "wall / floor, quieter rounds (range)",
                  "wall / floor, all rounds", "CPU s", "CPU / floor", "frames",
                  "draw ms/frame", "readback", "encode + write", "rest", "peak RSS MB"], rows)


def target_rows(rounds: Rounds, batch: str) -> list[list[str]]:
    q = rounds.quieter()
    out = []
    for name, limit in TARGETS.items():
        med = ratios(rounds, name, which=q)[0]
        out.append([f"{name} / the floor, wall, {batch}", f"{med:.2f}×", f"≤ {limit:g}",
                    "met" if med <= limit else "NOT met"])
    return out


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
               reps: int) -> tuple[str, dict[str, list[tuple[float, float]]]]:
    """One scene at 1920×1080 (a one-frame run): process start → first PNG on disk (its
    mtime) and → exit; returns the table and each contender's (first PNG, exit) per round."""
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
            {k: [(f, w) for f, w, _ in v] for k, v in per.items()})


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="a fast smoke run")
    ap.add_argument("--copies", type=int, help="Phong-sphere scenes (default 8, quick 2)")
    ap.add_argument("--reps", type=int, help="rounds (default 7, quick 2)")
    ap.add_argument("--no-pyrender", action="store_true", help="skip pyrender")
    ap.add_argument("--long-frames", type=int, help="frames of the memory run (default 2000)")
    ap.add_argument("--keep", type=Path, help="keep the work folder here (else a temp dir)")
    ap.add_argument("--wait-quiet", type=float, default=0, metavar="S",
                    help="first wait up to S seconds for the machine to be idle")
    ap.add_argument("--baseline", metavar="REV",
                    help="also run the batchrender rows from this git revision")
    ap.add_argument("--throughput-only", action="store_true",
                    help="only the two batches (no cold start, memory, levers)")
    a = ap.parse_args(argv)
    copies = a.copies if a.copies is not None else (2 if a.quick else 8)
    reps = a.reps or (2 if a.quick else 7)
    long_frames = a.long_frames or (300 if a.quick else 2000)
    work = a.keep or Path(tempfile.mkdtemp(prefix="batchrender-bench-"))
    processes.BYTECODE_ENV.update(PYTHONDONTWRITEBYTECODE="",
                                  PYTHONPYCACHEPREFIX=str(work / "pycache"))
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
        return _run(a, work, copies, reps, long_frames, t_start, busy0, own0, base_tree)
    finally:
        if a.baseline:
            subprocess.run(["git", "worktree", "remove", "--force", str(base_tree)], cwd=ROOT,
                           check=False)
        shutil.rmtree(base_tree.parent, ignore_errors=True)


def _run(a: argparse.Namespace, work: Path, copies: int, reps: int, long_frames: int,
         t_start: float, busy0: float, own0: float, base_tree: Path) -> int:
    sizes = [size_str(s) for s in BATCH_SIZES]
    pyr = None if a.no_pyrender else ensure_pyrender_venv()
    if a.no_pyrender:
        print("# pyrender: left out (--no-pyrender)")
    elif pyr:
        print(f"# pyrender venv: {pyr}")

    batches = {"spheres": write_spheres(work / "spheres", copies),
               "shipped": write_workload(work / "shipped", 0)}
    inputs = {k: {"scenes": files, "drawlists": [
        export_drawlist(f, work / f"drawlists_{k}" / f"{f.stem}.npz") for f in files]}
        for k, files in batches.items()}
    for k, files in batches.items():
        print(f"# {k}: {len(files)} scenes × {len(sizes)} sizes = {len(files) * len(sizes)} "
              f"frames ({', '.join(sizes)})")
    warm_cache = work / "mesa-cache"
    cs = contenders(pyr is not None, warm_cache)
    if a.baseline:
        cs += baseline_contenders(cs, a.baseline, base_tree)
    for k in batches:  # bytecode caches written, the warm shader cache filled, before timing
        for c in cs:
            if c.kind != "pyrender" or k == "spheres":
                w = run_child(c.command(inputs[k]["scenes" if c.kind == "batchrender"
                                                  else "drawlists"], work / "warm", ["64x48"]),
                              c.env, c.cwd)
                if w.returncode not in (0, 1):
                    raise RuntimeError(f"{c.name}: {w.stderr[-3000:]}")
                shutil.rmtree(work / "warm", ignore_errors=True)

    if a.wait_quiet and (state := wait_quiet(a.wait_quiet)) != "quiet":
        print(f"# {state}")
    summary: list[list[str]] = []
    for k in batches:
        section = [c for c in cs if c.kind != "pyrender" or k == "spheres"]
        rounds = run_all(section, inputs[k], work / f"run_{k}", reps, sizes)
        q = rounds.quieter()
        print(f"\n### The {k} batch: whole processes, {reps} rounds interleaved\n")
        print(throughput_table(rounds))
        print(f"\n- other processes' CPU per round (% of one core): "
              f"{', '.join(f'{b:.0f}' for b in rounds.background)}; the quieter rounds "
              f"({len(q)}): {', '.join(f'{rounds.background[i]:.0f}' for i in q)}")
        outs = work / f"run_{k}" / "out"
        floor_out = outs / FLOOR.replace(" ", "_")
        default_out = outs / DEFAULT.replace(" ", "_")
        print(f"- the floor's PNGs and the default command's: "
              f"{identical_pngs(floor_out, default_out)}; {same_frames(floor_out, default_out)}")
        print(f"- --jobs 2 and --jobs 1: "
              f"{identical_pngs(default_out, outs / JOBS2.replace(' ', '_'))}")
        summary += target_rows(rounds, k)

    if a.throughput_only:
        print("\n### Targets\n")
        print(table(["target", "value", "wanted", ""], summary))
        print(f"\n# total {time.perf_counter() - t_start:.0f} s; work folder {work}")
        if not a.keep:
            shutil.rmtree(work, ignore_errors=True)
        return 0
    cold = [c for c in cs if c.name in (FLOOR, DEFAULT, NO_CHECK, PYRENDER)]
    scene = batches["spheres"][0]
    print(f"\n### A one-frame run: {scene.name} at 1920×1080, process start → first PNG, "
          "→ exit\n")
    bg = Background()
    text, times = cold_start(cold, scene, inputs["spheres"]["drawlists"][0], work,
                             3 if a.quick else 9)
    print(text)
    for name in times:
        if name != FLOOR:
            r = [w / fw for (_, w), (_, fw) in zip(times[name], times[FLOOR], strict=True)]
            print(f"- {name} / the floor, to exit, paired per round: "
                  f"**{statistics.median(r):.2f}×** ({min(r):.2f}–{max(r):.2f})")
            if name == DEFAULT:
                summary.append([f"one-frame run, {DEFAULT} / the floor, to exit",
                                f"{statistics.median(r):.2f}×", "≤ 1.2",
                                "met" if statistics.median(r) <= 1.2 else "NOT met"])
    print(f"- {bg.line('during this section')}")

    print(f"\n### Memory over a long run (one in-process worker, the check on, "
          f"{long_frames} frames)\n")
    bg = Background()
    distinct = write_class_workload(work / "class", 100 if not a.quick else 30)
    rows, notes = [], []
    marks: list[int] = []
    for label, files in ((f"the spheres batch ({len(batches['spheres'])} scenes)",
                          batches["spheres"]),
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
                     *(["--quick"] if a.quick else []), *map(str, batches["shipped"])],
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
