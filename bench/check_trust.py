"""How far the resolution check can be trusted: false failures on correct scenes, and the
projection and viewport mistakes it catches.

    python -m bench.check_trust [--seed S] [--scenes N] [--mutations all|NAME,...]
                                [--out DIR] [--max-pixels P] [--only ID,...] [--list]

What it measures. The verdict ``batchrender render`` gives (``batch.run_batch(files, out,
gpu=gpu)``: per scene the record's ``status`` and its resolution check, ``rec.check``),
over scenes that are right by construction:

1. **False failures.** N random correct scenes (:func:`random_scene`; scene ``I`` of seed
   ``S`` comes from ``numpy.random.default_rng([S, I])``, so it can be made again alone)
   plus fixed regression cases (:data:`FIXED`: the three minimal false positives reported
   against the check and a scene at 1x1, 640x480 and 1920x1080) are rendered as they are.
   Any scene that does not come out ok is a false failure: nothing in it is wrong.
2. **Mutations.** Each entry of :data:`MUTATIONS` patches the renderer with one mistake in
   its projection or viewport, or after ``gl_Position`` (near and far swapped, a triangle
   dropped, the analytic sphere's outline cut, fragments discarded in bands, the depth
   test reversed; restored afterwards), and the same scenes are rendered again. A scene
   is *caught* when it no longer comes out ok. It is *exposable* when the mistake could
   show in it at all (:class:`Mutation` ``exposable``: e.g. a projection
   fixed at 4:3 cannot show in a scene whose every size is 4:3, a viewport stuck at the
   first size not in a scene with one size; every mistake needs a body visible in some
   frame; a mistake after ``gl_Position`` must change which body the colour pass shows at
   ≥ 1 % of some frame's pixels, by a grid of its body ids against the correct pass's:
   :class:`IdGrids`). Scenes that failed when rendered correctly are left out of both
   counts.

The scene families (:data:`FAMILIES`, taken in turn): bodies scattered over the view,
nested objects (``children``, non-uniform scales, rotations, matrices), overlapping bodies,
bodies on the frame's edge, a body cut by the near plane, the eye inside a body, a pane
facing the eye 10⁻⁹–10⁻² of its size in front of it (the near plane before or behind it),
a field of view of 0.001–0.05°. Each scene has 1–12 bodies of the built-in meshes (spheres
with their own ``bands``/``segments``, analytic spheres, cubes, planes) and small OBJ
meshes made with ``trimesh.creation`` and written next to the scene (box, icosphere,
cylinder, capsule, annulus, torus); materials of every built-in shader; fov_y 3–150°; 1–4
sizes with sides from 16 to 4096 whose pixels (times the supersampling factor squared) add
up to at most ``--max-pixels``; sometimes MSAA, supersampling or float32 precision. Every
scene is validated with ``batchrender.scene.parse_scene`` when it is written.

How it runs. One GL context (``Gpu()``) for the whole run; the scenes are written to
``--out/scenes`` (removed at the end unless ``--keep-scenes``) and rendered ``CHUNK`` at a
time by ``run_batch`` into a temporary folder under ``--out``, removed after each chunk
(only a small summary per scene is kept, so memory stays flat). PNGs are written at zlib
level 1: the PNG does not take part in the check. The default pixel budget
(``--max-pixels``) is meant for 2,000 scenes, every pass, within about a quarter of an
hour on two llvmpipe cores; the run prints its own estimate.

What it prints (Markdown, on stdout; progress on stderr):

- the machine, the seed, the scenes and the time of each pass;
- ``false failures: F / C correct scenes``, the measures they failed on, then the first
  few false failures (their ids and the first message); the failing scenes are copied to
  ``--out/false_failures/<id>/`` (scene, meshes, ``failures.txt``) so that
  ``batchrender render OUT/false_failures/*/*.json`` or ``--only ID`` renders them again;
- the scenes per family: how many, how many show a body, how many the check compared
  bodies in (``checked``: the check's status was ``passed``), false failures;
- the mutation table: ``mutation``, ``scenes tried``, ``exposable``, ``caught``,
  ``caught/exposable %``, ``checked`` (exposable scenes in which the correct render had
  bodies compared or checked for roundness), ``caught/checked %``, ``missed: went
  vacuous`` (checked scenes the mistake got past because it left the check nothing to
  compare, e.g. by pushing every body onto the frame's edge), ``caught, not exposable``
  (should be 0: a catch where the mistake cannot show would mean the exposability rule or
  the harness is wrong), ``top measures`` (what failed most), ``s`` (the pass's time);
- the total time and what 2,000 scenes would take at that rate.

Where the mutations patch. Every mutation is one small function in :data:`MUTATIONS`; they
use three patch points, kept in one place (:data:`PATCH_POINTS`) so they are easy to
re-point when ``batchrender.render`` changes:

- ``projection``: ``batchrender.render.Camera.set_frame`` is wrapped; after the original
  ran, the correct projection is recomputed (``Camera._perspective``, the frame's aspect),
  the mutation maps it to the wrong one, and the camera's subscribers (the programs) are
  notified when that differs from what they hold;
- ``viewport``: the ``viewport`` setter of the one ``moderngl.Context`` the run uses (its
  ``__class__`` is swapped for a subclass whose setter passes a wrong value on to GL; other
  contexts are untouched), only while a pass draws;
- ``passes``: ``SceneRenderer._color_pass`` and ``_id_pass`` are wrapped to record which
  renderer is drawing which pass (used by the viewport mutations and by
  ``colour-pass-only-4:3``); they change nothing.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import shutil
import sys
import tempfile
import time
import weakref
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from unittest import mock

import numpy as np

from bench.support.processes import rss_mb
from bench.support.report import machine_line, table

Json = dict[str, Any]
Mat4 = np.ndarray[Any, np.dtype[np.float64]]

DEFAULT_SCENES = 300
DEFAULT_MAX_PIXELS = 2_500_000  #: sum of W·H·k² per scene (k: supersampling)
HARD_MAX_PIXELS = 8_000_000  #: the most --max-pixels may be (sizes up to 4096 a side)
CHUNK = 25  #: scenes per run_batch call
PNG_LEVEL = 1
SHOWN_FAILURES = 5
FAMILIES = ("scatter", "nested", "overlap", "edge", "near-cut", "eye-inside", "near-pane",
            "narrow-fov")
SHADERS = ("constant", "lambert", "phong", "blinn")
OBJ_KINDS = ("box", "icosphere", "cylinder", "capsule", "annulus", "torus")
#: sizes people ask for, mixed with random ones
COMMON_SIZES = ((640, 480), (800, 600), (1024, 768), (320, 240), (64, 48), (160, 120),
                (1280, 720), (1920, 1080), (854, 480), (1080, 1920), (720, 1280), (800, 800),
                (256, 256), (16, 16), (512, 512), (1024, 64), (64, 1024), (4096, 16),
                (16, 4096), (4096, 256), (2560, 1080), (1280, 960), (1600, 1200))


# ---- scene generator ------------------------------------------------------------------------
def _unit(rng: np.random.Generator) -> np.ndarray[Any, Any]:
    v = rng.normal(size=3)
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-9 else np.array([0.0, 1.0, 0.0])


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _r(x: float) -> float:
    """A JSON-friendly number (12 significant digits are plenty and keep files small)."""
    return float(f"{x:.12g}")


def _vec(v: Any) -> list[float]:
    return [_r(float(x)) for x in v]


def random_sizes(rng: np.random.Generator, max_pixels: int, k: int) -> list[tuple[int, int]]:
    """1–4 distinct sizes, sides 16–4096, Σ W·H·k² ≤ ``max_pixels``. A quarter of the scenes
    have one aspect at every size (4:3, 1:1 or 16:9: mistakes in the aspect cannot show
    there, and the camera sees the same aspect twice)."""
    count = int(rng.choice([1, 2, 3, 4], p=[0.15, 0.35, 0.3, 0.2]))
    same = rng.random() < 0.25
    ratio = [(4, 3), (1, 1), (16, 9)][int(rng.integers(3))]

    def one() -> tuple[int, int]:
        if same:
            top = 4096 // max(ratio)
            m = round(_log_uniform(rng, max(1.0, 16 / min(ratio)), top))
            return ratio[0] * m, ratio[1] * m
        if rng.random() < 0.4:
            return COMMON_SIZES[int(rng.integers(len(COMMON_SIZES)))]
        return (round(_log_uniform(rng, 16, 4096)), round(_log_uniform(rng, 16, 4096)))

    sizes: list[tuple[int, int]] = []
    budget = max_pixels
    for _ in range(60):
        if len(sizes) == count:
            break
        w, h = one()
        if (w, h) not in sizes and w * h * k * k <= budget:
            sizes.append((w, h))
            budget -= w * h * k * k
    return sizes or [(64, 48)]


@dataclass
class _Meshes:
    """The meshes of one scene being generated: built-ins by name, OBJ files written into
    the scene's folder on first use. ``radius``: each mesh's bounding radius about its
    origin (what placement keeps inside the view)."""

    folder: Path
    rng: np.random.Generator
    specs: dict[str, Json] = field(default_factory=dict)
    radius: dict[str, float] = field(default_factory=dict)

    def pick(self, kind: str | None = None) -> str:
        rng = self.rng
        if kind is None:
            kind = str(rng.choice(["sphere", "cube", "plane", "obj"], p=[0.3, 0.15, 0.1, 0.45]))
        if kind == "obj":
            kind = OBJ_KINDS[int(rng.integers(len(OBJ_KINDS)))]
        if kind == "sphere":
            if rng.random() < 0.2:  # the analytic sphere
                return self._add("sphere_exact", {"builtin": "sphere", "exact": True}, 1.0)
            if rng.random() < 0.4:
                bands, segments = int(rng.integers(2, 49)), int(rng.integers(3, 97))
                name = f"sphere_{bands}x{segments}"
                return self._add(name, {"builtin": "sphere", "bands": bands,
                                        "segments": segments}, 1.0)
            return self._add("sphere", {"builtin": "sphere"}, 1.0)
        if kind == "cube":
            return self._add("cube", {"builtin": "cube"}, math.sqrt(3.0))
        if kind == "plane":
            return self._add("plane", {"builtin": "plane"}, math.sqrt(2.0))
        return self._obj(kind)

    def _add(self, name: str, spec: Json, radius: float) -> str:
        self.specs.setdefault(name, spec)
        self.radius.setdefault(name, radius)
        return name

    def _obj(self, kind: str) -> str:
        import trimesh.creation as tc

        rng = self.rng
        name = f"{kind}{len([n for n in self.specs if n.startswith(kind)])}"
        if kind == "box":
            m = tc.box(extents=rng.uniform(0.2, 2.0, size=3))
        elif kind == "icosphere":
            m = tc.icosphere(subdivisions=int(rng.integers(1, 4)), radius=1.0)
        elif kind == "cylinder":
            m = tc.cylinder(radius=rng.uniform(0.2, 1.0), height=rng.uniform(0.2, 2.0),
                            sections=int(rng.integers(6, 33)))
        elif kind == "capsule":
            m = tc.capsule(height=rng.uniform(0.2, 1.5), radius=rng.uniform(0.2, 0.6),
                           count=[int(rng.integers(6, 17))] * 2)
        elif kind == "annulus":
            r_min = rng.uniform(0.1, 0.7)
            m = tc.annulus(r_min=r_min, r_max=r_min + rng.uniform(0.1, 0.6),
                           height=rng.uniform(0.05, 0.8), sections=int(rng.integers(8, 41)))
        else:
            m = tc.torus(major_radius=1.0, minor_radius=rng.uniform(0.1, 0.5),
                         major_sections=int(rng.integers(8, 33)),
                         minor_sections=int(rng.integers(6, 17)))
        m.apply_translation(-m.bounds.mean(axis=0))
        m.export(self.folder / f"{name}.obj", file_type="obj")
        radius = float(np.linalg.norm(m.vertices, axis=1).max())
        return self._add(name, {"file": f"{name}.obj"}, radius)


def _rotation_step(rng: np.random.Generator) -> tuple[Json, Mat4]:
    from batchrender import transforms as tf

    angle, axis = float(rng.uniform(-180, 180)), _unit(rng)
    return {"rotate": {"angle": _r(angle), "axis": _vec(axis)}}, tf.rotate(angle, axis)


def _shape_steps(rng: np.random.Generator, uniform: bool) -> tuple[list[Json], Mat4]:
    """A rotation, then (unless ``uniform``) a non-uniform scale (sometimes mirrored) and
    sometimes an affine matrix with shear; their product."""
    from batchrender import transforms as tf

    rot, m = _rotation_step(rng)
    steps = [rot]
    if uniform:
        return steps, m
    s = rng.uniform(0.3, 1.0, size=3) * np.where(rng.random(3) < 0.1, -1.0, 1.0)
    steps.append({"scale": _vec(s)})
    m = m @ tf.scale(s)
    if rng.random() < 0.3:
        a = np.eye(4)
        a[:3, :3] = tf.rotate(float(rng.uniform(-90, 90)), _unit(rng))[:3, :3] @ (
            np.eye(3) + np.triu(rng.uniform(-0.6, 0.6, size=(3, 3)), 1))
        a[:3, 3] = rng.uniform(-0.2, 0.2, size=3)
        steps.append({"matrix": [_vec(row) for row in a]})
        m = m @ a
    return steps, m


def _extent(m: Mat4, radius: float) -> float:
    """Radius about ``m``'s origin of a mesh of bounding radius ``radius`` under ``m``."""
    return float(np.linalg.norm(m[:3, 3]) + np.linalg.norm(m[:3, :3], 2) * radius)


