"""PNG encoders compared on a real frame: speed, losslessness, size, GIL release, overlap.

    python -m bench.encoders [--quick]

The frame is the four-spheres scene rendered by batchrender at 1920×1080, as a contiguous
top-row-first RGB array (and as RGBA); what it costs to get there from the readback buffer
is printed above the table. Each encoder that is not installed is listed as such
(``pip install '.[bench]'`` brings them all). Columns:

- ``RGB ms`` / ``RGBA ms``: median encode time;
- ``KB``: file size of the RGB frame (and of the orrery frame, a busier picture);
- ``lossless``: decoded with Pillow and compared exactly, RGB and RGBA;
- ``2 threads``: speed-up of 2 threads encoding over 1 (≈2 on 2 cores when the GIL is
  released, ≈1 when it is held);
- ``overlap``: how much of the encode hides behind rendering when a thread encodes while
  the main thread renders (100 % = fully hidden, 0 % = serialised).
"""

from __future__ import annotations

import argparse
import io
import struct
import sys
import threading
import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bench.support.background import Background
from bench.support.report import machine_line, median_ms, table
from bench.support.workload import FOUR_SPHERES, SCENES, SIZES

Image8 = NDArray[np.uint8]
Encode = Callable[[Image8], bytes]


@dataclass
class Candidate:
    name: str
    package: str  #: distribution name (for the version)
    make: Callable[[], Encode]  #: imports lazily; raises ImportError when not installed
    slow: bool = False  #: fewer repetitions


def _pillow(level: int) -> Callable[[], Encode]:
    def make() -> Encode:
        from PIL import Image

        def enc(a: Image8) -> bytes:
            buf = io.BytesIO()
            Image.fromarray(np.ascontiguousarray(a)).save(buf, format="PNG",
                                                          compress_level=level)
            return buf.getvalue()
        return enc
    return make


def _fpng() -> Encode:
    import fpng

    return lambda a: bytes(fpng.from_ndarray(a))


def _fpng_packed() -> Encode:
    import fpng

    from batchrender.output import _copy_pixels

    def enc(a: Image8) -> bytes:
        packed = np.empty(a.shape, dtype=np.uint8)
        _copy_pixels(packed, a)
        return bytes(fpng.from_ndarray(packed))
    return enc


def _spng(level: int) -> Callable[[], Encode]:
    def make() -> Encode:
        import pyspng  # pyspng-seunglab: the fork with an encoder

        if not hasattr(pyspng, "encode"):
            raise ImportError("this pyspng has no encoder (pyspng-seunglab has)")
        return lambda a: bytes(pyspng.encode(a, compress_level=level))
    return make


def _imagecodecs_png(fast: bool) -> Callable[[], Encode]:
    def make() -> Encode:
        import imagecodecs

        if fast:  # the settings its docstring names for speed (OpenCV's)
            return lambda a: bytes(imagecodecs.png_encode(
                np.ascontiguousarray(a), level=1, strategy=3, filter=16))
        return lambda a: bytes(imagecodecs.png_encode(np.ascontiguousarray(a), level=1))
    return make


def _imagecodecs_spng() -> Encode:
    import imagecodecs

    return lambda a: bytes(imagecodecs.spng_encode(np.ascontiguousarray(a), level=1))


def _cv2(level: int) -> Callable[[], Encode]:
    def make() -> Encode:
        import cv2

        def enc(a: Image8) -> bytes:
            code = cv2.COLOR_RGBA2BGRA if a.shape[2] == 4 else cv2.COLOR_RGB2BGR
            ok, buf = cv2.imencode(".png", cv2.cvtColor(np.ascontiguousarray(a), code),
                                   [cv2.IMWRITE_PNG_COMPRESSION, level])
            assert ok
            return buf.tobytes()
        return enc
    return make


def _chunk(kind: bytes, data: bytes, crc32: Callable[[bytes], int]) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc32(kind + data))


