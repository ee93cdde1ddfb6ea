"""Frame sizes: the one grammar of ``"WxH"`` (``640x480``) and the frame limits.

A size is written ``<width>x<height>``: decimal, no sign, no leading zero, at most five
digits a side. Scenes, ``--size``, frame-record file names and reports all use it.
"""

from __future__ import annotations

import re

MAX_SIZE = 16384  #: pixels per side (the context may allow less; checked before rendering)
MAX_PIXELS = 64 * 1024 * 1024  #: per frame, after supersampling
#: the buffers of one frame together (see :func:`frame_bytes`): 3/8 of the 2 GiB a run may
#: use, leaving the rest to the scene's meshes (twice: ours and the driver's copy) and the
#: process (docs/scene-format.md#frame-limits). 8192² without MSAA needs all 768 MiB
MAX_FRAME_BYTES = 768 * 1024 * 1024

SIZE_PATTERN = r"^([1-9][0-9]{0,4})x([1-9][0-9]{0,4})$"
_SIZE = re.compile(SIZE_PATTERN)


def split_size(text: str) -> tuple[int, int]:
    """``"640x480"`` → ``(640, 480)`` by the grammar alone (no limits); ValueError else."""
    m = _SIZE.match(text.strip())
    if not m:
        raise ValueError(f"expected WIDTHxHEIGHT such as 640x480, got {text!r}")
    return int(m.group(1)), int(m.group(2))


def parse_size(text: str) -> tuple[int, int]:
    """``"640x480"`` → ``(640, 480)`` within the frame limits; ValueError with what was
    expected."""
    w, h = split_size(text)
    if w > MAX_SIZE or h > MAX_SIZE:
        raise ValueError(f"{text}: each side must be at most {MAX_SIZE}")
    if w * h > MAX_PIXELS:
        raise ValueError(f"{text}: at most {MAX_PIXELS} pixels a frame")
    return w, h


def _times(width: int, height: int, k: int) -> str:
    return f"{width}x{height}" + (f" × render.supersample {k} is {width * k}x{height * k}"
                                  if k > 1 else "")


def supersampled_too_big(width: int, height: int, k: int) -> str | None:
    """Why ``width``x``height`` supersampled ``k`` times per axis passes :data:`MAX_PIXELS`
    (what was expected), or None when it does not."""
    if width * k * height * k <= MAX_PIXELS:
        return None
    return (f"{_times(width, height, k)}, {width * k * height * k} pixels; at most "
            f"{MAX_PIXELS} pixels a frame")


def frame_bytes(width: int, height: int, k: int, samples: int) -> int:
    """What one frame's buffers take, per supersampled pixel: colour (RGBA8) and depth (32
    bits) per sample, the resolved colour and depth when multisampled, and the 8-bit
    readback."""
    per = max(samples, 1) * 8 + (8 if samples > 1 else 0) + 4
    return width * k * height * k * per


def frame_bytes_too_big(width: int, height: int, k: int, samples: int,
                        msaa: str = "") -> str | None:
    """Why the buffers of ``width``x``height`` supersampled ``k`` times with ``samples``
    MSAA samples pass :data:`MAX_FRAME_BYTES` (``msaa``: how the samples are named), or
    None when they do not."""
    need = frame_bytes(width, height, k, samples)
    if need <= MAX_FRAME_BYTES:
        return None
    shown = msaa or (f"{samples} MSAA samples" if samples > 1 else "no MSAA")
    return (f"{_times(width, height, k)} with {shown}: {need} bytes of frame buffers; at most "
            f"{MAX_FRAME_BYTES} bytes a frame")


def side_too_big(width: int, height: int, k: int, limit: int) -> str | None:
    """Why a side of ``width``x``height`` supersampled ``k`` times passes a context's
    ``limit``, or None when neither does."""
    if width * k <= limit and height * k <= limit:
        return None
    return f"{_times(width, height, k)}; this context's maximum frame side is {limit}"


def size_text(width: int, height: int) -> str:
    """``(640, 480)`` → ``"640x480"``."""
    return f"{width}x{height}"


def is_size(text: str) -> bool:
    """Whether ``text`` is written in the size grammar (no limits)."""
    return _SIZE.match(text) is not None


def frame_height(size: str) -> int:
    """``"640x480"`` → 480."""
    return split_size(size)[1]


def size_key(size: str) -> tuple[int, int]:
    """Sort order of sizes: by pixel count, then width; a malformed size sorts first."""
    try:
        w, h = split_size(size)
    except ValueError:
        return (0, 0)
    return (w * h, w)
