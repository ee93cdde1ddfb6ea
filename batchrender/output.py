"""Files: PNG frames and JSON documents, written atomically (temp file + rename).

PNG encoding (the measurements behind these choices: ``bench/encoders.py`` and
docs/performance.md). A frame is stored as 8-bit RGB (or RGBA), filter type 0 on every row
(the sub/up filters made rendered frames smaller for about the time one more zlib level
costs), in one zlib stream at ``level`` 0–9:

- ``zlib-ng`` (the `zlib-ng` package, zlib-ng's deflate): the default when installed; it
  releases the GIL while deflating;
- ``pillow``: the fallback when zlib-ng is missing, at the same zlib level (slower).

Both are lossless; the tests decode every encoder's output with Pillow and compare exactly.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import math
import os
import re
import stat
import struct
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from .printable import shown

#: zlib level. 2: smaller files than Pillow's level 1 in less time; level 1 is faster but
#: larger (bench/encoders.py, docs/performance.md)
DEFAULT_PNG_LEVEL = 2

Encoder = Literal["zlib-ng", "pillow"]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_COLOR_TYPE = {3: 2, 4: 6}  #: channels → PNG colour type (2 truecolour, 6 truecolour + alpha)
_MAX_CHUNK = 1 << 30  #: IDAT payload per chunk (the format allows up to 2³¹ − 1)
_BAND_BYTES = 1 << 18  #: rows handed to zlib-ng at a time


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` so that ``path`` is either the old file or the whole new one: into a
    new file next to it (``.<name>.<random>.tmp``, created exclusively, so writers on other
    processes or machines sharing the folder never collide), then renamed over it. The temp
    file is locked (``flock``) from before its first byte until after the rename, so that
    :func:`remove_stale_temps` in a concurrent run leaves it alone. The file gets the usual
    permissions (0666 less the umask). (Not :mod:`tempfile`: importing it would cost every
    process's start.)"""
    path.parent.mkdir(parents=True, exist_ok=True)
    while True:
        tmp = path.parent / f".{path.name}.{os.urandom(6).hex()}.tmp"
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            break
        except FileExistsError:  # pragma: no cover - 2⁴⁸ names
            continue
        except OSError as e:  # the file asked for, not the temp file's made-up name
            e.filename, e.filename2 = str(path), None
            raise
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)  # new and empty: nobody else can hold it
        with os.fdopen(fd, "wb", closefd=False) as f:
            f.write(data)
        tmp.replace(path)
    except BaseException as e:
        tmp.unlink(missing_ok=True)
        if isinstance(e, OSError) and e.errno:  # the file asked for, not the temp file
            e.filename, e.filename2 = str(path), None
        raise
    finally:
        os.close(fd)  # releases the lock, after the rename


#: the names :func:`atomic_write` gives its temp files (6 random bytes, in hex)
_TEMP_NAME = re.compile(r"\..+\.[0-9a-f]{12}\.tmp")


def is_temp_name(name: str) -> bool:
    """Whether ``name`` is one :func:`atomic_write` gives its temp files."""
    return _TEMP_NAME.fullmatch(name) is not None


def remove_stale_temps(folder: Path) -> list[Path]:
    """Remove the temp files an interrupted :func:`atomic_write` left in ``folder``: regular
    files named like its temp files that no writer holds locked and that have bytes in them
    (a writer locks before it writes, so an empty unlocked one may be a writer between its
    ``open`` and its lock: left alone). Nothing else, no subfolder, no link followed.
    Returns what was removed; a folder that cannot be listed is left as it is."""
    removed: list[Path] = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for e in entries:
        if not is_temp_name(e.name):
            continue
        try:
            fd = os.open(e.path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
        except OSError:  # a link, gone already, or not ours to read
            continue
        try:
            st = os.fstat(fd)
            if not stat.S_ISREG(st.st_mode) or st.st_size == 0:
                continue
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # held: a live writer's
            path = Path(e.path)
            path.unlink()  # renamed meanwhile: FileNotFoundError, skipped
            removed.append(path)
        except OSError:
            continue
        finally:
            os.close(fd)
    return removed


def write_error(e: OSError) -> str:
    """One line for a file that could not be written (the file, what was wrong)."""
    where = e.filename2 or e.filename or "output"  # a rename: filename2 is its target
    if isinstance(e, IsADirectoryError):
        return f"{where}: expected a file, found a folder: {e.strerror}"
    return f"{where}: cannot write: {e.strerror or e}"


def probe_writable(folder: Path) -> None:
    """Create ``folder`` (with its parents) and a temp file in it, then remove both (the
    folders it made too): raises the OSError that writing into it would (a file in the way,
    read-only, a full disk), and leaves nothing behind."""
    made = [p for p in (folder, *folder.parents) if not p.exists() and not p.is_symlink()]
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tmp = folder / f".probe.{os.urandom(6).hex()}.tmp"
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        try:
            os.write(fd, b"\0")
        finally:
            os.close(fd)
            tmp.unlink(missing_ok=True)
    finally:
        for p in made:  # deepest first
            with contextlib.suppress(OSError):
                p.rmdir()


def png_encoder() -> Encoder:
    """The encoder :func:`encode_png` uses by default here: zlib-ng when importable."""
    try:
        import zlib_ng.zlib_ng  # noqa: F401
    except ImportError:
        return "pillow"
    return "zlib-ng"


def encode_png(rgb: NDArray[np.uint8], level: int = DEFAULT_PNG_LEVEL, *,
               encoder: Encoder | None = None) -> bytes:
    """``rgb : (H, W, 3|4) uint8``, top row first, any strides (flipped or channel-sliced
    views of a readback buffer are fine) → PNG bytes, lossless, at zlib ``level`` 0–9.

    ``encoder`` forces one (``"zlib-ng"`` raises ImportError when it is not installed);
    by default it is :func:`png_encoder`.
    """
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] not in _COLOR_TYPE:
        raise ValueError(f"expected an (H, W, 3|4) uint8 image, got {rgb.shape} {rgb.dtype}")
    if rgb.shape[0] < 1 or rgb.shape[1] < 1:
        raise ValueError(f"an image needs at least one pixel, got {rgb.shape[1]}x{rgb.shape[0]}")
    if not 0 <= level <= 9:
        raise ValueError(f"PNG level must be 0-9, got {level}")
    if (encoder or png_encoder()) == "zlib-ng":
        return _encode_zlib_ng(rgb, level)
    return _encode_pillow(rgb, level)


