"""The resolution check: every body measures the same at every frame size, and a sphere
centred in view is round.

Measures come from :mod:`batchrender.silhouettes`, tolerances from
:mod:`batchrender.tolerances`, roundness allowances from :mod:`batchrender.spheres`; why
they hold: docs/resolution-check.md. Only bodies wholly inside the frame and at least
2 px across at every size of a scene are compared (a crop or a sliver changes every
measure), and the report says why a body was left out.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from .records import ROUNDNESS, Failure, SceneCheck, SceneRecord
from .silhouettes import Silhouette
from .sizes import frame_height, size_key
from .tolerances import MEASURES, MIN_SEMI_MINOR_PX, POSITION_PX, difference, tolerance


def _labels(by_size: Mapping[str, Sequence[Silhouette]]) -> dict[int, str]:
    """Display name per node index: its name, with ``#index`` when the name repeats."""
    names: dict[int, str] = {}
    for sils in by_size.values():
        for s in sils:
            names.setdefault(s.index, s.name)
    counts: dict[str, int] = {}
    for n in names.values():
        counts[n] = counts.get(n, 0) + 1
    return {i: (n if counts[n] == 1 else f"{n}#{i}") for i, n in names.items()}


def evaluate(scene: str, by_size: Mapping[str, Sequence[Silhouette]]) -> SceneCheck:
    """Cross-size agreement of every measure for the objects inside the frame at every size,
    and roundness of centred spheres at each size where they are inside."""
    sizes = sorted(by_size, key=size_key)
    result = SceneCheck(scene, sizes)
    label = _labels(by_size)
    at = {size: {s.index: s for s in by_size[size]} for size in sizes}
    heights = {size: frame_height(size) for size in sizes}
    for index in sorted(label):
        name = label[index]
        missing = [z for z in sizes if index not in at[z]]
        cut = [z for z in sizes if index in at[z] and not at[z][index].inside]
        thin = [f"{z} ({2.0 * at[z][index].minor * heights[z]:.2g} px)" for z in sizes
                if index in at[z] and at[z][index].minor * heights[z] < MIN_SEMI_MINOR_PX]
        if missing or cut or thin:
            why = ([f"not visible at {', '.join(missing)}"] if missing else []) + (
                [f"touches the frame's edge at {', '.join(cut)}"] if cut else []) + (
                [f"too thin to measure (under {2 * MIN_SEMI_MINOR_PX:g} px across) at "
                 f"{', '.join(thin)}"] if thin else [])
            result.excluded[name] = "; ".join(why)
        elif len(sizes) >= 2:
            result.compared.append(name)
            result.agreement[name] = _agree(scene, name, [(z, heights[z], at[z][index])
                                                         for z in sizes], result.failures)
        for z in sizes:
            s = at[z].get(index)
            if s is None or s.round_slack is None or not s.inside or not s.minor > 0.0:
                continue
            tol = (POSITION_PX / heights[z] + s.round_slack) / s.minor
            ratio = s.major / s.minor
            ok = ratio - 1.0 <= tol
            result.roundness.setdefault(name, {})[z] = {"ratio": ratio, "tolerance": tol,
                                                         "ok": ok}
            if not ok:
                result.failures.append(Failure(scene, name, z, z, ROUNDNESS, ratio, 1.0, tol))
    if not sizes:
        result.note = "no measured frame"
    elif len(sizes) < 2:
        result.note = "one size only: nothing to compare across sizes"
    return result


def _agree(scene: str, name: str, frames: Sequence[tuple[str, int, Silhouette]],
           failures: list[Failure]) -> dict[str, dict[str, Any]]:
    """Compare every pair of frames on every measure; record the worst pair per measure."""
    worst: dict[str, dict[str, Any]] = {}
    for m in MEASURES:
        best_ratio = -1.0
        for i, (za, ha, a) in enumerate(frames):
            for zb, hb, b in frames[i + 1:]:
                tol = tolerance(m, a, b, ha, hb)
                va, vb = a.value(m), b.value(m)
                if tol is None:
                    if m not in worst:
                        worst[m] = {"sizes": [za, zb], "values": [va, vb], "difference": None,
                                    "tolerance": None, "ok": True,
                                    "note": "not compared: too round to have an orientation"}
                    continue
                d = difference(m, va, vb)
                ok = d <= tol
                if not ok:
                    failures.append(Failure(scene, name, za, zb, m, va, vb, tol))
                ratio = d / tol if tol > 0 else math.inf
                if ratio > best_ratio:
                    best_ratio = ratio
                    worst[m] = {"sizes": [za, zb], "values": [va, vb], "difference": d,
                                "tolerance": tol, "ok": ok}
    return worst


def compare(scene: str, by_size: Mapping[str, Sequence[Silhouette]]) -> list[Failure]:
    """Cross-size agreement (every measure, every pair of sizes, objects inside the frame at
    every size) and roundness of spheres centred in view. ``by_size``: ``"WxH"`` → that
    frame's silhouettes (:func:`measure`). Empty when everything agrees."""
    return evaluate(scene, by_size).failures


def check_scenes(scenes: Iterable[SceneRecord]) -> list[SceneCheck]:
    """Run the checks over each scene's measured frames and store them in ``rec.check``."""
    out = []
    for rec in scenes:
        if rec.status == "failed" and not rec.frames:
            rec.check = None  # never loaded: nothing was measured
            continue
        by_size: dict[str, list[Silhouette]] = {}
        unmeasured: dict[str, str] = {}
        for fr in rec.frames:
            if fr.status != "ok":
                unmeasured[fr.size] = "the frame failed to render"
            elif fr.silhouettes is None:
                unmeasured[fr.size] = "rendered without measures (--no-check)"
            else:
                by_size[fr.size] = list(fr.silhouettes)
        result = evaluate(rec.scene, by_size)
        result.unmeasured = unmeasured
        rec.check = result
        out.append(result)
    return out