@dataclass
class _Placed:
    centre: np.ndarray[Any, Any]  #: view space (x, y, z), z < 0 in front of the eye
    radius: float  #: bounding radius in view units


class _SceneMaker:
    """One random scene in view space (camera at the origin looking down -z), written out
    in world space."""

    def __init__(self, rng: np.random.Generator, folder: Path, max_pixels: int,
                 narrow: bool = False) -> None:
        from batchrender import transforms as tf

        self.rng = rng
        self.meshes = _Meshes(folder, rng)
        self.unit = _log_uniform(rng, 0.01, 1000.0)  # the world's scale
        self.fov = (_log_uniform(rng, 0.001, 0.05) if narrow
                    else _log_uniform(rng, 3.0, 150.0) if rng.random() < 0.5
                    else float(rng.uniform(20.0, 100.0)))
        self.t = math.tan(math.radians(self.fov) / 2.0)
        self.supersample = 2 if rng.random() < 0.08 else 1
        self.sizes = random_sizes(rng, max_pixels, self.supersample)
        aspects = [w / h for w, h in self.sizes]
        self.a_min, self.a_max = min(aspects), max(aspects)
        self.eye = rng.normal(size=3) * self.unit * 3.0
        forward = _unit(rng)
        self.target = self.eye + forward * self.unit * float(rng.uniform(0.5, 5.0))
        self.up = forward.copy() if rng.random() < 0.05 else _unit(rng)  # ∥ view: fallback
        view, _ = tf.look_at(self.eye, self.target, self.up)
        self.to_world = np.linalg.inv(view)
        self.objects: list[Json] = []
        self.placed: list[_Placed] = []
        self.count = 0  #: objects made (their names)
        self.n_materials = int(rng.integers(1, 5))

    # -- placement in view space
    def depth(self) -> float:
        return self.unit * _log_uniform(self.rng, 0.5, 5.0)

    def _image_limit(self) -> tuple[float, float]:
        """Half-extent of the image plane at unit distance seen at every size."""
        return self.a_min * self.t, self.t

    def place(self, mode: str) -> _Placed:
        """A body's view-space bounding sphere: ``inside`` every frame (its whole bounding
        sphere), ``anywhere`` (in or out of view), ``edge`` (centred on a frame border of
        one of the sizes), ``centred`` (on the view axis)."""
        rng = self.rng
        d = self.depth()
        r = d * min(self.t * float(rng.uniform(0.03, 0.35)), 0.7)
        if mode == "centred":
            jitter = rng.normal(size=2) * 1e-3 * self.t * d
            return _Placed(np.array([jitter[0], jitter[1], -d]), r)
        if mode == "edge":
            a = self.sizes[int(rng.integers(len(self.sizes)))]
            side = a[0] / a[1] * self.t
            if rng.random() < 0.5:
                x, y = rng.choice([-1.0, 1.0]) * side, rng.uniform(-1, 1) * self.t
            else:
                x, y = rng.uniform(-1, 1) * side, rng.choice([-1.0, 1.0]) * self.t
            return _Placed(np.array([x * d, y * d, -d]), r)
        if mode == "anywhere":
            x = rng.uniform(-1.3, 1.3) * self.a_max * self.t
            y = rng.uniform(-1.3, 1.3) * self.t
            return _Placed(np.array([x * d, y * d, -d]), r)
        lx, ly = self._image_limit()
        for _ in range(20):  # inside: (|x| + r) / (d - r) within the narrowest frame
            x = rng.uniform(-1, 1) * (lx * d)
            y = rng.uniform(-1, 1) * (ly * d)
            if ((abs(x) + r) / (d - r) <= 0.95 * lx and (abs(y) + r) / (d - r) <= 0.95 * ly):
                return _Placed(np.array([x, y, -d]), r)
            r *= 0.8
        return _Placed(np.array([0.0, 0.0, -d]), r)

    def overlapping(self) -> _Placed:
        """A body intersecting one placed before."""
        rng = self.rng
        if not self.placed:
            return self.place("inside")
        other = self.placed[int(rng.integers(len(self.placed)))]
        r = other.radius * float(rng.uniform(0.4, 1.2))
        offset = _unit(rng) * (other.radius + r) * float(rng.uniform(0.2, 0.8))
        c = other.centre + offset
        if c[2] > -1.2 * r:  # stay in front of the eye
            c[2] = -1.2 * r - abs(c[2])
        return _Placed(c, r)

    def world(self, p: np.ndarray[Any, Any]) -> list[float]:
        return _vec((self.to_world @ np.array([*p, 1.0]))[:3])

    # -- objects
    def body(self, where: _Placed, *, mesh: str | None = None, uniform: bool = False,
             material: str | None = None) -> Json:
        """An object whose bounding sphere is ``where`` (its mesh's radius under its own
        shape steps, scaled to fit)."""
        rng = self.rng
        name = self.meshes.pick(mesh)
        steps, m = _shape_steps(rng, uniform or rng.random() < 0.25)
        c = where.radius / _extent(m, self.meshes.radius[name])
        self.count += 1
        self.placed.append(where)
        return {"name": f"b{self.count}", "mesh": name,
                "material": material or self.material(),
                "transform": [{"translate": self.world(where.centre)}, {"scale": _r(c)},
                              *steps]}

    def group(self, where: _Placed, depth: int = 0) -> Json:
        """A nested object: a parent (a body or an empty group) with 1–3 children placed
        in its frame, some with children of their own; the whole tree scaled to fit
        ``where``."""
        node, bound = self._subtree(depth)
        c = where.radius / bound
        node["transform"] = [{"translate": self.world(where.centre)}, {"scale": _r(c)},
                             *node["transform"]]
        self.placed.append(where)
        return node

    def _subtree(self, depth: int) -> tuple[Json, float]:
        """(node with its shape steps, bounding radius in its parent's frame)."""
        rng = self.rng
        steps, m = _shape_steps(rng, rng.random() < 0.2)
        self.count += 1
        node: Json = {"name": f"{'b' if depth else 'g'}{self.count}", "transform": steps}
        bound = 0.0
        if depth > 0 or rng.random() < 0.5:
            mesh = self.meshes.pick()
            node["mesh"], node["material"] = mesh, self.material()
            bound = _extent(m, self.meshes.radius[mesh])
        children = []
        for _ in range(int(rng.integers(1, 4)) if depth < 2 else 0):
            if depth == 1 and rng.random() < 0.5:
                continue
            child, child_bound = self._subtree(depth + 1)
            offset = _unit(rng) * float(rng.uniform(0.5, 2.0))
            child["transform"] = [{"translate": _vec(offset)},
                                  {"scale": _r(float(rng.uniform(0.2, 0.6)))},
                                  *child["transform"]]
            local = self._local(child["transform"][:2])
            bound = max(bound, _extent(m @ local, child_bound))
            children.append(child)
        if children:
            node["children"] = children
        if bound == 0.0:  # an empty group without children: give it a body
            mesh = self.meshes.pick()
            node["mesh"], node["material"] = mesh, self.material()
            bound = _extent(m, self.meshes.radius[mesh])
        return node, bound

    @staticmethod
    def _local(steps: Sequence[Json]) -> Mat4:
        from batchrender import transforms as tf

        m = tf.identity()
        for s in steps:
            m = m @ (tf.translate(s["translate"]) if "translate" in s else tf.scale(s["scale"]))
        return m

    def material(self) -> str:
        return f"m{int(self.rng.integers(self.n_materials))}"