def _copy_pixels(dst: NDArray[np.uint8], src: NDArray[np.uint8]) -> None:
    """``dst[...] = src`` for (H, W, C) arrays whose rows are contiguous in ``dst``.

    When ``src``'s pixels are packed (a C-contiguous image or a row-flipped view of one),
    numpy copies whole rows; otherwise (an RGB view of RGBA, pixel stride 4) one strided
    pass per channel, which runs faster than numpy's 3-byte inner loops.
    """
    c = src.shape[2]
    if src.strides[2] == 1 and src.strides[1] == c:
        dst[...] = src
    else:
        for k in range(c):
            dst[..., k] = src[..., k]


def _chunk(kind: bytes, data: bytes | memoryview, crc32: Any) -> bytes:
    """length (big-endian u32) · type · data · CRC-32 of type and data."""
    return (struct.pack(">I", len(data)) + kind + bytes(data)
            + struct.pack(">I", crc32(data, crc32(kind)) & 0xFFFFFFFF))


def _encode_zlib_ng(img: NDArray[np.uint8], level: int) -> bytes:
    from zlib_ng import zlib_ng

    h, w, c = img.shape
    # the zlib stream's input: per row, the filter-type byte (0 = none), then the pixels;
    # fed in bands of rows through one small reused buffer (cache-sized, faster than one
    # frame-sized buffer: bench/encoders.py; no allocation per PNG)
    band = max(1, min(h, _BAND_BYTES // (1 + w * c)))
    rows = np.empty((band, 1 + w * c), dtype=np.uint8)
    rows[:, 0] = 0
    z = zlib_ng.compressobj(level)
    parts = []
    for y in range(0, h, band):
        n = min(band, h - y)
        _copy_pixels(rows[:n, 1:].reshape(n, w, c), img[y:y + n])
        parts.append(z.compress(rows[:n]))
    parts.append(z.flush())
    data = memoryview(b"".join(parts))
    ihdr = struct.pack(">IIBBBBB", w, h, 8, _COLOR_TYPE[c], 0, 0, 0)  # 8 bit, no interlace
    parts = [PNG_SIGNATURE, _chunk(b"IHDR", ihdr, zlib_ng.crc32)]
    parts += [_chunk(b"IDAT", data[i:i + _MAX_CHUNK], zlib_ng.crc32)
              for i in range(0, len(data), _MAX_CHUNK)]
    parts.append(_chunk(b"IEND", b"", zlib_ng.crc32))
    return b"".join(parts)


def _encode_pillow(img: NDArray[np.uint8], level: int) -> bytes:
    import io

    from PIL import Image

    packed = np.empty(img.shape, dtype=np.uint8)
    _copy_pixels(packed, img)
    buf = io.BytesIO()
    Image.fromarray(packed).save(
        buf, format="PNG", compress_level=level)
    return buf.getvalue()


def write_png(path: Path, rgb: NDArray[np.uint8], level: int = DEFAULT_PNG_LEVEL) -> None:
    """Encode with :func:`encode_png` and write atomically."""
    atomic_write(path, encode_png(rgb, level))


def finite_json(obj: Any) -> Any:
    """Replace non-finite floats by None so no NaN or infinity reaches a report, and show
    each string as UTF-8 holds it (:func:`printable.shown`)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, str):  # a name of any bytes: escaped, so that UTF-8 holds it
        return shown(obj)
    if isinstance(obj, dict):
        return {shown(k) if isinstance(k, str) else k: finite_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite_json(v) for v in obj]
    if isinstance(obj, np.floating | np.integer):
        return finite_json(obj.item())
    return obj


def write_json(path: Path, obj: Any) -> None:
    """``obj`` as compact JSON (one line; ``python -m json.tool`` indents it), atomically.
    The C encoder takes it as it is when every value is JSON's already (the usual case);
    numpy scalars, a non-finite float or a name UTF-8 cannot hold (a lone surrogate from
    undecodable bytes) make it go through :func:`finite_json` first."""
    try:
        data = (json.dumps(obj, ensure_ascii=False, allow_nan=False, separators=(",", ":"))
                + "\n").encode()
    except (TypeError, ValueError):  # UnicodeEncodeError is a ValueError
        data = (json.dumps(finite_json(obj), ensure_ascii=False, allow_nan=False,
                           separators=(",", ":")) + "\n").encode()
    atomic_write(path, data)
