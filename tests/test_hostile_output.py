"""What is already in ``--out`` and what stops a run (issue 13): a scene named like the run's
own files, ``--out`` a file, read-only or full, files, folders and links in the way, an
interrupted run's temp files, SIGINT and SIGTERM. Each case runs beside a good scene: one
line (no traceback), the documented exit code, the good scene's frame and the report
written, nothing written outside ``--out``."""

from __future__ import annotations

import errno
import io
import json
import os
import signal
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import HANG_S, ROOT, minimal_scene

from batchrender import cli


def write(path: Path, obj: Any) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj))
    return path


def run(capsys: pytest.CaptureFixture[str], *argv: str | Path) -> tuple[int, str, str]:
    code = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    assert "Traceback" not in captured.out + captured.err
    return code, captured.out, captured.err


def one_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, err
    return lines[0]


def files_under(folder: Path) -> set[Path]:
    return set(folder.rglob("*"))


@pytest.fixture
def good(tmp_path: Path) -> Path:
    return write(tmp_path / "scenes" / "good.json", minimal_scene())


def report_of(out: Path) -> dict[str, Any]:
    report: dict[str, Any] = json.loads((out / "report.json").read_text())
    return {s["scene"]: s for s in report["scenes"]} | {"": report}


def assert_good_written(out: Path) -> dict[str, Any]:
    assert (out / "good" / "64x48.png").is_file()
    by = report_of(out)
    assert by["good"]["status"] == "ok"
    assert (out / "index.html").is_file()
    return by


@pytest.mark.gl
@pytest.mark.parametrize("name", ["report.json", "index.html"])
def test_a_scene_named_like_the_runs_own_files_gets_another_folder(
        name: str, tmp_path: Path, good: Path, capsys: pytest.CaptureFixture[str],
        gpu: Any) -> None:
    odd = write(tmp_path / "scenes" / f"{name}.json", minimal_scene())
    before = files_under(tmp_path) - files_under(tmp_path / "out")
    out = tmp_path / "out"
    code, _, err = run(capsys, "--out", out, good, odd)
    assert code == 0, err
    by = assert_good_written(out)
    assert (out / name).is_file()
    renamed = f"{name}-scene"
    assert by[renamed]["status"] == "ok"
    assert any(renamed in n and name in n for n in by[renamed]["notes"]), by[renamed]["notes"]
    assert (out / renamed / "64x48.png").is_file()
    assert json.loads((out / renamed / "64x48.json").read_text())["png"] == f"{renamed}/64x48.png"
    assert files_under(tmp_path) - files_under(out) - {out} == before


