"""Hostile input to `check`, shaders and `grade` (issue 13): each becomes one line naming
the file and what was expected, never a traceback."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from conftest import HANG_S

from batchrender import cli
from batchrender.frame_check import BodyMeasure
from batchrender.records import FrameRecord, SceneRecord

SIZES = ("64x48", "32x24")


def body(**kw: Any) -> dict[str, Any]:
    b = BodyMeasure(0, "ball", 8, 1e-4, 1e-3, 0.1, (-0.1, -0.1, 0.1, 0.1), True,
                    (32.0, 24.0), (32.0, 24.0), "", 1e-3).as_dict()
    b.update(kw)
    return b


def frame(scene: str, size: str, **kw: Any) -> dict[str, Any]:
    d = FrameRecord(scene, size, "ok", png=f"{scene}/{size}.png", samples=0,
                    bodies=[BodyMeasure.from_dict(body())]).as_dict()
    d.update(kw)
    return d


def out_dir(tmp_path: Path) -> Path:
    """Two good scenes, "bad" and "good", each at two sizes."""
    out = tmp_path / "out"
    for s in ("bad", "good"):
        (out / s).mkdir(parents=True)
        meta = SceneRecord(s, f"{s}.json", "ok", sizes=list(SIZES)).meta_dict()
        (out / s / "scene.json").write_text(json.dumps(meta))
        for z in SIZES:
            (out / s / f"{z}.json").write_text(json.dumps(frame(s, z)))
    return out


def _no_extent() -> dict[str, Any]:
    b = body()
    del b["extent"]
    return b


CASES: dict[str, tuple[str, Any, str | tuple[str, ...]]] = {
    "frame a list": ("64x48.json", [], "expected a frame record (a JSON object), got a list"),
    "frame null": ("64x48.json", None, "expected a frame record (a JSON object), got null"),
    "frame a string": ("64x48.json", "x", "expected a frame record (a JSON object)"),
    "scene.json []": ("scene.json", [], "expected a scene record (a JSON object), got a list"),
    "bodies a string": ("64x48.json", frame("bad", "64x48", bodies="abc"),
                        "'bodies': expected null or a list"),
    "body without extent": ("64x48.json", frame("bad", "64x48", bodies=[_no_extent()]),
                            "'extent': expected null or 4 finite numbers, missing"),
    "worst null": ("64x48.json", frame("bad", "64x48", bodies=[body(worst=None)]),
                   "'worst': expected a finite number"),
    # NaN and Infinity are refused by the reader (as in a scene), with their JSON path
    "worst NaN": ("64x48.json", frame("bad", "64x48", bodies=[body(worst=float("nan"))]),
                  "'bodies[0].worst': NaN is not valid JSON"),
    "size abc in the record": ("64x48.json", frame("bad", "abc"),
                               "'size': expected a size such as 640x480"),
    "size abc in scene.json": ("scene.json", SceneRecord("bad", "b.json", "ok",
                                                         sizes=["abc"]).meta_dict(),
                               "'sizes': expected a list of sizes"),
    "scene a number": ("scene.json", {"scene": 5, "file": "b.json"},
                       "'scene': expected a string"),
    "samples a string": ("64x48.json", frame("bad", "64x48", samples="4"),
                         "'samples': expected a whole number"),
    "render_ms infinite": ("64x48.json", frame("bad", "64x48", render_ms=float("inf")),
                           "'render_ms': Infinity is not valid JSON"),
}


class Raw(str):
    """A record's text, written as it is (not through json.dumps)."""


HUGE = "1" + "0" * 399  # 10^399: 400 digits, more than a double holds (about 1.8e308)


def _huge_at(doc: dict[str, Any], *where: str | int) -> Raw:
    """``doc`` with the number at ``where`` replaced by the 400-digit integer."""
    doc = json.loads(json.dumps(doc))  # tuples → lists
    node: Any = doc
    for k in where[:-1]:
        node = node[k]
    node[where[-1]] = 12345.0
    return Raw(json.dumps(doc).replace("12345.0", HUGE))


def _meta(**kw: Any) -> dict[str, Any]:
    d = SceneRecord("bad", "bad.json", "ok", sizes=list(SIZES)).meta_dict()
    d.update(kw)
    return d


def _nested(depth: int) -> dict[str, Any]:
    v: Any = 1
    for _ in range(depth):
        v = {"a": v}
    return v  # type: ignore[no-any-return]


