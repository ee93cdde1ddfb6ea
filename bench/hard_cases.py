"""The measurements behind two hard-case decisions (tests/test_hard_cases.py):

    python -m bench.hard_cases

1. Depth: two squares facing the camera, the front one (red) at distance d and the back
   one (green) at 1.01·d, near = 1e-4, far = 1e6, the back one drawn first. For OpenGL's
   default depth (24-bit fixed point, clip z in [-1, 1]) and for batchrender's reversed Z
   (float32, [0, 1], near → 1), the share of the middle of the frame where the front
   square wins — 100 % is right.
2. The largest frames: wall time of ``api.render`` (draw, readback) and the peak RSS of a
   fresh process (bench/support/children/large_frame.py, one per size, so the peak is that
   frame's alone) rendering one sphere at sizes up to the 64-Mpixel limit; the context's
   maximum side is queried.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from bench.support.processes import CHILDREN, python_env, run_child
from bench.support.report import machine_line, table

DISTANCES = [1e-3, 0.1, 1, 3, 10, 20, 30, 50, 100, 300, 1e3, 1e4, 1e5, 9e5]
SIZES = ["16384x16", "16x16384", "4096x4096", "8192x8192", "16384x4096"]


def two_squares(d: float) -> dict[str, Any]:
    def square(name: str, z: float, half: float) -> dict[str, Any]:
        return {"name": name, "mesh": "plane", "material": name,
                "transform": [{"translate": [0, 0, -z]},
                              {"rotate": {"angle": 90, "axis": [1, 0, 0]}}, {"scale": half}]}
    return {"version": 1,
            "camera": {"eye": [0, 0, 0], "target": [0, 0, -1], "up": [0, 1, 0], "fov_y": 60,
                       "near": 1e-4, "far": 1e6},
            "meshes": {"plane": {"builtin": "plane"}},
            "materials": {"red": {"shader": "constant", "color": [1, 0, 0]},
                          "green": {"shader": "constant", "color": [0, 1, 0]}},
            "objects": [square("green", 1.01 * d, d), square("red", d, 0.3 * d)],
            "render": {"sizes": ["64x64"]}}


def depth_table() -> str:
    from batchrender import api
    from batchrender.gl.resources import Gpu

    reversed_z = Gpu()
    standard = Gpu(ctx=reversed_z.ctx, reversed_z=False)
    rows = []
    for d in DISTANCES:
        row: list[object] = [f"{d:g}"]
        for gpu in (standard, reversed_z):
            (f,) = api.render(two_squares(d), gpu=gpu)
            middle = f.rgb[24:40, 24:40]
            row.append(f"{100 * float(((middle == (255, 0, 0)).all(axis=2)).mean()):.0f} %")
        rows.append(row)
    names = [standard.depth_format, reversed_z.depth_format]
    standard.release_resources()
    reversed_z.release()
    return table(["distance d", *names], rows)


def sizes_table() -> str:
    rows = []
    for size in SIZES:
        run = run_child([sys.executable, str(CHILDREN / "large_frame.py"), size],
                        env=python_env())
        r = run.json()
        rows.append([size, r["max_side"], f"{r['wall_ms']:.0f}", f"{r['draw_ms']:.0f}",
                     f"{r['readback_ms']:.0f}", f"{r['peak_rss_mb']:.0f}"])
    return table(["size", "context max side", "wall ms", "draw ms", "readback ms",
                  "peak RSS MB"], rows)


def main(argv: list[str] | None = None) -> int:
    argparse.ArgumentParser(description=__doc__.split("\n")[0]).parse_args(argv)  # --help
    print("# python -m bench.hard_cases")
    print(f"# {machine_line()}")
    print("\nDepth order, two squares 1 % apart, near 1e-4, far 1e6: share of the middle "
          "where the front one wins\n")
    print(depth_table())
    print("\nThe largest frames (one phong sphere; a fresh process each)\n")
    print(sizes_table())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
