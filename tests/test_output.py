"""PNG encoding and atomic writes (batchrender/output.py).

Every encoder batchrender ships is checked the same way: its bytes are decoded by Pillow
and compared exactly with the input array, and the chunk structure (lengths, CRC-32s,
IHDR fields) is checked with the standard library's zlib — independent of the encoder.
"""

from __future__ import annotations

import errno
import io
import math
import os
import struct
import sys
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from batchrender import output
from batchrender.output import DEFAULT_PNG_LEVEL, encode_png, png_encoder, write_json, write_png

ENCODERS = ("zlib-ng", "pillow")


def decode(png: bytes) -> tuple[str, np.ndarray]:
    with Image.open(io.BytesIO(png)) as im:
        return im.mode, np.asarray(im)


def chunks(png: bytes) -> list[tuple[bytes, bytes]]:
    """(type, data) per chunk, after checking the signature, each length and each CRC."""
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    out, i = [], 8
    while i < len(png):
        (n,) = struct.unpack(">I", png[i:i + 4])
        kind, data = png[i + 4:i + 8], png[i + 8:i + 8 + n]
        (crc,) = struct.unpack(">I", png[i + 8 + n:i + 12 + n])
        assert len(data) == n, f"{kind!r} is truncated"
        assert crc == zlib.crc32(kind + data), f"{kind!r} has a bad CRC"
        out.append((kind, data))
        i += 12 + n
    assert i == len(png)
    return out


