"""Only the effects a scene asks for: the minimal program variants against the one
all-effects program doing the same work, frame time at 1920×1080.

    python -m bench.effects [--size 1920x1080] [--repeat 30] [--wait-quiet S]

For each scene both resolutions of the same file are rendered side by side in one run:

- *minimal*: each material's program has only the effects its scene uses compiled in
  (``LIGHTS`` = the scene's count, ``ATTENUATION`` only when a light has it, ``SPECULAR``
  = the material's model or none, constant has its own shaders), as batchrender renders;
- *all-effects*: every built-in material uses one program (per shading frequency) with
  everything chosen at run time: up to 8 lights (``lightCount``), attenuation always
  evaluated, the specular model (``specularModel``: none, phong, blinn) and constant
  (``unlitMaterial``) per draw — ``resolve(..., all_effects=True)``.

Both draw the same image (checked: the largest difference is printed, in 8-bit levels).
Columns: ``draw ms`` is the median of the frame's draw (until glFinish, the part the
program changes), ``frame ms`` the median wall time of ``SceneRenderer.render`` (draw +
readback); frames alternate minimal / all-effects, after two warm-up frames each, and a
round during which other processes used more than 10 % of a core is discarded and run
again (the output says how many).
``ratio`` = all-effects / minimal.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from batchrender.gl.resources import Gpu
from batchrender.meshes import MeshLibrary
from batchrender.render import SceneRenderer
from batchrender.resolve import ResolvedScene, resolve
from batchrender.scene import Scene, load_scene, parse_scene
from batchrender.sizes import parse_size
from bench.support.background import frame_medians, wait_quiet
from bench.support.report import machine_line, table
from bench.support.workload import ROOT, SCENES


def grid_scene(shader: str, n: int = 20) -> dict[str, Any]:
    """n × n course spheres filling the frame, two unattenuated lights, one material."""
    objects = [{"name": f"s{i}_{j}", "mesh": "ball", "material": "m",
                "transform": [{"translate": [(i - (n - 1) / 2) * 0.9, (j - (n - 1) / 2) * 0.9,
                                             0]}, {"scale": 0.42}]}
               for i in range(n) for j in range(n)]
    return {
        "version": 1,
        "camera": {"eye": [0, 0, n * 1.05], "target": [0, 0, 0], "up": [0, 1, 0],
                   "fov_y": 50, "near": 0.1, "far": 100},
        "lights": [{"position": [5, 8, 12]}, {"position": [-8, -3, 10], "color": [0.3, 0.3, 0.5]}],
        "meshes": {"ball": {"builtin": "sphere"}},
        "materials": {"m": {"shader": shader, "color": [0.8, 0.55, 0.35]}},
        "objects": objects,
        "render": {"sizes": ["1920x1080"]},
    }


def workload() -> list[tuple[str, Scene, Path]]:
    out = []
    for name, d in (("400 Lambert spheres", grid_scene("lambert")),
                    ("400 constant spheres", grid_scene("constant"))):
        out.append((name, parse_scene(json.dumps(d), name), ROOT / "scene.json"))
    for f in ("lecture_1_four_spheres.json", "lecture_2_wrong_side.json",
              "lecture_3_models_and_shaders.json"):
        out.append((f.removesuffix(".json"), load_scene(SCENES / f), SCENES / f))
    return out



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
    lib = MeshLibrary()
    print(f"# python -m bench.effects --size {args.size} --repeat {args.repeat}")
    print(f"# {machine_line()}")
    print(f"# {gpu.info.renderer}, {gpu.info.version}; depth {gpu.depth_format}")
    if args.wait_quiet:
        print(f"# waited for a quiet machine: {wait_quiet(args.wait_quiet)}")
    rows, notes = [], []
    for name, scene, file in workload():
        variants: dict[str, ResolvedScene] = {
            "minimal": resolve(scene, file, lib),
            "all-effects": resolve(scene, file, lib, all_effects=True),
        }
        renderers = {k: SceneRenderer(gpu, r) for k, r in variants.items()}
        images = {k: r.render(w, h).rgb.astype(np.int16) for k, r in renderers.items()}
        diff = int(np.abs(images["minimal"] - images["all-effects"]).max())
        med, note = frame_medians(renderers, w, h, args.repeat)
        notes.append(f"- {name}: {note}")
        (d_min, f_min), (d_all, f_all) = med["minimal"], med["all-effects"]
        n_min = len(variants["minimal"].programs)
        rows.append([name, len(variants["minimal"].items), n_min,
                     f"{d_min:.1f}", f"{d_all:.1f}", f"{d_all / d_min:.2f}×",
                     f"{f_min:.1f}", f"{f_all:.1f}", f"{f_all / f_min:.2f}×", diff])
        print(f"#   {name}: draw {d_min:.1f} / {d_all:.1f} ms", file=sys.stderr, flush=True)
    print()
    print(table(["scene", "objects", "minimal programs", "draw ms minimal",
                 "draw ms all-effects", "draw ratio", "frame ms minimal",
                 "frame ms all-effects", "frame ratio", "max diff"], rows))
    print("\nTiming rounds:")
    print("\n".join(notes))
    gpu.release()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
