"""``--jobs N``: worker processes give the same outputs as one process, in plan order.

A batch rendered by this process alone and by this process plus spawned workers must write
the same files: every PNG byte for byte, every frame's record and ``scene.json`` equal
except the measured durations (``batch.TIMING_FIELDS``), ``report.json`` equal except those
and its ``run`` section (which says how it ran). The batch includes a scene that fails to
load and one whose shader does not compile, so failures travel through the workers too.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from conftest import HANG_S, ROOT, SCENES, minimal_scene

from batchrender.batch import run_batch
from batchrender.executors import WorkerConfig
from batchrender.executors.pool import ProcessPool
from batchrender.meshes import MeshLibrary
from batchrender.plan import plan
from batchrender.records import TIMING_FIELDS, FrameRecord
from batchrender.sandbox import DRIVER_CACHE
from batchrender.threads import lp_threads_for

SIZES = ["64x48", "48x64", "96x54"]


def batch_files(folder: Path) -> list[Path]:
    """The shipped scenes, one that does not validate, one whose fragment shader has a
    syntax error (every size of it fails, named by file and line)."""
    folder.mkdir(parents=True, exist_ok=True)
    bad = folder / "bad.json"
    bad.write_text(json.dumps(minimal_scene(camera={"eye": [0, 0, 0], "target": [0, 0, 0]})))
    (folder / "broken.vert").write_text((ROOT / "shaders" / "constant.vert").read_text())
    (folder / "broken.frag").write_text("#version 330 core\nout vec4 c;\nvoid main() { c = }\n")
    broken = folder / "broken.json"
    broken.write_text(json.dumps(minimal_scene(materials={"m": {"shader": {
        "vertex": "broken.vert", "fragment": "broken.frag"}}})))
    return [*sorted(SCENES.glob("*.json")), bad, broken]


def without_timings(doc: Any) -> Any:
    """A record (or report) with the measured durations taken out, recursively."""
    if isinstance(doc, dict):
        return {k: without_timings(v) for k, v in doc.items() if k not in TIMING_FIELDS}
    if isinstance(doc, list):
        return [without_timings(v) for v in doc]
    return doc


def assert_same_outputs(a: Path, b: Path) -> int:
    """Every file under ``a`` and ``b`` but the driver's shader cache (``.cache``: what
    Mesa keeps, not what the batch wrote): the same set; PNGs byte for byte; JSON documents
    equal without timings (report.json also without its ``run``). Returns the PNG count."""
    def outputs(d: Path) -> list[str]:
        return sorted(p.relative_to(d).as_posix() for p in d.rglob("*")
                      if p.is_file() and p.relative_to(d).parts[0] != DRIVER_CACHE)

    files_a, files_b = outputs(a), outputs(b)
    assert files_a == files_b
    pngs = 0
    for rel in files_a:
        if rel.endswith(".png"):
            assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel
            pngs += 1
        elif rel.endswith(".json"):
            da, db = (json.loads((d / rel).read_text()) for d in (a, b))
            if rel == "report.json":  # how it ran differs, by design
                da.pop("run"), db.pop("run")
            assert without_timings(da) == without_timings(db), rel
        elif rel == "index.html":  # the contact sheet shows no timings
            assert (a / rel).read_bytes() == (b / rel).read_bytes()
    return pngs


@pytest.mark.gl
@pytest.mark.slow
def test_two_processes_write_what_one_does(gpu: Any, tmp_path: Path) -> None:
    files = batch_files(tmp_path / "scenes")
    lines: dict[int, list[str]] = {1: [], 2: []}
    results = {}
    for jobs in (1, 2):
        results[jobs] = run_batch(files, tmp_path / f"out{jobs}", sizes=SIZES, gpu=gpu,
                                  jobs=jobs, progress=lines[jobs].append)
    pngs = assert_same_outputs(tmp_path / "out1", tmp_path / "out2")
    assert pngs == len(list(SCENES.glob("*.json"))) * len(SIZES)  # the two bad ones: none
    # progress in plan order, the same lines but for the timings
    def plain(line: str) -> str:
        return re.sub(r"\d+\.\d ms", "ms", line)
    assert [plain(x) for x in lines[1]] == [plain(x) for x in lines[2]]
    two = results[2]
    assert two.run["jobs"] == 2 and two.run["png_encoder"] in ("zlib-ng", "pillow")
    broken = next(s for s in two.scenes if s.scene == "broken")
    assert broken.status == "failed" and all(
        f.status == "failed" and "broken.frag:3" in (f.error or "") for f in broken.frames)
    assert next(s for s in two.scenes if s.scene == "bad").frames == []  # failed to load
    # the records came back in plan order: scene by scene, each scene's sizes in order
    want = [(t.scene, t.size) for t in plan(files, SIZES, MeshLibrary()).tasks]
    assert [(f.scene, f.size) for s in two.scenes for f in s.frames] == want


@pytest.mark.gl
@pytest.mark.slow
def test_a_worker_that_dies_fails_only_its_frame(gpu: Any, tmp_path: Path) -> None:
    files = sorted(SCENES.glob("*.json"))
    p = plan(files, ["320x240", "240x320", "200x200"], MeshLibrary())
    pool = ProcessPool(2, WorkerConfig(str(tmp_path / "out"), 2, False), gpu)
    try:
        records = []
        killed = None
        for fr in pool.run(p.tasks, p.resolved):
            records.append(fr)
            child = pool._procs[0]
            if killed is None and child.inflight and child.ready:
                killed = list(child.inflight)
                os.kill(child.process.pid, signal.SIGKILL)
    finally:
        pool.close()
    assert [(f.scene, f.size) for f in records] == [(t.scene, t.size) for t in p.tasks]
    failed = [f for f in records if f.status != "ok"]
    assert killed, "the worker never had a frame in flight"
    assert pool.restarts == 1
    assert len(failed) <= 1  # the frame it was rendering (unless it had just finished it)
    for f in failed:
        assert "worker process died" in (f.error or "")
        assert p.tasks.index(next(t for t in p.tasks if (t.scene, t.size) == (
            f.scene, f.size))) in killed
    assert all(isinstance(f, FrameRecord) for f in records)


@pytest.mark.gl
@pytest.mark.slow
def test_cli_jobs_progress_and_outputs(gpu: Any, tmp_path: Path) -> None:
    """The command line with --jobs 2 (its own process: a second context must not be made
    in this one) against this process's run of the same batch."""
    files = batch_files(tmp_path / "scenes")
    run_batch(files, tmp_path / "one", sizes=SIZES, gpu=gpu)
    size_args = [a for z in SIZES for a in ("--size", z)]
    r = subprocess.run([sys.executable, "-m", "batchrender", "--jobs", "2", "--out",
                        str(tmp_path / "two"), *size_args, *map(str, files)],
                       capture_output=True, text=True, cwd=ROOT, timeout=HANG_S,
                       env={**os.environ, "PYTHONPATH": str(ROOT)}, check=False)
    assert r.returncode == 1, r.stderr  # the two broken scenes
    assert_same_outputs(tmp_path / "one", tmp_path / "two")
    progress = [line for line in r.stdout.splitlines() if line.startswith("[")]
    n = len(progress)
    assert [int(line[1:].split("/")[0]) for line in progress] == list(range(1, n + 1))
    assert json.loads((tmp_path / "two" / "report.json").read_text())["run"]["jobs"] == 2


def test_jobs_usage_errors(capsys: pytest.CaptureFixture[str]) -> None:
    from batchrender import cli

    assert cli.main(["--jobs", "0", "x.json"]) == 2
    assert "--jobs" in capsys.readouterr().err
    assert cli.main(["--jobs", "2", "--executor", "dask", "--scheduler", "tcp://x:1",
                     "x.json"]) == 2
    assert cli.main(["--scheduler", "tcp://x:1", "x.json"]) == 2
    assert "needs --executor dask" in capsys.readouterr().err


def test_lp_num_threads_shares_the_cores(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("LP_NUM_THREADS", raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: 8)
    assert [lp_threads_for(j) for j in (1, 2, 3, 4, 8, 16)] == ["8", "4", "2", "2", "0", "0"]
    monkeypatch.setenv("LP_NUM_THREADS", "3")  # the user's choice wins
    assert lp_threads_for(2) == "3"