#: the reader's depth limit (validation.strict_json), or where it has none, the parser's
#: RecursionError caught
DEEP = ("nested more than 100 deep; at most 100", "invalid JSON: nested too deep")
TOO_BIG = "an integer of 400 digits is out of range (expected a number a double can hold)"
CASES.update({
    # an integer no double holds: named by its key, not an OverflowError traceback
    "render_ms 10^399": ("64x48.json", _huge_at(frame("bad", "64x48"), "render_ms"),
                         f"'render_ms': {TOO_BIG}"),
    "measure_ms 10^399": ("64x48.json", _huge_at(frame("bad", "64x48"), "measure_ms"),
                          f"'measure_ms': {TOO_BIG}"),
    "worst 10^399": ("64x48.json", _huge_at(frame("bad", "64x48"), "bodies", 0, "worst"),
                     f"'bodies[0].worst': {TOO_BIG}"),
    "extent[0] 10^399": ("64x48.json",
                         _huge_at(frame("bad", "64x48"), "bodies", 0, "extent", 0),
                         f"'bodies[0].extent[0]': {TOO_BIG}"),
    "drawn_at[1] 10^399": ("64x48.json",
                           _huge_at(frame("bad", "64x48"), "bodies", 0, "drawn_at", 1),
                           f"'bodies[0].drawn_at[1]': {TOO_BIG}"),
    "samples 10^399": ("64x48.json", _huge_at(frame("bad", "64x48"), "samples"),
                       f"'samples': {TOO_BIG}"),
    "effects.lights 10^399": ("scene.json", _huge_at(_meta(effects={"lights": 1}),
                                                     "effects", "lights"),
                              f"'effects.lights': {TOO_BIG}"),
    # the reader's own refusals, as for a scene
    "frame 10^400": ("64x48.json", Raw(json.dumps(frame("bad", "64x48"))
                                       .replace('"samples": 0', '"samples": 1' + "0" * 400)),
                     "'samples': an integer of 401 digits is out of range"),
    "frame a duplicate key": ("64x48.json", Raw(json.dumps(frame("bad", "64x48"))
                                                .replace("{", '{"size": 1, ', 1)),
                              "duplicate key 'size' in the top-level object"),
    "scene.json a duplicate key": ("scene.json",
                                   Raw(json.dumps(_meta()).replace("{", '{"file": "x", ', 1)),
                                   "duplicate key 'file' in the top-level object"),
    "frame truncated": ("64x48.json", Raw('{"scene": "bad", "size": '),
                        "line 1, column 26: invalid JSON: Expecting value"),
    # nesting: beyond the parser's recursion, and deeper than any record (asdict recurses)
    "frame nested 10^5 deep": ("64x48.json", Raw("[" * 100_000 + "]" * 100_000), DEEP),
    "scene.json nested 10^5 deep": ("scene.json", Raw("[" * 100_000 + "]" * 100_000), DEEP),
    "effects nested 40 deep": ("scene.json", _meta(effects=_nested(40)),
                               "'effects" + ".a" * 32 + "': nested too deep (at most 32 levels)"),
})


@pytest.mark.parametrize("case", list(CASES))
def test_check_reports_a_malformed_record_naming_its_file(
        case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    name, data, expected = CASES[case]
    out = out_dir(tmp_path)
    (out / "bad" / name).write_text(data if isinstance(data, Raw) else json.dumps(data))
    assert_one_line(out, name, expected, cli.main(["check", str(out), "-q"]),
                    capsys.readouterr().err)


def assert_one_line(out: Path, name: str, expected: str | tuple[str, ...], code: int,
                    err: str) -> None:
    """`check` exited 1 with one line naming ``out/bad/<name>`` and saying ``expected`` (or
    one of them), and the good scene beside it was still checked and passed."""
    said = (expected,) if isinstance(expected, str) else expected
    assert code == 1, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        f"batchrender check: {out / 'bad' / name}: unreadable "), err
    assert any(e in lines[0] for e in said), err
    report = json.loads((out / "report.json").read_text())
    by_name = {s["scene"]: s for s in report["scenes"]}
    assert by_name["good"]["status"] == "ok" and by_name["good"]["check"]["status"] == "passed"
    assert by_name["bad"]["status"] == "failed"
    assert any(e in by_name["bad"]["error"] for e in said)


def _sparse(p: Path, size: int) -> None:
    with p.open("wb") as f:
        f.write(b'{"scene": "')
        f.truncate(size)


#: record files that are no regular file of a sane size: (setup, what the line says)
SPECIAL: dict[str, tuple[Any, str]] = {
    "a folder": (lambda p: p.mkdir(), "not a regular file (a folder, FIFO or device"),
    "a dangling symlink": (lambda p: p.symlink_to("nowhere.json"),
                           "cannot read: No such file or directory"),
    "a symlink loop": (lambda p: p.symlink_to(p.name),
                       "cannot read: Too many levels of symbolic links"),
    # a record outside OUT is not read, whatever it holds (here: a valid-looking one)
    "a link out of OUT": (lambda p: ((p.parents[2] / "elsewhere.json").write_text("{}"),
                                     p.symlink_to(p.parents[2] / "elsewhere.json")),
                          "leads outside"),
    # one byte over the limit, sparse: refused by its size (fstat), before any is read
    "64 MiB + 1 sparse": (lambda p: _sparse(p, (64 << 20) + 1),
                          "file is 67108865 bytes; at most 67108864"),
}


