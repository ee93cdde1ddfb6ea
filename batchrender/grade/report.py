"""Writers: a student's ``report.json``, evidence images and page; the class's
``summary.csv`` and ``index.html`` (a sortable table with thumbnails, self-contained: no
script, style or font is fetched from anywhere).

Layout under the output folder::

    <student>/report.json            findings, scores, measures (no timings: deterministic)
    <student>/<item>.<label>.png     evidence: submission, reference, difference (or where)
    <student>/<item>.png             the same side by side
    <student>/thumb.png              the student's scene, small
    <student>/index.html             the report as a page
    summary.csv                      one row per student, one column per rubric item
    index.html                       the class
"""

from __future__ import annotations

import csv
import html
import io
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..output import atomic_write, write_json, write_png
from ..printable import encoded
from .results import CODES, NEEDS_TEACHER, Image, SubmissionResult, rounded
from .rubric import Rubric

RESERVED = {"index.html", "summary.csv", "timing.json", "history"}  #: not a student's name
_LABEL = re.compile(r"[^A-Za-z0-9_.-]+")
GAP = 6
PAGE_FINDINGS = 8  #: findings shown per item on a student's page (report.json has all)


def _file(item: str, label: str) -> str:
    return f"{item}.{_LABEL.sub('_', label)}.png"


def strip(images: Sequence[Image]) -> Image:
    """Images side by side on a grey ground, tops aligned, GAP pixels apart."""
    h = max(i.shape[0] for i in images)
    w = sum(i.shape[1] for i in images) + GAP * (len(images) - 1)
    out = np.full((h, w, 3), 64, np.uint8)
    x = 0
    for img in images:
        out[: img.shape[0], x: x + img.shape[1]] = img[..., :3]
        x += img.shape[1] + GAP
    return out


def _clean_dir(d: Path) -> None:
    """Remove what an earlier run wrote here (only our own kinds of file)."""
    if not d.is_dir():
        return
    for p in d.iterdir():
        if p.is_file() and (p.suffix in (".png", ".json") or p.name == "index.html"):
            p.unlink()


def submission_dict(res: SubmissionResult, rubric: Rubric, rubric_name: str,
                    files: dict[str, dict[str, str]]) -> dict[str, Any]:
    return {
        "student": res.student,
        "folder": res.folder,
        "rubric": {"title": rubric.title, "file": rubric_name},
        "score": rounded(res.score),
        "max": rounded(res.max_points),
        "needs_teacher": res.needs_teacher,
        "findings": [f.as_dict() for f in res.findings],
        "items": [i.as_dict(files.get(i.id, {})) for i in res.items],
        "objects": res.objects,
        "thumbnail": "thumb.png" if res.thumbnail is not None else None,
        **({"origin": rounded(res.origin)} if res.origin is not None else {}),
    }


def write_submission(out_dir: Path, res: SubmissionResult, rubric: Rubric,
                     rubric_name: str = "") -> Path:
    """``out_dir/<student>/``: report.json, the evidence images, thumb.png, index.html."""
    d = out_dir / res.student
    _clean_dir(d)
    d.mkdir(parents=True, exist_ok=True)
    files: dict[str, dict[str, str]] = {}
    for item in res.items:
        if not item.images:
            continue
        names = {}
        for label, img in item.images.items():
            names[label] = _file(item.id, label)
            write_png(d / names[label], img)
        names["side_by_side"] = f"{item.id}.png"
        write_png(d / names["side_by_side"], strip(list(item.images.values())))
        files[item.id] = names
    if res.thumbnail is not None:
        write_png(d / "thumb.png", res.thumbnail)
    data = submission_dict(res, rubric, rubric_name, files)
    write_json(d / "report.json", data)
    atomic_write(d / "index.html", encoded(student_page(data)))
    return d


# ---- the class ---------------------------------------------------------------------------------
def write_class(out_dir: Path, results: Sequence[SubmissionResult], rubric: Rubric,
                rubric_name: str = "") -> None:
    ids = [i.id for i in rubric.items]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    commits = any(r.origin is not None for r in results)  # graded from repositories
    w.writerow(["student", "score", "max", *ids, "findings",
                *(COMMIT_COLUMNS if commits else ())])
    for r in results:
        by = {i.id: i for i in r.items}
        w.writerow([r.student, f"{r.score:g}", f"{r.max_points:g}",
                    *(_cell(by[k].score, by[k].status) if k in by else "" for k in ids),
                    " ".join(dict.fromkeys(f.code for f in r.all_findings())),
                    *(_commit_cells(r.origin) if commits else ())])
    atomic_write(out_dir / "summary.csv", encoded(buf.getvalue()))
    atomic_write(out_dir / "index.html", encoded(class_page(results, rubric, rubric_name)))


