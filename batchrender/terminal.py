"""What the terminal shows after a run: the failed checks, one line each, and the scenes ×
sizes table (✓, or ✗ with the measure furthest out of tolerance)."""

from __future__ import annotations

from collections.abc import Sequence

from .records import INTERRUPTED, SceneCheck, SceneRecord, checks_of
from .sizes import size_key


def cell(rec: SceneRecord, size: str, check: SceneCheck | None) -> str:
    """One table cell: ✓, ✗ with the failing measure, or – (not rendered at this size)."""
    fr = next((f for f in rec.frames if f.size == size), None)
    if fr is None:
        return "–"
    if fr.status == INTERRUPTED:
        return "– stopped"
    if fr.status != "ok":
        return "✗ render"
    fails = check.failed_at(size) if check else []
    if not fails:
        return "✓"
    worst: dict[str, float] = {}
    for f in fails:
        worst[f.measure] = max(worst.get(f.measure, 0.0), f.severity)
    measures = sorted(worst, key=lambda m: -worst[m])  # the furthest out of tolerance first
    return f"✗ {measures[0]}" + (f" +{len(measures) - 1}" if len(measures) > 1 else "")


def table(scenes: Sequence[SceneRecord]) -> str:
    """Scenes × sizes: ✓, or ✗ with the (first) failing measure."""
    sizes = sorted({f.size for rec in scenes for f in rec.frames}, key=size_key)
    rows = [["scene", *(sizes or ["frames"])]]  # no frame at all: every scene failed to load
    for rec in scenes:
        if rec.status == "failed" and not rec.frames:
            rows.append([rec.scene, *(["✗ load"] * max(len(sizes), 1))])
        else:
            rows.append([rec.scene, *(cell(rec, z, rec.check) for z in sizes)])
    width = [max(len(r[i]) for r in rows if i < len(r)) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(width[i]) for i, c in enumerate(r)).rstrip() for r in rows]
    return "\n".join([lines[0], "  ".join("─" * w for w in width), *lines[1:]])


LEGEND = ("✓ rendered, checks passed · ✗ failed: the measure furthest out of tolerance "
          "(+ how many more) · – not rendered at this size")
#: added to the legend when some frame was not rendered because the run was stopped
STOPPED = " (stopped: the run was interrupted first)"


def summary_lines(scenes: Sequence[SceneRecord], *, limit: int = 20,
                  checked: bool = True) -> list[str]:
    """The failures, one line each (at most ``limit``), then the scenes × sizes table.
    ``checked``: False when the run had ``--no-check``."""
    checks = checks_of(scenes)
    fails = [f for c in checks.values() for f in c.failures]
    lines = [f"✗ {f}" for f in fails[:limit]]
    if len(fails) > limit:
        lines.append(f"… and {len(fails) - limit} more failed checks (see report.json)")
    status = [c.status for c in checks.values()]
    alone = [s for s, c in checks.items() if len(c.sizes) >= 2 and c.measured
             and not c.compared]
    if checks:
        lines.append(
            f"checks: {status.count('passed')} scenes passed, {status.count('failed')} failed "
            f"({len(fails)} failed checks)"
            + (f", {status.count('vacuous')} with nothing to check" if "vacuous" in status
               else "")
            + (f"; no body in front of the eye at two sizes of {', '.join(alone)}"
               if alone else ""))
    elif checked:
        lines.append("checks: nothing to check (no scene rendered)")
    else:
        lines.append("checks: off (--no-check)")
    stopped = any(f.status == INTERRUPTED for rec in scenes for f in rec.frames)
    return [*lines, LEGEND + (STOPPED if stopped else ""), table(scenes)]
