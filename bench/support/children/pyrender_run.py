"""pyrender 0.1.45 drawing the benchmark's frames offscreen with EGL, as a pyrender user would.

    bench/.venv-pyrender/bin/python bench/support/children/pyrender_run.py --out DIR
        [--encoder pillow|zlib-ng] [--no-msaa] --size WxH ... DRAWLIST.npz...

A child program of ``bench.throughput``, in pyrender's own virtual environment (which
``bench.throughput`` makes); the draw lists come from ``bench.support.workload``. Each draw
list becomes a ``pyrender.Scene``: one ``Mesh`` per (mesh, material) with the same triangles
and normals, a metallic-roughness material of the same colour, one ``PointLight`` per light,
a ``PerspectiveCamera`` with the same vertical field of view at each frame's aspect. One
``OffscreenRenderer`` is reused, resized per size. pyrender always draws into a 4× MSAA
framebuffer; ``--no-msaa`` patches that sample count to 0 for a like-for-like comparison.

PNG: ``--encoder pillow`` is what a pyrender user writes (``Image.fromarray(color).save``,
Pillow's default level); ``--encoder zlib-ng`` uses batchrender's own encoder
(``batchrender.output.encode_png``, default level) so the comparison can leave encoding out;
that venv has no batchrender, so the parent puts this checkout on ``PYTHONPATH`` for it.
Prints one JSON line like ``floor.py``.
"""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import argparse
import io
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import pyrender
import pyrender.renderer
from PIL import Image

TIMES = {"draw": 0.0, "readback": 0.0, "encode": 0.0, "write": 0.0}


def patch_readback_timer() -> None:
    """Time pyrender's readback (MSAA blit + glReadPixels of colour and depth) separately."""
    original = pyrender.renderer.Renderer._read_main_framebuffer

    def timed(self: Any, *a: Any, **k: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return original(self, *a, **k)
        finally:
            TIMES["readback"] += (time.perf_counter() - t0) * 1e3
    pyrender.renderer.Renderer._read_main_framebuffer = timed


def patch_no_msaa() -> None:
    original = pyrender.renderer.glRenderbufferStorageMultisample

    def single_sample(target: int, samples: int, fmt: int, w: int, h: int) -> None:
        original(target, 0, fmt, w, h)
    pyrender.renderer.glRenderbufferStorageMultisample = single_sample


def build(path: Path) -> tuple[pyrender.Scene, dict[str, Any], pyrender.Node]:
    z = np.load(path)
    meta = json.loads(str(z["meta"]))
    bg = [*meta["background"], 1.0]
    scene = pyrender.Scene(bg_color=bg, ambient_light=[0.1, 0.1, 0.1])
    meshes: dict[tuple[Any, ...], pyrender.Mesh] = {}
    for i, it in enumerate(meta["items"]):
        key = (it["mesh"], tuple(it["color"]), it["shininess"], it["mode"])
        mesh = meshes.get(key)
        if mesh is None:
            v = z[f"mesh{it['mesh']}"]
            rough = float(np.clip(1.0 - it["shininess"] / 128.0, 0.05, 1.0))
            mat = pyrender.MetallicRoughnessMaterial(
                baseColorFactor=[*it["color"], 1.0], metallicFactor=0.0, roughnessFactor=rough,
                emissiveFactor=it["color"] if it["mode"] == 0 else None)
            mesh = meshes[key] = pyrender.Mesh([pyrender.Primitive(
                positions=v[:, :3], normals=v[:, 3:], mode=4, material=mat)])
        scene.add(mesh, pose=z["world"][i])
    for li in meta["lights"]:
        pose = np.eye(4)
        pose[:3, 3] = li["position"]
        scene.add(pyrender.PointLight(color=li["color"], intensity=30.0), pose=pose)
    cam = meta["camera"]
    camera = pyrender.PerspectiveCamera(yfov=np.radians(cam["fov_y"]), znear=cam["near"],
                                        zfar=cam["far"])
    cam_node = scene.add(camera, pose=np.linalg.inv(z["view"]))  # camera → world
    return scene, meta, cam_node


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("drawlists", nargs="+", type=Path)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--size", action="append", required=True)
    ap.add_argument("--encoder", default="pillow", choices=("pillow", "zlib-ng"))
    ap.add_argument("--no-msaa", action="store_true")
    a = ap.parse_args()
    patch_readback_timer()
    if a.no_msaa:
        patch_no_msaa()
    encode_png = None
    if a.encoder == "zlib-ng":
        from batchrender.output import encode_png  # from PYTHONPATH (the checkout)
    sizes = [tuple(int(v) for v in s.split("x")) for s in a.size]
    renderer: pyrender.OffscreenRenderer | None = None
    frames, first_png_ns = 0, None
    for path in a.drawlists:
        scene, meta, _ = build(path)
        for w, h in sizes:
            if renderer is None:
                renderer = pyrender.OffscreenRenderer(w, h)
            renderer.viewport_width, renderer.viewport_height = w, h
            t0 = time.perf_counter()
            color, _depth = renderer.render(scene)
            t1 = time.perf_counter()
            if encode_png is None:  # what a pyrender user writes: Pillow, default settings
                buf = io.BytesIO()
                Image.fromarray(color).save(buf, format="PNG")
                png = buf.getvalue()
            else:
                png = encode_png(color)
            t2 = time.perf_counter()
            out = a.out / meta["name"] / f"{w}x{h}.png"
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_bytes(png)
            t3 = time.perf_counter()
            first_png_ns = first_png_ns or time.time_ns()
            TIMES["draw"] += (t1 - t0) * 1e3  # minus the readback, below
            TIMES["encode"] += (t2 - t1) * 1e3
            TIMES["write"] += (t3 - t2) * 1e3
            frames += 1
    TIMES["draw"] -= TIMES["readback"]
    if renderer is not None:
        renderer.delete()
    print(json.dumps({"frames": frames, "ms": TIMES, "first_png_ns": first_png_ns,
                      "pyrender": pyrender.__version__}))


if __name__ == "__main__":
    main()
