"""`check` over hostile records (issue 21): a record's size is its file's name, a scene of
more sizes than are checked is one line, and the cross-size comparison gives what the
pairwise definition gives (a second implementation here), however many sizes."""

from __future__ import annotations

import json
import math
import random
from pathlib import Path
from typing import Any

import pytest
from test_hostile_records import assert_one_line, body, frame, out_dir

from batchrender import cli
from batchrender.frame_check import BodyMeasure
from batchrender.outdir import MAX_CHECKED_SIZES
from batchrender.records import EXTENT, Failure
from batchrender.resolution_check import EDGES, _agree


@pytest.mark.parametrize("forged", ["120x160", "99999x99999", "64x48"])
def test_a_record_whose_size_is_not_its_file_name_fails_its_scene(
        forged: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = out_dir(tmp_path)
    name = "32x24.json" if forged == "64x48" else "64x48.json"
    (out / "bad" / name).write_text(json.dumps(frame("bad", forged)))
    assert_one_line(out, name, f"'size': {forged!r} in a record named {name}: expected "
                    f"{name.removesuffix('.json')!r}", cli.main(["check", str(out), "-q"]),
                    capsys.readouterr().err)
    report = json.loads((out / "report.json").read_text())
    bad = next(s for s in report["scenes"] if s["scene"] == "bad")
    assert sorted(f["size"] for f in bad["frames"]) == ["32x24", "64x48"]
    assert forged not in {f["size"] for f in bad["frames"]} or forged == "64x48"
    assert bad["status"] == "failed"


def test_a_scene_of_too_many_frame_records_is_one_line_unread(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = out_dir(tmp_path)
    for i in range(MAX_CHECKED_SIZES + 1 - 2):
        size = f"{100 + i}x48"
        (out / "bad" / f"{size}.json").write_text(json.dumps(frame("bad", size)))
    (out / "bad" / "100x48.json").write_text("not read")
    code = cli.main(["check", str(out), "-q"])
    err = capsys.readouterr().err
    assert code == 1
    assert err.strip().splitlines() == [
        f"batchrender check: {out / 'bad'}: unreadable scene record: "
        f"{MAX_CHECKED_SIZES + 1} frame records; at most {MAX_CHECKED_SIZES} sizes a scene "
        "are checked"]
    report = json.loads((out / "report.json").read_text())
    by = {s["scene"]: s for s in report["scenes"]}
    assert by["bad"]["status"] == "failed" and by["good"]["check"]["status"] == "passed"


def test_as_many_sizes_as_are_checked_pass(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    out = out_dir(tmp_path)
    for i in range(MAX_CHECKED_SIZES - 2):
        size = f"{100 + i}x48"
        (out / "bad" / f"{size}.json").write_text(json.dumps(frame("bad", size)))
    assert cli.main(["check", str(out), "-q"]) == 0, capsys.readouterr().err


# ---- the comparison, against the pairwise definition written out ------------------------
def pairwise(scene: str, name: str, frames: list[tuple[str, BodyMeasure]],
             failures: list[Failure]) -> dict[str, dict[str, Any]]:
    """Every pair of sizes on every edge, the first worst pair per edge (docs/
    resolution-check.md): the definition, one pair at a time."""
    worst: dict[str, dict[str, Any]] = {}
    for e, edge in enumerate(EDGES):
        best = -1.0
        for i, (za, a) in enumerate(frames):
            for zb, b in frames[i + 1:]:
                assert a.extent is not None and b.extent is not None
                ha, hb = int(za.split("x")[1]), int(zb.split("x")[1])
                tol = a.extent_slack_px / ha + b.extent_slack_px / hb
                va, vb = a.extent[e], b.extent[e]
                d = abs(va - vb)
                if not d <= tol:
                    failures.append(Failure(scene, name, za, zb, EXTENT, va, vb, tol, edge))
                ratio = d / tol if tol > 0 else (math.inf if d > 0 else 0.0)
                if ratio > best:
                    best = ratio
                    worst[edge] = {"sizes": [za, zb], "values": [va, vb], "difference": d,
                                   "tolerance": tol, "ok": d <= tol}
    return worst


def _measure(rng: random.Random, kind: str) -> BodyMeasure:
    base = [-0.25, -0.2, 0.25, 0.2]
    if kind == "same":  # every ratio 0: the first pair is the worst
        ext = base
    elif kind == "near":  # within tolerance, mostly
        ext = [v + rng.uniform(-1e-3, 1e-3) for v in base]
    else:  # some far out
        ext = [v + rng.choice([0.0, 0.0, rng.uniform(-0.1, 0.1)]) for v in base]
    slack = 0.0 if kind == "zero slack" else rng.choice([1e-3, 0.5, 2.0])
    if kind == "zero slack":
        ext = [v + rng.choice([0.0, 1e-9]) for v in base]
    b = body(extent=ext, extent_slack_px=slack)
    return BodyMeasure.from_dict(b)


@pytest.mark.parametrize("kind", ["same", "near", "far", "zero slack"])
@pytest.mark.parametrize("n", [2, 3, 17, 60])
def test_the_comparison_is_the_pairwise_definition(kind: str, n: int) -> None:
    rng = random.Random(n * 31 + len(kind))
    frames = [(f"{rng.randint(1, 4000)}x{rng.randint(1, 4000)}", _measure(rng, kind))
              for _ in range(n)]
    want: list[Failure] = []
    got: list[Failure] = []
    expected = pairwise("s", "ball", frames, want)
    assert _agree("s", "ball", frames, got) == expected
    assert got == want
    if kind == "far" and n > 3:
        assert want  # the case does fail somewhere