#: summary.csv's columns for a class graded from repositories
COMMIT_COLUMNS = ("commit", "committed", "authored", "message")


def _commit_cells(origin: dict[str, Any] | None) -> list[str]:
    c = (origin or {}).get("commit") or {}
    return [c.get("sha", ""), c.get("committed", ""),
            c.get("authored", "") if c.get("authored") != c.get("committed") else "",
            c.get("subject", "")]


def _cell(score: float, status: str) -> str:
    return NEEDS_TEACHER if status == "not_judged" else f"{score:g}"


_STYLE = """
body { font: 14px/1.4 system-ui, sans-serif; margin: 1.5em; color: #222; }
h1 { font-size: 1.4em; margin: 0 0 .3em; }
table { border-collapse: collapse; }
th, td { border: 1px solid #ccc; padding: 4px 8px; text-align: left; vertical-align: middle; }
th { background: #eee; cursor: pointer; user-select: none; white-space: nowrap; }
th.sorted-asc::after { content: " ▲"; } th.sorted-desc::after { content: " ▼"; }
td.pass { background: #d8f3d8; } td.fail { background: #f8d4d4; }
td.not_run { background: #e6e6e6; color: #666; }
td.not_judged { background: #fff2c4; color: #664; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
img.thumb { display: block; max-width: 160px; max-height: 120px; }
.codes { font-family: ui-monospace, monospace; font-size: 12px; color: #933; }
.finding { margin: .3em 0; padding: .3em .6em; border-left: 4px solid #c33; background: #fbeeee; }
.item { margin: 1.2em 0; } .item h3 { margin: .2em 0; font-size: 1.05em; }
figure { display: inline-block; margin: 0 8px 8px 0; } figcaption { font-size: 12px; color: #555; }
figure img { image-rendering: pixelated; border: 1px solid #999; max-width: 400px; }
.muted { color: #666; }
"""

_SORT = """
document.querySelectorAll('table.sortable').forEach(function (table) {
  table.querySelectorAll('th').forEach(function (th, col) {
    th.addEventListener('click', function () {
      var asc = !th.classList.contains('sorted-asc');
      table.querySelectorAll('th').forEach(function (h) {
        h.classList.remove('sorted-asc', 'sorted-desc'); });
      th.classList.add(asc ? 'sorted-asc' : 'sorted-desc');
      var body = table.tBodies[0];
      var rows = Array.prototype.slice.call(body.rows);
      rows.sort(function (a, b) {
        var x = a.cells[col].getAttribute('data-sort'), y = b.cells[col].getAttribute('data-sort');
        var nx = parseFloat(x), ny = parseFloat(y);
        var c = (!isNaN(nx) && !isNaN(ny)) ? nx - ny : x.localeCompare(y);
        return asc ? c : -c;
      });
      rows.forEach(function (r) { body.appendChild(r); });
    });
  });
});
"""


def _e(x: object) -> str:
    return html.escape(str(x), quote=True)