def _raw_png(compress: Callable[[bytes], bytes], crc32: Callable[[bytes], int],
             png_filter: str) -> Encode:
    """A minimal PNG writer: every row with filter none, sub or up; one zlib stream."""
    def enc(a: Image8) -> bytes:
        h, w, c = a.shape
        rows = np.empty((h, 1 + w * c), dtype=np.uint8)
        px = np.ascontiguousarray(a).reshape(h, w * c)
        if png_filter == "sub":  # each byte minus the byte one pixel to the left (mod 256)
            rows[:, 0] = 1
            rows[:, 1:1 + c] = px[:, :c]
            np.subtract(px[:, c:], px[:, :-c], out=rows[:, 1 + c:])
        elif png_filter == "up":  # each byte minus the byte one row above (mod 256)
            rows[:, 0] = 2
            rows[0, 1:] = px[0]
            np.subtract(px[1:], px[:-1], out=rows[1:, 1:])
        else:
            rows[:, 0] = 0
            rows[:, 1:] = px
        ihdr = struct.pack(">IIBBBBB", w, h, 8, 6 if c == 4 else 2, 0, 0, 0)
        return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", ihdr, crc32)
                + _chunk(b"IDAT", compress(rows.tobytes()), crc32) + _chunk(b"IEND", b"", crc32))
    return enc


def _zlib_ng(png_filter: str, level: int) -> Callable[[], Encode]:
    def make() -> Encode:
        from zlib_ng import zlib_ng

        return _raw_png(lambda b: zlib_ng.compress(b, level), zlib_ng.crc32, png_filter)
    return make


def _batchrender(level: int, encoder: str = "zlib-ng") -> Callable[[], Encode]:
    """batchrender.output.encode_png as shipped (filter none, one zlib stream)."""
    def make() -> Encode:
        import zlib_ng.zlib_ng  # noqa: F401  (ImportError → "not installed")

        from batchrender.output import encode_png

        return lambda a: encode_png(a, level, encoder=encoder)  # type: ignore[arg-type]
    return make


def _stdlib_zlib() -> Encode:
    return _raw_png(lambda b: zlib.compress(b, 1), zlib.crc32, "none")


def _pypng() -> Encode:
    import png

    def enc(a: Image8) -> bytes:
        h, w, c = a.shape
        buf = io.BytesIO()
        png.Writer(w, h, greyscale=False, alpha=c == 4, compression=1).write_array(
            buf, np.ascontiguousarray(a).reshape(-1))
        return buf.getvalue()
    return enc


CANDIDATES = [
    *(Candidate(f"Pillow level {lv}", "pillow", _pillow(lv), slow=lv >= 7) for lv in range(10)),
    Candidate("fpng (py-fpng-nb)", "fpng", _fpng),
    Candidate("pyspng-seunglab level 1", "pyspng-seunglab", _spng(1)),
    Candidate("pyspng-seunglab level 6", "pyspng-seunglab", _spng(6)),
    Candidate("imagecodecs png level 1", "imagecodecs", _imagecodecs_png(False)),
    Candidate("imagecodecs png fast (1, RLE, sub)", "imagecodecs", _imagecodecs_png(True)),
    Candidate("imagecodecs spng level 1", "imagecodecs", _imagecodecs_spng),
    Candidate("cv2.imencode level 1 (+BGR)", "opencv-python-headless", _cv2(1)),
    *(Candidate(f"batchrender zlib-ng level {lv}", "zlib-ng", _batchrender(lv), slow=lv >= 7)
      for lv in (0, 1, 2, 3, 4, 6, 9)),
    # batchrender's writer without its bands: the rows in one frame-sized buffer
    Candidate("zlib-ng level 2, filter none, one frame-sized buffer", "zlib-ng",
              _zlib_ng("none", 2)),
    Candidate("zlib-ng level 2, filter sub", "zlib-ng", _zlib_ng("sub", 2)),
    Candidate("zlib-ng level 2, filter up", "zlib-ng", _zlib_ng("up", 2)),
    Candidate("stdlib zlib level 1, filter none", "python", lambda: _stdlib_zlib()),
    Candidate("pypng compression 1", "pypng", _pypng, slow=True),
]


def _version(dist: str) -> str:
    if dist == "python":
        return sys.version.split()[0]
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return "-"


