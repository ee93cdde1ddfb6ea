"""The driver's shader cache and a full disk (issue 21): Mesa maps its cache index and
writes it through the mapping, so a full disk used to end the run with SIGBUS (exit 135);
the index is now made here with its blocks allocated, or the cache switched off, and a
full disk is one line and exit 2. ``out/.cache`` is never written through a link."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from conftest import minimal_scene

from batchrender.sandbox import (
    CACHE_OFF,
    MESA_INDEX_BYTES,
    driver_cache_env,
    release_driver_cache,
    reserve_driver_cache,
)

REPO = Path(__file__).resolve().parent.parent


def render(out: Path, scene: Path,
           env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    full = {k: v for k, v in os.environ.items() if not k.startswith("MESA_")}
    full.update({"PYTHONPATH": str(REPO), **(env or {})})
    return subprocess.run([sys.executable, "-m", "batchrender", "-q", "--out", str(out),
                           str(scene)], capture_output=True, text=True, env=full, timeout=120)


def test_the_index_is_made_with_its_blocks(tmp_path: Path) -> None:
    assert reserve_driver_cache(tmp_path)
    index = tmp_path / "mesa_shader_cache" / "index"
    st = index.stat()
    assert st.st_size == MESA_INDEX_BYTES
    assert st.st_blocks * 512 >= MESA_INDEX_BYTES  # allocated, not a sparse hole
    assert index.read_bytes() == b"\0" * MESA_INDEX_BYTES  # the empty index


def test_an_index_mesa_wrote_keeps_its_data(tmp_path: Path) -> None:
    sub = tmp_path / "mesa_shader_cache"
    sub.mkdir()
    data = b"\x07" + b"\0" * 7 + b"k" * 20
    with (sub / "index").open("wb") as f:
        f.write(data)
        f.truncate(MESA_INDEX_BYTES)  # sparse, as Mesa makes it
    assert reserve_driver_cache(tmp_path)
    got = (sub / "index").read_bytes()
    assert got[:len(data)] == data and len(got) == MESA_INDEX_BYTES
    assert (sub / "index").stat().st_blocks * 512 >= MESA_INDEX_BYTES


def test_an_index_that_is_a_link_is_not_touched(tmp_path: Path) -> None:
    elsewhere = tmp_path / "elsewhere"
    elsewhere.write_bytes(b"mine")
    (tmp_path / "c" / "mesa_shader_cache").mkdir(parents=True)
    (tmp_path / "c" / "mesa_shader_cache" / "index").symlink_to(elsewhere)
    assert not reserve_driver_cache(tmp_path / "c")
    assert elsewhere.read_bytes() == b"mine"


def test_an_unused_index_is_released(tmp_path: Path) -> None:
    assert reserve_driver_cache(tmp_path)
    release_driver_cache(tmp_path)
    assert list(tmp_path.iterdir()) == []
    assert reserve_driver_cache(tmp_path)
    (tmp_path / "mesa_shader_cache" / "ab").mkdir()  # an entry: Mesa used it
    release_driver_cache(tmp_path)
    assert (tmp_path / "mesa_shader_cache" / "index").is_file()


@pytest.mark.parametrize("kind", ["link to a folder", "a file", "a dangling link"])
def test_a_cache_that_is_not_a_folder_of_out_switches_the_cache_off(
        tmp_path: Path, kind: str) -> None:
    out = tmp_path / "out"
    out.mkdir()
    if kind == "a file":
        (out / ".cache").write_text("x")
    else:
        (out / ".cache").symlink_to(tmp_path / ("elsewhere" if kind != "a dangling link"
                                                else "nothing"))
        (tmp_path / "elsewhere").mkdir()
    assert driver_cache_env(out, {}) == CACHE_OFF
    assert driver_cache_env(tmp_path / "new", {}) == {
        "MESA_SHADER_CACHE_DIR": str((tmp_path / "new").resolve() / ".cache")}


@pytest.mark.gl
def test_mesa_writes_nothing_through_a_cache_link(tmp_path: Path) -> None:
    scene = tmp_path / "good.json"
    scene.write_text(json.dumps(minimal_scene()))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / ".cache").symlink_to(elsewhere)
    run = render(tmp_path / "out", scene)
    assert run.returncode == 0, run.stderr
    assert list(elsewhere.iterdir()) == []
    assert (tmp_path / "out" / "good" / "64x48.png").is_file()


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A 3 MiB tmpfs (needs the right to mount: skipped without it)."""
    mnt = tmp_path / "disk"
    mnt.mkdir()
    made = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", str(mnt)],
                          capture_output=True)
    if made.returncode != 0:
        pytest.skip("cannot mount a small tmpfs here")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", str(mnt)], check=False)


def fill(disk: Path, leave_kib: int) -> None:
    st = os.statvfs(disk)
    free = st.f_bavail * st.f_frsize
    with (disk / "fill").open("wb") as f:
        f.write(b"\0" * max(0, free - leave_kib * 1024))


@pytest.mark.gl
@pytest.mark.parametrize("leave_kib", [4, 8, 40, 1400])
def test_a_nearly_full_disk_is_never_a_bus_error(small_disk: Path, tmp_path: Path,
                                                 leave_kib: int) -> None:
    """4 and 8 KiB left: SIGBUS before (Mesa's index page found no block)."""
    scene = tmp_path / "good.json"
    scene.write_text(json.dumps(minimal_scene()))
    fill(small_disk, leave_kib)
    run = render(small_disk / "out", scene)
    assert run.returncode in (0, 2), (run.returncode, run.stderr)
    assert "Traceback" not in run.stderr
    if run.returncode == 2:
        assert run.stderr.count("\n") == 1 and "No space left on device" in run.stderr
    else:
        assert (small_disk / "out" / "good" / "64x48.png").is_file()
