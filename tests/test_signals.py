"""SIGINT and SIGTERM at any moment of a run's first two seconds (README, exit codes): one
line on stderr, exit code 130 or 143 and a report of what was written (an empty one when
nothing was), or — when the run was already over — exit 0 and the whole report; never a
traceback, never a death by the signal. ``--jobs 1`` and ``--jobs 2`` (its spawned worker
gets a Ctrl-C too), to the process and to its group, through the console script and
``python -m batchrender``.

The moments count from when the program has its handlers (the kernel shows them:
``SigCgt`` in ``/proc/<pid>/status``), which ``batchrender.launch`` installs before any
heavy import; so no moment depends on how fast this machine starts Python. What a run
reaches by each moment does depend on the machine, and every outcome is judged for what it
says it is."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from conftest import HANG_S, ROOT, minimal_scene

from batchrender import __version__
from bench.support.processes import has_stop_handlers

needs_proc = pytest.mark.skipif(not Path("/proc/self/status").is_file(),
                                reason="needs Linux's /proc to see the handlers")

#: 20 moments from 0 to 2 s after the handlers are in place
MOMENTS = [round(2.0 * k / 19, 3) for k in range(20)]
#: enough frames that a quiet machine is still rendering at 2 s (the test holds either way)
SIZES = [f"{640 + 32 * k}x{480 + 24 * k}" for k in range(24)]
SCRIPT = Path(sys.executable).with_name("batchrender")


@dataclass
class Outcome:
    sig: int
    moment: float
    jobs: int
    group: bool
    code: int
    stderr: str
    stdout: str
    report: dict[str, Any] | None
    handlers_s: float | None  #: from the process's start until it had its handlers

    @property
    def what(self) -> str:
        if self.report is None:
            return "no report"
        s = self.report["summary"]
        if self.code == 0:
            return f"completed {s['frames_ok']}/{s['frames']}"
        if not s["frames"]:
            return "before rendering (empty report)"
        return f"{s['frames_ok']}/{s['frames']} rendered, {s['frames_interrupted']} interrupted"


def _wait(p: subprocess.Popen[str], seconds: float) -> None:
    """Up to ``seconds`` for the process to end (it may: then nothing waits longer)."""
    with contextlib.suppress(subprocess.TimeoutExpired):
        p.wait(max(seconds, 0.0))


def _run(base: Path, scene: Path, k: int, sig: int) -> Outcome:
    moment = MOMENTS[k]
    jobs, group = 1 + k % 2, (k // 2) % 2 == 1
    out = base / f"out-{signal.Signals(sig).name}-{k}"
    cmd = ([str(SCRIPT)] if group and SCRIPT.is_file() else [sys.executable, "-m", "batchrender"])
    p = subprocess.Popen([*cmd, "-q", "--jobs", str(jobs), "--out", str(out), str(scene)],
                         cwd=base, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    t0 = time.perf_counter()
    while p.poll() is None and not (seen := has_stop_handlers(p.pid)):
        _wait(p, 0.002)
    ready = time.perf_counter()
    _wait(p, ready + moment - time.perf_counter())
    with contextlib.suppress(ProcessLookupError):
        if p.poll() is None:
            (os.killpg if group else os.kill)(p.pid, sig)
    stdout, stderr = p.communicate(timeout=600)
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(p.pid, signal.SIGKILL)  # nothing of the run's may outlive the test
    report = json.loads((out / "report.json").read_text()) if (out / "report.json").is_file() \
        else None
    return Outcome(sig, moment, jobs, group, p.returncode, stderr, stdout, report,
                   ready - t0 if seen else None)


def _broken(o: Outcome, out: Path) -> list[str]:
    """What this outcome breaks of the README's promise, if anything."""
    name = signal.Signals(o.sig).name
    why: list[str] = []
    if o.handlers_s is None:
        why.append("never had its handlers")
    if "Traceback" in o.stderr + o.stdout:
        why.append("a traceback")
    if o.code not in (0, 128 + o.sig):
        why.append(f"exit {o.code}" + (" (killed by the signal)" if o.code < 0 else ""))
    if o.report is None:
        return [*why, "no report.json"]
    s = o.report["summary"]
    if o.code == 0:  # the run was over before the signal: all of it, and no word of a signal
        if o.stderr.strip() or s["frames_ok"] != len(SIZES):
            why.append(f"exit 0 but {s['frames_ok']}/{len(SIZES)} frames, stderr {o.stderr!r}")
        return why
    lines = [ln for ln in o.stderr.splitlines() if ln.strip()]
    if len(lines) != 1 or f"interrupted by {name}" not in lines[0]:
        why.append(f"{len(lines)} lines on stderr, expected one saying 'interrupted by {name}'")
    if o.report["run"].get("interrupted") not in (name, None):  # None: stopped after it
        why.append(f"report says interrupted by {o.report['run'].get('interrupted')}")
    if s["frames_failed"] or s["frames_ok"] + s["frames_interrupted"] != s["frames"]:
        why.append(f"summary {s}")
    if s["frames"] not in (0, len(SIZES)):
        why.append(f"{s['frames']} frames in the report, expected 0 or {len(SIZES)}")
    for rec in o.report["scenes"]:
        for f in rec["frames"]:
            png = out / rec["scene"] / f"{f['size']}.png"
            if (f["status"] == "ok") != png.is_file():
                made = "written" if png.is_file() else "not written"
                why.append(f"{f['size']} is {f['status']}, its PNG {made}")
    return why


