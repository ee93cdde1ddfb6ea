"""The CI workflows `.github/workflows/render-matrix.yml` and `ranges.yml`: their structure,
checked as data.

Nothing here runs GitHub Actions; it checks what a typo would break: the YAML parses, the
matrix sizes are valid and cover every shipped scene's sizes, each render job renders at
its matrix size and uploads out/, and the gather job depends on the render jobs, downloads
every artifact into one out/ and runs `batchrender check` with JUnit output; the ranges
workflow installs the lowest and the newest versions pyproject allows and runs `make test`
on them.
"""

from __future__ import annotations

import json
import re
from typing import Any

import pytest
from conftest import ROOT, SCENES

from batchrender.sizes import parse_size

yaml = pytest.importorskip("yaml", reason="pyyaml is in the test extra: pip install -e '.[test]'")

WORKFLOW = ROOT / ".github" / "workflows" / "render-matrix.yml"
RANGES = ROOT / ".github" / "workflows" / "ranges.yml"


def load(path: Any) -> dict[Any, Any]:
    doc = yaml.safe_load(path.read_text())
    assert isinstance(doc, dict)
    return doc


@pytest.fixture(scope="module")
def wf() -> dict[Any, Any]:
    return load(WORKFLOW)


def well_formed(wf: dict[Any, Any]) -> None:
    # YAML 1.1 reads the key `on` as the boolean True
    triggers = wf.get("on", wf.get(True))
    assert triggers and {"push", "pull_request"} <= set(triggers)
    for job in wf["jobs"].values():
        assert job["runs-on"].startswith("ubuntu")
        for s in steps(job):
            assert ("uses" in s) != ("run" in s), s  # each step does exactly one thing
            if "uses" in s:
                assert re.fullmatch(r"[\w.-]+/[\w.-]+@v\d+", s["uses"]), s["uses"]


def steps(job: dict[str, Any]) -> list[dict[str, Any]]:
    out = job["steps"]
    assert isinstance(out, list) and all(isinstance(s, dict) for s in out)
    return out


def runs(job: dict[str, Any]) -> str:
    return "\n".join(s.get("run", "") for s in steps(job))


def uses(job: dict[str, Any], action: str) -> list[dict[str, Any]]:
    return [s for s in steps(job) if str(s.get("uses", "")).split("@")[0] == action]


def test_it_parses_and_triggers(wf: dict[Any, Any]) -> None:
    well_formed(wf)
    assert set(wf["jobs"]) == {"render", "sequence", "gather"}


def test_matrix_sizes_are_valid_and_cover_the_shipped_scenes(wf: dict[Any, Any]) -> None:
    strategy = wf["jobs"]["render"]["strategy"]
    assert strategy["fail-fast"] is False  # a failing size must not cancel the others
    sizes = strategy["matrix"]["size"]
    assert isinstance(sizes, list) and len(sizes) == len(set(sizes)) >= 2
    for z in sizes:
        w, h = parse_size(z)
        assert z == f"{w}x{h}"  # canonical: the gathered file names are <W>x<H>.json
    shipped = {z for f in SCENES.glob("*.json") for z in json.loads(f.read_text())["render"]
               .get("sizes", ["640x480"])}
    assert shipped <= set(sizes), shipped - set(sizes)


def test_render_jobs_render_their_size_and_upload_out(wf: dict[Any, Any]) -> None:
    render = wf["jobs"]["render"]
    text = runs(render)
    assert "apt-get install -y libegl1 libgl1-mesa-dri" in text
    assert re.search(r"pip install \.(\s|$)", text)
    cmd = next(line for line in text.splitlines() if line.strip().startswith("batchrender"))
    assert "--size ${{ matrix.size }}" in cmd and "--out out" in cmd and "scenes/" in cmd
    assert "--no-check" not in cmd  # the measures are what the gather job checks
    (up,) = uses(render, "actions/upload-artifact")
    assert up["with"]["path"].rstrip("/") == "out"
    assert "${{ matrix.size }}" in up["with"]["name"]  # one artifact per job
    assert up.get("if") == "${{ !cancelled() }}"  # a failed job's frames still reach gather


