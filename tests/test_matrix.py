"""The resolution matrix end to end: shards, matrix jobs + `batchrender check`, JUnit, the
terminal table — and the check itself catching deliberately wrong projections on the
shipped scenes while passing correct rendering at every size.

The wrong projections are monkeypatched in-process (so they reach the renderer of the
session's one context): the aspect fixed at 4:3 as the course's template does, the aspect
inverted (H/W), and glViewport left at the first frame's size.
"""

from __future__ import annotations

import json
import shutil
import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from conftest import SCENES, minimal_scene

from batchrender import cli
from batchrender import transforms as tf
from batchrender.batch import run_batch
from batchrender.meshes import MeshLibrary
from batchrender.plan import parse_shard, plan, shard_of

SHIPPED = sorted(SCENES.glob("*.json"))
MATRIX = ["640x480", "1280x720", "1920x1080", "1080x1920", "800x800", "64x1024", "1024x64"]


def write(path: Path, obj: Any) -> Path:
    path.write_text(json.dumps(obj))
    return path


@pytest.fixture
def cli_gpu(gpu: Any, monkeypatch: pytest.MonkeyPatch) -> Any:
    """``cli.main`` renders on the session's context instead of making its own: a second
    moderngl context created (and released) in this process leaves the session's with
    GL_INVALID_OPERATION and, later, blank frames."""
    import functools

    from batchrender import batch

    monkeypatch.setattr(batch, "run_batch", functools.partial(batch.run_batch, gpu=gpu))
    return gpu


# ---- wrong projections ------------------------------------------------------------------------
def aspect_fixed_4_3(mp: pytest.MonkeyPatch) -> None:
    real = tf.perspective
    mp.setattr(tf, "perspective", lambda fov, _aspect, n, f: real(fov, 4 / 3, n, f))


def aspect_inverted(mp: pytest.MonkeyPatch) -> None:
    real = tf.perspective
    mp.setattr(tf, "perspective", lambda fov, aspect, n, f: real(fov, 1 / aspect, n, f))


def viewport_stuck(mp: pytest.MonkeyPatch) -> None:
    """glViewport keeps the first frame's size (a resize callback that never calls it)."""
    import moderngl

    prop = moderngl.Context.viewport
    first: list[tuple[int, int, int, int]] = []

    def setter(ctx: Any, value: tuple[int, int, int, int]) -> None:
        if not first:
            first.append(tuple(value))  # type: ignore[arg-type]
        prop.fset(ctx, first[0])

    mp.setattr(moderngl.Context, "viewport", property(prop.fget, setter))


WRONG: dict[str, Callable[[pytest.MonkeyPatch], None]] = {
    "aspect-fixed-4:3": aspect_fixed_4_3,
    "aspect-inverted": aspect_inverted,
    "viewport-not-following": viewport_stuck,
}


