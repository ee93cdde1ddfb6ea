"""The compile-check (issue 13): a program with shaders of the scene's own is compiled, linked
and drawn once in a child process first, so a GL driver that runs out of memory or crashes
on it fails that scene alone; verdicts are cached per source; batchrender's own shaders are
never sent to the child."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from conftest import ROOT, minimal_scene

from batchrender import cli
from batchrender.errors import ShaderError
from batchrender.gl import compile_check
from batchrender.gl.compile_check import CompileCheck, counts
from batchrender.glsl import ProgramSpec, Source, shader_dir

pytestmark = pytest.mark.gl

VERTEX = (shader_dir() / "constant.vert").read_text()  # the scenes get a copy: not built-in
GOOD_FRAG = ("#version 330 core\nout vec4 color;\n"
             "void main() { color = vec4(1.0, 0.5, 0.2, 1.0); }\n")
#: LLVM allocates the array at the first draw: 5.5 GB without a limit (issue 13)
HUGE_ARRAY = ("#version 330 core\nout vec4 color;\nuniform int k;\n"
              "void main() {\n    float a[10000000];\n    a[k] = 1.0;\n"
              "    color = vec4(a[k + 1]);\n}\n")
#: each macro twice the last: 2^30 terms, in statements far below glsl's length limits;
#: Mesa's preprocessor segfaults in under a second (found while building the check)
DOUBLING = ("#version 330 core\nout vec4 color;\nuniform float u;\n#define A0 u\n"
            + "".join(f"#define A{i + 1} (A{i}+A{i})\n" for i in range(30))
            + "void main() { color = vec4(A30); }\n")
GIB = 1 << 30


def shader_scene(folder: Path, fragment: str, vertex: str = VERTEX) -> Path:
    """``folder/scene.json`` with one sphere in a material of its own vertex and fragment
    shader (``my.vert``, ``my.frag``)."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "my.vert").write_text(vertex)
    (folder / "my.frag").write_text(fragment)
    scene = minimal_scene(materials={"m": {"shader": {"vertex": "my.vert",
                                                       "fragment": "my.frag"}}})
    path = folder / f"{folder.name}.json"
    path.write_text(json.dumps(scene))
    return path


def run_batch(tmp_path: Path, bad_fragment: str) -> tuple[int, int, dict[str, Any], Path]:
    """``batchrender -q --out OUT bad.json good.json`` as its own process: exit code, peak
    RSS in bytes (ru_maxrss: the process and the children it waited for), the report."""
    bad = shader_scene(tmp_path / "bad", bad_fragment)
    good = tmp_path / "good.json"
    good.write_text(json.dumps(minimal_scene()))
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "batchrender", "-q", "--out", str(out),
                             str(bad), str(good)], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    report = json.loads((out / "report.json").read_text())
    return proc.returncode, usage.ru_maxrss * 1024, report, out


def bad_entry(report: dict[str, Any], out: Path) -> str:
    """The good scene rendered and ok; the bad scene's error line."""
    by = {s["scene"]: s for s in report["scenes"]}
    assert by["good"]["status"] == "ok"
    assert (out / "good" / "64x48.png").is_file()
    assert by["bad"]["status"] == "failed"
    error: str = by["bad"]["error"]
    assert len(error.splitlines()) == 1, error
    return error


def test_an_out_of_memory_shader_fails_its_scene_in_bounded_memory(tmp_path: Path) -> None:
    code, peak, report, out = run_batch(tmp_path, HUGE_ARRAY)
    assert code == 1  # README: some scene failed, the others rendered and reported
    error = bad_entry(report, out)
    frag = tmp_path / "bad" / "my.frag"
    assert error.endswith(f"{frag}: compiling needed more than {compile_check.MEMORY_MB} MiB "
                          "(the GL driver ran out of memory)"), error
    assert peak < 2 * GIB, f"peak RSS {peak / GIB:.2f} GiB"


def test_a_driver_crash_fails_its_scene(tmp_path: Path) -> None:
    code, peak, report, out = run_batch(tmp_path, DOUBLING)
    assert code == 1
    error = bad_entry(report, out)
    assert f"{tmp_path / 'bad' / 'my.frag'}: the GL driver crashed" in error, error
    assert error.endswith("(SIGSEGV)"), error
    assert peak < 2 * GIB, f"peak RSS {peak / GIB:.2f} GiB"


def spec_in(folder: Path, fragment: str = GOOD_FRAG) -> ProgramSpec:
    shader_scene(folder, fragment)
    return ProgramSpec(folder / "my.vert", folder / "my.frag", root=folder)


