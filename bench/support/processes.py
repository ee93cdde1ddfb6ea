"""Child processes: running one to completion with its own CPU time and peak RSS (from
wait4), the environment children get, this process's resident set size, and whether a
process has its SIGINT and SIGTERM handlers yet."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.support.workload import ROOT

#: the programs an entry point starts by path (bench/support/children/)
CHILDREN = Path(__file__).resolve().parent / "children"


@dataclass
class ChildRun:
    """A finished child process: wall time, its own CPU time and peak RSS, its stdout."""

    wall_s: float
    cpu_s: float
    peak_rss_mb: float
    stdout: str
    stderr: str
    returncode: int
    spawn_ns: int  #: time.time_ns() just before the process was started

    @property
    def cpu_pct(self) -> float:
        return 100.0 * self.cpu_s / self.wall_s if self.wall_s > 0 else 0.0

    def json(self) -> Any:
        """The last stdout line that is a JSON document (the child's summary)."""
        for line in reversed(self.stdout.splitlines()):
            if line.startswith("{"):
                return json.loads(line)
        raise RuntimeError(f"no JSON summary from child (rc={self.returncode}):\n"
                           f"{self.stdout[-2000:]}\n{self.stderr[-4000:]}")


#: every child Python caches its bytecode as an installed package does (this sandbox sets
#: PYTHONDONTWRITEBYTECODE=1, which would make each process compile every module afresh),
#: and every contender's GL driver shares one warm shader cache (batchrender's own default
#: is a cache inside its --out, which each round empties): the same for every contender;
#: set by bench.throughput to folders of its run
BYTECODE_ENV: dict[str, str] = {}


def run_child(cmd: Sequence[str], env: dict[str, str] | None = None,
              cwd: Path | None = None) -> ChildRun:
    """Run ``cmd`` to completion; rusage (CPU, peak RSS) comes from wait4 on that child."""
    full_env = {**os.environ, **BYTECODE_ENV, **(env or {})}
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        spawn_ns = time.time_ns()
        t0 = time.perf_counter()
        p = subprocess.Popen(list(cmd), stdout=out, stderr=err, env=full_env, cwd=cwd)
        _, status, ru = os.wait4(p.pid, 0)
        wall = time.perf_counter() - t0
        p.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        return ChildRun(wall, ru.ru_utime + ru.ru_stime, ru.ru_maxrss / 1024.0,
                        out.read().decode(errors="replace"), err.read().decode(errors="replace"),
                        p.returncode, spawn_ns)


def python_env() -> dict[str, str]:
    """Environment for children that import batchrender from this checkout."""
    pp = os.environ.get("PYTHONPATH", "")
    return {"PYTHONPATH": str(ROOT) + (os.pathsep + pp if pp else "")}


def rss_mb() -> float:
    """Resident set size of this process now (from /proc/self/statm)."""
    pages = int(Path("/proc/self/statm").read_text().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def has_stop_handlers(pid: int) -> bool:
    """Whether process ``pid`` catches SIGINT and SIGTERM, as Linux shows it (``SigCgt`` in
    ``/proc/<pid>/status``): Python catches SIGINT from its start, SIGTERM only once
    ``batchrender.launch`` holds both — the point a signal test counts its moments from, so
    that none depends on how fast the machine starts Python. False when it is gone."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    line = next((ln for ln in text.splitlines() if ln.startswith("SigCgt:")), "SigCgt: 0")
    want = (1 << (signal.SIGINT - 1)) | (1 << (signal.SIGTERM - 1))
    return int(line.split()[1], 16) & want == want
