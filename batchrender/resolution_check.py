"""The resolution check: in every frame, every body was drawn where the geometry puts it
(:mod:`batchrender.frame_check`, per frame, so one size alone is checked too); across a
scene's sizes, every body's extent is the same in units of the frame height — the picture a
user reads ("this body is the same shape at every size"), drawn from the same measures.

Frames of one scene are compared only when they show one version of it (the resolved
scene's digest in every record); stale frames in an output folder are refused, named.
Why it holds: docs/resolution-check.md.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from .frame_check import BodyMeasure
from .pixel_check import PixelSpots
from .records import EXTENT, INTERRUPTED, PIXEL, POSITION, Failure, SceneCheck, SceneRecord
from .sizes import frame_height, size_key

EDGES = ("x0", "y0", "x1", "y1")


def _labels(by_size: Mapping[str, Sequence[BodyMeasure]]) -> dict[int, str]:
    """Display name per node index: its name, with ``#index`` when the name repeats."""
    names: dict[int, str] = {}
    for bodies in by_size.values():
        for b in bodies:
            names.setdefault(b.index, b.name)
    counts: dict[str, int] = {}
    for n in names.values():
        counts[n] = counts.get(n, 0) + 1
    return {i: (n if counts[n] == 1 else f"{n}#{i}") for i, n in names.items()}


def evaluate(scene: str, by_size: Mapping[str, Sequence[BodyMeasure]],
             spots: Mapping[str, PixelSpots] | None = None) -> SceneCheck:
    """The check over one scene's measured frames (``"WxH"`` → that frame's measures), and
    their pixel spot checks (``"WxH"`` → :class:`PixelSpots`) when given."""
    sizes = sorted(by_size, key=size_key)
    result = SceneCheck(scene, sizes)
    label = _labels(by_size)
    at = {z: {b.index: b for b in by_size[z]} for z in sizes}
    for index in sorted(label):
        name = label[index]
        frames = [(z, at[z][index]) for z in sizes if index in at[z]]
        for z, b in frames:
            if b.vertices == 0 and b.ok:
                continue
            result.positions.setdefault(name, {})[z] = {
                "error_px": b.error_px, "slack_px": b.slack_px, "worst": b.worst, "ok": b.ok}
            if not b.ok and b.drawn_at is None:  # not a distance: the note says what
                result.failures.append(Failure(scene, name, z, z, POSITION, 0.0, 0.0, 0.0,
                                               reason=b.note or "not drawn"))
            elif not b.ok:
                drawn = b.drawn_at
                where = (f"vertex drawn at ({drawn[0]:.2f}, {drawn[1]:.2f}), "
                         f"expected at ({b.expected_at[0]:.2f}, {b.expected_at[1]:.2f}) px "
                         "from the bottom-left corner"
                         if drawn is not None and b.expected_at is not None else b.note)
                result.failures.append(Failure(scene, name, z, z, POSITION, b.error_px, 0.0,
                                               b.slack_px, where))
        if name in result.positions:
            result.measured.append(name)
        else:
            notes = sorted({b.note for _, b in frames if b.note}) or ["not measured"]
            result.excluded[name] = "; ".join(notes)
        with_extent = [(z, b) for z, b in frames if b.extent is not None and b.ok]
        if len(with_extent) >= 2:
            result.compared.append(name)
            result.agreement[name] = _agree(scene, name, with_extent, result.failures)
    for z, sp in sorted((spots or {}).items(), key=lambda kv: size_key(kv[0])):
        result.spots[z] = {"cast": sp.cast, "judged": sp.judged, "wrong": sp.wrong}
        if sp.wrong:
            result.failures.extend(_pixel_failures(scene, z, sp, label))
    if not sizes:
        result.note = "no measured frame"
    elif not result.measured:
        result.note = "no body was measured at any size"
    return result


def _pixel_failures(scene: str, size: str, sp: PixelSpots,
                    label: Mapping[int, str]) -> list[Failure]:
    """One failure per body a wrong pixel should have shown (the background's under its
    own name), naming its first such pixel, the body expected and the one found."""
    def name(i: int) -> str:
        return "the background" if i == -1 else label.get(i, f"a fragment of no body (id {i})")

    out: dict[int, Failure] = {}
    for m in sp.misses:
        if m.expected not in out:
            out[m.expected] = Failure(
                scene, label.get(m.expected, "background"), size, size, PIXEL,
                float(sp.wrong), float(sp.judged), 0.0,
                reason=(f"pixel ({m.x}, {m.y}) from the top-left shows {name(m.found)}; the "
                        f"ray cast puts {name(m.expected)} there ({sp.wrong} of {sp.judged} "
                        "judged pixels wrong)"))
    return list(out.values())