def test_the_same_sources_are_checked_once(gpu: Any, tmp_path: Path) -> None:
    before = counts.checks
    gpu.program(spec_in(tmp_path / "a"))
    assert counts.checks == before + 1
    gpu.program(spec_in(tmp_path / "b"))  # other files, the same text: the cached verdict
    assert counts.checks == before + 1
    gpu.program(spec_in(tmp_path / "c", GOOD_FRAG.replace("0.5", "0.25")))  # new text
    assert counts.checks == before + 2


def test_a_batch_checks_a_shared_source_once(tmp_path: Path) -> None:
    """Two scenes in two folders with the same shader text, the frame check off (no id
    pass): one program's text, one child."""
    a = shader_scene(tmp_path / "a", GOOD_FRAG.replace("0.5", "0.75"))
    b = shader_scene(tmp_path / "b", GOOD_FRAG.replace("0.5", "0.75"))
    asked, before = counts.asked, counts.checks
    assert cli.main(["-q", "--no-check", "--out", str(tmp_path / "out"), str(a), str(b)]) == 0
    assert counts.asked == asked + 2  # each scene's program came to the check
    assert counts.checks == before + 1


def test_builtin_shaders_are_never_sent(tmp_path: Path) -> None:
    scene = tmp_path / "shipped.json"
    scene.write_text(json.dumps(minimal_scene(materials={
        "m": {"shader": "phong"}, "c": {"shader": "constant"},
        "l": {"shader": "lambert"}, "b": {"shader": "blinn"}})))
    asked, before = counts.asked, counts.checks
    assert cli.main(["-q", "--out", str(tmp_path / "out"), str(scene),
                     str(ROOT / "scenes" / "lecture_3_models_and_shaders.json"),
                     "--size", "64x48"]) == 0
    assert (counts.asked, counts.checks) == (asked, before)


def test_a_crash_costs_its_child_only(tmp_path: Path) -> None:
    """In this process: the crash is the child's; the next program gets a fresh child."""
    check = CompileCheck()
    files = (tmp_path / "x.vert", tmp_path / "x.frag")
    spec = ProgramSpec(*files)
    started = counts.processes
    with pytest.raises(ShaderError, match=r"x\.frag: the GL driver crashed .*\(SIGSEGV\)$"):
        check(spec, Source(VERTEX, files[:1]), Source(DOUBLING, files[1:]))
    check(spec, Source(VERTEX, files[:1]), Source(GOOD_FRAG.replace("0.5", "0.0625"),
                                                  files[1:]))
    assert counts.processes == started + 2  # the one that crashed (or its retry), a new one


def test_compile_errors_keep_their_file_and_line(gpu: Any, tmp_path: Path) -> None:
    before = counts.checks
    bad = GOOD_FRAG.replace("void main()", "float x = ;\nvoid main()")
    with pytest.raises(ShaderError, match=rf"^{tmp_path / 'e' / 'my.frag'}:3: error"):
        gpu.program(spec_in(tmp_path / "e", bad))
    assert counts.checks == before + 1  # the child saw it; the error is the driver's own


def test_a_timeout_is_one_line_naming_the_files(tmp_path: Path) -> None:
    """A limit already over when the answer is awaited: the child is stopped before it can
    answer, however fast the machine and whether or not it was running already (another
    memory limit: a child of its own, not the running one). No shader is endless here: llvmpipe
    leaves a loop after at most 65535 turns (a 3·10⁷-turn loop drew in 0.15 s), and the check
    draws 16 pixels."""
    spec_in(tmp_path / "t")
    files = (tmp_path / "t" / "my.vert", tmp_path / "t" / "my.frag")
    vs, fs = Source(VERTEX, files[:1], "vertex"), Source(GOOD_FRAG, files[1:], "fragment")
    with pytest.raises(ShaderError) as e:
        CompileCheck(memory_mb=1000, timeout_s=0.0)(ProgramSpec(*files), vs, fs)
    assert str(e.value) == (f"{files[0]} + {files[1]}: compiling, linking and drawing it once "
                            "took more than 0 s (stopped)")


def test_the_switch_compiles_in_process(tmp_path: Path) -> None:
    from batchrender.gl.resources import Gpu

    g = Gpu(compile_check=False)
    try:
        before = counts.checks
        g.program(spec_in(tmp_path / "s", GOOD_FRAG.replace("0.5", "0.125")))
        assert counts.checks == before
    finally:
        g.release()


def test_which_sources_are_builtin(tmp_path: Path) -> None:
    own = Source("", (shader_dir() / "lit.frag", shader_dir() / "lighting.glsl"))
    theirs = Source("", (tmp_path / "lit.frag",))
    mixed = Source("", (shader_dir() / "lit.frag", tmp_path / "x.glsl"))
    assert compile_check.is_builtin(own)
    assert not compile_check.is_builtin(theirs)
    assert not compile_check.is_builtin(mixed)