def frames() -> tuple[Image8, Image8, Image8]:
    """(spheres RGBA, spheres RGB, orrery RGB), all contiguous, top row first."""
    from batchrender import api
    from batchrender.gl.resources import Gpu

    gpu = Gpu()
    try:
        spheres = api.render(FOUR_SPHERES, [(1920, 1080)], gpu=gpu)[0].rgba
        orrery = api.render(SCENES / "demo_orrery.json", [(1920, 1080)], gpu=gpu)[0].rgba
    finally:
        gpu.release()
    return (np.ascontiguousarray(spheres), np.ascontiguousarray(spheres[..., :3]),
            np.ascontiguousarray(orrery[..., :3]))


def conversions(rgba: Image8, reps: int) -> dict[str, float]:
    """ms to turn the readback buffer (RGBA, bottom row first) into top-first RGB."""
    buf = np.ascontiguousarray(rgba[::-1])  # as glReadPixels leaves it
    out = np.empty((*rgba.shape[:2], 3), dtype=np.uint8)

    def per_channel() -> None:
        view = buf[::-1]
        for c in range(3):  # long strided rows per channel instead of 3-byte inner loops
            out[..., c] = view[..., c]

    return {"np.ascontiguousarray(view)": median_ms(
                lambda: np.ascontiguousarray(buf[::-1, :, :3]), reps),
            "per-channel copy": median_ms(per_channel, reps),
            "flip only (RGB readback)": median_ms(
                lambda: np.ascontiguousarray(out[::-1]), reps)}


def workload_frames() -> list[Image8]:
    """Every shipped scene at the five benchmark sizes, each as batchrender holds it: the
    RGB view of a bottom-row-first RGBA buffer (flipped, pixel stride 4)."""
    from batchrender import api
    from batchrender.gl.resources import Gpu

    gpu = Gpu()
    out = []
    try:
        for f in sorted(SCENES.glob("*.json")):
            for fr in api.render(f, list(SIZES), gpu=gpu):
                buf = np.ascontiguousarray(fr.rgba[::-1])
                out.append(buf[::-1][..., :3])
    finally:
        gpu.release()
    return out


WORKLOAD_ENCODERS: list[tuple[str, str, Callable[[], Encode]]] = [
    ("batchrender before (Pillow level 1, numpy copy)", "pillow", _pillow(1)),
    ("Pillow level 6 (Pillow's default)", "pillow", _pillow(6)),
    ("fpng (its own copy of the view)", "fpng", _fpng),
    ("fpng after batchrender's per-channel copy", "fpng", _fpng_packed),
    *((f"batchrender zlib-ng level {lv}", "zlib-ng", _batchrender(lv)) for lv in (1, 2, 3, 4, 6)),
    *((f"batchrender fallback: Pillow level {lv}", "pillow", _batchrender(lv, "pillow"))
      for lv in (1, 2)),
]


def workload_table(reps: int) -> str:
    imgs = workload_frames()
    rows = []
    for name, _dist, make in WORKLOAD_ENCODERS:
        try:
            enc = make()
        except ImportError:
            rows.append([name, "not installed", "", ""])
            continue
        sizes = [len(enc(a)) for a in imgs]
        ms = [median_ms(lambda a=a, enc=enc: enc(a), reps, warmup=0)  # type: ignore[misc]
              for a in imgs]
        rows.append([name, f"{sum(ms):.0f}", f"{max(ms):.1f}", f"{sum(sizes) / 2**20:.2f}"])
    return (f"# the whole shipped set: {len(imgs)} frames (4 scenes × {len(SIZES)} sizes), "
            "from batchrender's RGBA view\n"
            + table(["encoder", "total ms", "slowest frame ms", "total MB"], rows))


def decode(png: bytes) -> Image8:
    from PIL import Image

    with Image.open(io.BytesIO(png)) as im:
        return np.asarray(im)


