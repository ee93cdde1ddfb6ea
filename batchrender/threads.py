"""The one thread policy: how many rasteriser threads llvmpipe gets in each of N rendering
processes on this machine (``LP_NUM_THREADS``, read when a context is made)."""

from __future__ import annotations

import os


def lp_threads_for(processes: int) -> str:
    """``LP_NUM_THREADS`` for each of ``processes`` rendering processes: the cores shared
    out; where that is one core each, 0 — llvmpipe then rasterises in the calling thread,
    with no hand-off to a thread of its own (docs/performance.md measured 0, 1 and 2 alike
    there). A value already in the environment wins."""
    share = (os.cpu_count() or 1) // max(1, processes)
    return os.environ.get("LP_NUM_THREADS") or str(share if share > 1 else 0)