def _materials(rng: np.random.Generator, n: int, offset: int) -> dict[str, Json]:
    out = {}
    for i in range(n):
        shader = SHADERS[(offset + i) % len(SHADERS)]  # every shader, scene after scene
        out[f"m{i}"] = {"shader": shader, "color": _vec(rng.uniform(0.1, 1.0, size=3)),
                        "ambient": _r(float(rng.uniform(0.0, 0.3))),
                        "diffuse": _r(float(rng.uniform(0.2, 1.5))),
                        "specular": _r(float(rng.uniform(0.0, 1.5))),
                        "shininess": _r(_log_uniform(rng, 1.0, 1000.0)),
                        "shading": "vertex" if rng.random() < 0.25 else "fragment"}
    return out


def random_scene(seed: int, index: int, root: Path, max_pixels: int) -> tuple[Path, str]:
    """Write scene ``index`` of ``seed`` as ``root/<id>/<id>.json`` (its OBJ files beside
    it); returns the file and its family. The same (seed, index, max_pixels) give the same
    scene."""
    from batchrender.scene import parse_scene

    rng = np.random.default_rng([seed, index])
    family = FAMILIES[index % len(FAMILIES)]
    sid = scene_id(seed, index)
    folder = root / sid
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    mk = _SceneMaker(rng, folder, max_pixels, narrow=family == "narrow-fov")
    n = int(rng.integers(1, 13))
    near_cut: _Placed | None = None
    enclosure: _Placed | None = None
    if family == "near-cut":  # a body straddling the near plane, partly in view
        d = mk.depth() * 0.5
        r = d * float(rng.uniform(0.3, 0.85))
        xy = rng.uniform(-0.8, 0.8, size=2) * np.array([mk.a_min * mk.t, mk.t]) * d
        near_cut = _Placed(np.array([xy[0], xy[1], -d]), r)
        mk.objects.append(mk.body(near_cut))
        n -= 1
    elif family == "eye-inside":  # a big body around the eye; the others inside it
        r = mk.unit * float(rng.uniform(8.0, 20.0))
        enclosure = _Placed(rng.normal(size=3) * 0.1 * r, r)
        mk.objects.append(mk.body(enclosure, mesh=str(rng.choice(["sphere", "cube", "obj"]))))
        n -= 1
    for _ in range(max(n, 0)):
        u = rng.random()
        if family == "nested" and u < 0.7:
            mk.objects.append(mk.group(mk.place("inside" if rng.random() < 0.7 else "anywhere")))
        elif family == "overlap" and u < 0.7:
            mk.objects.append(mk.body(mk.overlapping()))
        elif family == "edge" and u < 0.5:
            mk.objects.append(mk.body(mk.place("edge")))
        elif u < 0.15:  # a sphere centred in view (the roundness check)
            kind = "sphere" if rng.random() < 0.7 else "icosphere"
            mk.objects.append(mk.body(mk.place("centred"), mesh=kind, uniform=True))
        else:
            mk.objects.append(mk.body(mk.place("inside" if rng.random() < 0.7 else "anywhere")))
    fronts = [-p.centre[2] - p.radius for p in mk.placed
              if p is not enclosure and p is not near_cut]
    backs = [-p.centre[2] + p.radius for p in mk.placed if p is not enclosure]
    if near_cut is not None:
        near = -near_cut.centre[2] + near_cut.radius * float(rng.uniform(-0.8, 0.8))
    else:
        near = max(min(fronts, default=mk.unit), 1e-6 * mk.unit) * float(rng.uniform(0.05, 0.9))
        if rng.random() < 0.15:
            near *= 1e-3
    if family == "near-pane":  # a pane facing the eye a hair in front of it (issue 22)
        near = min(near, _pane(mk, rng, near))
    far = max(max(backs, default=mk.unit) * 10 ** float(rng.uniform(0.05, 3.0)), 2 * near)
    if enclosure is not None:
        far = max(far, 3.0 * (enclosure.radius * 2.0 + float(np.linalg.norm(enclosure.centre))))
    lights = []
    for _ in range(int(rng.integers(0, 4))):
        att = [1.0, 0.0, 0.0] if rng.random() < 0.6 else [
            1.0, min(0.1 / mk.unit, 1000.0), min(0.01 / mk.unit**2, 1000.0)]
        lights.append({"position": mk.world(rng.normal(size=3) * mk.unit * 2.0),
                       "color": _vec(rng.uniform(0.3, 1.0, size=3)), "attenuation": _vec(att)})
    render: Json = {"sizes": [f"{w}x{h}" for w, h in mk.sizes],
                    "background": _vec(rng.uniform(0.0, 0.3, size=3))}
    if rng.random() < 0.2:
        render["msaa"] = int(rng.choice([2, 4]))
    if mk.supersample > 1:
        render["supersample"] = mk.supersample
    if rng.random() < 0.1:
        render["precision"] = "float32"
    materials = _materials(rng, mk.n_materials, index)
    if "sphere_exact" in mk.meshes.specs:  # the analytic sphere is lit per fragment only
        for m in materials.values():
            m["shading"] = "fragment"
    scene = {"version": 1,
             "camera": {"eye": _vec(mk.eye), "target": _vec(mk.target), "up": _vec(mk.up),
                        "fov_y": _r(mk.fov), "near": _r(near), "far": _r(far)},
             "lights": lights, "meshes": mk.meshes.specs,
             "materials": materials, "objects": mk.objects,
             "render": render}
    return _write(folder / f"{sid}.json", scene, parse_scene), family