def thread_speedup(enc: Encode, img: Image8, n: int) -> float:
    """Time of ``n`` encodes in one thread over the same split across two threads
    (``n`` grows until the serial run takes ≥ 0.25 s, so thread start-up is noise)."""
    t0 = time.perf_counter()
    enc(img)
    n = max(n, min(64, int(0.25 / max(time.perf_counter() - t0, 1e-4))))
    n += n % 2
    def work(k: int) -> None:
        for _ in range(k):
            enc(img)
    t0 = time.perf_counter()
    work(n)
    t1 = time.perf_counter() - t0
    threads = [threading.Thread(target=work, args=(n // 2,)) for _ in range(2)]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    t2 = time.perf_counter() - t0
    return t1 / t2


class RenderLoop:
    """Renders the four-spheres frame at 1920×1080 on the main thread, repeatedly."""

    def __init__(self) -> None:
        from batchrender import api
        from batchrender.gl.resources import Gpu
        from batchrender.render import SceneRenderer

        self.gpu = Gpu()
        self.renderer = SceneRenderer(self.gpu, api.load(FOUR_SPHERES))
        self.renderer.render(1920, 1080)

    def run(self, n: int) -> float:
        t0 = time.perf_counter()
        for _ in range(n):
            self.renderer.render(1920, 1080)
        return time.perf_counter() - t0


def overlap(enc: Encode, img: Image8, loop: RenderLoop, n: int) -> float:
    """Share of the encode time hidden behind rendering when one thread encodes ``n``
    frames while the main thread renders ``n`` (1 = fully hidden, 0 = serialised)."""
    t_render = loop.run(n)
    t0 = time.perf_counter()
    for _ in range(n):
        enc(img)
    t_encode = time.perf_counter() - t0
    th = threading.Thread(target=lambda: [enc(img) for _ in range(n)])
    t0 = time.perf_counter()
    th.start()
    loop.run(n)
    th.join()
    t_both = time.perf_counter() - t0
    hidden = (t_render + t_encode - t_both) / min(t_render, t_encode)
    return max(0.0, min(1.0, hidden))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = ap.parse_args(argv)
    reps = 3 if args.quick else 9
    bg = Background()
    rgba, rgb, orrery = frames()
    loop = RenderLoop()
    render_ms = median_ms(lambda: loop.renderer.render(1920, 1080), reps)
    rows = []
    for c in CANDIDATES:
        try:
            enc = c.make()
        except ImportError as e:
            rows.append([c.name, "not installed", "", "", "", "", "", f"({e.name or e})"])
            continue
        r = 1 if c.slow and args.quick else (3 if c.slow else reps)
        png_rgb, png_rgba = enc(rgb), enc(rgba)
        exact = (np.array_equal(decode(png_rgb), rgb), np.array_equal(decode(png_rgba), rgba))
        ms_rgb = median_ms(lambda: enc(rgb), r)  # noqa: B023
        ms_rgba = median_ms(lambda: enc(rgba), r)  # noqa: B023
        kb_orrery = len(enc(orrery)) / 1024
        n = 2 if c.slow else (6 if args.quick else 16)
        speedup = thread_speedup(enc, rgb, n)
        hidden = overlap(enc, rgb, loop, n)
        rows.append([c.name, f"{ms_rgb:.1f}", f"{ms_rgba:.1f}",
                     f"{len(png_rgb) / 1024:.0f} / {kb_orrery:.0f}",
                     "yes" if all(exact) else f"NO (RGB {exact[0]}, RGBA {exact[1]})",
                     f"{speedup:.2f}×", f"{100 * hidden:.0f} %", _version(c.package)])
    loop.gpu.release()
    print(f"# PNG encoders, 1920×1080 four-spheres frame ({machine_line()})")
    print(f"# render of the same frame (draw + readback): {render_ms:.1f} ms median")
    print("# readback buffer → contiguous top-first RGB: " + ", ".join(
        f"{k} {v:.1f} ms" for k, v in conversions(rgba, reps).items()))
    print(table(["encoder", "RGB ms", "RGBA ms", "KB spheres / orrery", "lossless",
                 "2 threads", "overlap", "version"], rows))
    print()
    print(workload_table(1 if args.quick else 3))
    print(f"- {bg.line('during this section')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
