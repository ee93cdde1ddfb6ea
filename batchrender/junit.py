"""JUnit XML for CI dashboards: one test case per scene × size × check.

Checks per (scene, size): ``render`` (the frame rendered), ``projection`` (every body
was drawn where the geometry puts it, in this frame) and ``agreement`` (every body's extent is
the same as at the scene's other sizes). A check with nothing to do is *skipped* with the
reason (one size only, no body measured, rendered with ``--no-check``); a scene that does
not load is one failing ``load`` case. A failure's text is the
:class:`~batchrender.records.Failure` lines.
"""

from __future__ import annotations

import errno
import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

from .output import atomic_write
from .records import (
    EXTENT,
    INTERRUPTED,
    PIXEL,
    POSITION,
    FrameRecord,
    SceneCheck,
    SceneRecord,
    checks_of,
)
from .sandbox import file_target_problem
from .sizes import size_key

CHECKS = ("render", "projection", "agreement")


def _case(suite: ET.Element, scene: str, name: str, *, time_ms: float | None = None,
          failure: str | None = None, skipped: str | None = None) -> None:
    case = ET.SubElement(suite, "testcase", classname=f"batchrender.{scene}", name=name,
                         time=f"{(time_ms or 0.0) / 1e3:.3f}")
    if failure is not None:
        lines = failure.splitlines() or [""]
        el = ET.SubElement(case, "failure", message=lines[0][:500], type=name.split()[-1])
        el.text = failure
    elif skipped is not None:
        ET.SubElement(case, "skipped", message=skipped)


def _frame_cases(suite: ET.Element, rec: SceneRecord, fr: FrameRecord,
                 check: SceneCheck | None) -> None:
    size = fr.size
    if fr.status == INTERRUPTED:  # not the scene's fault: skipped, not failed
        for c in CHECKS:
            _case(suite, rec.scene, f"{size} {c}", skipped=fr.error or INTERRUPTED)
        return
    _case(suite, rec.scene, f"{size} render", time_ms=(fr.render_ms or 0.0) + (fr.write_ms or 0.0),
          failure=None if fr.status == "ok" else (fr.error or "failed"))
    if fr.status != "ok":
        for c in CHECKS[1:]:
            _case(suite, rec.scene, f"{size} {c}", skipped="the frame failed to render")
        return
    if check is None or size in check.unmeasured or size not in check.sizes:
        why = check.unmeasured.get(size) if check else None
        for c in CHECKS[1:]:
            _case(suite, rec.scene, f"{size} {c}",
                  skipped=why or "not checked (rendered with --no-check)")
        return
    fails = check.failed_at(size)
    drawn = [str(f) for f in fails if f.measure in (POSITION, PIXEL)]
    if drawn:
        _case(suite, rec.scene, f"{size} projection", time_ms=fr.measure_ms,
              failure="\n".join(drawn))
    elif not any(size in per_size for per_size in check.positions.values()):
        _case(suite, rec.scene, f"{size} projection", skipped="no body was measured")
    else:
        _case(suite, rec.scene, f"{size} projection", time_ms=fr.measure_ms)
    agree = [str(f) for f in fails if f.measure == EXTENT]
    if agree:
        _case(suite, rec.scene, f"{size} agreement", failure="\n".join(agree))
    elif len(check.sizes) < 2:
        _case(suite, rec.scene, f"{size} agreement",
              skipped="one size only: nothing to compare across sizes")
    elif not check.compared:
        _case(suite, rec.scene, f"{size} agreement",
              skipped="no body was measured at two sizes")
    else:
        _case(suite, rec.scene, f"{size} agreement")


def junit_xml(scenes: Sequence[SceneRecord]) -> bytes:
    """The JUnit document: a ``testsuite`` per scene inside one ``testsuites``."""
    checks = checks_of(scenes)
    root = ET.Element("testsuites", name="batchrender")
    for rec in scenes:
        suite = ET.SubElement(root, "testsuite", name=f"batchrender.{rec.scene}",
                              file=rec.file)
        if rec.status == "failed" and not rec.frames:
            _case(suite, rec.scene, "load", failure=rec.error or "failed")
        for fr in sorted(rec.frames, key=lambda f: size_key(f.size)):
            _frame_cases(suite, rec, fr, checks.get(rec.scene))
        _count(suite)
    _count(root)
    ET.indent(root)
    doc: bytes = ET.tostring(root, encoding="utf-8", xml_declaration=True)
    return doc + b"\n"


def _count(el: ET.Element) -> None:
    cases = list(el.iter("testcase"))
    el.set("tests", str(len(cases)))
    el.set("failures", str(sum(c.find("failure") is not None for c in cases)))
    el.set("errors", "0")
    el.set("skipped", str(sum(c.find("skipped") is not None for c in cases)))


def write_junit(path: Path, scenes: Sequence[SceneRecord]) -> None:
    """Write into ``path`` when it is new or a regular file; anything else (a device, a
    FIFO, a folder, a link such as ``/dev/stdout``) is refused: an OSError naming it, as a
    write that failed (the temp file renamed over it would replace what is not ours)."""
    why = file_target_problem(path)
    if why and path.is_dir() and not path.is_symlink():
        raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(path))
    if why:
        raise FileExistsError(errno.EEXIST, why, str(path))
    atomic_write(path, junit_xml(scenes))
