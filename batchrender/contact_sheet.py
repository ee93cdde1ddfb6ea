"""``out/index.html``: the contact sheet. One row per scene, one thumbnail per size.

The page is a single self-contained file: inline CSS, no script, no fonts or anything else
from a network, and relative links to the PNGs next to it, so it opens from disk (or from a
downloaded CI artifact) with no server. Failed checks are marked in place: a numbered box
over the failing object's bounding box on the thumbnail of each size involved (one number
per object, the same on every thumbnail of the scene), and under the thumbnail that number
with each failed measure, both values and the tolerance.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from pathlib import Path
from urllib.parse import quote

from .frame_check import BodyMeasure
from .output import atomic_write
from .printable import encoded
from .records import (
    INTERRUPTED,
    POSITION,
    Failure,
    FrameRecord,
    SceneCheck,
    SceneRecord,
    checks_of,
)
from .sizes import size_key, split_size

#: thumbnails fit inside this box (CSS pixels), keeping the frame's aspect
THUMB_W, THUMB_H = 240, 150

CSS = """
body { font: 14px/1.4 system-ui, sans-serif; margin: 1.5em; color: #1d1d1f; background: #f6f6f8; }
h1 { font-size: 1.4em; margin: 0 0 .2em; }
.summary { color: #555; margin: 0 0 1.2em; }
.scene { background: #fff; border: 1px solid #ddd; border-radius: 6px; padding: .8em 1em;
         margin: 0 0 1em; }
.scene h2 { font-size: 1.1em; margin: 0; display: flex; gap: .6em; align-items: baseline; }
.file { color: #777; font-size: .85em; margin: 0 0 .6em; }
.status { font-size: .75em; padding: .1em .5em; border-radius: 1em; background: #e3f3e3;
          color: #1a6b1a; }
.status.failed, .status.load-failed { background: #fbe3e3; color: #a11; }
.status.vacuous, .status.unchecked, .status.interrupted { background: #eee; color: #555; }
.frames { display: flex; flex-wrap: wrap; gap: 1em; align-items: flex-start; }
.frame { margin: 0; max-width: 300px; }
.thumb { position: relative; background: #000; outline: 1px solid #ccc; }
.thumb img { display: block; width: 100%; height: 100%; }
.thumb.failed { outline: 3px solid #d22; }
.mark { position: absolute; border: 2px solid #ff2d2d; box-sizing: border-box;
        min-width: 6px; min-height: 6px; }
.mark span { position: absolute; top: -2px; left: -2px; transform: translateY(-100%);
             background: #ff2d2d; color: #fff; font: bold 11px/1.3 system-ui, sans-serif;
             padding: 0 4px; border-radius: 3px 3px 3px 0; white-space: nowrap; }
figcaption { font-size: .85em; margin-top: .3em; }
.ok { color: #1a6b1a; } .bad { color: #b11; }
.placeholder { display: flex; align-items: center; justify-content: center; color: #fff;
               background: #a11; font-size: .8em; padding: .3em; text-align: center; }
.placeholder.stopped { background: #777; }
ol.failures { margin: .3em 0 0; padding-left: 1.6em; font-size: .8em; color: #a11; }
.notes { font-size: .8em; color: #555; margin: .6em 0 0; }
pre { white-space: pre-wrap; font-size: .85em; color: #a11; margin: .3em 0 0; }
"""


def thumb_size(width: int, height: int) -> tuple[int, int]:
    """CSS size of a frame's thumbnail: inside THUMB_W × THUMB_H, at least 8 px a side."""
    s = min(THUMB_W / width, THUMB_H / height)
    return max(8, round(width * s)), max(8, round(height * s))


def _mark(obj: str, number: int, fails: Sequence[Failure], rec: SceneRecord, size: str) -> str:
    """A numbered box over the failing object's bbox in the frame ``size`` (percentages)."""
    fr = _frame(rec, size)
    body = next((b for b in (fr.bodies or []) if _label_matches(b, obj)), None) \
        if fr else None
    if body is None or body.extent is None:
        return ""
    w, h = split_size(size)
    half_w = w / (2 * h)  # the frame spans x ∈ [−W/2H, W/2H], y ∈ [−½, ½] (units of H)
    x0, y0, x1, y1 = body.extent
    x0, x1 = max(x0, -half_w), min(x1, half_w)  # the part inside the frame
    y0, y1 = max(y0, -0.5), min(y1, 0.5)
    if x1 <= x0 or y1 <= y0:
        return ""
    left, top = (x0 + half_w) / (2 * half_w), 0.5 - y1
    wide, tall = (x1 - x0) / (2 * half_w), y1 - y0
    title = html.escape("\n".join(str(f) for f in fails), quote=True)
    return (f'<div class="mark" data-object="{html.escape(obj, quote=True)}" title="{title}" '
            f'style="left:{100 * left:.2f}%;top:{100 * top:.2f}%;width:{100 * wide:.2f}%;'
            f'height:{100 * tall:.2f}%"><span>{number}</span></div>')


def _label_matches(body: BodyMeasure, label: str) -> bool:
    return label in (body.name, f"{body.name}#{body.index}")


def _frame(rec: SceneRecord, size: str) -> FrameRecord | None:
    return next((f for f in rec.frames if f.size == size), None)


def _measure_text(f: Failure, size: str) -> str:
    """One failed measure as seen from the frame ``size``: its value, the other's, the bound."""
    if f.reason:
        return f.reason
    if f.measure == POSITION:
        return (f"drawn {f.value_a:.3g} px from where the geometry puts it (allowed "
                f"{f.tolerance:.2g} px)" + (f": {f.detail}" if f.detail else ""))
    here_first = f.size_a == size
    mine, other = (f.value_a, f.value_b) if here_first else (f.value_b, f.value_a)
    return (f"extent {f.detail} {mine:.5g} vs {other:.5g} at "
            f"{f.size_b if here_first else f.size_a} (|Δ| {abs(mine - other):.3g} > "
            f"{f.tolerance:.3g})")


def _by_object(fails: Sequence[Failure]) -> dict[str, list[Failure]]:
    out: dict[str, list[Failure]] = {}
    for f in fails:
        out.setdefault(f.object, []).append(f)
    return out


def _scene_status(rec: SceneRecord, check: SceneCheck | None) -> str:
    if rec.status == "failed" and not rec.frames:
        return "load-failed"
    if rec.status == INTERRUPTED:
        return INTERRUPTED
    if check is None:
        return "failed" if rec.status != "ok" else "unchecked"
    if rec.status != "ok":
        return "failed"
    return check.status


def _scene_html(rec: SceneRecord, check: SceneCheck | None) -> str:
    status = _scene_status(rec, check)
    # one number per failing object, the same on every thumbnail of the scene
    number = {obj: n for n, obj in enumerate(_by_object(check.failures if check else []), 1)}
    parts = [f'<section class="scene" id="scene-{html.escape(rec.scene, quote=True)}" '
             f'data-scene="{html.escape(rec.scene, quote=True)}" data-status="{status}">',
             f"<h2>{html.escape(rec.scene)} <span class=\"status {status}\">"
             f"{status.replace('-', ' ')}</span></h2>",
             f'<p class="file">{html.escape(rec.file)}</p>']
    if status == "load-failed":
        parts.append(f"<pre>{html.escape(rec.error or '')}</pre></section>")
        return "\n".join(parts)
    parts.append('<div class="frames">')
    for fr in sorted(rec.frames, key=lambda f: size_key(f.size)):
        w, h = split_size(fr.size)
        tw, th = thumb_size(w, h)
        fails = check.failed_at(fr.size) if check else []
        objects = _by_object(fails)
        failed = bool(fails) or fr.status != "ok"
        parts.append(f'<figure class="frame" data-size="{fr.size}" '
                     f'data-failures="{len(fails)}">')
        style = f"width:{tw}px;height:{th}px"
        if fr.status == "ok" and fr.png:
            src = html.escape(quote(fr.png), quote=True)
            marks = "".join(_mark(o, number[o], fs, rec, fr.size) for o, fs in objects.items())
            parts.append(f'<div class="thumb{" failed" if failed else ""}" style="{style}">'
                         f'<a href="{src}"><img src="{src}" alt="{html.escape(rec.scene)} '
                         f'at {fr.size}" width="{tw}" height="{th}"></a>{marks}</div>')
        else:
            err = html.escape((fr.error or "not rendered").splitlines()[0][:160])
            kind = "stopped" if fr.status == INTERRUPTED else "failed"  # grey, not red
            parts.append(f'<div class="thumb {kind} placeholder" style="{style}">{err}</div>')
        if fr.status == INTERRUPTED:
            caption = "– not rendered (the run was interrupted)"
        elif fr.status != "ok":
            caption = '<span class="bad">✗ render failed</span>'
        elif fails:
            caption = (f'<span class="bad">✗ {len(fails)} failed check'
                       f'{"s" if len(fails) > 1 else ""}</span>')
        elif fr.bodies is None:
            caption = '<span class="ok">✓ rendered</span> (not checked)'
        else:
            caption = '<span class="ok">✓</span>'
        parts.append(f"<figcaption>{fr.size} {caption}</figcaption>")
        if objects:
            parts.append('<ol class="failures">' + "".join(
                f'<li value="{number[o]}"><b>{html.escape(o)}</b>: '
                + "; ".join(html.escape(_measure_text(f, fr.size)) for f in fs) + "</li>"
                for o, fs in objects.items()) + "</ol>")
        parts.append("</figure>")
    parts.append("</div>")
    if check is not None:
        notes = []
        if check.measured:
            notes.append("checked where they are drawn in every frame: "
                         + ", ".join(check.measured))
        if check.compared:
            notes.append("extents compared across sizes: " + ", ".join(check.compared))
        notes += [f"not measured: {o}: {why}" for o, why in check.excluded.items()]
        notes += [check.note] if check.note else []
        notes += [f"{z}: {why}" for z, why in check.unmeasured.items()]
        parts.append('<p class="notes">' + "<br>".join(html.escape(n) for n in notes) + "</p>")
    parts.append("</section>")
    return "\n".join(parts)


def render_index(scenes: Sequence[SceneRecord]) -> str:
    """The contact sheet's HTML for these scene records (with their checks, if run)."""
    checks = checks_of(scenes)
    frames = [f for s in scenes for f in s.frames]
    n_fail = sum(len(c.failures) for c in checks.values())
    summary = (f"{len(scenes)} scenes, {sum(f.status == 'ok' for f in frames)}/{len(frames)} "
               f"frames rendered, " + (f"{n_fail} failed checks" if checks else "not checked"))
    body = "\n".join(_scene_html(rec, checks.get(rec.scene)) for rec in scenes)
    return ("<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
            "<title>batchrender contact sheet</title>\n"
            f"<style>{CSS}</style></head>\n<body>\n<h1>batchrender contact sheet</h1>\n"
            f'<p class="summary">{html.escape(summary)}. Each row is a scene, each thumbnail a '
            "size; a red box marks an object with failed checks, numbered as in the list "
            "under the thumbnail (hover a box for the full messages).</p>\n"
            f"{body}\n</body></html>\n")


def write_index(out_dir: Path, scenes: Sequence[SceneRecord]) -> Path:
    """Write ``out_dir/index.html`` (atomically) and return its path."""
    path = out_dir / "index.html"
    atomic_write(path, encoded(render_index(scenes)))
    return path
