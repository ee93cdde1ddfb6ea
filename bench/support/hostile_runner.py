"""Running one hostile case and judging it against the README's promises.

Each case runs the installed CLI in a fresh folder of its own (HOME, XDG_CACHE_HOME and TMPDIR
inside it), beside a good scene or submission; the child is killed at 60 s (a hang) or past
4 GiB of resident memory, and its peak RSS comes from wait4 (which on Linux includes its
reaped descendants)."""

from __future__ import annotations

import contextlib
import json
import os
import random
import re
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bench.support import hostile_files, hostile_round2, hostile_runs
from bench.support.hostile_cases import (
    CATEGORIES,
    ROOT,
    Case,
    Plan,
    json_cases,
    minimal_scene,
    schema_cases,
    write,
)
from bench.support.processes import has_stop_handlers

#: the promises, in the table's column order
PROMISES = (
    "exit",
    "traceback",
    "message",
    "good output",
    "outside --out",
    "Mesa cache",
    "leftovers",
    "hang",
    "memory",
)
#: a hang: far beyond any case's own time (the longest, 6.3 s) on a busy machine too
TIME_LIMIT_S = 240.0
MEMORY_LIMIT_MB = 2048.0
KILL_MB = 4096.0


def cli_command() -> list[str]:
    exe = ROOT / ".venv" / "bin" / "batchrender"
    if exe.is_file():
        return [str(exe)]
    return [sys.executable, "-m", "batchrender"]


def prepare(shared: Path) -> None:
    """What cases share: the compressed bombs, and the records of a real run for `records`."""
    hostile_files.make_bombs(shared / "bombs")
    records = shared / "records"
    if not (records / "report.json").is_file():
        d = shared / "records-run"
        shutil.rmtree(d, ignore_errors=True)
        d.mkdir(parents=True)
        for name in ("bad", "good"):
            write(d / f"{name}.json", minimal_scene(render={"sizes": ["64x48", "32x24"]}))
        r = subprocess.run(
            [*cli_command(), "-q", "--out", str(records), "bad.json", "good.json"],
            cwd=d,
            capture_output=True,
            text=True,
            env=case_env(d),
        )
        if r.returncode != 0:
            raise RuntimeError(f"the records' run failed ({r.returncode}): {r.stdout}{r.stderr}")
    hostile_runs.RECORDS[:] = [records]


def all_cases() -> list[Case]:
    """The whole corpus, in category order (needs prepare() first, for the records)."""
    return [
        *json_cases(),
        *schema_cases(),
        *hostile_files.mesh_cases(),
        *hostile_files.shader_cases(),
        *hostile_runs.environment_cases(),
        *hostile_runs.records_cases(),
        *hostile_runs.grading_cases(),
        *hostile_runs.signal_cases(),
        *hostile_round2.round2_cases(),
    ]


def sample(cases: Sequence[Case], n: int, seed: int, max_cost: float | None = None) -> list[Case]:
    """n cases spread evenly over the categories present (each drawn with the seed)."""
    rng = random.Random(seed)
    by: dict[str, list[Case]] = {}
    for case in cases:
        if max_cost is None or case.cost <= max_cost:
            by.setdefault(case.category, []).append(case)
    cats = [k for k in CATEGORIES if k in by]
    picked: list[Case] = []
    share = dict.fromkeys(cats, 0)
    left = n
    while left > 0 and any(share[k] < len(by[k]) for k in cats):
        for k in cats:
            if left and share[k] < len(by[k]):
                share[k] += 1
                left -= 1
    for k in cats:
        picked += rng.sample(by[k], share[k])
    return sorted(picked, key=lambda c: (CATEGORIES.index(c.category), c.id))


@dataclass
class Result:
    id: str
    category: str
    what: str
    code: int | None
    wall_s: float
    peak_mb: float
    broken: list[str] = field(default_factory=list)
    why: list[str] = field(default_factory=list)
    output: str = ""

    def as_dict(self) -> dict[str, Any]:
        return self.__dict__.copy()


def case_env(d: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("MESA_", "XDG_"))}
    for k, sub in (("HOME", "home"), ("XDG_CACHE_HOME", "cache"), ("TMPDIR", "tmp")):
        (d / sub).mkdir(exist_ok=True)
        env[k] = str(d / sub)
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # a write into the checkout's __pycache__ shows
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