def _pane(mk: _SceneMaker, rng: np.random.Generator, near: float) -> float:
    """Add a pane (the built-in plane, normal +y) of half-size h facing the eye, turned a
    little, at a depth 10⁻⁹–10⁻² of h; returns a near plane from a tenth to ten times
    that depth (so the pane is in front of it, or cut away)."""
    from batchrender import transforms as tf

    half = mk.unit * _log_uniform(rng, 0.5, 50.0)
    depth = half * _log_uniform(rng, 1e-9, 1e-2)
    m = np.zeros((4, 4))
    m[:3, 0], m[:3, 1], m[:3, 2] = (half, 0, 0), (0, 0, 1), (0, half, 0)  # y → toward the eye
    m[:3, 3] = (*(rng.normal(size=2) * 0.1 * half), -depth)
    m[3, 3] = 1.0
    turn = tf.rotate(float(rng.uniform(-3, 3)), _unit(rng))
    world = mk.to_world @ turn @ m
    mk.count += 1
    mk.objects.append({"name": f"pane{mk.count}", "mesh": mk.meshes._add(
        "plane", {"builtin": "plane"}, math.sqrt(2.0)), "material": mk.material(),
        "transform": [{"matrix": [_vec(row) for row in world]}]})
    return depth * 10 ** float(rng.uniform(-1.0, 1.0))


def scene_id(seed: int, index: int) -> str:
    return f"s{seed}-{index:05d}"


def _write(path: Path, scene: Json, parse: Callable[[str, str], Any]) -> Path:
    text = json.dumps(scene, indent=1)
    parse(text, str(path))  # a generator bug, not a finding: raises
    path.write_text(text)
    return path


# ---- fixed regression cases -----------------------------------------------------------------
def _fixed_scene(camera: Json, objects: list[Json], sizes: list[str],
                 meshes: Json | None = None) -> Json:
    return {"version": 1, "camera": {"target": [0, 0, 0], "up": [0, 1, 0], **camera},
            "lights": [{"position": [2, 3, 10]}],
            "meshes": meshes or {"ball": {"builtin": "sphere"}},
            "materials": {"m": {"shader": "lambert", "color": [0.8, 0.8, 0.8]}},
            "objects": objects, "render": {"sizes": sizes}}


def _ball(name: str, at: list[float], scale: float | list[float] = 1.0) -> Json:
    return {"name": name, "mesh": "ball", "material": "m",
            "transform": [{"translate": at}, {"scale": scale}]}


#: id → (what it is, the scene). (a)–(c): the minimal false positives reported against the
#: check; (d): the extreme sizes 1x1, 640x480 and 1920x1080 of a simple scene.
FIXED: dict[str, tuple[str, Json]] = {
    "fixed-a": ("two unit spheres, fov 3°, near 1e-4, far 1e6, 640x480", _fixed_scene(
        {"eye": [0, 0, 100], "fov_y": 3, "near": 1e-4, "far": 1e6},
        [_ball("front", [0, 0, 0]), _ball("back", [0.8, 0.3, -1])], ["640x480"])),
    "fixed-b": ("a sphere in front of a squashed one, 64x48 and 640x480", _fixed_scene(
        {"eye": [0, 0, 10], "fov_y": 30},
        [_ball("front", [0, 0, 0]), _ball("back", [0.2, 0.1, -1], [1, 0.9, 1])],
        ["64x48", "640x480"])),
    "fixed-c": ("the plane turned 5° about x, 64x48 and 640x480", _fixed_scene(
        {"eye": [0, 0, 5], "fov_y": 40},
        [{"name": "plane", "mesh": "plane", "material": "m",
          "transform": [{"rotate": {"angle": 5, "axis": [1, 0, 0]}}]}],
        ["64x48", "640x480"], {"plane": {"builtin": "plane"}})),
    "fixed-d": ("a sphere and a cube at 1x1, 640x480, 1920x1080", _fixed_scene(
        {"eye": [0, 1, 6], "fov_y": 45},
        [_ball("ball", [-1, 0, 0], 0.7),
         {"name": "box", "mesh": "box", "material": "m",
          "transform": [{"translate": [1.2, 0, 0]}, {"rotate": {"angle": 30, "axis": [0, 1, 0]}},
                        {"scale": 0.5}]}],
        ["1x1", "640x480", "1920x1080"],
        {"ball": {"builtin": "sphere"}, "box": {"builtin": "cube"}})),
}


