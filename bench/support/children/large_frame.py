"""One phong sphere rendered once at the size given, after a small warm-up frame.

    python bench/support/children/large_frame.py WxH

A child program of ``bench.hard_cases``, which starts it once per size so that the peak RSS
it prints is that frame's alone. Prints one JSON line: the context's maximum side, wall,
draw and readback ms of the frame, peak RSS.
"""

import json
import resource
import sys
import time

from batchrender import api
from batchrender.gl.resources import Gpu


def main() -> None:
    gpu = Gpu()
    w, h = (int(v) for v in sys.argv[1].split("x"))
    scene = {"version": 1, "camera": {"eye": [0, 0, 5], "target": [0, 0, 0]},
             "lights": [{"position": [2, 2, 5]}], "meshes": {"ball": {"builtin": "sphere"}},
             "materials": {"m": {"shader": "phong"}},
             "objects": [{"mesh": "ball", "material": "m"}]}
    api.render(scene, [(64, 48)], gpu=gpu)  # programs compiled, buffers uploaded
    t = time.perf_counter()
    (f,) = api.render(scene, [(w, h)], gpu=gpu)
    wall = (time.perf_counter() - t) * 1e3
    print(json.dumps({"max_side": gpu.info.max_size, "wall_ms": wall, "draw_ms": f.draw_ms,
                      "readback_ms": f.readback_ms,
                      "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))


if __name__ == "__main__":
    main()