@dataclass
class Run:
    code: int | None
    wall_s: float
    peak_mb: float
    stdout: str
    stderr: str
    hung: bool
    killed_mb: bool


def group_rss_mb(pgid: int) -> float:
    total = 0
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            fields = (proc / "stat").read_text().rsplit(")", 1)[1].split()
            if int(fields[2]) == pgid:
                total += int(fields[21])
        except (OSError, IndexError, ValueError):
            continue
    return total * os.sysconf("SC_PAGE_SIZE") / 2**20


def run_cli(argv: list[str], d: Path, sig: tuple[int, float, bool] | None = None) -> Run:
    """The CLI in d: killed (its whole group) at TIME_LIMIT_S or KILL_MB; ``sig`` is sent its
    delay after the program holds SIGINT and SIGTERM (never earlier, while Python starts:
    a moment that depends on the machine's speed), to the process or to its group (as a
    terminal's Ctrl-C is)."""
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        t0 = time.perf_counter()
        p = subprocess.Popen(
            [*cli_command(), *argv],
            cwd=d,
            env=case_env(d),
            stdout=out,
            stderr=err,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
        state = {"hung": False, "mem": False}
        done = threading.Event()

        def watch() -> None:
            sent, ready = False, None
            while not done.wait(0.01 if sig and not sent else 0.1):
                now = time.perf_counter() - t0
                if sig and ready is None and has_stop_handlers(p.pid):
                    ready = now
                if sig and not sent and ready is not None and now >= ready + sig[1]:
                    sent = True
                    with contextlib.suppress(ProcessLookupError):
                        if sig[2]:
                            os.killpg(p.pid, sig[0])
                        else:
                            os.kill(p.pid, sig[0])
                if now > TIME_LIMIT_S:
                    state["hung"] = True
                elif group_rss_mb(p.pid) > KILL_MB:
                    state["mem"] = True
                else:
                    continue
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
                return

        w = threading.Thread(target=watch, daemon=True)
        w.start()
        _, status, ru = os.wait4(p.pid, 0)
        wall = time.perf_counter() - t0
        done.set()
        w.join()
        # grandchildren left behind (a grading worker): this case's own group
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(p.pid, signal.SIGKILL)
        p.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        return Run(
            p.returncode,
            wall,
            ru.ru_maxrss / 1024.0,
            out.read().decode(errors="replace"),
            err.read().decode(errors="replace"),
            state["hung"],
            state["mem"],
        )


def snapshot(d: Path, skip: Sequence[Path]) -> dict[str, tuple[Any, ...]]:
    """Every entry under d but the ``skip`` folders: type, size, mtime, link target."""
    skip_s = {str(p) for p in skip}
    snap: dict[str, tuple[Any, ...]] = {}

    def visit(folder: str) -> None:
        try:
            entries = list(os.scandir(folder))
        except OSError:
            return
        for e in entries:
            if e.path in skip_s:
                continue
            try:
                st = os.lstat(e.path)
            except OSError:
                continue
            if stat.S_ISDIR(st.st_mode):
                snap[e.path] = ("dir",)
                visit(e.path)
            elif stat.S_ISLNK(st.st_mode):
                snap[e.path] = ("link", str(Path(e.path).readlink()))
            else:
                snap[e.path] = ("file", st.st_size, st.st_mtime_ns, stat.S_IFMT(st.st_mode))

    visit(str(d))
    return snap


STALE = re.compile(r"^\..+\.[0-9a-f]{12}\.tmp$")
TEMP = re.compile(r"(\.tmp$|\.tmp\.|~$|\.partial$)")


def leftovers(out: Path, before: dict[str, tuple[Any, ...]]) -> list[str]:
    """New or changed files under out that are temp files or not whole (PNG, JSON)."""
    bad: list[str] = []
    if not out.is_dir() or out.is_symlink():
        return bad
    now = snapshot(out, [])
    for path, info in now.items():
        name = Path(path).name
        if info[0] == "file" and STALE.match(name):  # a run's own temp file, even one left
            bad.append(f"temp file {path}")  # by an earlier run
            continue
        if before.get(path) == info or info[0] != "file" or info[3] != stat.S_IFREG:
            continue
        if TEMP.search(name):
            bad.append(f"temp file {path}")
        elif name.endswith(".png"):
            data = Path(path).read_bytes()
            if not (data.startswith(b"\x89PNG") and data[-12:-4] == b"\0\0\0\0IEND"):
                bad.append(f"partial PNG {path}")
        elif name.endswith(".json"):
            try:
                json.loads(Path(path).read_text())
            except (ValueError, UnicodeDecodeError):
                bad.append(f"partial JSON {path}")
    return bad


USAGE_BLOCK = re.compile(r"^(usage: |\s{2,}\S)")


def message_lines(text: str) -> list[str]:
    """stderr without argparse's usage block and blank lines."""
    return [ln for ln in text.splitlines() if ln.strip() and not USAGE_BLOCK.match(ln)]


def run_case(case: Case, seed: int, keep: Path | None = None) -> Result:
    rng = random.Random(f"{seed}:{case.id}")
    base = Path(tempfile.mkdtemp(prefix=f"hostile-{case.id}-"))
    d = base / "case"
    d.mkdir()
    try:
        write(d / "good.json", minimal_scene())
        case_env(d)  # its HOME, cache and temp folders exist before the snapshot
        try:
            plan = case.build(d, rng)
        except Exception as e:  # the harness's own bug: reported as such, the others go on
            r = Result(case.id, case.category, case.what, None, 0.0, 0.0)
            broke(r, "harness", f"the case could not be set up: {type(e).__name__}: {e}"[:300])
            return r
        out = d if plan.out in ("", ".") else d / plan.out
        skip = [out, *(d / e for e in plan.exempt)]
        before = snapshot(d, skip)
        out_before = snapshot(out, []) if out.is_dir() and not out.is_symlink() else {}
        run = run_cli(plan.argv, d, plan.signal)
        result = Result(
            case.id,
            case.category,
            case.what,
            run.code,
            run.wall_s,
            run.peak_mb,
            output=(run.stdout + run.stderr)[:4000],
        )
        judge(result, plan, run, d, out, out_before)
        if plan.rerun and not run.hung:
            again = run_cli(plan.argv, d)
            result.output += "\n--- rerun ---\n" + (again.stdout + again.stderr)[:2000]
            if again.code != 0:
                broke(result, "exit", f"the rerun exited {again.code}, expected 0")
            if "Traceback" in again.stdout + again.stderr:
                broke(result, "traceback", "a traceback in the rerun")
            if again.hung:
                broke(result, "hang", f"the rerun took over {TIME_LIMIT_S:.0f} s")
            good_output(result, plan, d, out)
        if plan.rerun or not plan.signal:
            for what in leftovers(out, out_before):
                broke(result, "leftovers", what)
        after = snapshot(d, skip)
        changed = sorted(set(before.items()) ^ set(after.items()))
        outside = sorted({p for p, _ in changed})
        mesa = [p for p in outside if "mesa_shader_cache" in p]
        if mesa and out != d:
            broke(
                result, "Mesa cache", f"Mesa's shader cache written: {os.path.relpath(mesa[0], d)}"
            )
        outside = [
            p
            for p in outside
            if "mesa_shader_cache" not in p and not p.endswith(("/cache", "/home/.cache"))
        ]
        if outside and out != d:  # --out '' is the case folder itself: nothing is outside
            broke(
                result,
                "outside --out",
                "written outside --out: " + ", ".join(os.path.relpath(p, d) for p in outside[:5]),
            )
        return result
    finally:
        if keep is not None:
            shutil.copytree(
                base,
                keep / case.id,
                symlinks=True,
                dirs_exist_ok=True,
                ignore_dangling_symlinks=True,
                copy_function=copy_small,
            )
        make_removable(base)
        shutil.rmtree(base, ignore_errors=True)


def copy_small(src: str, dst: str) -> None:
    """--keep copies regular files under 50 MB (not FIFOs, not the sparse giants)."""
    st = os.lstat(src)
    if stat.S_ISREG(st.st_mode) and st.st_size < 50 << 20:
        shutil.copy2(src, dst)


def make_removable(base: Path) -> None:
    for root, dirs, _ in os.walk(base):
        for x in dirs:
            p = Path(root) / x
            if not p.is_symlink():
                with contextlib.suppress(OSError):
                    p.chmod(0o700)


def broke(r: Result, promise: str, why: str) -> None:
    if promise not in r.broken:
        r.broken.append(promise)
    r.why.append(f"{promise}: {why}")


def report_entry(out: Path, bad: str | None) -> tuple[dict[str, Any] | None, dict[str, Any] | None]:
    """(the run's report, the bad scene's entry in it)."""
    try:
        report = json.loads((out / "report.json").read_text())
    except (OSError, ValueError):
        return None, None
    if bad is None:
        return report, None
    for s in report.get("scenes", []):
        f = str(s.get("file", ""))
        if bad and (
            f == bad or f.endswith("/" + bad) or Path(f).name == Path(bad).name
        ):
            return report, s
    return report, None


def good_output(r: Result, plan: Plan, d: Path, out: Path) -> None:
    if not plan.good:
        return
    if plan.kind == "grade":
        rep = out / "correct" / "report.json"
        try:
            g = json.loads(rep.read_text())
            if g["score"] != g["max"]:
                broke(
                    r,
                    "good output",
                    f"the good submission scored {g['score']} of {g['max']}: "
                    + "; ".join(
                        f"{f.get('code')}: {f.get('message')}" for f in g.get("findings", [])
                    )[:300],
                )
        except (OSError, ValueError, KeyError):
            broke(r, "good output", f"no {rep.relative_to(d)}")
        return
    report, _ = report_entry(out, None)
    if report is None:
        broke(r, "good output", "no readable report.json")
        return
    goods = [s for s in report.get("scenes", []) if s.get("file") == "good.json"]
    # its frame, wherever the report says it went (a folder renamed after a collision)
    frames = [f for s in goods for f in s.get("frames", []) if f.get("size") == "64x48"]
    png = out / str(frames[0].get("png") or "good/64x48.png") if frames else out / "good/64x48.png"
    if not png.is_file():
        broke(r, "good output", f"no {png.relative_to(d) if png.is_relative_to(d) else png}")
    if not goods:
        broke(r, "good output", "good.json is not in report.json")
    elif goods[0].get("status") != "ok" or (goods[0].get("check") or {}).get("status") != "passed":
        broke(
            r,
            "good output",
            f"good.json: status {goods[0].get('status')}, "
            f"check {(goods[0].get('check') or {}).get('status')}",
        )


def ancestors(path: str) -> list[str]:
    """A JSON path and up to four of its ancestors (an error may name the step, or the list
    of steps, a wrong value sits in: a singular matrix entry is the transform's fault)."""
    out = [path]
    for _ in range(4):
        cut = max(path.rfind("."), path.rfind("["))
        if cut <= 0:
            break
        path = path[:cut]
        out.append(path)
    return out


def names_ok(text: str, plan: Plan) -> bool:
    return not plan.names or any(n in text for n in plan.names)


def judge(
    r: Result, plan: Plan, run: Run, d: Path, out: Path, out_before: dict[str, tuple[Any, ...]]
) -> None:
    if run.hung:
        broke(r, "hang", f"killed after {TIME_LIMIT_S:.0f} s")
        return
    if run.killed_mb or run.peak_mb > MEMORY_LIMIT_MB:
        broke(
            r,
            "memory",
            f"peak RSS {run.peak_mb:.0f} MB"
            + (f" (killed past {KILL_MB:.0f} MB)" if run.killed_mb else ""),
        )
    if run.code not in plan.codes:
        broke(r, "exit", f"exit {run.code}, expected {sorted(plan.codes)}")
    if "Traceback" in run.stdout + run.stderr:
        broke(r, "traceback", "a traceback in the output")
    if plan.signal:
        if run.code not in (0, -signal.SIGKILL):
            lines = message_lines(run.stderr)
            if len(lines) != 1 or "interrupted" not in lines[0]:
                broke(
                    r, "message", f"{len(lines)} lines on stderr, expected one saying 'interrupted'"
                )
            if report_entry(out, None)[0] is None:
                broke(r, "good output", "no report.json after the signal")
        return
    text_lines: list[str] = []
    if plan.kind == "usage":
        lines = message_lines(run.stderr)
        # one line; a list of problems (an invalid rubric) may be several, each naming the file
        if run.code != 0 and (
            not lines
            or not all(names_ok(ln, plan) for ln in lines)
            or (len(lines) > 1 and not plan.names)
        ):
            broke(
                r,
                "message",
                f"{len(lines)} lines on stderr, expected one naming "
                f"{' or '.join(plan.names) or 'the problem'}",
            )
        text_lines = lines
    elif plan.kind == "render":
        report, entry = report_entry(out, plan.bad)
        err_lines = message_lines(run.stderr)
        if len(err_lines) > plan.lines:
            broke(r, "message", f"{len(err_lines)} lines on stderr")
        if entry is not None and entry.get("status") != "ok":
            errors = [entry.get("error") or ""] + [
                f.get("error") or "" for f in entry.get("frames", []) if f.get("status") == "failed"
            ]
            errors = [e for e in errors if e]  # none: only the check failed (judged as such)
            for e in errors[:1]:
                # several lines (a compiler log, a list of problems): each names the file
                lines = e.splitlines() or [""]
                if (
                    not all(names_ok(ln, plan) for ln in lines)
                    or (plan.paths and not any(a in e for p in plan.paths for a in ancestors(p)))
                ):
                    broke(
                        r,
                        "message",
                        f"the error {e[:300]!r} is not one line naming "
                        f"{' or '.join(plan.names)}"
                        + (f" and {' or '.join(plan.paths)}" if plan.paths else ""),
                    )
            text_lines = errors
        elif entry is None and plan.bad and run.code not in (0, None) and report is not None:
            failed = [ln for ln in run.stdout.splitlines() if ln.startswith("failed:")]
            if len(failed) != 1 or not names_ok(failed[0], plan):
                broke(r, "message", "the bad input is not in report.json and no one line names it")
    elif plan.kind == "check":
        lines = message_lines(run.stderr)
        if len(lines) > 1 or (lines and not names_ok(lines[0], plan)):
            broke(
                r,
                "message",
                f"{len(lines)} lines on stderr, expected at most one naming {plan.names[0]}",
            )
        text_lines = lines
        report, entry = report_entry(out, None)
        if report is not None:
            goods = [s for s in report.get("scenes", []) if s.get("scene") == "good"]
            if not goods or (goods[0].get("check") or {}).get("status") != "passed":
                broke(r, "good output", "the good scene's check did not pass")
        else:
            broke(r, "good output", "no readable report.json")
    elif plan.kind == "grade" and plan.bad:
        rep = out / plan.bad / "report.json"
        folders = [p for p in out.iterdir() if p.is_dir()] if out.is_dir() else []
        found = [
            p / "report.json"
            for p in folders
            if p.name != "correct" and (p / "report.json").is_file()
        ]
        if plan.bad.startswith("."):
            if "skipped" not in run.stdout + run.stderr:
                broke(r, "message", "a folder starting with '.' skipped without a word")
        elif not rep.is_file() and not found:
            broke(r, "good output", f"no report for the student {plan.bad!r}")
        else:
            g = json.loads((rep if rep.is_file() else found[0]).read_text())
            findings = g.get("findings", []) + [
                f for i in g.get("items", []) for f in i.get("findings", [])
            ]
            codes = {f.get("code") for f in findings}
            msgs = [str(f.get("message", "")) for f in findings]
            if "internal_error" in codes:
                broke(
                    r,
                    "message",
                    "an internal_error finding: "
                    + next(
                        m
                        for f, m in zip(findings, msgs, strict=True)
                        if f.get("code") == "internal_error"
                    )[:300],
                )
            if any("\n" in m for m in msgs):
                broke(r, "message", "a finding's message is more than one line")
            if plan.findings and not codes & plan.findings:
                broke(
                    r,
                    "message",
                    f"findings {sorted(c for c in codes if c)}, expected one of "
                    f"{sorted(plan.findings)}",
                )
            elif (
                plan.names
                and plan.findings
                and not any(
                    any(n in m for n in plan.names)
                    for f, m in zip(findings, msgs, strict=True)
                    if f.get("code") in plan.findings
                )
            ):
                broke(r, "message", f"no finding names {' or '.join(plan.names)}")
            text_lines = msgs
    if any("internal error" in t for t in text_lines):
        broke(
            r,
            "message",
            "an internal error: " + next(t for t in text_lines if "internal error" in t)[:300],
        )
    if not plan.rerun:
        good_output(r, plan, d, out)