def fixed_scene(fid: str, root: Path) -> Path:
    from batchrender.scene import parse_scene

    folder = root / fid
    folder.mkdir(parents=True, exist_ok=True)
    return _write(folder / f"{fid}.json", FIXED[fid][1], parse_scene)


# ---- mutations ------------------------------------------------------------------------------
#: where the mutations patch (docs for re-pointing them; the code is in the _patch_* helpers)
PATCH_POINTS = {
    "projection": "batchrender.render.Camera.set_frame (wrapped; the correct projection from "
                  "Camera._perspective, then notifies Camera._subscribers)",
    "viewport": "viewport setter of the run's moderngl.Context (instance __class__ swapped for "
                "a subclass), while a pass draws",
    "passes": "batchrender.render.SceneRenderer._color_pass / _id_pass (wrapped: which "
              "renderer draws which pass; no change)",
    "sources": "batchrender.gl.programs.expand (wrapped: the expanded GLSL edited; the "
               "context's programs released before and after)",
    "depth": "batchrender.gl.resources.Gpu.begin_pass (wrapped: the depth test and clear)",
    "id grids": "batchrender.render.SceneRenderer.render (wrapped in every pass: a grid of "
                "the colour pass's body ids kept, for the exposability of the mistakes after "
                "gl_Position; no change)",
}


#: the renderer's passes (SceneRenderer methods) and what the mutations call them
PASSES = (("_color_pass", "colour"), ("_id_pass", "id"))

#: installs a mutation's patches on the stack (which undoes them): (stack, gpu)
Install = Callable[[contextlib.ExitStack, Any], None]


@dataclass(frozen=True)
class SceneInfo:
    """What a correct render of a scene showed (the exposability rules read this)."""

    sizes: tuple[tuple[int, int], ...]
    visible: bool  #: some frame shows a body
    checked: bool  #: the check compared bodies or roundness in it (status "passed")

    def any_size(self, pred: Callable[[int, int], bool]) -> bool:
        return any(pred(w, h) for w, h in self.sizes)


@dataclass(frozen=True)
class Mutation:
    name: str
    what: str
    where: str  #: a key of PATCH_POINTS (+ detail)
    install: Install
    exposable: Callable[[SceneInfo], bool]
    #: a mistake after gl_Position: exposable where it changes which body the colour pass
    #: shows at ≥ CHANGED_MIN of some frame's pixels (see IdGrids), besides ``exposable``
    after_position: bool = False


class _Passes:
    """Which renderer draws which pass right now (``kind``: ``"colour"`` or ``"id"``)."""

    def __init__(self) -> None:
        self.renderer: Any = None
        self.kind: str | None = None


def _patch_passes(stack: contextlib.ExitStack) -> _Passes:
    """Wrap the two passes to record the renderer and the pass that is drawing."""
    from batchrender import render

    state = _Passes()
    for attr, kind in PASSES:
        original = getattr(render.SceneRenderer, attr, None)
        if original is None:  # a renderer without that pass
            continue

        def wrapper(self: Any, *args: Any, _original: Any = original, _kind: str = kind,
                    **kwargs: Any) -> Any:
            saved = state.renderer, state.kind
            state.renderer, state.kind = self, _kind
            try:
                return _original(self, *args, **kwargs)
            finally:
                state.renderer, state.kind = saved

        stack.enter_context(mock.patch.object(render.SceneRenderer, attr, wrapper))
    return state


Wrong = Callable[[Mat4, int, int, str | None], Mat4]


def _patch_projection(stack: contextlib.ExitStack, wrong: Wrong,
                      passes: _Passes | None = None) -> None:
    """``Camera.set_frame`` runs as before, then the projection becomes
    ``wrong(correct, width, height, pass)`` and the programs are told when it changed."""
    from batchrender import render

    original = render.Camera.set_frame

    def set_frame(camera: Any, width: int, height: int) -> None:
        original(camera, width, height)
        correct = camera._perspective(camera.fov_y, width / height, camera.near, camera.far)
        target = wrong(correct, width, height, passes.kind if passes else None)
        if not np.array_equal(target, camera.projection):
            camera.projection = target
            for notify in camera._subscribers:
                notify(camera)

    stack.enter_context(mock.patch.object(render.Camera, "set_frame", set_frame))


Viewport = tuple[int, int, int, int]


def _patch_viewport(stack: contextlib.ExitStack, gpu: Any,
                    wrong: Callable[[_Passes, Viewport], Viewport]) -> None:
    """While a pass draws, every ``ctx.viewport = v`` on the run's context sets
    ``wrong(passes, v)`` in GL instead."""
    passes = _patch_passes(stack)
    ctx = gpu.ctx
    base = type(ctx)
    prop = base.viewport

    def setter(self: Any, value: Viewport) -> None:
        v = tuple(int(x) for x in value)
        prop.fset(self, wrong(passes, v) if passes.renderer is not None else v)

    ctx.__class__ = type(f"Mutated{base.__name__}", (base,),
                         {"viewport": property(prop.fget, setter)})
    stack.callback(setattr, ctx, "__class__", base)


def _aspect(p: Mat4, aspect: float, wrong_aspect: float) -> Mat4:
    """``p`` with its x scale for ``wrong_aspect`` instead of ``aspect`` (f / aspect)."""
    q = p.copy()
    q[0, 0] = p[0, 0] * aspect / wrong_aspect
    return q


def _projection(wrong: Wrong, needs_pass: bool = False) -> Install:
    def install(stack: contextlib.ExitStack, _gpu: Any) -> None:
        _patch_projection(stack, wrong, _patch_passes(stack) if needs_pass else None)
    return install


def _fixed_aspect(aspect: float) -> Wrong:
    return lambda p, w, h, _pass: _aspect(p, w / h, aspect)


def _fov_horizontal(p: Mat4, w: int, h: int, _pass: str | None) -> Mat4:
    """fov_y taken as the horizontal field: x scale cot(fov/2), y scale cot(fov/2)·aspect."""
    q = p.copy()
    q[0, 0], q[1, 1] = p[1, 1], p[1, 1] * (w / h)
    return q


def _half_pixel(p: Mat4, w: int, _h: int, _pass: str | None) -> Mat4:
    """Everything half a pixel to the right: clip x += w_clip / W (1/W in NDC; W is the
    frame drawn, so with supersampling half a pixel of the larger frame)."""
    t = np.eye(4)
    t[0, 3] = 1.0 / w
    out: Mat4 = t @ p
    return out


def _colour_only_4_3(p: Mat4, w: int, h: int, pass_: str | None) -> Mat4:
    return _aspect(p, w / h, 4 / 3) if pass_ == "colour" else p


def _viewport(wrong: Callable[[_Passes, Viewport], Viewport]) -> Install:
    def install(stack: contextlib.ExitStack, gpu: Any) -> None:
        _patch_viewport(stack, gpu, wrong)
    return install


def _stuck() -> Install:
    """The viewport each renderer set first (per pass: the colour pass may be supersampled)
    is kept for all its later frames: a resize that never calls glViewport."""
    def install(stack: contextlib.ExitStack, gpu: Any) -> None:
        first: weakref.WeakKeyDictionary[Any, dict[str | None, Viewport]] = (
            weakref.WeakKeyDictionary())

        def wrong(passes: _Passes, v: Viewport) -> Viewport:
            seen = first.setdefault(passes.renderer, {})
            return seen.setdefault(passes.kind, v)

        _patch_viewport(stack, gpu, wrong)
    return install


def _visible(s: SceneInfo) -> bool:
    return s.visible


def _not_4_3(s: SceneInfo) -> bool:
    return s.visible and s.any_size(lambda w, h: 3 * w != 4 * h)


def _not_square(s: SceneInfo) -> bool:
    return s.visible and s.any_size(lambda w, h: w != h)