def test_out_is_a_file(tmp_path: Path, good: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    out.write_text("not a folder")
    code, _, err = run(capsys, "--out", out, good)
    assert code == 2
    line = one_line(err)
    assert str(out) in line and "expected a folder" in line
    assert out.read_text() == "not a folder"


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_out_is_read_only(tmp_path: Path, good: Path,
                          capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    out.mkdir(mode=0o500)
    try:
        code, _, err = run(capsys, "--out", out, good)
    finally:
        out.chmod(0o700)
    assert code == 2
    assert str(out) in one_line(err)
    assert not any(out.iterdir())


def test_out_cannot_be_created(tmp_path: Path, good: Path, monkeypatch: pytest.MonkeyPatch,
                               capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ro" / "out"
    real = Path.mkdir

    def mkdir(self: Path, *args: Any, **kwargs: Any) -> None:
        if self.is_relative_to(tmp_path / "ro"):
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(self))
        real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "mkdir", mkdir)
    code, _, err = run(capsys, "--out", out, good)
    assert code == 2
    line = one_line(err)
    assert str(out) in line and "expected a folder it can write into" in line
    assert "Permission denied" in line


def test_out_on_a_full_disk(tmp_path: Path, good: Path, monkeypatch: pytest.MonkeyPatch,
                            capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    real = os.open

    def full(path: Any, *args: Any, **kwargs: Any) -> int:
        if str(path).startswith(str(out)):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return real(path, *args, **kwargs)

    monkeypatch.setattr(os, "open", full)
    code, _, err = run(capsys, "--out", out, good)
    assert code == 2
    line = one_line(err)
    assert str(out) in line and os.strerror(errno.ENOSPC) in line
    assert not out.exists()  # the folder the probe made is gone again


@pytest.mark.gl
def test_the_disk_fills_while_a_frame_is_written(tmp_path: Path, good: Path,
                                                  monkeypatch: pytest.MonkeyPatch,
                                                  capsys: pytest.CaptureFixture[str],
                                                  gpu: Any) -> None:
    """The probe passed, then the disk filled: that frame fails with one line naming its
    file, the other scene is written and reported, and nothing half-written is left."""
    bad = write(tmp_path / "scenes" / "full.json", minimal_scene())
    out = tmp_path / "out"
    real = os.fdopen

    class Full(io.RawIOBase):  # a file on a disk that is full
        def __init__(self, fd: int, closefd: bool) -> None:
            self.fd, self.closefd = fd, closefd

        def write(self, data: Any) -> int:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        def close(self) -> None:
            if self.closefd:
                os.close(self.fd)
            super().close()

    def fdopen(fd: int, *args: Any, **kwargs: Any) -> Any:
        target = str(Path(f"/proc/self/fd/{fd}").readlink())
        if target.startswith(str(out / "full" / ".64x48.png.")):
            return Full(fd, kwargs.get("closefd", True))
        return real(fd, *args, **kwargs)

    monkeypatch.setattr(os, "fdopen", fdopen)
    code, outp, err = run(capsys, "--out", out, good, bad)
    assert code == 1, err
    assert "Traceback" not in outp + err
    by = assert_good_written(out)
    (frame,) = by["full"]["frames"]
    assert frame["status"] == "failed"
    assert frame["error"].count("\n") == 0 and os.strerror(errno.ENOSPC) in frame["error"]
    assert str(out / "full") in frame["error"] and "internal error" not in frame["error"]
    assert not list(out.rglob("*.tmp")) and not (out / "full" / "64x48.png").exists()


@pytest.mark.gl
def test_a_file_where_a_scenes_folder_goes(tmp_path: Path, good: Path,
                                           capsys: pytest.CaptureFixture[str],
                                           gpu: Any) -> None:
    other = write(tmp_path / "scenes" / "other.json", minimal_scene())
    out = tmp_path / "out"
    out.mkdir()
    (out / "other").write_text("in the way")
    code, stdout, _ = run(capsys, "--out", out, other, good)
    assert code == 1
    by = assert_good_written(out)
    assert by["other"]["status"] == "failed"
    assert str(out / "other") in by["other"]["error"]
    assert "found a file" in by["other"]["error"]
    assert (out / "other").read_text() == "in the way"
    assert f"failed: {out / 'other'}" in stdout


@pytest.mark.gl
def test_a_folder_where_a_frame_goes(tmp_path: Path, good: Path,
                                     capsys: pytest.CaptureFixture[str], gpu: Any) -> None:
    two = write(tmp_path / "scenes" / "two.json",
                minimal_scene(render={"sizes": ["64x48", "32x24"]}))
    out = tmp_path / "out"
    (out / "two" / "64x48.png").mkdir(parents=True)
    code, _, _ = run(capsys, "--out", out, two, good)
    assert code == 1
    by = assert_good_written(out)
    frames = by["two"]["frames"]
    assert [f["size"] for f in frames] == ["64x48", "32x24"]
    assert frames[0]["status"] == "failed"
    assert str(out / "two" / "64x48.png") in frames[0]["error"]
    assert "found a folder" in frames[0]["error"]
    assert frames[1]["status"] == "ok" and (out / "two" / "32x24.png").is_file()


@pytest.mark.gl
def test_junit_names_a_folder(tmp_path: Path, good: Path,
                              capsys: pytest.CaptureFixture[str], gpu: Any) -> None:
    junit = tmp_path / "junit"
    junit.mkdir()
    out = tmp_path / "out"
    code, _, err = run(capsys, "--out", out, "--junit", junit, good)
    assert code == 2
    line = one_line(err)
    assert str(junit) in line and "expected a file" in line
    assert_good_written(out)
    assert not any(junit.iterdir())


@pytest.mark.gl
def test_a_link_out_of_out_is_not_followed(tmp_path: Path, good: Path,
                                           capsys: pytest.CaptureFixture[str],
                                           gpu: Any) -> None:
    other = write(tmp_path / "scenes" / "other.json", minimal_scene())
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = tmp_path / "out"
    out.mkdir()
    (out / "other").symlink_to(elsewhere)
    code, _, _ = run(capsys, "--out", out, other, good)
    assert code == 1
    by = assert_good_written(out)
    assert by["other"]["status"] == "failed"
    assert str(out / "other") in by["other"]["error"]
    assert "symbolic link" in by["other"]["error"]
    assert not any(elsewhere.iterdir())


@pytest.mark.gl
def test_an_interrupted_runs_temp_files_are_removed(tmp_path: Path, good: Path,
                                                    capsys: pytest.CaptureFixture[str],
                                                    gpu: Any) -> None:
    out = tmp_path / "out"
    stale = [out / "good" / ".64x48.png.0123456789ab.tmp", out / ".report.json.abcdef012345.tmp"]
    kept = [out / "good" / ".notes.tmp", out / "good" / "keep.0123456789ab.tmp",
            out / "good" / ".x.0123456789abc.tmp", tmp_path / ".report.json.0123456789ab.tmp"]
    (out / "good" / ".64x48.json.0123456789ab.tmp").mkdir(parents=True)  # a folder: kept
    for p in stale + kept:
        p.write_bytes(b"partial")
    code, _, err = run(capsys, "--out", out, good)
    assert code == 0, err
    assert_good_written(out)
    assert not any(p.exists() for p in stale)
    assert all(p.is_file() for p in kept)
    assert (out / "good" / ".64x48.json.0123456789ab.tmp").is_dir()


def _stop_after_first_frame(monkeypatch: pytest.MonkeyPatch, stop: Any,
                            during: bool = False) -> None:
    """``stop()`` as the second frame starts, or (``during``) as the first one ends."""
    from batchrender.worker import Worker

    real = Worker.run
    done: list[Any] = []

    def run_one(self: Worker, task: Any) -> Any:
        if done and not during:
            stop()
        done.append(task)
        frame = real(self, task)
        if during and len(done) == 1:
            stop()
        return frame

    monkeypatch.setattr(Worker, "run", run_one)


def _interrupted(tmp_path: Path, good: Path, capsys: pytest.CaptureFixture[str],
                 expected: int, name: str) -> None:
    later = write(tmp_path / "scenes" / "later.json", minimal_scene())
    out = tmp_path / "out"
    code, _, err = run(capsys, "--out", out, "--junit", tmp_path / "junit.xml", good, later)
    assert code == expected
    suites = {el.get("name"): el for el in ET.parse(tmp_path / "junit.xml").getroot()}
    stopped = suites["batchrender.later"]
    assert stopped.get("failures") == "0" and stopped.get("skipped") == stopped.get("tests") != "0"
    line = one_line(err)
    assert f"interrupted by {name}" in line and str(out / "report.json") in line
    by = assert_good_written(out)
    assert by[""]["run"]["interrupted"] == name
    # the scene the run did not get to is neither ok nor failed: interrupted, everywhere
    assert by["later"]["status"] == "interrupted"
    assert "not rendered" in by["later"]["error"] and name in by["later"]["error"]
    assert [(f["size"], f["status"]) for f in by["later"]["frames"]] == [("64x48", "interrupted")]
    assert by[""]["summary"]["scenes_failed"] == 0
    assert by[""]["summary"]["scenes_interrupted"] == 1
    assert by[""]["summary"]["frames_interrupted"] == 1
    assert not (out / "later" / "64x48.png").exists()
    assert not (out / "later" / "64x48.json").exists()  # no record of a frame never rendered
    page = (out / "index.html").read_text()
    later = page[page.index('data-scene="later"'):]
    assert 'data-status="interrupted"' in later[:200] and "not rendered" in later
    assert 'class="thumb stopped placeholder"' in later and "thumb failed" not in later
    assert by["later"]["check"]["unmeasured"] == {
        "64x48": "not rendered: the run was interrupted first"}


@pytest.mark.gl
def test_sigint_reports_what_was_rendered(tmp_path: Path, good: Path,
                                          monkeypatch: pytest.MonkeyPatch,
                                          capsys: pytest.CaptureFixture[str], gpu: Any) -> None:
    def sigint() -> None:
        raise KeyboardInterrupt

    _stop_after_first_frame(monkeypatch, sigint)
    _interrupted(tmp_path, good, capsys, 130, "SIGINT")


@pytest.mark.gl
def test_sigterm_reports_what_was_rendered(tmp_path: Path, good: Path,
                                           monkeypatch: pytest.MonkeyPatch,
                                           capsys: pytest.CaptureFixture[str],
                                           gpu: Any) -> None:
    """A signal during a frame is acted on when it is finished (a GL call does not survive an
    exception from inside it): the next frame is not rendered."""
    before = signal.getsignal(signal.SIGTERM)
    _stop_after_first_frame(monkeypatch, lambda: os.kill(os.getpid(), signal.SIGTERM),
                            during=True)
    _interrupted(tmp_path, good, capsys, 143, "SIGTERM")
    assert signal.getsignal(signal.SIGTERM) is before


def _as_a_user(tmp_path: Path, *argv: str | Path,
               env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    """The command in a process of its own, with a home of its own and no Mesa settings."""
    home = tmp_path / "home"
    home.mkdir(exist_ok=True)
    base = {k: v for k, v in os.environ.items() if not k.startswith(("MESA_", "XDG_"))}
    return subprocess.run([sys.executable, "-m", "batchrender", *map(str, argv)],
                          env={**base, "HOME": str(home), **(env or {})}, cwd=tmp_path,
                          capture_output=True, text=True, timeout=HANG_S, check=False)


@pytest.mark.gl
@pytest.mark.parametrize("jobs", ["1", "2"])
def test_the_drivers_shader_cache_stays_inside_out(tmp_path: Path, jobs: str) -> None:
    """Mesa's on-disk shader cache (by default ~/.cache/mesa_shader_cache) is written inside
    --out, by the rendering processes and the compile-check's child alike; `check` on the
    folder ignores it."""
    shaders = tmp_path / "scenes"
    shaders.mkdir()
    (shaders / "my.vert").write_text((ROOT / "shaders" / "constant.vert").read_text())
    (shaders / "my.frag").write_text("#version 330 core\nout vec4 c;\n"
                                     "void main() { c = vec4(0.25, 0.5, 0.75, 1.0); }\n")
    own = minimal_scene(materials={"m": {"shader": {"vertex": "my.vert",
                                                    "fragment": "my.frag"}}})
    files = [write(shaders / "a.json", minimal_scene()), write(shaders / "b.json", own)]
    r = _as_a_user(tmp_path, "-q", "--jobs", jobs, "--out", "out", *files)
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""  # Mesa says when it cannot make the folder (out/ did not exist)
    assert not (tmp_path / "home" / ".cache").exists()
    cached = list((tmp_path / "out" / ".cache").rglob("*"))
    assert any(p.is_file() for p in cached), "Mesa wrote no cache at all: nothing was tested"
    assert set(tmp_path.iterdir()) == {tmp_path / "home", tmp_path / "out", shaders}
    c = _as_a_user(tmp_path, "check", "out")
    assert c.returncode == 0, c.stdout + c.stderr
    assert ".cache" not in c.stdout + c.stderr


@pytest.mark.gl
def test_a_users_own_mesa_cache_setting_is_kept(tmp_path: Path) -> None:
    good = write(tmp_path / "good.json", minimal_scene())
    r = _as_a_user(tmp_path, "-q", "--out", "out", good,
                   env={"MESA_SHADER_CACHE_DISABLE": "true"})
    assert r.returncode == 0, r.stderr
    assert not (tmp_path / "out" / ".cache").exists()
    assert not (tmp_path / "home" / ".cache").exists()


@pytest.mark.gl
def test_a_scene_with_nothing_to_draw_renders_its_background(
        tmp_path: Path, good: Path, capsys: pytest.CaptureFixture[str], gpu: Any) -> None:
    """Only an empty group: no vertex to capture (mapping 0 bytes of the capture buffer
    failed as an internal error); the frame is the background and the check has nothing."""
    bare = write(tmp_path / "scenes" / "bare.json",
                 minimal_scene(objects=[{"name": "g", "children": []}]))
    code, outp, err = run(capsys, "--out", tmp_path / "out", good, bare)
    assert code == 0, outp + err
    by = assert_good_written(tmp_path / "out")
    assert by["bare"]["status"] == "ok" and by["bare"]["check"]["status"] == "vacuous"
    from PIL import Image

    img = np.asarray(Image.open(tmp_path / "out" / "bare" / "64x48.png"))
    assert (img == img[0, 0]).all()  # one colour: the background
