"""A non-editable install finds its shaders; the README's example is a valid scene."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from conftest import ROOT

from batchrender.scene import parse_scene


def test_readme_example_scene_validates() -> None:
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```json\n(.*?)```", text, re.S)
    scenes = [b for b in blocks if '"version": 1' in b]
    assert scenes, "the README shows a full example scene"
    for b in scenes:
        parse_scene(b, "README.md")
        assert json.loads(b)["version"] == 1


@pytest.mark.slow
def test_wheel_ships_the_shaders(tmp_path: Path) -> None:
    pytest.importorskip("hatchling")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                    "-q", "-w", str(tmp_path), str(ROOT)], check=True, capture_output=True)
    (wheel,) = tmp_path.glob("batchrender-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    shipped = {p.name for p in (ROOT / "shaders").iterdir() if p.suffix in (".vert", ".frag",
                                                                             ".glsl")}
    assert {f"batchrender/shaders/{n}" for n in shipped} <= names
    # installed without the source tree, shader_dir() finds the packaged copy
    target = tmp_path / "site"
    with zipfile.ZipFile(wheel) as z:
        z.extractall(target)
    code = ("import batchrender.glsl as s; d = s.shader_dir(); "
            "print(d); assert d.parent.name == 'batchrender', d")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path,
                         env={"PYTHONPATH": str(target)}, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert str(target) in out.stdout