# -- mistakes after gl_Position
def _sources(edit: Callable[[str, Path], str]) -> Install:
    """Every program built while installed has its expanded sources passed through
    ``edit(text, file)``; the context's programs are released on install and on exit (so
    none built with the mistake outlives it, nor one without it is reused)."""
    def install(stack: contextlib.ExitStack, gpu: Any) -> None:
        from batchrender.gl import programs
        from batchrender.glsl import Source

        original = programs.expand  # type: ignore[attr-defined]

        def expand(path: Path, *args: Any, **kw: Any) -> Any:
            src = original(path, *args, **kw)
            return Source(edit(src.text, path), src.files, src.stage)

        gpu.release_resources()
        stack.callback(gpu.release_resources)
        stack.enter_context(mock.patch.object(programs, "expand", expand))
    return install


def _in_fragment_main(code: str) -> Callable[[str, Path], str]:
    """``code`` first in main() of every colour fragment shader (not the id pass's)."""
    def edit(text: str, path: Path) -> str:
        if path.suffix == ".frag" and path.name != "id.frag":
            return text.replace("void main() {", "void main() {\n" + code, 1)
        return text
    return edit


def _shrunk_outline(text: str, path: Path) -> str:
    """The analytic sphere's clip octagon 0.05 NDC inside its outline (issue 22)."""
    return text.replace("const float MARGIN = 0.01;", "const float MARGIN = -0.05;")


def _near_far_swapped(p: Mat4, _w: int, _h: int, _pass: str | None) -> Mat4:
    """The depth row made with near and far exchanged: the standard one is negated; reversed
    Z's (n/(f−n), fn/(f−n)) becomes (f/(n−f), fn/(n−f))."""
    q = p.copy()
    if p[2, 2] > 0:  # reversed Z: recover n and f from its row
        far = p[2, 3] / p[2, 2]
        near = p[2, 2] * far / (1.0 + p[2, 2])
        q[2, 2], q[2, 3] = far / (near - far), far * near / (near - far)
    else:
        q[2] = -p[2]
    return q


def _depth_reversed() -> Install:
    """Each pass's depth test the other way round (and cleared to the other end, so the
    farthest surface wins instead of nothing)."""
    def install(stack: contextlib.ExitStack, _gpu: Any) -> None:
        from batchrender.gl.resources import Gpu

        original = Gpu.begin_pass

        def begin_pass(self: Any, fbo: Any, rgba: Any) -> None:
            original(self, fbo, rgba)
            self.ctx.depth_func = "<" if self.reversed_z else ">"
            fbo.clear(color=rgba, depth=1.0 if self.reversed_z else 0.0)
            if fbo.color_attachments and len(fbo.color_attachments) > 1:
                self.clear_bodies(fbo)

        stack.enter_context(mock.patch.object(Gpu, "begin_pass", begin_pass))
    return install


#: the mutations, one mistake each; ``--mutations`` picks by name
MUTATIONS: tuple[Mutation, ...] = (
    Mutation("aspect-4:3", "the projection always uses aspect 4/3", "projection",
             _projection(_fixed_aspect(4 / 3)), _not_4_3),
    Mutation("aspect-inverted", "the projection's aspect is H/W", "projection",
             _projection(lambda p, w, h, _pass: _aspect(p, w / h, h / w)), _not_square),
    Mutation("fov-horizontal", "fov_y is used as the horizontal field of view", "projection",
             _projection(_fov_horizontal), _not_square),
    Mutation("viewport-stuck", "the viewport stays at a renderer's first frame size",
             "viewport", _stuck(), lambda s: s.visible and len(s.sizes) >= 2),
    Mutation("viewport-width-1", "the viewport is one pixel narrower than the frame",
             "viewport", _viewport(lambda _p, v: (v[0], v[1], v[2] - 1, v[3])), _visible),
    Mutation("half-pixel-shift", "the image is shifted half a pixel right (NDC x + 1/W)",
             "projection", _projection(_half_pixel), _visible),
    Mutation("aspect-1%", "the projection's aspect is 1 % too large", "projection",
             _projection(lambda p, w, h, _pass: _aspect(p, w / h, 1.01 * w / h)), _visible),
    Mutation("colour-pass-only-4:3", "only the colour pass's projection uses 4:3 (the id "
             "pass is right)", "projection + passes", _projection(_colour_only_4_3, True),
             _not_4_3),
    Mutation("near-far-swapped", "the projection's depth row made with near and far "
             "exchanged (x, y, w rows right)", "projection", _projection(_near_far_swapped),
             _visible, after_position=True),
    Mutation("triangle-dropped", "the first triangle of every draw discarded "
             "(gl_PrimitiveID 0)", "sources", _sources(_in_fragment_main(
                 "if (gl_PrimitiveID == 0) discard;")), _visible, after_position=True),
    Mutation("outline-shrunk", "the analytic sphere's clip octagon 0.05 NDC inside its "
             "outline", "sources", _sources(_shrunk_outline), _visible, after_position=True),
    Mutation("band-discarded", "fragments discarded in rows 0–3 of every 32", "sources",
             _sources(_in_fragment_main("if (mod(floor(gl_FragCoord.y), 32.0) < 4.0) "
                                        "discard;")), _visible, after_position=True),
    Mutation("depth-reversed", "the depth test the other way round (cleared to the other "
             "end)", "depth", _depth_reversed(), _visible, after_position=True),
)


@contextlib.contextmanager
def installed(mutation: Mutation | None, gpu: Any) -> Iterator[None]:
    """The renderer with ``mutation`` patched in (None: as it is), restored on exit."""
    from batchrender import render

    def patched() -> tuple[Any, ...]:
        return (render.Camera.set_frame, type(gpu.ctx),
                *(getattr(render.SceneRenderer, attr, None) for attr, _ in PASSES))

    before = patched()
    with contextlib.ExitStack() as stack:
        if mutation is not None:
            mutation.install(stack, gpu)
        yield
    if patched() != before:
        raise RuntimeError(f"{mutation and mutation.name}: its patches were not undone")


# ---- running --------------------------------------------------------------------------------
@dataclass
class Outcome:
    """One scene's verdict in one pass (all that is kept of it)."""

    ok: bool
    message: str = ""
    measures: tuple[str, ...] = ()
    info: SceneInfo | None = None
    #: the largest share of a frame's id-grid pixels showing another body than in the
    #: correct pass (IdGrids); 0 in the correct pass
    changed: float = 0.0


def shows_a_body(fr: Any) -> bool:
    """Whether a correct frame's record shows some body: the pixel-moment check's records
    list the visible bodies' ``silhouettes``; the projection check's list every drawn body
    (``bodies``) with the ``extent`` of its vertices in front of the eye, which counts here
    when it overlaps the frame (occlusion aside). Re-point this when the records change."""
    sils = getattr(fr, "silhouettes", None)
    if sils is not None:
        return bool(sils)
    w, h = (int(x) for x in fr.size.split("x"))
    half = w / (2.0 * h)
    for b in getattr(fr, "bodies", None) or []:
        e = getattr(b, "extent", None)
        if e is not None and e[0] < half and e[2] > -half and e[1] < 0.5 and e[3] > -0.5:
            return True
    return False


def _outcome(rec: Any) -> Outcome:
    from batchrender.sizes import parse_size

    check = rec.check
    ok = rec.status == "ok" and (check is None or check.status != "failed")
    fails = list(check.failures) if check is not None else []
    if rec.status != "ok":
        message = (rec.error or "failed").splitlines()[0]
    else:
        message = str(fails[0]) if fails else ""
    visible = any(shows_a_body(fr) for fr in rec.frames if fr.status == "ok")
    info = SceneInfo(tuple(parse_size(z) for z in rec.sizes), visible,
                     check is not None and check.status == "passed")
    return Outcome(ok, message, tuple(f.measure for f in fails), info)