def class_page(results: Sequence[SubmissionResult], rubric: Rubric, rubric_name: str) -> str:
    commits = any(r.origin is not None for r in results)  # graded from repositories
    heads = ["", "student", "score"] + [i.id for i in rubric.items] + ["findings"] + (
        ["commit"] if commits else [])
    titles = ["thumbnail", "student folder", f"of {rubric.max_points:g} points"] + [
        f"{i.title} ({i.points:g} points)" for i in rubric.items] + ["finding codes"] + (
        ["the commit graded: the last at or before the deadline"] if commits else [])
    rows = []
    for r in results:
        by = {i.id: i for i in r.items}
        thumb = (f'<img class="thumb" src="{_e(r.student)}/thumb.png" alt="{_e(r.student)}">'
                 if r.thumbnail is not None else '<span class="muted">—</span>')
        cells = [f'<td data-sort="{_e(r.student)}">{thumb}</td>',
                 f'<td data-sort="{_e(r.student)}"><a href="{_e(r.student)}/index.html">'
                 f"{_e(r.student)}</a></td>",
                 f'<td class="num" data-sort="{r.score:g}">{r.score:g} / {r.max_points:g}</td>']
        for item in rubric.items:
            it = by.get(item.id)
            if it is None:
                cells.append('<td data-sort="-1"></td>')
                continue
            tip = "; ".join(f.message for f in it.findings) or it.reason or it.status
            mark = {"pass": "✓", "fail": "✗", "not_run": "–", "not_judged": "?"}[it.status]
            shown = NEEDS_TEACHER if it.status == "not_judged" else f"{it.score:g}"
            cells.append(f'<td class="{it.status} num" data-sort="{it.score:g}" '
                         f'title="{_e(tip)}">{mark} {shown}</td>')
        codes = " ".join(dict.fromkeys(f.code for f in r.all_findings()))
        cells.append(f'<td class="codes" data-sort="{_e(codes)}">{_e(codes)}</td>')
        if commits:
            sha, when, _, subject = _commit_cells(r.origin)
            cells.append(f'<td data-sort="{_e(when)}" title="{_e(subject)}"><code>'
                         f"{_e(sha[:10])}</code> {_e(when)}</td>")
        rows.append("<tr>" + "".join(cells) + "</tr>")
    head = "".join(f'<th title="{_e(t)}">{_e(h)}</th>' for h, t in zip(heads, titles,
                                                                       strict=True))
    legend = "".join(f"<li><code>{_e(k)}</code>: {_e(v)}</li>" for k, v in CODES.items())
    return (f"<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>Grades: {_e(rubric.title)}</title><style>{_STYLE}</style></head><body>\n"
            f"<h1>Grades</h1><p>{_e(rubric.title)}"
            f"{' — rubric ' + _e(rubric_name) if rubric_name else ''}. "
            f"{len(results)} submissions. Click a column's head to sort.</p>\n"
            f'<table class="sortable" id="grades"><thead><tr>{head}</tr></thead>\n<tbody>\n'
            + "\n".join(rows) + "\n</tbody></table>\n"
            f"<h2>Finding codes</h2><ul>{legend}</ul>\n<script>{_SORT}</script></body></html>\n")


def student_page(data: dict[str, Any]) -> str:
    parts = [f"<h1>{_e(data['student'])}: {data['score']:g} / {data['max']:g}</h1>",
             f"<p class=\"muted\">{_e(data['rubric']['title'])}. "
             "<a href=\"../index.html\">All students</a> · "
             "<a href=\"report.json\">report.json</a></p>"]
    if data.get("origin"):
        parts += _origin(data["origin"])
    if data["findings"]:
        parts.append("<h2>The submission</h2>")
        parts += [_finding(f) for f in data["findings"]]
    for it in data["items"]:
        mark = {"pass": "✓ passed", "fail": "✗ failed", "not_run": "– not run",
                "not_judged": f"? not judged, {NEEDS_TEACHER}"}[it["status"]]
        parts.append(f'<div class="item"><h3>{_e(it["id"])}: {mark}, {it["score"]:g} of '
                     f'{it["points"]:g} points</h3><div class="muted">{_e(it["title"])}'
                     + (f" — {_e(it['reason'])}" if it["reason"] else "") + "</div>")
        parts += [_finding(f) for f in it["findings"][:PAGE_FINDINGS]]
        if len(it["findings"]) > PAGE_FINDINGS:
            parts.append(f'<div class="muted">… and {len(it["findings"]) - PAGE_FINDINGS} more '
                         "findings in report.json</div>")
        fitted = it["measures"].get("fitted")
        if fitted:
            parts.append(f'<div class="muted">fitted model: {_e(fitted["model"])}</div>')
        if it.get("bindings"):
            rows = "".join(
                f"<tr><td><code>{_e(b['input'])}</code></td><td>{_e(b['type'])}</td>"
                f"<td>{_e(b['fed_by'] or '— left at 0')}</td><td>{_e(b.get('note') or '')}</td>"
                "</tr>" for b in it["bindings"])
            parts.append("<details><summary>what the grader fed each input</summary><table>"
                         "<thead><tr><th>input</th><th>type</th><th>fed by</th><th></th></tr>"
                         f"</thead><tbody>{rows}</tbody></table></details>")
        imgs = {k: v for k, v in it["images"].items() if k != "side_by_side"}
        if imgs:
            parts.append("<div>" + "".join(
                f'<figure><img src="{_e(v)}" alt="{_e(k)}"><figcaption>{_e(k)}</figcaption>'
                "</figure>" for k, v in imgs.items()) + "</div>")
        parts.append("</div>")
    if data["objects"]:
        rows = "".join(f"<tr><td>{_e(o['name'])}</td><td>{_e(o['material'])}</td>"
                       f"<td>{_e(o['role'] or '?')}</td>"
                       f"<td>{'own' if o['own_shader'] else 'built-in'}</td>"
                       f"<td>{_e(o['vertex'] or '')} {_e(o['fragment'] or '')}</td></tr>"
                       for o in data["objects"])
        parts.append("<h2>Bodies in the scene</h2><table><thead><tr><th>body</th>"
                     "<th>material</th><th>role</th><th>shader</th><th>files</th></tr></thead>"
                     f"<tbody>{rows}</tbody></table>")
    return (f"<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>"
            f"{_e(data['student'])}</title><style>{_STYLE}</style></head><body>\n"
            + "\n".join(parts) + "\n</body></html>\n")


