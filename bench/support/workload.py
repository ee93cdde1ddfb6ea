"""The benchmarks' workload: the scenes they render and the draw lists they hand to the
programs that do not read the scene format.

The workload is the shipped scenes plus ``n`` copies of the four-spheres scene with varied
materials, all copied into a temporary folder (with ``scenes/models``) so a variant can set
``render.msaa`` without touching the repository.

A *draw list* (``.npz``) is a resolved scene flattened to arrays — vertices per mesh, world
and normal matrices per object, materials, lights, camera — so that the floor
(``bench/support/children/floor.py``) and pyrender (``bench/support/children/pyrender_run.py``)
draw the same frames as batchrender without parsing the scene format themselves. Exporting it
is set-up, not timed.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / "scenes"
FOUR_SPHERES = SCENES / "lecture_1_four_spheres.json"
SIZES: tuple[tuple[int, int], ...] = ((640, 480), (1280, 720), (1920, 1080), (1080, 1920),
                                      (800, 800))
#: the batch of issue 23: the four-spheres scene's own sizes
BATCH_SIZES: tuple[tuple[int, int], ...] = ((640, 480), (1920, 1080), (1080, 1920), (800, 800))
SHADER_MODES = {"constant": 0, "lambert": 1, "phong": 2, "blinn": 3}


def size_str(wh: tuple[int, int]) -> str:
    return f"{wh[0]}x{wh[1]}"


def sphere_variant(i: int) -> dict[str, Any]:
    """The four-spheres scene with material ``i`` of a deterministic series: colour,
    shininess and the lighting model (phong, blinn, lambert) vary; geometry does not."""
    d: dict[str, Any] = json.loads(FOUR_SPHERES.read_text())
    d.pop("$schema", None)
    rng = np.random.default_rng(1000 + i)
    shader = ("phong", "blinn", "lambert")[i % 3]
    mats = {}
    for k, obj in enumerate(d["objects"]):  # one material per sphere
        name = f"m{k}"
        color = [round(float(c), 3) for c in rng.uniform(0.1, 1.0, 3)]
        mats[name] = {"shader": shader, "color": color, "ambient": 0.1, "diffuse": 1.0,
                      "specular": round(float(rng.uniform(0.3, 1.0)), 3),
                      "shininess": int(rng.integers(4, 128))}
        obj["material"] = name
    d["materials"] = mats
    return d


def write_spheres(folder: Path, n: int) -> list[Path]:
    """``n`` variants of the four-spheres scene (four spheres of the course mesh around a
    light at the origin), every material Phong: sphere variant ``i``'s colours and
    shininess with its shader set to phong."""
    folder.mkdir(parents=True, exist_ok=True)
    files = []
    for i in range(n):
        d = sphere_variant(i)
        for m in d["materials"].values():
            m["shader"] = "phong"
        path = folder / f"phong_spheres_{i:03d}.json"
        path.write_text(json.dumps(d, indent=1))
        files.append(path)
    return files


def write_workload(folder: Path, copies: int, msaa: int | None = None) -> list[Path]:
    """Copy the shipped scenes (and their models) into ``folder`` and add ``copies`` sphere
    variants; ``msaa`` (when given) replaces every scene's ``render.msaa``."""
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copytree(SCENES / "models", folder / "models", dirs_exist_ok=True)
    docs: list[tuple[str, dict[str, Any]]] = []
    for f in sorted(SCENES.glob("*.json")):
        d = json.loads(f.read_text())
        d.pop("$schema", None)
        docs.append((f.name, d))
    docs += [(f"spheres_{i:03d}.json", sphere_variant(i)) for i in range(copies)]
    files = []
    for name, d in docs:
        if msaa is not None:
            d.setdefault("render", {})["msaa"] = msaa
        path = folder / name
        path.write_text(json.dumps(d, indent=1))
        files.append(path)
    return files


def write_class_workload(folder: Path, n: int) -> list[Path]:
    """``n`` distinct scenes as a class of submissions would be: each in its own folder with
    its own copy of the built-in Phong shaders (so a program of its own), its own mesh file
    (a vertex buffer of its own) and its own materials (sphere variant ``i``'s colours)."""
    folder.mkdir(parents=True, exist_ok=True)
    shaders = ROOT / "shaders"
    files = []
    for i in range(n):
        d = folder / f"student_{i:03d}"
        d.mkdir(exist_ok=True)
        for name in ("lit.vert", "lit.frag", "lighting.glsl"):
            shutil.copyfile(shaders / name, d / name)
        shutil.copyfile(SCENES / "models" / "icosahedron.h", d / "ico.h")
        doc = sphere_variant(i)
        doc["meshes"]["ico"] = {"file": "ico.h"}
        doc["materials"]["own"] = {"shader": {"vertex": "lit.vert", "fragment": "lit.frag"},
                                   "color": [0.8, 0.3, 0.2]}
        doc["objects"].append({"name": "ico", "mesh": "ico", "material": "own",
                               "transform": [{"scale": 0.6}]})
        path = d / "scene.json"
        path.write_text(json.dumps(doc, indent=1))
        files.append(path)
    return files


def export_drawlist(scene_file: Path, dest: Path) -> Path:
    """Resolve ``scene_file`` with batchrender (no GL) and flatten it into ``dest`` (.npz)."""
    from batchrender.api import load

    r = load(scene_file)
    sc = r.scene
    mesh_keys: list[str] = []
    arrays: dict[str, np.ndarray] = {}
    items = []
    for it in r.items:
        if it.mesh.key not in mesh_keys:
            arrays[f"mesh{len(mesh_keys)}"] = np.asarray(it.mesh.vertices, dtype=np.float32)
            mesh_keys.append(it.mesh.key)
        m = it.material
        shader = m.shader if isinstance(m.shader, str) else "phong"
        items.append({"mesh": mesh_keys.index(it.mesh.key), "mode": SHADER_MODES[shader],
                      "color": list(m.color), "ambient": m.ambient, "diffuse": m.diffuse,
                      "specular": m.specular, "shininess": m.shininess})
    arrays["world"] = np.array([it.world for it in r.items], dtype=np.float64).reshape(-1, 4, 4)
    arrays["normal"] = np.array([it.normal for it in r.items],
                                dtype=np.float64).reshape(-1, 3, 3)
    arrays["view"] = np.asarray(r.view, dtype=np.float64)
    cam = sc.camera
    meta = {
        "name": r.name,
        "camera": {"eye": list(cam.eye), "fov_y": cam.fov_y, "near": cam.near, "far": cam.far},
        "lights": [{"position": list(li.position), "color": list(li.color),
                    "attenuation": list(li.attenuation)} for li in sc.lights],
        "background": list(sc.render.background),
        "msaa": sc.render.msaa,
        "items": items,
    }
    dest.parent.mkdir(parents=True, exist_ok=True)
    np.savez(dest, meta=np.array(json.dumps(meta)), **arrays)  # type: ignore[arg-type]
    return dest