@pytest.mark.parametrize("name", ["64x48.json", "scene.json"])
@pytest.mark.parametrize("case", list(SPECIAL))
def test_a_record_that_is_no_regular_file_is_one_line(
        case: str, name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    setup, expected = SPECIAL[case]
    out = out_dir(tmp_path)
    (out / "bad" / name).unlink()
    setup(out / "bad" / name)
    assert_one_line(out, name, expected, cli.main(["check", str(out), "-q"]),
                    capsys.readouterr().err)


@pytest.mark.parametrize("name", ["64x48.json", "scene.json"])
def test_a_fifo_as_a_record_does_not_block(name: str, tmp_path: Path) -> None:
    out = out_dir(tmp_path)
    (out / "bad" / name).unlink()
    os.mkfifo(out / "bad" / name)
    # in a child, so that a blocking open fails the test instead of hanging it
    run = subprocess.run([sys.executable, "-m", "batchrender", "check", str(out), "-q"],
                         capture_output=True, text=True, timeout=HANG_S)
    assert_one_line(out, name, "not a regular file (a folder, FIFO or device", run.returncode,
                    run.stderr)


def test_a_frame_file_not_named_as_a_size_is_ignored(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = out_dir(tmp_path)
    (out / "bad" / "abc.json").write_text(json.dumps(frame("bad", "abc")))
    assert cli.main(["check", str(out), "-q"]) == 0
    assert capsys.readouterr().err == ""


# --- shaders: refused with file:line before the driver sees them ---------------------------

VERT = ("#version 330 core\nlayout(location = 0) in vec3 p;\n"
        "void main() { gl_Position = vec4(p, 1.0); }\n")


def frag(body: str) -> str:
    return f"#version 330 core\nout vec4 c;\nvoid main() {{\n{body}\n}}\n"


def expand_error(tmp_path: Path, text: str, name: str = "s.frag") -> str:
    from batchrender.errors import ShaderError
    from batchrender.glsl import expand

    f = tmp_path / name
    f.write_text(text)
    with pytest.raises(ShaderError) as e:
        expand(f, (("LIGHTS", 1),), tmp_path, stage="fragment")
    msg = str(e.value)
    assert "\n" not in msg
    return msg


def test_a_120kb_one_expression_shader_is_refused_before_compiling(tmp_path: Path) -> None:
    # Mesa's compiler segfaults on this one (exit 139, the whole batch)
    expr = "+".join(["1.0"] * 30_000)
    msg = expand_error(tmp_path, frag(f"    c = vec4({expr});"))
    assert msg.startswith(f"{tmp_path / 's.frag'}:4: a line of 120014 characters; at most 65536")
    expr = "+".join(["1"] * 24_000)  # 48 KB: also a segfault
    msg = expand_error(tmp_path, frag(f"    c = vec4(float({expr}));"))
    assert msg.startswith(f"{tmp_path / 's.frag'}:4: a statement of more than 16384 characters")
    many_lines = "+\n".join(["1"] * 24_000)  # one statement over many lines
    msg = expand_error(tmp_path, frag(f"    c = vec4(float({many_lines}));"))
    assert msg.startswith(f"{tmp_path / 's.frag'}:4: a statement of more than")
    msg = expand_error(tmp_path, frag("// " + "x" * 70_000))
    assert msg.startswith(f"{tmp_path / 's.frag'}:4: a line of 70003 characters; at most 65536")


def test_a_file_of_many_short_statements_is_fine(tmp_path: Path) -> None:
    from batchrender.glsl import expand

    f = tmp_path / "s.frag"
    f.write_text(frag("    float a = 0.0;\n" + "    a += 1.0;\n" * 5000 + "    c = vec4(a);"))
    assert "a += 1.0;" in expand(f, (), tmp_path, stage="fragment").text


@pytest.mark.parametrize("directive", ["#line 20000000", "#line 5 7", "  #  line 3"])
def test_a_line_directive_of_the_students_is_refused_with_file_line(
        tmp_path: Path, directive: str) -> None:
    msg = expand_error(tmp_path, frag(f"{directive}\n    c = vec4(x);"))
    assert msg.startswith(f"{tmp_path / 's.frag'}:4: ") and "#line directive is not allowed" in msg
    (tmp_path / "lib.glsl").write_text(f"float f() {{ return 1.0; }}\n{directive}\n")
    msg = expand_error(tmp_path, '#version 330 core\n#include "lib.glsl"\nout vec4 c;\n'
                       "void main() { c = vec4(f()); }\n")
    assert msg.startswith(f"{tmp_path / 'lib.glsl'}:2: ")


def test_the_source_limit_counts_the_includes(tmp_path: Path) -> None:
    chunk = "float v{0} = 1.0;\n"
    for k in range(4):  # four includes of 300 KB each: each under the limit, together over
        (tmp_path / f"big{k}.glsl").write_text(
            "".join(chunk.format(f"{k}_{i}") for i in range(300_000 // len(chunk))))
    includes = "".join(f'#include "big{k}.glsl"\n' for k in range(4))
    msg = expand_error(tmp_path, f"#version 330 core\n{includes}out vec4 c;\n"
                       "void main() { c = vec4(1.0); }\n")
    assert msg.startswith(f"{tmp_path / 's.frag'}: ")
    assert "bytes with its includes; at most 1048576" in msg


def test_an_include_name_too_long_is_a_shader_error(tmp_path: Path) -> None:
    name = "a" * 300 + ".glsl"
    msg = expand_error(tmp_path, f'#version 330 core\n#include "{name}"\nout vec4 c;\n'
                       "void main() { c = vec4(1.0); }\n")
    assert msg.startswith(f"{tmp_path / 's.frag'}:2: #include") and "File name too long" in msg


def test_a_segfaulting_shader_costs_its_scene_only(
        tmp_path: Path, gpu: Any, capsys: pytest.CaptureFixture[str]) -> None:
    from conftest import minimal_scene

    (tmp_path / "v.vert").write_text(VERT)
    (tmp_path / "f.frag").write_text(frag("    c = vec4(" + "+".join(["1.0"] * 30_000) + ");"))
    mine = {"shader": {"vertex": "v.vert", "fragment": "f.frag"}, "color": [1, 0, 0]}
    (tmp_path / "bad.json").write_text(json.dumps(minimal_scene(materials={"m": mine})))
    (tmp_path / "good.json").write_text(json.dumps(minimal_scene()))
    out = tmp_path / "out"
    assert cli.main([str(tmp_path / "bad.json"), str(tmp_path / "good.json"), "--out", str(out),
                     "-q"]) == 1
    report = {s["scene"]: s for s in json.loads((out / "report.json").read_text())["scenes"]}
    assert report["good"]["status"] == "ok"
    assert report["bad"]["error"].startswith(f"{tmp_path / 'f.frag'}:4: a line of 120014 ")


def test_long_line_comments_are_no_statement(tmp_path: Path) -> None:
    from batchrender.glsl import expand

    f = tmp_path / "s.frag"
    f.write_text(frag("// " + "licence text " * 100 + ("// more words here\n" * 2000)
                      + "    c = vec4(1.0);"))
    assert "c = vec4(1.0);" in expand(f, (), tmp_path, stage="fragment").text


# --- grading -------------------------------------------------------------------------------

CLASS = Path(__file__).resolve().parent / "submissions"


@pytest.mark.parametrize("n", ["-2", "0", "two"])
def test_grade_refuses_a_worker_count_below_one(
        n: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["grade", str(CLASS), "--out", str(tmp_path / "g"), f"--workers={n}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == ("batchrender grade: error: argument --workers: expected a whole number "
                       f"of processes ≥ 1, got '{n}'")
    assert not (tmp_path / "g").exists()


@pytest.mark.gl
def test_a_memory_limit_too_low_for_a_context_says_so(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], _gpu_session: Any) -> None:
    pytest.importorskip("flip_evaluator")
    import shutil

    subs = tmp_path / "class"
    subs.mkdir()
    shutil.copytree(CLASS / "correct", subs / "alice")
    assert cli.main(["grade", str(subs), "--out", str(tmp_path / "g"), "--workers", "1",
                     "--memory-mb", "300", "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["batchrender grade: the memory limit of 300 MiB is too low for an OpenGL "
                   "context (a worker within it could not make one; without the limit one is "
                   "made): raise the rubric's limits.memory_mb or --memory-mb"]


@pytest.mark.gl
def test_a_scene_nested_beyond_any_recursion_limit_is_a_scene_error(
        tmp_path: Path, _gpu_session: Any) -> None:
    import shutil

    from batchrender.grade.rubric import default_rubric_path, load_rubric
    from batchrender.grade.runner import discover, grade_class

    root = Path(__file__).resolve().parent
    subs = tmp_path / "class"
    d = subs / "deep"
    shutil.copytree(root / "submissions" / "correct", d)
    (d / "scene.json").write_text('{"objects": ' + "[" * 100_000 + "]" * 100_000 + "}")
    grade_class(discover(subs), load_rubric(default_rubric_path()), tmp_path / "out",
                workers=1, rubric_name="lecture6.json")
    rep = json.loads((tmp_path / "out" / "deep" / "report.json").read_text())
    assert [f["code"] for f in rep["findings"]] == ["scene_error"], rep["findings"]