def _finding(f: dict[str, Any]) -> str:
    return (f'<div class="finding"><code>{_e(f["code"])}</code> {_e(f["message"])}</div>')


def _origin(o: dict[str, Any]) -> list[str]:
    """The student page's account of where the graded files came from."""
    out = ["<h2>What was graded</h2>"]
    c = o.get("commit")
    if c:
        dates = f"committed {_e(c['committed'])}" + (
            f", authored {_e(c['authored'])}" if c.get("authored") != c["committed"] else "")
        out.append(f"<p>Commit <code>{_e(c['sha'][:10])}</code> on "
                   f"<code>{_e(o.get('branch', ''))}</code> of <code>{_e(o.get('folder', ''))}"
                   f"</code> ({dates}), the last at or before the deadline "
                   f"{_e(o.get('deadline', ''))}: <q>{_e(c['subject'])}</q></p>")
        if c.get("message", "").strip() != c["subject"].strip():
            out.append(f"<pre class=\"muted\">{_e(c['message'])}</pre>")
    for note in o.get("notes", []):
        out.append(f'<p class="muted">{_e(note)}</p>')
    if o.get("programs"):
        rows = "".join(f"<tr><td>{_e(p['role'])}</td><td><code>{_e(p['vertex'])}</code></td>"
                       f"<td><code>{_e(p['fragment'])}</code></td><td>{_e(p['from'])}</td></tr>"
                       for p in o["programs"])
        out.append("<table><thead><tr><th>role</th><th>vertex</th><th>fragment</th>"
                   f"<th>paired by</th></tr></thead><tbody>{rows}</tbody></table>")
    if o.get("cpp_pairs"):
        out.append("<details><summary>every pair the C++ makes</summary><ul>" + "".join(
            f"<li>{_e(p)}</li>" for p in o["cpp_pairs"]) + "</ul></details>")
    if o.get("unused"):
        out.append("<p>Shader files the C++ never names (not graded): "
                   + ", ".join(f"<code>{_e(u)}</code>" for u in o["unused"]) + "</p>")
    if o.get("history"):
        out += _history(o["history"])
    return out


def _history(h: dict[str, Any]) -> list[str]:
    """Per commit that changed a shader, each check's verdict; when each first passed and
    when it broke."""
    ids = h["items"]
    rows = []
    for c in h["commits"]:
        cells = "".join(
            f'<td class="{_e(c["status"].get(i, "not_run"))}">'
            f'{ {"pass": "✓", "fail": "✗"}.get(c["status"].get(i, ""), "–") }</td>'
            for i in ids)
        same = (f' <span class="muted">(as {_e(c["same_as"])}: only unused files changed)'
                "</span>" if c.get("same_as") else "")
        rows.append(f"<tr><td><code>{_e(c['sha'][:10])}</code></td><td>{_e(c['committed'])}"
                    f"</td><td>{_e(c['subject'])}{same}</td><td class=\"num\">{c['score']:g}</td>"
                    f"{cells}</tr>")
    events = "".join(f"<li>{_e(e)}</li>" for e in h.get("events", []))
    head = "".join(f"<th>{_e(i)}</th>" for i in ids)
    more = (f"<p class=\"muted\">{_e(h['note'])}</p>" if h.get("note") else "")
    return ["<h2>History</h2>", more, f"<ul>{events}</ul>" if events else "",
            "<table><thead><tr><th>commit</th><th>committed</th><th>message</th><th>score</th>"
            f"{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>"]