def picture(h: int, w: int, c: int, seed: int = 0) -> np.ndarray:
    """A frame-like image: flat background, a gradient disc, and some noise (so both long
    runs and incompressible bytes go through the encoder)."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:w]
    img = np.zeros((h, w, c), dtype=np.uint8)
    disc = (x - w / 2) ** 2 + (y - h / 2) ** 2 < (min(h, w) / 3) ** 2
    img[disc, 0] = (255 * x[disc] / max(w - 1, 1)).astype(np.uint8)
    img[disc, 1] = (255 * y[disc] / max(h - 1, 1)).astype(np.uint8)
    img[: h // 4] = rng.integers(0, 256, (h // 4, w, c), dtype=np.uint8)
    if c == 4:
        img[..., 3] = rng.integers(0, 256, (h, w), dtype=np.uint8)
    return img


@pytest.mark.parametrize("encoder", ENCODERS)
@pytest.mark.parametrize("channels", [3, 4])
@pytest.mark.parametrize("level", [0, 1, DEFAULT_PNG_LEVEL, 9])
def test_round_trip_is_exact(encoder: Any, channels: int, level: int) -> None:
    img = picture(37, 53, channels)
    png = encode_png(img, level, encoder=encoder)
    mode, back = decode(png)
    assert mode == {3: "RGB", 4: "RGBA"}[channels]
    assert back.shape == img.shape
    assert np.array_equal(back, img)


@pytest.mark.parametrize("encoder", ENCODERS)
def test_header_and_chunks(encoder: Any) -> None:
    png = encode_png(picture(20, 30, 3), encoder=encoder)
    cs = chunks(png)
    assert cs[0][0] == b"IHDR" and cs[-1] == (b"IEND", b"")
    w, h, depth, color_type, comp, filt, interlace = struct.unpack(">IIBBBBB", cs[0][1])
    assert (w, h, depth, color_type, interlace) == (30, 20, 8, 2, 0)
    assert (comp, filt) == (0, 0)


def test_zlib_ng_rows_use_filter_none_and_the_level() -> None:
    img = picture(16, 24, 3)
    idat = b"".join(d for k, d in chunks(encode_png(img, 0, encoder="zlib-ng")) if k == b"IDAT")
    raw = zlib.decompress(idat)  # level 0: stored blocks, still a valid zlib stream
    rows = np.frombuffer(raw, dtype=np.uint8).reshape(16, 1 + 24 * 3)
    assert np.all(rows[:, 0] == 0)
    assert np.array_equal(rows[:, 1:].reshape(16, 24, 3), img)
    assert len(idat) > img.nbytes  # stored, not compressed
    small = encode_png(np.zeros((256, 256, 3), np.uint8), 6, encoder="zlib-ng")
    assert len(small) < 2000  # 196 KB of zeros deflate to almost nothing


@pytest.mark.parametrize("rows_per_band", [1, 3, 10, 11])
def test_rows_fed_in_bands_make_one_stream(monkeypatch: pytest.MonkeyPatch,
                                           rows_per_band: int) -> None:
    img = picture(10, 7, 3)[::-1]  # 10 rows: bands of 3 leave a short last band
    monkeypatch.setattr(output, "_BAND_BYTES", rows_per_band * (1 + 7 * 3))
    png = encode_png(img, 2, encoder="zlib-ng")
    idat = b"".join(d for k, d in chunks(png) if k == b"IDAT")
    rows = np.frombuffer(zlib.decompress(idat), dtype=np.uint8).reshape(10, 1 + 7 * 3)
    assert np.all(rows[:, 0] == 0)
    assert np.array_equal(rows[:, 1:].reshape(10, 7, 3), img)


def test_large_streams_split_into_several_idat_chunks(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(output, "_MAX_CHUNK", 1000)
    img = picture(64, 64, 4)
    png = encode_png(img, 1, encoder="zlib-ng")
    assert sum(k == b"IDAT" for k, _ in chunks(png)) > 3
    assert np.array_equal(decode(png)[1], img)


def _views(rgba: np.ndarray) -> dict[str, np.ndarray]:
    """Arrays with the strides batchrender and its callers hand over."""
    return {
        "flipped RGBA": rgba[::-1],
        "RGB of RGBA": rgba[..., :3],
        "flipped RGB of RGBA (batchrender's frame.rgb)": rgba[::-1][..., :3],
        "Fortran order": np.asfortranarray(rgba),
        "every other column": rgba[:, ::2],
        "BGR (reversed channels)": rgba[..., 2::-1],
    }


@pytest.mark.parametrize("encoder", ENCODERS)
@pytest.mark.parametrize("view", list(_views(np.zeros((2, 2, 4), np.uint8))))
def test_views_encode_as_their_values(encoder: Any, view: str) -> None:
    rgba = picture(31, 44, 4, seed=3)
    arr = _views(rgba)[view]
    assert not arr.flags.c_contiguous
    _, back = decode(encode_png(arr, 1, encoder=encoder))
    assert np.array_equal(back, arr)


@settings(max_examples=40, deadline=None)
@given(h=st.integers(1, 9), w=st.integers(1, 9), c=st.sampled_from([3, 4]),
       level=st.integers(0, 9), flip=st.booleans(), seed=st.integers(0, 2**16))
def test_any_small_shape_round_trips(h: int, w: int, c: int, level: int, flip: bool,
                                     seed: int) -> None:
    img = np.random.default_rng(seed).integers(0, 256, (h, w, 4), dtype=np.uint8)
    arr = (img[::-1] if flip else img)[..., :c]
    for enc in ENCODERS:
        assert np.array_equal(decode(encode_png(arr, level, encoder=enc))[1], arr), enc


@pytest.mark.parametrize("bad, what", [
    (np.zeros((4, 4, 3), np.float32), "uint8"),
    (np.zeros((4, 4), np.uint8), "(H, W, 3|4)"),
    (np.zeros((4, 4, 2), np.uint8), "(H, W, 3|4)"),
    (np.zeros((0, 4, 3), np.uint8), "at least one pixel"),
])
def test_bad_arrays_are_refused(bad: np.ndarray, what: str) -> None:
    with pytest.raises(ValueError, match=r"expected|at least") as e:
        encode_png(bad)
    assert what in str(e.value)


@pytest.mark.parametrize("level", [-1, 10])
def test_bad_levels_are_refused(level: int) -> None:
    with pytest.raises(ValueError, match="0-9"):
        encode_png(np.zeros((2, 2, 3), np.uint8), level)


def test_zlib_ng_is_the_default_when_installed() -> None:
    pytest.importorskip("zlib_ng")
    assert png_encoder() == "zlib-ng"
    img = picture(8, 8, 3)
    assert encode_png(img) == encode_png(img, DEFAULT_PNG_LEVEL, encoder="zlib-ng")


def _hide_zlib_ng(monkeypatch: pytest.MonkeyPatch) -> None:
    # a None entry in sys.modules makes `import zlib_ng...` raise ImportError
    for name in ("zlib_ng", "zlib_ng.zlib_ng"):
        monkeypatch.setitem(sys.modules, name, None)


def test_fallback_to_pillow_without_zlib_ng(monkeypatch: pytest.MonkeyPatch,
                                            tmp_path: Path) -> None:
    _hide_zlib_ng(monkeypatch)
    assert png_encoder() == "pillow"
    img = picture(25, 19, 3, seed=5)[::-1]
    assert encode_png(img) == encode_png(img, encoder="pillow")
    write_png(tmp_path / "f.png", img)
    assert np.array_equal(decode((tmp_path / "f.png").read_bytes())[1], img)
    with pytest.raises(ImportError):
        encode_png(img, encoder="zlib-ng")


def test_write_png_replaces_atomically(tmp_path: Path) -> None:
    path = tmp_path / "deep" / "er" / "64x48.png"  # missing folders are made
    first, second = picture(48, 64, 3, seed=1), picture(48, 64, 3, seed=2)
    write_png(path, first)
    write_png(path, second)
    assert np.array_equal(decode(path.read_bytes())[1], second)
    assert [p.name for p in path.parent.iterdir()] == ["64x48.png"]  # no temp files left


def test_a_write_failing_midway_leaves_the_old_file_and_no_temp(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "f.png"
    write_png(path, picture(64, 64, 3))
    before = path.read_bytes()
    new = picture(64, 64, 3, seed=9)
    new_png = encode_png(new)
    assert new_png != before
    seen: dict[str, Any] = {}
    real_fdopen = os.fdopen

    class DiskFillsUp:
        """The file the writer opens: half of what it is asked to write reaches the disk,
        then the disk is full."""

        def __init__(self, f: Any) -> None:
            self.f = f

        def __enter__(self) -> DiskFillsUp:
            return self

        def __exit__(self, *exc: object) -> None:
            self.f.close()

        def write(self, data: bytes) -> int:
            self.f.write(data[:len(data) // 2])
            self.f.flush()
            seen["written"] = os.fstat(self.f.fileno()).st_size
            seen["asked"] = len(data)
            seen["folder"] = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
            raise OSError(errno.ENOSPC, "No space left on device (simulated)")

        def __getattr__(self, name: str) -> Any:
            return getattr(self.f, name)

    monkeypatch.setattr(os, "fdopen", lambda *a, **k: DiskFillsUp(real_fdopen(*a, **k)))
    with pytest.raises(OSError, match="simulated"):
        write_png(path, new)
    monkeypatch.undo()
    # the failure came mid-write: a temp file next to the target held the new PNG's first half
    assert seen["asked"] == len(new_png) and seen["written"] == len(new_png) // 2 > 0
    temps = {n: b for n, b in seen["folder"].items() if n != "f.png"}
    assert len(temps) == 1, sorted(seen["folder"])
    ((temp_name, partial),) = temps.items()
    assert temp_name.startswith(".f.png.") and temp_name.endswith(".tmp")
    assert partial == new_png[:len(new_png) // 2]
    assert seen["folder"]["f.png"] == before  # the old file untouched while writing
    # and after: the old file byte for byte, the temp file gone
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["f.png"]


def test_a_failed_write_leaves_the_old_file_and_no_temp(tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "f.png"
    write_png(path, picture(8, 8, 3))
    before = path.read_bytes()

    def fail(self: Path, target: Any) -> Path:
        raise OSError("disk full (simulated)")

    monkeypatch.setattr(Path, "replace", fail)
    with pytest.raises(OSError, match="simulated"):
        write_png(path, picture(8, 8, 3, seed=9))
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["f.png"]


# --- temp files and concurrent runs: a run's cleanup must not take a live writer's file ---


def test_a_cleanup_at_the_worst_moment_leaves_a_live_write_whole(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Another run's remove_stale_temps between the last byte and the rename (where an
    unlocked, non-empty temp looks exactly like an interrupted one) removes nothing."""
    target = tmp_path / "a.png"
    real = Path.replace
    swept: list[list[Path]] = []

    def replace(self: Path, dest: Any) -> Any:
        swept.append(output.remove_stale_temps(self.parent))
        return real(self, dest)

    monkeypatch.setattr(Path, "replace", replace)
    output.atomic_write(target, b"whole")
    assert swept == [[]]
    assert target.read_bytes() == b"whole"
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def _hold_lock(path: Path) -> Any:
    """A child process that writes ``path`` and holds it locked (as atomic_write does)."""
    import subprocess

    code = ("import fcntl, os, sys\n"
            "fd = os.open(sys.argv[1], os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)\n"
            "fcntl.flock(fd, fcntl.LOCK_EX); os.write(fd, b'partial')\n"
            "print('held', flush=True); sys.stdin.read()\n")  # held until it is killed
    child = subprocess.Popen([sys.executable, "-c", code, str(path)], stdout=subprocess.PIPE,
                             stdin=subprocess.PIPE, text=True)
    assert child.stdout is not None and child.stdout.readline() == "held\n"
    return child