@needs_proc
@pytest.mark.gl
@pytest.mark.slow
def test_a_signal_at_any_of_20_moments_is_one_line_an_exit_code_and_a_report(
        tmp_path: Path) -> None:
    scene = tmp_path / "frames.json"
    scene.write_text(json.dumps(minimal_scene(render={"sizes": SIZES})))
    runs = [(k, sig) for k in range(len(MOMENTS)) for sig in (signal.SIGINT, signal.SIGTERM)]
    with ThreadPoolExecutor(2) as pool:  # two at a time, as the machine has cores
        outcomes = list(pool.map(lambda r: _run(tmp_path, scene, *r), runs))
    table, broken = [], []
    for o in outcomes:
        name = signal.Signals(o.sig).name
        out = tmp_path / f"out-{name}-{MOMENTS.index(o.moment)}"
        why = _broken(o, out)
        row = (f"{name:7} at {o.moment:5.3f} s, --jobs {o.jobs}, to the "
               f"{'group  ' if o.group else 'process'}: exit {o.code:3}, {o.what}")
        table.append(row + (f"  BROKEN: {'; '.join(why)}" if why else ""))
        if why:
            broken.append(f"{row}: {'; '.join(why)}\n{o.stderr[-1500:]}")
    slowest = max(o.handlers_s or 0.0 for o in outcomes)
    print("\n".join([*table, f"handlers in place within {slowest:.3f} s of the start"]))
    assert broken == [], "\n".join(broken)
    # the test is worth something only if some signals stopped a run (on any machine the
    # first moments land before the last frame)
    assert any(o.code == 128 + o.sig for o in outcomes)


def test_the_handlers_come_before_the_heavy_imports() -> None:
    """The console script's function (pyproject) holds the signals before the command line,
    numpy or pydantic is imported; ``python -m batchrender`` runs the same function."""
    assert 'batchrender = "batchrender.launch:main"' in (ROOT / "pyproject.toml").read_text()
    probe = ("import sys\n"
             "import batchrender.stop as stop\n"
             "real = stop.hold\n"
             "def hold():\n"
             "    print(sorted(m for m in sys.modules if m.split('.')[0] in "
             "('numpy', 'pydantic', 'moderngl') or m == 'batchrender.cli'), flush=True)\n"
             "    real()\n"
             "stop.hold = hold\n"
             "sys.argv = ['batchrender', '--version']\n"
             "import runpy; runpy.run_module('batchrender', run_name='__main__')\n")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                       timeout=600, check=False)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == ["[]", f"batchrender {__version__}"]


