"""The command line: a batch survives its broken scenes; exit codes; validate; schema."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import pytest
from conftest import SCENES, minimal_scene

from batchrender import cli


def write(path: Path, obj: Any) -> Path:
    path.write_text(obj if isinstance(obj, str) else json.dumps(obj))
    return path


@pytest.fixture
def batch_dir(tmp_path: Path) -> Path:
    """Two good scenes and one of each kind of broken one, in one folder."""
    d = tmp_path / "scenes"
    d.mkdir()
    write(d / "good_a.json", minimal_scene())
    write(d / "good_b.json", minimal_scene(render={"sizes": ["32x32", "48x24"]}))
    write(d / "bad_json.json", '{"version": 1, "camera": ')
    write(d / "bad_schema.json", minimal_scene(objects=[{"mesh": "ball", "material": "m",
                                                         "transform": [{"scale": 0}]}]))
    write(d / "bad_mesh.json", minimal_scene(meshes={"ball": {"file": "missing.obj"}}))
    (d / "broken.frag").write_text("#version 330 core\nout vec4 c;\nvoid main() { c = 1 }\n")
    shutil.copy(Path(__file__).parent.parent / "shaders" / "constant.vert", d / "ok.vert")
    write(d / "bad_shader.json", minimal_scene(
        materials={"m": {"shader": {"vertex": "ok.vert", "fragment": "broken.frag"}}}))
    return d


@pytest.mark.gl
def test_broken_scenes_do_not_stop_the_batch(batch_dir: Path, tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str],
                                             gpu: Any) -> None:
    out = tmp_path / "out"
    files = sorted(str(p) for p in batch_dir.glob("*.json"))
    code = cli.main(["--out", str(out), *files])
    assert code == 1
    assert (out / "good_a" / "64x48.png").is_file()
    assert (out / "good_b" / "32x32.png").is_file() and (out / "good_b" / "48x24.png").is_file()
    report = json.loads((out / "report.json").read_text())
    by = {s["scene"]: s for s in report["scenes"]}
    assert by["good_a"]["status"] == by["good_b"]["status"] == "ok"
    assert by["good_b"]["frames"][1]["size"] == "48x24"
    assert by["good_b"]["frames"][0]["gl_renderer"]
    # the context and its depth mode, which decides how surfaces that nearly touch resolve
    assert report["gl"]["depth"] == gpu.depth_format
    assert report["gl"]["depth"] in ("float32, reversed Z", "24-bit fixed point, standard")
    expected_errors = {
        "bad_json": "invalid JSON",
        "bad_schema": "objects[0].transform[0].scale: must be non-zero",
        "bad_mesh": "meshes.ball.file: 'missing.obj': no such file",
        "bad_shader": "broken.frag:3: error",
    }
    for name, text in expected_errors.items():
        assert by[name]["status"] == "failed"
        assert text in by[name]["error"], by[name]["error"]
        assert name in by[name]["error"] or "broken.frag" in by[name]["error"]
    assert report["summary"]["scenes_failed"] == 4
    printed = capsys.readouterr().out
    assert "✗ bad_schema" in printed and "frames rendered" in printed
    # every frame record is also next to its PNG, for gathering across processes or CI jobs
    frame = json.loads((out / "good_a" / "64x48.json").read_text())
    assert frame["status"] == "ok" and frame["png"] == "good_a/64x48.png"


@pytest.mark.gl
def test_a_batch_where_nothing_loads_still_reports(batch_dir: Path, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str],
                                                   gpu: Any) -> None:
    # no frame at all: the table has no size column to put "✗ load" under (it crashed)
    files = [str(batch_dir / "bad_json.json"), str(batch_dir / "bad_mesh.json")]
    assert cli.main(["--out", str(tmp_path / "out"), *files]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert "checks: nothing to check (no scene rendered)" in lines
    assert lines[-2].split() == ["bad_json", "✗", "load"]
    assert lines[-1].split() == ["bad_mesh", "✗", "load"]
    assert lines[-4].split() == ["scene", "frames"]
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["summary"]["scenes_failed"] == 2
    assert (tmp_path / "out" / "index.html").is_file()


@pytest.mark.gl
def test_all_good_exits_0_and_size_overrides(tmp_path: Path, gpu: Any) -> None:
    scene = write(tmp_path / "s.json", minimal_scene())
    out = tmp_path / "out"
    assert cli.main(["--out", str(out), "--size", "20x10", "--size", "10x20", str(scene)]) == 0
    assert sorted(p.name for p in (out / "s").glob("*.png")) == ["10x20.png", "20x10.png"]
    from PIL import Image

    assert Image.open(out / "s" / "20x10.png").size == (20, 10)


@pytest.mark.gl
def test_shipped_scenes_render(tmp_path: Path, gpu: Any) -> None:
    out = tmp_path / "out"
    files = sorted(str(p) for p in SCENES.glob("*.json"))
    assert len(files) >= 4
    assert cli.main(["-q", "--out", str(out), "--size", "64x48", *files]) == 0


def test_usage_errors_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main([]) == 2
    assert cli.main(["--size", "12", str(tmp_path / "x.json")]) == 2
    assert "--size" in capsys.readouterr().err
    assert cli.main([str(tmp_path / "nope.json")]) == 2
    assert "no such scene file" in capsys.readouterr().err
    assert cli.main([str(tmp_path)]) == 2  # a folder: say how to name its scenes
    assert f"is a folder: name its scenes, e.g. {tmp_path / '*.json'}" in capsys.readouterr().err
    assert cli.main(["render", "--bogus", "x.json"]) == 2


def test_no_context_is_one_clear_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    import moderngl

    def fail(**_: Any) -> None:
        raise Exception("eglGetDisplay failed")  # what glcontext says without libEGL

    monkeypatch.setattr(moderngl, "create_context", fail)
    scene = write(tmp_path / "s.json", minimal_scene())
    assert cli.main(["--out", str(tmp_path / "out"), str(scene)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "OpenGL 3.3" in err[0] and "libegl1" in err[0] and "libgl1-mesa-dri" in err[0]
    assert "eglGetDisplay failed" in err[0]
    assert not (tmp_path / "out").exists()  # nothing written when nothing can render


def test_validate_and_schema(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    good = write(tmp_path / "good.json", minimal_scene())
    bad = write(tmp_path / "bad.json", minimal_scene(camera={"eye": [0, 0, 0],
                                                             "target": [0, 0, 0]}))
    assert cli.main(["validate", str(good)]) == 0
    assert cli.main(["validate", str(good), str(bad)]) == 1
    out = capsys.readouterr().out
    assert f"✗ {bad}: camera: eye and target must differ" in out
    assert cli.main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert schema["title"].startswith("batchrender scene")
    # the copy shipped for editors ("$schema": "../docs/scene.schema.json") is up to date
    shipped = json.loads((SCENES.parent / "docs" / "scene.schema.json").read_text())
    assert shipped == schema, "run: batchrender schema > docs/scene.schema.json"