def test_a_temp_another_process_is_writing_is_left_until_it_dies(tmp_path: Path) -> None:
    live = tmp_path / ".a.png.0123456789ab.tmp"
    orphan = tmp_path / ".b.png.ba9876543210.tmp"
    orphan.write_bytes(b"partial")  # nobody holds it: an interrupted write
    child = _hold_lock(live)
    try:
        assert output.remove_stale_temps(tmp_path) == [orphan]
        assert live.read_bytes() == b"partial"
    finally:
        child.kill()
        child.communicate()  # closes its stdin and stdout too
    assert output.remove_stale_temps(tmp_path) == [live]  # its writer is gone
    assert not live.exists()


def test_an_empty_unlocked_temp_is_left(tmp_path: Path) -> None:
    """A writer between its open and its lock has an empty, unlocked file: not removed."""
    fresh = tmp_path / ".a.png.0123456789ab.tmp"
    fresh.touch()
    assert output.remove_stale_temps(tmp_path) == []
    assert fresh.exists()


@pytest.mark.parametrize("where", ["proc", "folder"])
def test_a_failed_write_names_the_file_asked_for_not_its_temp(tmp_path: Path,
                                                              where: str) -> None:
    """/proc/self refuses new files (the temp file's open fails); a folder in the way
    refuses the rename: either way the error names the target."""
    target = Path("/proc/self/j.xml") if where == "proc" else tmp_path / "x.png"
    if where == "folder":
        target.mkdir()
    with pytest.raises(OSError) as e:
        output.atomic_write(target, b"data")
    assert e.value.filename == str(target) and e.value.filename2 is None
    assert output.write_error(e.value).startswith(f"{target}: ")
    assert ".tmp" not in output.write_error(e.value)


def test_write_json_is_compact_and_finite(tmp_path: Path) -> None:
    p = tmp_path / "r.json"
    write_json(p, {"a": 1, "b": [True, None, 0.1], "c": "é"})  # plain values: as they are
    assert p.read_text(encoding="utf-8") == '{"a":1,"b":[true,null,0.1],"c":"é"}\n'
    write_json(p, {"a": [1.5, float("nan")], "b": np.float32(0.25), "c": (np.int64(2), -math.inf)})
    assert p.read_text(encoding="utf-8") == '{"a":[1.5,null],"b":0.25,"c":[2,null]}\n'