@pytest.mark.gl
@pytest.mark.parametrize("wrong", list(WRONG))
def test_wrong_projections_are_caught_on_the_shipped_scenes(
        wrong: str, gpu: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    WRONG[wrong](monkeypatch)
    result = run_batch(SHIPPED, tmp_path / "out", gpu=gpu)  # each scene at its own sizes
    assert all(f.status == "ok" for f in result.frames)  # it renders; it is just wrong
    assert not result.ok
    caught = {s.scene: s.check.failures for s in result.scenes
              if s.check and s.check.failures}
    # every scene but lecture_2 (whose one sphere fills a portrait frame's width) compares
    # bodies across all its sizes; each of them sees the deformation
    assert {"lecture_1_four_spheres", "lecture_3_models_and_shaders",
            "demo_orrery"} <= set(caught), sorted(caught)
    for fails in caught.values():
        # (a distance beyond its tolerance, or what went wrong in words: a pixel spot check)
        assert all(f.measure and (f.tolerance > 0 or f.reason) and str(f) for f in fails)
        assert all(f.reason or abs(f.value_a - f.value_b) > f.tolerance for f in fails)


@pytest.mark.gl
def test_correct_rendering_passes_on_the_shipped_scenes_at_every_size(gpu: Any,
                                                                       tmp_path: Path) -> None:
    result = run_batch(SHIPPED, tmp_path / "out", sizes=MATRIX, gpu=gpu)
    assert result.ok, [str(f) for s in result.scenes for f in (s.check.failures if s.check
                                                                 else [])]
    for s in result.scenes:
        assert s.check is not None and s.check.status == "passed"
        assert sorted(s.check.sizes) == sorted(MATRIX)
    # every body is measured in every frame, whole or cut by the frame's edge: the sun
    # overflows the 64x1024 frame (1/16 H wide; the sun is 0.15 H across) and still counts
    orrery = next(s for s in result.scenes if s.scene == "demo_orrery")
    assert orrery.check is not None
    assert set(orrery.check.positions["sun"]) == set(MATRIX)


@pytest.mark.gl
def test_shipped_scenes_at_their_own_sizes_compare_their_bodies(gpu: Any, tmp_path: Path) -> None:
    result = run_batch(SHIPPED, tmp_path / "out", gpu=gpu)
    assert result.ok
    compared = {s.scene: s.check.compared for s in result.scenes if s.check}
    assert compared["lecture_1_four_spheres"] == ["east", "west", "north", "south"]
    assert len(compared["lecture_3_models_and_shaders"]) == 4
    assert {"sun", "mercury", "earth", "moon"} <= set(compared["demo_orrery"])


def column_scene() -> dict[str, Any]:
    """Three bodies on the vertical axis, narrow enough for 64x1024 (x ∈ ±1/32 H) and big
    enough to measure there: camera at distance 10, fov 30° → 1 H = 2·10·tan 15° = 5.36 units.

    - a sphere of radius 0.12 at the centre (0.022 H: round at every size),
    - a cube of half-side 0.1 turned 30° about the view axis (half-width 0.137 = 0.026 H),
    - a sphere squeezed to an ellipsoid 0.08 × 0.2, turned 20° (an orientation to compare).
    """
    return minimal_scene(
        camera={"eye": [0, 0, 10], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 30,
                "near": 1, "far": 20},
        meshes={"ball": {"builtin": "sphere"}, "box": {"builtin": "cube"}},
        objects=[
            {"name": "ball", "mesh": "ball", "material": "m", "transform": [{"scale": 0.12}]},
            {"name": "box", "mesh": "box", "material": "m",
             "transform": [{"translate": [0, 1.2, 0]},
                           {"rotate": {"angle": 30, "axis": [0, 0, 1]}}, {"scale": 0.1}]},
            {"name": "egg", "mesh": "ball", "material": "m",
             "transform": [{"translate": [0, -1.2, 0]},
                           {"rotate": {"angle": 20, "axis": [0, 0, 1]}},
                           {"scale": [0.08, 0.2, 0.08]}]},
        ],
        render={"sizes": MATRIX},
    )


@pytest.mark.gl
def test_a_scene_built_for_extreme_sizes_passes_with_every_body_compared(
        gpu: Any, tmp_path: Path) -> None:
    scene = write(tmp_path / "column.json", column_scene())
    result = run_batch([scene], tmp_path / "out", gpu=gpu)
    check = result.scenes[0].check
    assert check is not None
    assert result.ok, [str(f) for f in check.failures]
    assert check.compared == ["ball", "box", "egg"]
    assert set(check.positions["ball"]) == set(MATRIX)
    assert set(check.agreement["egg"]) == {"x0", "y0", "x1", "y1"}


@pytest.mark.gl
@pytest.mark.parametrize("wrong", list(WRONG))
def test_wrong_projections_are_caught_on_the_extreme_scene(
        wrong: str, gpu: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    scene = write(tmp_path / "column.json", column_scene())
    WRONG[wrong](monkeypatch)
    result = run_batch([scene], tmp_path / "out", gpu=gpu)
    check = result.scenes[0].check
    assert not result.ok and check is not None and check.failures


# ---- shards --------------------------------------------------------------------------------------
def test_shards_partition_the_pairs() -> None:
    sizes = ["32x24", "24x32", "640x480", "1920x1080", "800x800", "64x1024", "1024x64"]
    meshes = MeshLibrary()
    full = {(t.scene, t.size) for t in plan(SHIPPED, sizes, meshes).tasks}
    assert len(full) == len(SHIPPED) * len(sizes)
    for n in (1, 2, 3, 5, 8):
        parts = [[(t.scene, t.size) for t in plan(SHIPPED, sizes, meshes, (k, n)).tasks]
                 for k in range(1, n + 1)]
        flat = [p for part in parts for p in part]
        assert len(flat) == len(set(flat)) == len(full)  # none done twice
        assert set(flat) == full  # none lost
    # a pair's shard depends on the pair alone: not on the other files or sizes in the batch
    one = plan(SHIPPED[:1], sizes[:2], meshes, (1, 3)).tasks
    assert {(t.scene, t.size) for t in one} == {
        (t.scene, t.size) for t in plan(SHIPPED, sizes, meshes, (1, 3)).tasks
        if t.file == str(SHIPPED[0]) and t.size in sizes[:2]}
    assert shard_of("scenes/a.json", "64x48", 4) == shard_of("./scenes/a.json", "64x48", 4)


def test_shard_syntax() -> None:
    assert parse_shard("2/4") == (2, 4) and parse_shard(" 1 / 1 ") == (1, 1)
    for bad in ("0/4", "5/4", "2", "a/b", "1/0", "-1/2"):
        with pytest.raises(ValueError, match="K/N"):
            parse_shard(bad)
    assert cli.main(["--shard", "3/2", "x.json"]) == 2
    assert cli.main(["--shard", "x", "x.json"]) == 2


@pytest.mark.gl
def test_shard_jobs_gathered_equal_one_run(cli_gpu: Any, tmp_path: Path) -> None:
    scenes = [write(tmp_path / f"s{i}.json", minimal_scene()) for i in range(3)]
    sizes = ["32x24", "24x32", "40x40", "48x27"]
    args = [a for z in sizes for a in ("--size", z)]
    merged = tmp_path / "merged"
    for k in (1, 2, 3):
        job = tmp_path / f"job{k}"
        assert cli.main(["-q", "--out", str(job), "--shard", f"{k}/3", *args,
                         *map(str, scenes)]) == 0
        shutil.copytree(job, merged, dirs_exist_ok=True)  # what download-artifact merges
    frames = sorted(p.relative_to(merged).as_posix() for p in merged.glob("*/*x*.png"))
    assert frames == sorted(f"s{i}/{z}.png" for i in range(3) for z in sizes)
    assert cli.main(["check", "-q", str(merged)]) == 0
    report = json.loads((merged / "report.json").read_text())
    assert report["summary"]["frames"] == 12
    assert all(sorted(s["check"]["sizes"]) == sorted(sizes) for s in report["scenes"])


# ---- matrix jobs, check, JUnit, the table --------------------------------------------------------
SMALL = ["160x120", "200x200", "320x180", "180x320"]


def matrix_jobs(tmp_path: Path, scenes: list[Path], sizes: list[str]) -> Path:
    """One render per size into its own folder, then merged as the gather job does."""
    merged = tmp_path / "out"
    for z in sizes:
        job = tmp_path / f"job-{z}"
        cli.main(["-q", "--out", str(job), "--size", z, *map(str, scenes)])
        shutil.copytree(job, merged, dirs_exist_ok=True)
    return merged


@pytest.mark.gl
def test_matrix_jobs_then_check(cli_gpu: Any, tmp_path: Path,
                                capsys: pytest.CaptureFixture[str]) -> None:
    out = matrix_jobs(tmp_path, SHIPPED, SMALL)
    capsys.readouterr()
    junit = tmp_path / "junit.xml"
    assert cli.main(["check", str(out), "--junit", str(junit)]) == 0
    printed = capsys.readouterr().out.rstrip().splitlines()
    # the terminal summary ends with the table: a header of sizes, a rule, a row per scene
    table = printed[-(len(SHIPPED) + 2):]
    assert table[0].split()[0] == "scene" and set(table[0].split()[1:]) == set(SMALL)
    assert all(set(row.split()[1:]) == {"✓"} for row in table[2:])
    report = json.loads((out / "report.json").read_text())
    assert report["summary"]["frames"] == len(SHIPPED) * len(SMALL)
    for s in report["scenes"]:
        assert sorted(s["check"]["sizes"]) == sorted(SMALL)
        # every measure is kept: per frame, and the worst pair per compared object
        body = s["frames"][0]["bodies"][0]
        assert {"error_px", "slack_px", "worst", "extent", "vertices"} <= set(body)
        assert s["frames"][0]["scene_digest"] == s["check"]["digest"]
    cases = ET.parse(junit).getroot().iter("testcase")
    names = [(c.get("classname"), c.get("name")) for c in cases]
    assert len(names) == len(SHIPPED) * len(SMALL) * 3  # scene × size × check
    assert ("batchrender.lecture_1_four_spheres", "160x120 agreement") in names
    assert (out / "index.html").is_file()


@pytest.mark.gl
def test_a_wrong_job_fails_the_gather(cli_gpu: Any, tmp_path: Path,
                                      monkeypatch: pytest.MonkeyPatch,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    scene = SCENES / "lecture_1_four_spheres.json"
    out = matrix_jobs(tmp_path, [scene], SMALL[:2])
    aspect_fixed_4_3(monkeypatch)  # the third job's machine has the template's bug
    job = tmp_path / "job-wrong"
    # a job of one size is checked on its own: its frame is not where the geometry says
    assert cli.main(["-q", "--out", str(job), "--size", "320x180", str(scene)]) == 1
    shutil.copytree(job, out, dirs_exist_ok=True)
    capsys.readouterr()
    junit = tmp_path / "junit.xml"
    assert cli.main(["check", str(out), "--junit", str(junit)]) == 1
    printed = capsys.readouterr().out.rstrip().splitlines()
    assert any(line.startswith("✗ lecture_1_four_spheres: ") and "320x180" in line
               for line in printed)
    header, row = printed[-2 - 1].split(), printed[-1]
    assert header[0] == "scene" and row.startswith("lecture_1_four_spheres")
    col = header.index("320x180")
    cells = [c.strip() for c in row[len("lecture_1_four_spheres"):].split("  ") if c.strip()]
    assert cells[col - 1].startswith("✗ ")  # ✗ with the failing measure
    assert cells[col - 1].split()[1] == "position"
    failed = [c for c in ET.parse(junit).getroot().iter("testcase")
              if c.find("failure") is not None]
    # the wrong job's frame fails on its own (the per-frame check; a frame that failed it
    # is not compared across sizes again); the right jobs' frames pass
    assert {c.get("name") for c in failed} == {"320x180 projection"}
    text = failed[0].find("failure").text or ""  # type: ignore[union-attr]
    assert "lecture_1_four_spheres" in text and "from where the geometry puts it" in text
    report = json.loads((out / "report.json").read_text())
    assert report["summary"]["checks_failed"] > 0


@pytest.mark.gl
def test_local_run_does_both_and_no_check_skips_the_measures(
        cli_gpu: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scene = write(tmp_path / "s.json", minimal_scene(render={"sizes": ["64x48", "48x64"]}))
    out = tmp_path / "out"
    junit = tmp_path / "j.xml"
    assert cli.main(["--out", str(out), "--junit", str(junit), str(scene)]) == 0
    printed = capsys.readouterr().out
    assert "checks: 1 scenes passed, 0 failed (0 failed checks)" in printed
    frame = json.loads((out / "s" / "64x48.json").read_text())
    assert frame["bodies"][0]["name"] == "ball" and frame["measure_ms"] > 0
    assert 0 <= frame["bodies"][0]["worst"] <= 1  # drawn where the geometry puts it
    assert json.loads((out / "report.json").read_text())["scenes"][0]["check"]["positions"]
    assert len(list(ET.parse(junit).getroot().iter("testcase"))) == 2 * 3

    out2 = tmp_path / "out2"
    assert cli.main(["-q", "--no-check", "--out", str(out2), str(scene)]) == 0
    frame = json.loads((out2 / "s" / "64x48.json").read_text())
    assert frame["bodies"] is None and frame["measure_ms"] is None
    assert json.loads((out2 / "report.json").read_text())["scenes"][0]["check"] is None
    capsys.readouterr()
    assert cli.main(["check", str(out2), "--junit", str(junit)]) == 0
    skipped = [c.find("skipped") for c in ET.parse(junit).getroot().iter("testcase")]
    assert sum(s is not None and "--no-check" in (s.get("message") or "") for s in skipped) == 4


def test_check_usage_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["check"]) == 2
    assert cli.main(["check", str(tmp_path / "missing")]) == 2
    assert cli.main(["check", str(tmp_path)]) == 2  # no frame records
    assert "no scene folders" in capsys.readouterr().err


def test_check_reads_failed_and_broken_records(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    (out / "bad").mkdir(parents=True)
    write(out / "bad" / "scene.json", {"scene": "bad", "file": "bad.json", "status": "failed",
                                       "error": "bad.json: camera: eye and target must differ"})
    (out / "torn").mkdir()
    (out / "torn" / "64x48.json").write_text('{"scene": "torn", "si')
    junit = tmp_path / "j.xml"
    assert cli.main(["check", str(out), "--junit", str(junit)]) == 1
    printed = capsys.readouterr().out
    assert "✗ load" in printed and "✗ render" in printed
    failures = [c.find("failure").get("message") for c in ET.parse(junit).getroot().iter(
        "testcase") if c.find("failure") is not None]  # type: ignore[union-attr]
    assert any("eye and target must differ" in (m or "") for m in failures)
    assert any("unreadable frame record" in (m or "") for m in failures)