def _agree(scene: str, name: str, frames: Sequence[tuple[str, BodyMeasure]],
           failures: list[Failure]) -> dict[str, dict[str, Any]]:
    """Every pair of sizes on every edge of the extent; the worst pair per edge. Each
    drawn vertex is within its allowance of the exact position, whose extent in units of H
    is the same at every size, so an edge moves by at most the largest allowance among the
    extent's vertices: two frames differ by at most the sum."""
    worst: dict[str, dict[str, Any]] = {}
    n = len(frames)
    # each frame's allowance in units of H, once (the pairs below are n²/2: one row of
    # them at a time in numpy, the same float64 operations in the same order of pairs)
    slack = np.array([b.extent_slack_px / frame_height(z) for z, b in frames])
    extents = np.array([b.extent for _, b in frames], dtype=np.float64).reshape(n, 4)
    for e, edge in enumerate(EDGES):
        best = -1.0
        v = extents[:, e]
        for i in range(n - 1):
            tol = slack[i] + slack[i + 1:]
            d = np.abs(v[i] - v[i + 1:])
            bad = ~(d <= tol)
            for jj in np.flatnonzero(bad):
                j = i + 1 + int(jj)
                failures.append(Failure(scene, name, frames[i][0], frames[j][0], EXTENT,
                                        float(v[i]), float(v[j]),
                                        float(slack[i] + slack[j]), edge))
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(tol > 0, d / tol, np.where(d > 0, math.inf, 0.0))
            k = int(np.argmax(ratio))  # the first of the row's largest, as pairs go
            if ratio[k] > best:
                best = float(ratio[k])
                worst[edge] = {"sizes": [frames[i][0], frames[i + 1 + k][0]],
                               "values": [float(v[i]), float(v[i + 1 + k])],
                               "difference": float(d[k]), "tolerance": float(tol[k]),
                               "ok": bool(d[k] <= tol[k])}
    return worst


def check_scenes(scenes: Iterable[SceneRecord]) -> list[SceneCheck]:
    """Run the check over each scene's measured frames and store it in ``rec.check``. A
    scene whose frames show different versions of it (stale frames left in a folder) is
    not checked: it fails, naming the files and the versions."""
    out = []
    for rec in scenes:
        if rec.status == "failed" and not rec.frames:
            rec.check = None  # never loaded: nothing was measured
            continue
        stale = _versions(rec)
        if stale:
            rec.check = None
            rec.status, rec.error = "failed", stale
            continue
        by_size: dict[str, list[BodyMeasure]] = {}
        spots: dict[str, PixelSpots] = {}
        unmeasured: dict[str, str] = {}
        for fr in rec.frames:
            if fr.status == INTERRUPTED:
                unmeasured[fr.size] = "not rendered: the run was interrupted first"
            elif fr.status != "ok":
                unmeasured[fr.size] = "the frame failed to render"
            elif fr.bodies is None:
                unmeasured[fr.size] = "rendered without measures (--no-check)"
            else:
                by_size[fr.size] = list(fr.bodies)
                if fr.pixels is not None:
                    spots[fr.size] = fr.pixels
        result = evaluate(rec.scene, by_size, spots)
        result.unmeasured = unmeasured
        result.digest = next((f.scene_digest for f in rec.frames if f.scene_digest), None)
        rec.check = result
        out.append(result)
    return out


def _versions(rec: SceneRecord) -> str | None:
    """Why the frames of ``rec`` cannot be compared (two versions of the scene), or None."""
    seen: dict[str, str] = {}
    for fr in rec.frames:
        if fr.status == "ok" and fr.scene_digest is not None:
            seen.setdefault(fr.scene_digest, fr.size)
    if rec.digest is not None and seen and rec.digest not in seen:
        size, version = next((z, v) for v, z in seen.items())
        return (f"{rec.scene}/{size}.json shows version {version} of the scene, but "
                f"{rec.scene}/scene.json is version {rec.digest}: stale frames from an "
                "earlier run; render into an empty folder or delete them")
    if len(seen) > 1:
        (va, za), (vb, zb) = list(seen.items())[:2]
        return (f"{rec.scene}/{za}.json shows version {va} of the scene and "
                f"{rec.scene}/{zb}.json version {vb}: frames of different runs cannot be "
                "compared; render into an empty folder or delete the stale ones")
    return None