#: a mistake after gl_Position is exposable where it changes this share of a frame's
#: id-grid pixels (the spot checks judge a few hundred pixels: a mistake confined to fewer
#: than 1 % of a frame is beyond what they promise)
CHANGED_MIN = 0.01
#: ... and ≥ 5 %: a share 64 uniformly random pixels miss with probability 0.95⁶⁴ < 4 %
CHANGED_WIDE = 0.05
GRID = 48


class IdGrids:
    """The colour pass's body ids on a GRID × GRID grid of pixel centres of every frame
    (``Frame.capture.ids``), per (scene id, size): kept from the correct pass, compared in
    a mutated one. Two renders of one frame on one context give the same ids, so any
    difference is the mistake's."""

    def __init__(self) -> None:
        self.correct: dict[tuple[str, int, int], np.ndarray[Any, Any]] = {}
        self.changed: dict[str, float] = {}
        self.keep = True

    @contextlib.contextmanager
    def recording(self, keep: bool) -> Iterator[None]:
        from batchrender import render

        self.keep, self.changed = keep, {}
        original = render.SceneRenderer.render
        grids = self

        def wrapped(renderer: Any, width: int, height: int, **kw: Any) -> Any:
            frame = original(renderer, width, height, **kw)
            cap = frame.capture
            if cap is not None and cap.ids is not None:
                ids = cap.ids
                ys = ((np.arange(GRID) + 0.5) * ids.shape[0] / GRID).astype(int)
                xs = ((np.arange(GRID) + 0.5) * ids.shape[1] / GRID).astype(int)
                g = ids[np.ix_(ys, xs)].astype(np.int32)
                key = (Path(renderer.scene.file).stem, width, height)
                if grids.keep:
                    grids.correct[key] = g
                elif key in grids.correct:
                    share = float(np.mean(g != grids.correct[key]))
                    grids.changed[key[0]] = max(grids.changed.get(key[0], 0.0), share)
            return frame

        with mock.patch.object(render.SceneRenderer, "render", wrapped):
            yield


def run_pass(files: Sequence[Path], out: Path, gpu: Any, label: str,
             grids: IdGrids | None = None, correct: bool = True) -> dict[str, Outcome]:
    """Render ``files`` (``CHUNK`` at a time, each chunk into a temporary folder under
    ``out``, removed afterwards); each scene's outcome by its id (the file's stem).
    ``grids``: keep (``correct``) or compare the frames' id grids."""
    from batchrender.batch import run_batch

    outcomes: dict[str, Outcome] = {}
    t0 = time.perf_counter()
    for i in range(0, len(files), CHUNK):
        chunk = files[i:i + CHUNK]
        tmp = Path(tempfile.mkdtemp(prefix="render-", dir=out))
        try:
            with (grids.recording(correct) if grids is not None
                  else contextlib.nullcontext()):
                result = run_batch(chunk, tmp, gpu=gpu, png_level=PNG_LEVEL)
            for rec in result.scenes:
                sid = Path(rec.file).stem
                outcomes[sid] = _outcome(rec)
                if grids is not None:
                    outcomes[sid].changed = grids.changed.get(sid, 0.0)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        done = min(i + CHUNK, len(files))
        print(f"  {label}: {done}/{len(files)} scenes, {time.perf_counter() - t0:.0f} s, "
              f"RSS {rss_mb():.0f} MB", file=sys.stderr)
    return outcomes


@dataclass
class Tally:
    tried: int = 0
    exposable: int = 0
    caught: int = 0
    checked: int = 0
    caught_checked: int = 0
    caught_unexposable: int = 0
    #: checked scenes the mutation got past because the check found nothing left to
    #: compare (status "vacuous": e.g. every body pushed onto the frame's edge)
    vacuous: int = 0
    measures: Counter[str] = field(default_factory=Counter)
    seconds: float = 0.0
    #: a mistake after gl_Position, per family: exposable and caught scenes; and those that
    #: change ≥ CHANGED_WIDE of a frame (what 64 random pixels alone find 95 % of the time)
    by_family: Counter[tuple[str, str]] = field(default_factory=Counter)
    wide: int = 0
    caught_wide: int = 0


def tally(mutation: Mutation, baseline: dict[str, Outcome],
          mutated: dict[str, Outcome], family: dict[str, str] | None = None) -> Tally:
    t = Tally(tried=len(mutated))
    for sid, got in mutated.items():
        base = baseline.get(sid)
        if base is None or not base.ok or base.info is None:
            continue  # a false failure already: whatever happens now says nothing
        caught = not got.ok
        if mutation.exposable(base.info) and (not mutation.after_position
                                              or got.changed >= CHANGED_MIN):
            t.exposable += 1
            t.caught += caught
            fam = (family or {}).get(sid, "?")
            t.by_family[(fam, "exposable")] += 1
            t.by_family[(fam, "caught")] += caught
            if mutation.after_position and got.changed >= CHANGED_WIDE:
                t.wide += 1
                t.caught_wide += caught
            t.checked += base.info.checked
            t.caught_checked += caught and base.info.checked
            t.vacuous += (base.info.checked and not caught and got.info is not None
                          and not got.info.checked)
        else:
            t.caught_unexposable += caught
        if caught:
            t.measures.update(set(got.measures) or {"(render failed)"})
    return t


def _pct(a: int, b: int) -> str:
    return f"{100.0 * a / b:.1f}" if b else "–"


def write_false_failures(out: Path, messages: dict[str, list[str]],
                         files: dict[str, Path]) -> Path | None:
    """Copy each falsely failing scene's folder to ``out/false_failures/<id>/`` with its
    failure messages in ``failures.txt``."""
    dest = out / "false_failures"
    shutil.rmtree(dest, ignore_errors=True)
    for sid, lines in messages.items():
        shutil.copytree(files[sid].parent, dest / sid)
        (dest / sid / "failures.txt").write_text("\n".join(lines) + "\n")
    return dest if messages else None


def _messages(files: Sequence[Path], gpu: Any, out: Path) -> dict[str, list[str]]:
    """Every failure message of these scenes (rendered once more: the pass kept only one)."""
    from batchrender.batch import run_batch

    tmp = Path(tempfile.mkdtemp(prefix="render-", dir=out))
    try:
        result = run_batch(list(files), tmp, gpu=gpu, png_level=PNG_LEVEL)
        msgs = {}
        for rec in result.scenes:
            lines = [rec.error] if rec.error else []
            lines += [str(f) for f in (rec.check.failures if rec.check else [])]
            msgs[Path(rec.file).stem] = lines
        return msgs
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="python -m bench.check_trust",
                                 description=__doc__.split("\n\n")[0] if __doc__ else None)
    ap.add_argument("--seed", type=int, default=0, help="scene I is default_rng([SEED, I])")
    ap.add_argument("--scenes", type=int, default=DEFAULT_SCENES,
                    help=f"random scenes (default {DEFAULT_SCENES}), besides the fixed cases")
    ap.add_argument("--mutations", default="all",
                    help="all, none, or names separated by commas (--list shows them)")
    ap.add_argument("--out", type=Path, default=Path("out/check_trust"),
                    help="work folder; false failures go to OUT/false_failures")
    ap.add_argument("--max-pixels", type=int, default=DEFAULT_MAX_PIXELS,
                    help=f"Σ W·H·supersample² per scene (default {DEFAULT_MAX_PIXELS}, at most "
                         f"{HARD_MAX_PIXELS})")
    ap.add_argument("--only", default="",
                    help="only these scenes: indices of random scenes and fixed ids "
                         "(e.g. 17,203,fixed-b)")
    ap.add_argument("--no-fixed", action="store_true", help="leave the fixed cases out")
    ap.add_argument("--keep-scenes", action="store_true",
                    help="keep the generated scenes in OUT/scenes")
    ap.add_argument("--list", action="store_true", help="list the mutations and exit")
    args = ap.parse_args(argv)
    bad = [x for x in args.only.split(",") if x and not x.isdigit() and x not in FIXED]
    if bad:
        ap.error(f"--only: {', '.join(bad)} is neither a scene index nor one of "
                 f"{', '.join(FIXED)}")
    if not 0 < args.max_pixels <= HARD_MAX_PIXELS:
        ap.error(f"--max-pixels must be in 1..{HARD_MAX_PIXELS}")
    names = {m.name for m in MUTATIONS}
    if args.mutations not in ("all", "none"):
        unknown = set(args.mutations.split(",")) - names
        if unknown:
            ap.error(f"unknown mutation(s) {', '.join(sorted(unknown))}; known: "
                     f"{', '.join(m.name for m in MUTATIONS)}")
    return args


