"""Hostile names, environments and output targets (issue 21): a file or folder name of any
bytes, a path of any length, a terminal of any encoding, a stdout that cannot be written,
an output path that is not ours — each one line (or shown escaped), never a traceback, and
the good scene or submission beside it still rendered and reported."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from conftest import minimal_scene

from batchrender import cli
from batchrender.errors import ShaderError
from batchrender.glsl import expand
from batchrender.printable import GuardedStream, encoded, shown

REPO = Path(__file__).resolve().parent.parent


def batchrender(*args: str, env: dict[str, str] | None = None, cwd: Path | None = None,
                stdout: Any = subprocess.PIPE,
                timeout: float = 120) -> subprocess.CompletedProcess[str]:
    """The command as a user runs it: its own process, its own stdout."""
    full = {**os.environ, "PYTHONPATH": str(REPO), **(env or {})}
    return subprocess.run([sys.executable, "-m", "batchrender", *args], stdout=stdout,
                          stderr=subprocess.PIPE, text=True, env=full, cwd=cwd,
                          timeout=timeout, errors="surrogateescape")


def good_scene(folder: Path, name: str = "good.json") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    p = folder / name
    p.write_text(json.dumps(minimal_scene()))
    return p


# ---- the text helpers -------------------------------------------------------------------
def test_names_of_any_bytes_are_shown_escaped() -> None:
    name = os.fsdecode(b"\xe9t\xe9.json")  # as Python holds an undecodable name
    assert shown(name) == "\\xe9t\\xe9.json"
    assert shown("\ud800x") == "\\ud800x"  # JSON's lone surrogate
    assert shown("été ✓") == "été ✓"  # text UTF-8 holds stays as it is
    assert encoded(name) == b"\\xe9t\\xe9.json"
    assert encoded("été") == "été".encode()
    assert json.loads(json.dumps(shown(name))) == "\\xe9t\\xe9.json"


def test_an_ascii_stream_gets_ascii_marks() -> None:
    import io

    buf = io.BytesIO()
    s = io.TextIOWrapper(buf, encoding="ascii")
    from batchrender.printable import printable_streams

    printable_streams(s)
    s.write("✓ a ✗ b – c " + os.fsdecode(b"\xff") + " \u2603\n")
    s.flush()
    assert buf.getvalue() == b"+ a x b - c \\xff \\u2603\n"


def test_a_guarded_stream_keeps_the_first_error() -> None:
    class Full:
        def write(self, _t: str) -> int:
            raise OSError(28, "No space left on device")

        def flush(self) -> None:
            raise OSError(28, "No space left on device")

    g = GuardedStream(Full())
    assert g.write("abc") == 3
    g.flush()
    assert g.error is not None and g.error.errno == 28


# ---- names -----------------------------------------------------------------------------
@pytest.mark.gl
def test_a_scene_file_named_with_undecodable_bytes_beside_a_good_scene(tmp_path: Path) -> None:
    good = good_scene(tmp_path)
    odd = tmp_path / os.fsdecode(b"\xe9t\xe9.json")
    odd.write_text(good.read_text())
    broken = tmp_path / os.fsdecode(b"\xffbad.json")
    broken.write_text("{")
    run = batchrender("--out", str(tmp_path / "out"), str(odd), str(broken), str(good))
    assert run.returncode == 1, run.stderr
    assert "Traceback" not in run.stderr
    assert (tmp_path / "out" / "good" / "64x48.png").is_file()
    report = json.loads((tmp_path / "out" / "report.json").read_bytes())
    by = {s["file"]: s for s in report["scenes"]}
    assert by[str(tmp_path / "\\xe9t\\xe9.json")]["status"] == "ok"
    assert by[str(tmp_path / "\\xffbad.json")]["status"] == "failed"
    shown_name = tmp_path / "\\xffbad.json"
    assert f"failed: {shown_name}: " in run.stdout
    (tmp_path / "out" / "index.html").read_bytes().decode("utf-8")  # valid UTF-8


@pytest.mark.gl
@pytest.mark.parametrize("kind", ["one long name", "a long path"])
def test_a_path_of_100000_characters_is_one_line_beside_a_good_scene(
        tmp_path: Path, kind: str) -> None:
    good = good_scene(tmp_path)
    long = "a" * 100_000 + ".json" if kind == "one long name" else "a/" * 50_000 + "x.json"
    run = batchrender("-q", "--out", str(tmp_path / "out"), long, str(good), cwd=tmp_path)
    assert run.returncode == 1, run.stderr[-500:]
    assert "Traceback" not in run.stderr
    assert (tmp_path / "out" / "good" / "64x48.png").is_file()
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    bad = next(s for s in report["scenes"] if s["scene"] != "good")
    assert bad["error"] == f"{long}: cannot read: File name too long"
    assert len(bad["scene"]) <= 100


@pytest.mark.gl
def test_an_ascii_terminal_gets_ascii_marks(tmp_path: Path) -> None:
    good = good_scene(tmp_path)
    run = batchrender("--out", str(tmp_path / "out"), str(good),
                      env={"PYTHONIOENCODING": "ascii"})
    assert run.returncode == 0, run.stderr
    assert "Traceback" not in run.stderr
    assert "[1/1] + good 64x48" in run.stdout
    assert run.stdout.isascii()


@pytest.mark.gl
def test_a_student_folder_of_undecodable_bytes_is_graded_with_the_class(tmp_path: Path) -> None:
    pytest.importorskip("flip_evaluator")
    import shutil

    subs = tmp_path / "subs"
    shutil.copytree(REPO / "tests" / "submissions" / "correct", subs / "correct")
    shutil.copytree(REPO / "tests" / "submissions" / "correct", subs / os.fsdecode(b"\xff\xfe"))
    run = batchrender("grade", str(subs), "--out", str(tmp_path / "grades"), "-q",
                      timeout=300)
    assert run.returncode == 0, run.stderr
    assert "Traceback" not in run.stderr
    rows = (tmp_path / "grades" / "summary.csv").read_bytes().decode("utf-8").splitlines()
    assert len(rows) == 3 and rows[1].startswith("correct,10,10")


# ---- the commands' own output ----------------------------------------------------------
def test_schema_to_a_full_device_is_one_line() -> None:
    with open("/dev/full", "w") as full:  # noqa: PTH123 - a device
        run = batchrender("schema", stdout=full)
    assert run.returncode == 2
    assert run.stderr == "batchrender: cannot write to stdout: No space left on device\n"


@pytest.mark.gl
def test_a_render_to_a_full_stdout_is_reported_and_one_line(tmp_path: Path) -> None:
    good = good_scene(tmp_path)
    with open("/dev/full", "w") as full:  # noqa: PTH123 - a device
        run = batchrender("--out", str(tmp_path / "out"), str(good), stdout=full)
    assert run.returncode == 2
    assert run.stderr == "batchrender: cannot write to stdout: No space left on device\n"
    assert (tmp_path / "out" / "good" / "64x48.png").is_file()
    assert json.loads((tmp_path / "out" / "report.json").read_text())["scenes"]


@pytest.mark.parametrize("argv", [
    ["--out", "", "x.json"], ["grade", "subs", "--out", ""], ["check", ""],
    ["--junit", "", "x.json"], ["check", "out", "--junit", ""]])
def test_an_empty_output_path_is_a_usage_error(
        argv: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "expected a path, got ''" in err and "Traceback" not in err


def test_grade_out_a_file_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("flip_evaluator")
    (tmp_path / "subs" / "a").mkdir(parents=True)
    (tmp_path / "F").write_text("mine")
    assert cli.main(["grade", str(tmp_path / "subs"), "--out", str(tmp_path / "F")]) == 2
    assert capsys.readouterr().err == (f"batchrender grade: --out {tmp_path / 'F'}: expected "
                                       "a folder, found a file\n")
    assert (tmp_path / "F").read_text() == "mine"


# ---- writes over what is not ours ------------------------------------------------------
@pytest.mark.gl
@pytest.mark.parametrize(("target", "why"), [
    ("/dev/full", "cannot write: is not a regular file (a device or FIFO)"),
    ("/dev/null", "cannot write: is not a regular file (a device or FIFO)"),
    ("/dev/stdout", "cannot write: is a link: expected a new file or a regular one"),
    ("fifo", "cannot write: is not a regular file (a device or FIFO)"),
    ("folder", "expected a file, found a folder"),
    ("link", "cannot write: is a link: expected a new file or a regular one"),
])
@pytest.mark.parametrize("command", ["render", "check"])
def test_junit_is_refused_unless_a_regular_file_or_new(
        tmp_path: Path, target: str, why: str, command: str,
        capsys: pytest.CaptureFixture[str], gpu: Any) -> None:
    """The batch is rendered and reported; the JUnit file is not written over what is not
    ours (its temp file renamed over a device, a FIFO or a link would replace it)."""
    (tmp_path / "folder").mkdir()
    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "mine.xml").write_text("mine")
    (tmp_path / "link").symlink_to(tmp_path / "mine.xml")
    good = good_scene(tmp_path / "s")
    path = target if target.startswith("/") else str(tmp_path / target)
    out = tmp_path / "out"
    if command == "check":
        assert cli.main(["-q", "--out", str(out), str(good)]) == 0
        argv = ["check", "-q", str(out), "--junit", path]
    else:
        argv = ["-q", "--out", str(out), "--junit", path, str(good)]
    capsys.readouterr()
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    prefix = "batchrender: " if command == "render" else "batchrender check: "
    assert err.startswith(f"{prefix}{path}: {why}") and err.count("\n") == 1, err
    assert (tmp_path / "mine.xml").read_text() == "mine"
    assert (tmp_path / "link").is_symlink() and (tmp_path / "fifo").is_fifo()
    assert (out / "good" / "64x48.png").is_file() and (out / "report.json").is_file()


@pytest.mark.gl
@pytest.mark.parametrize("existing", [False, True])
def test_junit_into_a_new_or_regular_file_is_written(tmp_path: Path, existing: bool) -> None:
    good = good_scene(tmp_path)
    junit = tmp_path / "junit.xml"
    if existing:
        junit.write_text("old")
    assert cli.main(["-q", "--out", str(tmp_path / "out"), "--junit", str(junit),
                     str(good)]) == 0
    assert junit.read_text().startswith("<?xml")


# ---- shaders ---------------------------------------------------------------------------
def test_a_nul_byte_in_an_included_file_names_that_file_and_line(tmp_path: Path) -> None:
    (tmp_path / "lib.glsl").write_bytes(b"// a helper\nfloat f() { return 1.0; }\x00 junk\n")
    main = tmp_path / "x.frag"
    main.write_text('#version 330 core\n#include "lib.glsl"\nvoid main() {}\n')
    with pytest.raises(ShaderError) as e:
        expand(main, (), tmp_path)
    assert str(e.value) == (f"{tmp_path / 'lib.glsl'}:2: a NUL byte at column 26: expected "
                            "text (the GL driver would end the source there)")


def test_a_nul_byte_in_the_shader_itself_is_named(tmp_path: Path) -> None:
    main = tmp_path / "x.frag"
    main.write_bytes(b"#version 330 core\n\x00void main() {}\n")
    with pytest.raises(ShaderError, match=r"x\.frag:2: a NUL byte at column 1: expected text"):
        expand(main, (), tmp_path)
