"""Shared pieces of the benchmarks: the workload, the draw-list export, child processes, tables.

The workload is the shipped scenes plus ``n`` copies of the four-spheres scene with varied
materials, all copied into a temporary folder (with ``scenes/models``) so a variant can set
``render.msaa`` without touching the repository.

A *draw list* (``.npz``) is a resolved scene flattened to arrays — vertices per mesh, world
and normal matrices per object, materials, lights, camera — so that the floor
(``bench/_floor.py``) and pyrender (``bench/_pyrender_run.py``) draw the same frames as
batchrender without parsing the scene format themselves. Exporting it is set-up, not timed.
"""

from __future__ import annotations

import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "scenes"
FOUR_SPHERES = SCENES / "lecture_1_four_spheres.json"
SIZES: tuple[tuple[int, int], ...] = ((640, 480), (1280, 720), (1920, 1080), (1080, 1920),
                                      (800, 800))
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


@dataclass
class ChildRun:
    """A finished child process: wall time, its own CPU time and peak RSS, its stdout."""

    wall_s: float
    cpu_s: float
    peak_rss_mb: float
    stdout: str
    stderr: str
    returncode: int
    spawn_ns: int  #: time.time_ns() just before the process was started

    @property
    def cpu_pct(self) -> float:
        return 100.0 * self.cpu_s / self.wall_s if self.wall_s > 0 else 0.0

    def json(self) -> Any:
        """The last stdout line that is a JSON document (the child's summary)."""
        for line in reversed(self.stdout.splitlines()):
            if line.startswith("{"):
                return json.loads(line)
        raise RuntimeError(f"no JSON summary from child (rc={self.returncode}):\n"
                           f"{self.stdout[-2000:]}\n{self.stderr[-4000:]}")


#: every child Python caches its bytecode as an installed package does (this sandbox sets
#: PYTHONDONTWRITEBYTECODE=1, which would make each process compile every module afresh):
#: the same for every contender; set by bench/throughput.py to a folder of its run
BYTECODE_ENV: dict[str, str] = {}


def run_child(cmd: Sequence[str], env: dict[str, str] | None = None,
              cwd: Path | None = None) -> ChildRun:
    """Run ``cmd`` to completion; rusage (CPU, peak RSS) comes from wait4 on that child."""
    import tempfile

    full_env = {**os.environ, **BYTECODE_ENV, **(env or {})}
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        spawn_ns = time.time_ns()
        t0 = time.perf_counter()
        p = subprocess.Popen(list(cmd), stdout=out, stderr=err, env=full_env, cwd=cwd)
        _, status, ru = os.wait4(p.pid, 0)
        wall = time.perf_counter() - t0
        p.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        return ChildRun(wall, ru.ru_utime + ru.ru_stime, ru.ru_maxrss / 1024.0,
                        out.read().decode(errors="replace"), err.read().decode(errors="replace"),
                        p.returncode, spawn_ns)


def python_env() -> dict[str, str]:
    """Environment for children that import batchrender from this checkout."""
    pp = os.environ.get("PYTHONPATH", "")
    return {"PYTHONPATH": str(ROOT) + (os.pathsep + pp if pp else "")}


def rss_mb() -> float:
    """Resident set size of this process now (from /proc/self/statm)."""
    pages = int(Path("/proc/self/statm").read_text().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def median_ms(fn: Callable[[], object], repeat: int, warmup: int = 1) -> float:
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(ts)


def table(headers: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A Markdown table (pipes), columns padded; floats as given (format them before)."""
    cells = [[str(h) for h in headers]] + [[str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    def line(r: Sequence[str]) -> str:
        return "| " + " | ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) + " |"
    return "\n".join([line(cells[0]), "|" + "|".join("-" * (w + 2) for w in widths) + "|",
                      *(line(r) for r in cells[1:])])


def machine_line() -> str:
    """One line naming the machine the numbers come from."""
    import platform

    cpu = "?"
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            cpu = line.split(":", 1)[1].strip()
            break
    return (f"{platform.python_implementation()} {platform.python_version()}, {os.cpu_count()} "
            f"cores ({cpu}), {sys.platform}")