@dataclass
class Scenes:
    """The scenes of a run: file, family and where it comes from, by id."""

    files: dict[str, Path] = field(default_factory=dict)
    family: dict[str, str] = field(default_factory=dict)
    origin: dict[str, str] = field(default_factory=dict)
    random: int = 0
    fixed: int = 0


def make_scenes(args: argparse.Namespace, root: Path) -> Scenes:
    """Write the fixed cases and the random scenes ``args`` asks for under ``root``."""
    only = [x for x in args.only.split(",") if x]
    indices = [int(x) for x in only if x.isdigit()] if only else list(range(args.scenes))
    fixed = ([x for x in only if x in FIXED] if only
             else [] if args.no_fixed else list(FIXED))
    s = Scenes(random=len(indices), fixed=len(fixed))
    for fid in fixed:
        s.files[fid], s.family[fid], s.origin[fid] = fixed_scene(fid, root), "fixed", FIXED[fid][0]
    for i in indices:
        path, fam = random_scene(args.seed, i, root, args.max_pixels)
        sid = path.stem
        s.files[sid], s.family[sid], s.origin[sid] = path, fam, f"seed {args.seed} index {i}"
    return s


def print_report(args: argparse.Namespace, scenes: Scenes, baseline: dict[str, Outcome],
                 tallies: dict[str, Tally], dest: Path | None,
                 times: dict[str, float]) -> None:
    false = {sid: o for sid, o in baseline.items() if not o.ok}
    print(f"# check_trust: seed {args.seed}, {scenes.random} random scenes + {scenes.fixed} "
          f"fixed, ≤ {args.max_pixels:,} px a scene\n")
    print(machine_line())
    print(f"{times['gl']}; the correct pass took {times['correct']:.0f} s\n")
    print(f"false failures: {len(false)} / {len(baseline)} correct scenes tried")
    by_measure = Counter(m for o in false.values() for m in set(o.measures) or {"(render)"})
    if by_measure:
        print("by measure (scenes): " + ", ".join(f"{k} {v}" for k, v in
                                                   by_measure.most_common()))
    for sid in list(false)[:SHOWN_FAILURES]:
        print(f"- {sid} ({scenes.family[sid]}; {scenes.origin[sid]}): {false[sid].message}")
    if dest is not None:
        print(f"\nthe failing scenes are in {dest} (batchrender render {dest}/*/*.json)")
    print()
    rows: list[list[object]] = []
    for fam in ("fixed", *FAMILIES):
        ids = [s for s in baseline if scenes.family[s] == fam]
        if ids:
            info = [baseline[s].info for s in ids]
            rows.append([fam, len(ids), sum(bool(i and i.visible) for i in info),
                         sum(bool(i and i.checked) for i in info),
                         sum(not baseline[s].ok for s in ids)])
    print(table(["family", "scenes", "a body visible", "checked", "false failures"], rows))
    if tallies:
        rows = []
        for name, t in tallies.items():
            top = ", ".join(f"{k} {v}" for k, v in t.measures.most_common(3))
            rows.append([name, t.tried, t.exposable, t.caught, _pct(t.caught, t.exposable),
                         t.checked, _pct(t.caught_checked, t.checked), t.vacuous,
                         t.caught_unexposable, top or "–", f"{t.seconds:.0f}"])
        print()
        print(table(["mutation", "scenes tried", "exposable", "caught", "caught/exposable %",
                     "checked", "caught/checked %", "missed: went vacuous",
                     "caught, not exposable", "top measures", "s"], rows))
        fams = sorted({f for t in tallies.values() for f, _ in t.by_family})
        print("\ncaught / exposable per family (%):\n")
        print(table(["mutation", *fams], [[name, *(
            _pct(t.by_family[(f, "caught")], t.by_family[(f, "exposable")]) for f in fams)]
            for name, t in tallies.items()]))
        wide = [[name, t.wide, t.caught_wide, _pct(t.caught_wide, t.wide)]
                for name, t in tallies.items() if t.wide]
        if wide:
            print(f"\nmistakes after gl_Position where they change ≥ {CHANGED_WIDE:.0%} of a "
                  "frame's id grid:\n")
            print(table(["mutation", "exposable", "caught", "caught/exposable %"], wide))
        print("\nexposable and checked leave out the false failures above. checked: the "
              "correct render had something checked (status passed, not vacuous). missed: "
              "went vacuous: checked scenes the mistake got past because it left nothing "
              "to check.")
    n = len(scenes.files)
    per_2000 = times["total"] / max(n, 1) * 2000
    print(f"\ntotal {times['total']:.0f} s ({times['write']:.0f} s writing scenes) for {n} "
          f"scenes × {1 + len(tallies)} passes: 2,000 scenes would take ≈ "
          f"{per_2000 / 60:.1f} min")


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    if args.list:
        print(table(["mutation", "what", "patches"],
                    [[m.name, m.what, m.where] for m in MUTATIONS]))
        print()
        print(table(["patch point", "where"], [[k, v] for k, v in PATCH_POINTS.items()]))
        return 0
    chosen = ([] if args.mutations == "none" else list(MUTATIONS) if args.mutations == "all"
              else [m for m in MUTATIONS if m.name in args.mutations.split(",")])

    from batchrender.gl.resources import Gpu

    t_start = time.perf_counter()
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    scenes_dir = out / "scenes"
    scenes = make_scenes(args, scenes_dir)
    times = {"write": time.perf_counter() - t_start}
    print(f"{len(scenes.files)} scenes written in {times['write']:.1f} s", file=sys.stderr)

    gpu = Gpu()
    gl_line = f"GL: {gpu.info.renderer}, depth {gpu.depth_format}"
    tallies: dict[str, Tally] = {}
    try:
        paths = list(scenes.files.values())
        t0 = time.perf_counter()
        grids = IdGrids() if any(m.after_position for m in chosen) else None
        with installed(None, gpu):
            baseline = run_pass(paths, out, gpu, "correct", grids)
        times["correct"] = time.perf_counter() - t0
        for m in chosen:
            t0 = time.perf_counter()
            with installed(m, gpu):
                mutated = run_pass(paths, out, gpu, m.name,
                                   grids if m.after_position else None, correct=False)
            tallies[m.name] = tally(m, baseline, mutated, scenes.family)
            tallies[m.name].seconds = time.perf_counter() - t0
        false = [sid for sid, o in baseline.items() if not o.ok]
        messages = _messages([scenes.files[s] for s in false], gpu, out) if false else {}
    finally:
        gpu.release()
    dest = write_false_failures(out, messages, scenes.files)  # (clears an earlier run's)
    if not args.keep_scenes:
        shutil.rmtree(scenes_dir, ignore_errors=True)
    times["total"] = time.perf_counter() - t_start
    print_report(args, scenes, baseline, tallies, dest, {**times, "gl": gl_line})
    return 0


if __name__ == "__main__":
    sys.exit(main())
