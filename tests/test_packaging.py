"""A non-editable install finds its shaders; the README's example is a valid scene; the lock
(requirements/*.txt) holds every dependency at a version its range allows."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tomllib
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


# ---- the lock: what `make render` and `make test` install --------------------------------
LOCKS = ROOT / "requirements"
_PIN = re.compile(r"^([A-Za-z0-9][\w.-]*)==([^\s;\\]+)( ;[^\\]*)?\s*\\$")


def pins(lock: Path) -> dict[str, tuple[str, list[str]]]:
    """``name[ ; marker] → (version, its sha256 hashes)`` of a uv-compiled requirements
    file (a universal lock pins some packages once per Python version range)."""
    out: dict[str, tuple[str, list[str]]] = {}
    name = None
    for line in lock.read_text().splitlines():
        m = _PIN.match(line)
        if m:
            name = canonical(m.group(1)) + (m.group(3) or "").rstrip()
            assert name not in out, f"{lock.name}: {name} pinned twice"
            out[name] = (m.group(2), [])
        elif line.strip().startswith("--hash=sha256:") and name:
            out[name][1].append(line.strip().removeprefix("--hash=sha256:").rstrip(" \\"))
        elif line.strip() and not line.lstrip().startswith("#"):
            raise AssertionError(f"{lock.name}: unexpected line {line!r}")
    return out


def canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def test_the_lock_pins_every_dependency_within_its_range() -> None:
    # every requirement of the package and of its test extra is pinned, with hashes, at a
    # version its range allows: a range edited without `make lock` fails here
    from packaging.requirements import Requirement

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    locked = pins(LOCKS / "test.txt")
    assert all(len(h) >= 1 and all(re.fullmatch(r"[0-9a-f]{64}", x) for x in h)
               for _, h in locked.values())
    wanted = [Requirement(r) for r in (*project["dependencies"],
                                       *project["optional-dependencies"]["test"])]
    # the build backend too: make installs the package without build isolation
    build = tomllib.loads((ROOT / "pyproject.toml").read_text())["build-system"]["requires"]
    for req in (*wanted, *map(Requirement, build)):
        versions = [v for n, (v, _) in locked.items()
                    if n.split(" ;")[0] == canonical(req.name)]
        assert versions, f"{req} is not in requirements/test.txt (make lock)"
        assert all(req.specifier.contains(v, prereleases=True) for v in versions), (req,
                                                                                     versions)


def test_the_bench_lock_extends_the_test_lock() -> None:
    # `make bench` installs bench.txt over the test venv: the versions they share agree
    test, bench = pins(LOCKS / "test.txt"), pins(LOCKS / "bench.txt")
    assert {n: v for n, (v, _) in test.items()} == {n: bench[n][0] for n in test}
    assert "matplotlib" in bench and "matplotlib" not in test and "moderngl" in test


def test_the_makefile_installs_from_the_lock() -> None:
    make = (ROOT / "Makefile").read_text()
    assert "LOCK   := requirements/test.txt" in make
    assert "pip sync --quiet --python $(BIN)/python --require-hashes $(LOCK)" in make
    # the package alone, its build backend from the lock
    assert "--no-deps --no-build-isolation -e ." in make
    # uv itself from its own hashed lock, installed by the venv's pip
    assert "--require-hashes -r $(UV_LOCK)" in make
    assert "UV_LOCK := requirements/lock-tool.txt" in make
    stamp = next(line for line in make.splitlines() if line.startswith("STAMP"))
    assert "$(LOCK)" in stamp and "pyproject.toml" in stamp  # a refreshed lock reinstalls
    assert (ROOT / ".ci" / "run").read_text().rstrip().endswith("exec make test")
    tool = pins(LOCKS / "lock-tool.txt")
    assert list(tool) == ["uv"] and tool["uv"][1]
