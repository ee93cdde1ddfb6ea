"""Files: PNG frames and JSON documents, written atomically (temp file + rename)."""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

DEFAULT_PNG_LEVEL = 1  # zlib level: see bench/throughput.py for the measurement behind it


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` so that ``path`` is either the old file or the whole new one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        Path(tmp).replace(path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def encode_png(rgb: NDArray[np.uint8], level: int = DEFAULT_PNG_LEVEL) -> bytes:
    """``rgb : (H, W, 3|4) uint8`` (any strides) → PNG bytes, lossless."""
    import io

    from PIL import Image

    arr = np.ascontiguousarray(rgb)
    mode = {3: "RGB", 4: "RGBA"}[arr.shape[2]]
    buf = io.BytesIO()
    Image.fromarray(arr, mode).save(buf, format="PNG", compress_level=level)
    return buf.getvalue()


def write_png(path: Path, rgb: NDArray[np.uint8], level: int = DEFAULT_PNG_LEVEL) -> None:
    atomic_write(path, encode_png(rgb, level))


def finite_json(obj: Any) -> Any:
    """Replace non-finite floats by None so no NaN or infinity reaches a report."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite_json(v) for v in obj]
    if isinstance(obj, np.floating | np.integer):
        return finite_json(obj.item())
    return obj


def write_json(path: Path, obj: Any) -> None:
    text = json.dumps(finite_json(obj), indent=2, ensure_ascii=False, allow_nan=False)
    atomic_write(path, (text + "\n").encode())