def test_gather_depends_on_render_and_checks_everything(wf: dict[Any, Any]) -> None:
    render, gather = wf["jobs"]["render"], wf["jobs"]["gather"]
    needs = gather["needs"]
    assert (needs if isinstance(needs, list) else [needs]) == ["render"]
    assert gather.get("if") == "${{ !cancelled() }}"
    (down,) = uses(gather, "actions/download-artifact")
    (up,) = uses(render, "actions/upload-artifact")
    pattern = down["with"]["pattern"]
    name = up["with"]["name"].replace("${{ matrix.size }}", "640x480")
    assert re.fullmatch(pattern.replace("*", ".*"), name)  # downloads every render artifact
    assert down["with"]["merge-multiple"] is True and down["with"]["path"] == "out"
    order = [s.get("uses", s.get("run", "")) for s in steps(gather)]
    i_down = next(i for i, s in enumerate(order) if "download-artifact" in s)
    i_check = next(i for i, s in enumerate(order) if "batchrender check out" in s)
    assert i_down < i_check
    assert re.search(r"batchrender check out --junit (\S+)", order[i_check])
    junit = re.search(r"--junit (\S+)", order[i_check]).group(1)  # type: ignore[union-attr]
    (report,) = uses(gather, "actions/upload-artifact")
    uploaded = report["with"]["path"]
    assert junit in uploaded and "out/report.json" in uploaded and "out/index.html" in uploaded
    assert report.get("if") == "${{ !cancelled() }}"  # uploaded when the check fails too


def test_one_job_renders_every_size_in_one_process(wf: dict[Any, Any]) -> None:
    # a mistake carried from one size to the next only shows where one renderer draws
    # several sizes: the sequence job renders every matrix size in one batchrender run
    sizes = wf["jobs"]["render"]["strategy"]["matrix"]["size"]
    cmd = runs(wf["jobs"]["sequence"])
    assert re.findall(r"--size (\S+)", cmd) == sizes
    assert "scenes/*.json" in cmd and "--no-check" not in cmd


def test_the_readme_explains_it() -> None:
    readme = (ROOT / "README.md").read_text()
    assert "## The resolution matrix" in readme
    assert ".github/workflows/render-matrix.yml" in readme
    assert "batchrender check out" in readme and "--shard" in readme


def test_the_ranges_job_runs_make_test_at_both_ends() -> None:
    wf = load(RANGES)
    well_formed(wf)
    assert "schedule" in wf.get("on", wf.get(True))  # a new release shows within a week
    (job,) = wf["jobs"].values()
    strategy = job["strategy"]
    assert strategy["fail-fast"] is False
    assert strategy["matrix"]["resolution"] == ["lowest-direct", "highest"]
    cmds = [" ".join(s["run"].split()) for s in steps(job) if "run" in s]
    assert "apt-get install -y libegl1 libgl1-mesa-dri" in "\n".join(cmds)
    # uv itself from its pinned, hashed requirements; then the ranges, not the lock
    uv = next(c for c in cmds if "lock-tool.txt" in c)
    assert "--require-hashes" in uv
    install = next(c for c in cmds if "--resolution" in c)
    assert "--resolution ${{ matrix.resolution }}" in install and "-e '.[test]'" in install
    assert "test.txt" not in install
    assert cmds[-1] == "make test INSTALL="
    assert steps(job)[-1]["env"]["CI"] == "true"  # a missing GL context fails, not skips
    # `INSTALL=` leaves out only the lock install: lint and test run the same commands
    make = (ROOT / "Makefile").read_text()
    assert "INSTALL ?= $(STAMP)" in make
    assert re.search(r"^lint: \$\(INSTALL\)$", make, re.M)
    assert re.search(r"^test: lint$", make, re.M)
    # .ci/run stays the locked `make test`
    assert (ROOT / ".ci" / "run").read_text().rstrip().endswith("exec make test")