def _grade_process(tmp_path: Path) -> tuple[subprocess.Popen[str], Path]:
    """``batchrender grade`` on alice (a correct submission) and zed (one whose shader never
    finishes, under a limit it does not reach in this test), one worker: alice first."""
    subs = tmp_path / "class"
    shutil.copytree(ROOT / "tests" / "submissions" / "correct", subs / "alice")
    shutil.copytree(ROOT / "tests" / "submissions" / "endless", subs / "zed")
    out = tmp_path / "grades"
    p = subprocess.Popen([sys.executable, "-m", "batchrender", "grade", str(subs), "--out",
                          str(out), "--workers", "1", "--time-limit", "3600"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    return p, out


def _grade_stopped(p: subprocess.Popen[str], out: Path, sig: int, graded: list[str]) -> None:
    stdout, stderr = p.communicate(timeout=600)
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(p.pid, signal.SIGKILL)
    assert "Traceback" not in stdout + stderr
    assert p.returncode == 128 + sig, stderr
    (line,) = [ln for ln in stderr.splitlines() if ln.strip()]
    name = signal.Signals(sig).name
    assert f"interrupted by {name}: {len(graded)} of 2 submissions graded" in line
    rows = (out / "summary.csv").read_text().splitlines()[1:]
    assert [r.split(",")[0] for r in rows] == graded
    assert not (out / "zed").exists()  # stopped while it was graded: not reported


@needs_proc
@pytest.mark.gl
@pytest.mark.slow
def test_grade_stopped_after_a_submission_reports_it(tmp_path: Path) -> None:
    """SIGTERM once the command says alice is graded (its progress line): alice in the
    summary, zed (in progress) stopped and left out."""
    p, out = _grade_process(tmp_path)
    assert p.stdout is not None
    first = p.stdout.readline()
    assert first.startswith("[1/2] alice: 10/10"), first
    os.killpg(p.pid, signal.SIGTERM)
    _grade_stopped(p, out, signal.SIGTERM, ["alice"])


@needs_proc
@pytest.mark.gl
def test_grade_stopped_at_its_start_reports_nothing_graded(tmp_path: Path) -> None:
    p, out = _grade_process(tmp_path)
    while p.poll() is None and not has_stop_handlers(p.pid):
        _wait(p, 0.002)
    os.killpg(p.pid, signal.SIGINT)
    _grade_stopped(p, out, signal.SIGINT, [])


@pytest.mark.gl
@pytest.mark.slow
def test_a_stop_in_a_jobs_2_run_reports_every_frame_a_process_wrote(tmp_path: Path) -> None:
    """Ctrl-C (to the group) once the run says its first frame is done: the frames a spawned
    process finished as the stop came, and those it had sent ahead of the order, are in the
    report as rendered; the rest are interrupted and have no files."""
    scene = tmp_path / "frames.json"
    scene.write_text(json.dumps(minimal_scene(render={"sizes": SIZES})))
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "batchrender", "--jobs", "2", "--out", str(out),
                          str(scene)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, start_new_session=True)
    assert p.stdout is not None
    first = p.stdout.readline()
    assert first.startswith(f"[1/{len(SIZES)}] ✓"), first
    os.killpg(p.pid, signal.SIGINT)
    _, stderr = p.communicate(timeout=HANG_S)
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(p.pid, signal.SIGKILL)
    assert "Traceback" not in stderr
    assert p.returncode in (0, 130), stderr  # 0: it had finished before the signal came
    report = json.loads((out / "report.json").read_text())
    (rec,) = report["scenes"]
    statuses = {f["size"]: f["status"] for f in rec["frames"]}
    assert set(statuses.values()) <= {"ok", "interrupted"} and len(statuses) == len(SIZES)
    for size, status in statuses.items():
        written = (out / rec["scene"] / f"{size}.png").is_file()
        assert written == (status == "ok"), (size, status, written)
        assert (out / rec["scene"] / f"{size}.json").is_file() == written
    assert list(statuses.values()).count("ok") >= 1


def test_a_signal_during_python_shutdown_waits_instead_of_killing() -> None:
    """Python's shutdown puts back each signal's default action; a signal landing then,
    after the report and the exit code, ended the process silently (exit −2, seen at 24/24
    frames in the 20-moment test). After the command, both wait: here the default action
    is put back by hand and the signal sent, as the shutdown would meet it."""
    probe = ("import os, signal, sys\n"
             "from batchrender import launch\n"
             "sys.argv = ['batchrender', 'schema']\n"
             "code = launch.main()\n"
             "signal.signal(signal.SIGINT, signal.SIG_DFL)\n"
             "signal.signal(signal.SIGTERM, signal.SIG_DFL)\n"
             "os.kill(os.getpid(), signal.SIGINT)\n"
             "os.kill(os.getpid(), signal.SIGTERM)\n"
             "print('alive', code, file=sys.stderr)\n")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                       timeout=600, check=False)
    assert r.returncode == 0, (r.returncode, r.stderr)
    assert r.stderr.strip() == "alive 0"
