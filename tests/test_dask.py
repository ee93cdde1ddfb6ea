"""``--executor dask``: the same outputs, byte for byte, from a Dask cluster as from a local
run — here a ``distributed.LocalCluster`` of 2 worker processes (each with its own GL
context on its own thread), against this process's run of the same batch.

Compared as in tests/test_jobs.py: every PNG byte for byte, every frame's record, every
``scene.json`` and ``report.json`` equal except the measured durations
(``batch.TIMING_FIELDS``) and the report's ``run`` section (which names the executor).
"""

from __future__ import annotations

import importlib.util
import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from unittest import mock

import pytest
from conftest import SCENES
from test_jobs import SIZES, assert_same_outputs, batch_files

from batchrender import cli
from batchrender.batch import run_batch


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    distributed = pytest.importorskip("distributed")
    # distributed sets OMP_NUM_THREADS, MALLOC_TRIM_THRESHOLD_ … in this process's
    # environment for its workers; later tests' spawned processes must not inherit them
    with mock.patch.dict(os.environ), distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        yield c


@pytest.mark.gl
@pytest.mark.slow
def test_dask_outputs_equal_a_local_run(gpu: Any, cluster: Any, tmp_path: Path) -> None:
    files = batch_files(tmp_path / "scenes")
    local = run_batch(files, tmp_path / "local", sizes=SIZES, gpu=gpu)
    lines: list[str] = []
    dask = run_batch(files, tmp_path / "dask", sizes=SIZES, executor="dask",
                     scheduler=cluster, progress=lines.append)
    pngs = assert_same_outputs(tmp_path / "local", tmp_path / "dask")
    assert pngs == len(list(SCENES.glob("*.json"))) * len(SIZES)
    assert dask.run["executor"] == "dask" and dask.run["dask_workers"] == 2
    assert dask.gl["renderer"] == local.gl["renderer"]
    # the check ran on the gathered records, as locally
    assert [s.check for s in dask.scenes] == [s.check for s in local.scenes]
    progress = [line for line in lines if line.startswith("[")]
    assert [int(line[1:].split("/")[0]) for line in progress] == list(
        range(1, len(progress) + 1))
    report = json.loads((tmp_path / "dask" / "report.json").read_text())
    assert report["run"]["scheduler"].startswith("tcp://")


@pytest.mark.slow
def test_cli_dask_by_address(cluster: Any, tmp_path: Path,
                             capsys: pytest.CaptureFixture[str]) -> None:
    scene = SCENES / "lecture_1_four_spheres.json"
    out = tmp_path / "out"
    assert cli.main(["-q", "--executor", "dask", "--scheduler", cluster.scheduler_address,
                     "--size", "64x48", "--out", str(out), str(scene)]) == 0
    frame = json.loads((out / "lecture_1_four_spheres" / "64x48.json").read_text())
    assert frame["status"] == "ok" and frame["bodies"]
    assert (out / "lecture_1_four_spheres" / "64x48.png").is_file()


def test_dask_usage_errors(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                           capsys: pytest.CaptureFixture[str]) -> None:
    scene = str(SCENES / "lecture_1_four_spheres.json")
    assert cli.main(["--executor", "dask", scene]) == 2  # no scheduler
    err = capsys.readouterr().err
    assert "--scheduler ADDRESS" in err or "distributed" in err
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "distributed" else real(name, *a))
    assert cli.main(["--executor", "dask", "--scheduler", "tcp://127.0.0.1:1", scene]) == 2
    assert "pip install 'batchrender[dask]'" in capsys.readouterr().err
