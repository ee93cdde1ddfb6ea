"""The analytic sphere's frame time against the course's 16×32 sphere, in the same run, at
1920×1080 (issue 14's target: at most 1.5× with MSAA off).

    python -m bench.exact_sphere [--size 1920x1080] [--repeat 30] [--wait-quiet S]

Scenes: the lecture's four spheres and the wrong-side scene (scenes/), and one sphere
filling most of the frame (the most fragments the analytic sphere's shader can cost). Each
is drawn four ways from the same file, changed only in ``meshes`` and ``render.msaa``:

- *course*: the 16×32 UV sphere (``{"builtin": "sphere"}``, the default), MSAA off;
- *exact*: ``{"builtin": "sphere", "exact": true}`` (a cube bound, the ray-quadric
  intersection per fragment), MSAA off;
- *course MSAA* and *exact MSAA*: the same with ``render.msaa`` 4 (the exact sphere's
  outline then covered per sample: each covered sample's own ray is tested).

Columns: ``draw ms`` is the median of the frame's draw (until glFinish, the part the
sphere changes), ``frame ms`` the median wall time of ``SceneRenderer.render`` (draw, MSAA
resolve, readback). Frames are timed in interleaved rounds (one frame of every variant of
the scene per round) after two warm-up frames each; a round during which other processes
used more than 10 % of a core is discarded and run again (the output says how many).
``ratio`` = exact / course at the same MSAA setting.
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
from typing import Any

from batchrender import api
from batchrender.gl.resources import Gpu
from batchrender.render import SceneRenderer
from batchrender.sizes import parse_size
from bench.support.background import frame_medians, wait_quiet
from bench.support.report import machine_line, table
from bench.support.workload import SCENES

TARGET = 1.5  #: issue 14: exact / course frame time at most this, MSAA off
MSAA = 4


def lecture(name: str) -> dict[str, Any]:
    d: dict[str, Any] = json.loads((SCENES / name).read_text())
    d.pop("$schema", None)
    return d


def close_up() -> dict[str, Any]:
    """One Phong sphere filling most of a 16:9 frame (radius 1 seen from 2.2 units)."""
    return {
        "version": 1,
        "camera": {"eye": [0, 0, 2.2], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 60,
                   "near": 0.1, "far": 100},
        "lights": [{"position": [2, 3, 4]}],
        "meshes": {"ball": {"builtin": "sphere"}},
        "materials": {"m": {"shader": "phong", "color": [0.3, 0.6, 0.9], "shininess": 40}},
        "objects": [{"name": "ball", "mesh": "ball", "material": "m"}],
        "render": {"sizes": ["1920x1080"]},
    }


def variant(base: dict[str, Any], exact: bool, msaa: int) -> dict[str, Any]:
    d = copy.deepcopy(base)
    for m in d["meshes"].values():
        if m.get("builtin") == "sphere":
            m.clear()
            m.update({"builtin": "sphere", "exact": True} if exact else {"builtin": "sphere"})
    d["render"]["msaa"] = msaa
    return d


VARIANTS = (("course", False, 0), ("exact", True, 0),
            ("course MSAA", False, MSAA), ("exact MSAA", True, MSAA))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", default="1920x1080", help="frame size (default 1920x1080)")
    ap.add_argument("--repeat", type=int, default=30,
                    help="timed frames per variant (default 30)")
    ap.add_argument("--wait-quiet", type=float, default=0, metavar="S",
                    help="first wait up to S seconds for other processes to go quiet")
    args = ap.parse_args(argv)
    w, h = parse_size(args.size)
    gpu = Gpu()
    samples = min(MSAA, gpu.info.max_samples)
    print(f"# python -m bench.exact_sphere --size {args.size} --repeat {args.repeat}")
    print(f"# {machine_line()}")
    print(f"# {gpu.info.renderer}, {gpu.info.version}; depth {gpu.depth_format}; "
          f"MSAA {samples}× (GL_MAX_SAMPLES {gpu.info.max_samples})")
    if args.wait_quiet:
        print(f"# waited for a quiet machine: {wait_quiet(args.wait_quiet)}")
    scenes = {"four spheres": lecture("lecture_1_four_spheres.json"),
              "wrong side": lecture("lecture_2_wrong_side.json"),
              "one sphere, close up": close_up()}
    rows, notes, ratios = [], [], []
    for name, base in scenes.items():
        renderers = {k: SceneRenderer(gpu, api.load(variant(base, ex, samples if m else 0)))
                     for k, ex, m in VARIANTS}
        med, note = frame_medians(renderers, w, h, args.repeat)
        notes.append(f"- {name}: {note}")
        for r in renderers.values():
            r.close()
        for course, exact in (("course", "exact"), ("course MSAA", "exact MSAA")):
            (dc, fc), (de, fe) = med[course], med[exact]
            msaa = samples if "MSAA" in course else 0
            rows.append([name, f"{msaa}×" if msaa else "off", f"{dc:.2f}", f"{de:.2f}",
                         f"{de / dc:.2f}×", f"{fc:.2f}", f"{fe:.2f}", f"{fe / fc:.2f}×"])
            if not msaa:
                ratios.append((name, fe / fc))
        (_, f0), (_, f1) = med["exact"], med["exact MSAA"]
        (_, c0), (_, c1) = med["course"], med["course MSAA"]
        notes.append(f"  MSAA {samples}× costs the exact sphere {f1 / f0:.2f}× its frame time "
                     f"without, the course sphere {c1 / c0:.2f}×")
        print(f"#   {name}: frame {med['course'][1]:.1f} / {med['exact'][1]:.1f} ms",
              file=sys.stderr, flush=True)
    print()
    print(table(["scene", "MSAA", "draw ms course", "draw ms exact", "draw ratio",
                 "frame ms course", "frame ms exact", "frame ratio"], rows))
    print()
    worst = max(ratios, key=lambda x: x[1])
    ok = "met" if worst[1] <= TARGET else "NOT met"
    print(f"Target (exact ≤ {TARGET:g}× the course sphere's frame time, MSAA off): {ok}; "
          f"the largest ratio is {worst[1]:.2f}× ({worst[0]}).")
    print("\nTiming rounds:")
    print("\n".join(notes))
    gpu.release()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
