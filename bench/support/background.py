"""Other processes' CPU while a benchmark runs (the machine's cores are shared): waiting
for a quiet machine, and timing rounds that keep only those run while it was quiet. Used
by every benchmark."""

from __future__ import annotations

import os
import resource
import statistics
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Protocol, TypeVar


def busy_cpu_s() -> float:
    """CPU seconds all processes on this machine have used since boot (/proc/stat)."""
    fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]
    user, nice, system, _idle, _iowait, irq, softirq, steal = map(int, fields[:8])
    return (user + nice + system + irq + softirq + steal) / os.sysconf("SC_CLK_TCK")


def own_cpu_s() -> float:
    """CPU seconds of this process and its waited-for children."""
    return sum(ru.ru_utime + ru.ru_stime for ru in (resource.getrusage(resource.RUSAGE_SELF),
                                                   resource.getrusage(resource.RUSAGE_CHILDREN)))


class Background:
    """Share of one core that *other* processes used since this was made."""

    def __init__(self) -> None:
        self.t, self.busy, self.own = time.perf_counter(), busy_cpu_s(), own_cpu_s()

    def percent(self) -> float:
        wall = time.perf_counter() - self.t
        others = max(0.0, (busy_cpu_s() - self.busy) - (own_cpu_s() - self.own))
        return 100.0 * others / wall if wall > 0 else 0.0

    def line(self, during: str = "while timing") -> str:
        pct = self.percent()
        state = "quiet" if pct < 10 else "DISTURBED: other processes competed for the cores"
        return f"background load {during}: {pct:.0f} % of one core ({state})"


def wait_quiet(limit_s: float) -> str:
    """Wait up to ``limit_s`` until other processes use < 10 % of a core for 5 s."""
    deadline = time.perf_counter() + limit_s
    while time.perf_counter() < deadline:
        b = Background()
        time.sleep(5)
        if b.percent() < 10:
            return "quiet"
    return f"still busy after waiting {limit_s:.0f} s; measuring anyway"


T = TypeVar("T")


def quiet_rounds(run_round: Callable[[], T], wanted: int, limit: float = 10.0,
                 max_rounds: int | None = None) -> tuple[list[T], str]:
    """Run timing rounds until ``wanted`` of them ran while other processes used less than
    ``limit`` % of a core (at most ``max_rounds``, default 4 × wanted); the disturbed ones
    are discarded. Returns the kept rounds' results and a line saying what happened; when
    too few rounds were quiet, every round is kept and the line says DISTURBED."""
    limit_rounds = max_rounds or 4 * wanted
    results: list[tuple[T, float]] = []
    for _ in range(limit_rounds):
        b = Background()
        out = run_round()
        results.append((out, b.percent()))
        if sum(p < limit for _, p in results) >= wanted:
            break
    quiet = [(r, p) for r, p in results if p < limit]
    if len(quiet) >= wanted:
        dropped = len(results) - len(quiet)
        mean_bg = sum(p for _, p in quiet) / len(quiet)
        return [r for r, _ in quiet], (
            f"{len(quiet)} quiet rounds kept, {dropped} disturbed ones discarded (other "
            f"processes above {limit:g} % of a core); background in the kept rounds "
            f"{mean_bg:.0f} % of a core")
    mean_bg = sum(p for _, p in results) / len(results)
    return [r for r, _ in results], (
        f"DISTURBED: only {len(quiet)} of {len(results)} rounds were quiet; all kept, "
        f"background {mean_bg:.0f} % of a core")


class _Renders(Protocol):
    def render(self, width: int, height: int) -> Any: ...  # a Frame: .draw_ms


def frame_medians(renderers: Mapping[str, _Renders], width: int, height: int, wanted: int,
                  warmup: int = 2) -> tuple[dict[str, tuple[float, float]], str]:
    """Each renderer's median frame at ``width`` × ``height``: (draw ms, whole frame ms by
    the wall clock), over ``wanted`` quiet rounds (:func:`quiet_rounds`), each round one
    frame of every renderer in turn (interleaved: the machine's drift hits them alike),
    after ``warmup`` frames each. Also the line saying how quiet the rounds were."""
    for r in renderers.values():
        for _ in range(warmup):
            r.render(width, height)

    def one_round() -> dict[str, tuple[float, float]]:
        out = {}
        for k, r in renderers.items():
            t0 = time.perf_counter()
            f = r.render(width, height)
            out[k] = (f.draw_ms, (time.perf_counter() - t0) * 1e3)
        return out

    rounds, note = quiet_rounds(one_round, wanted)
    return {k: (statistics.median(r[k][0] for r in rounds),
                statistics.median(r[k][1] for r in rounds)) for k in renderers}, note
