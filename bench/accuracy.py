"""What accuracy costs in time: every quality knob on the lecture scenes, against the
analytic float64 reference (tests/reference.py), at 1920×1080.

    python -m bench.accuracy [--size 1920x1080] [--repeat 15] [--plot docs/accuracy.png]
                             [--json out/accuracy.json] [--cache DIR] [--wait-quiet S]

Scenes: the lecture's four spheres (scenes/lecture_1_four_spheres.json), the wrong-side
scene (scenes/lecture_2_wrong_side.json), and the four spheres moved 1e5 units out in x,
y and z with the camera and the light (where matrix precision matters). Every knob is a
scene-file setting: ``meshes.ball`` (``bands``, ``segments``, ``decimals``),
``materials.*.shading``, ``render.msaa`` (the context's GL_MAX_SAMPLES, queried),
``render.supersample``, ``render.precision``.

Columns, per setting:

- ``mean``, ``max``: absolute error in 8-bit levels (the largest of the three channels)
  over the *covered* pixels — those whose centre both the reference and our id pass (the
  same geometry, drawn without anti-aliasing) put on an object. Pixels covered by only
  one are the ``silhouette`` column instead (in pixels), so the two do not mix.
- ``FLIP``: mean of NVIDIA's FLIP (``flip-evaluator``, LDR, 67 pixels per degree) over
  the whole frame; it sees silhouettes and anti-aliasing too.
- ``ms``: median wall time per frame of ``SceneRenderer.render`` (draw, MSAA resolve or
  supersample filter, glFinish, readback); ``ms+PNG``: the same plus PNG encoding and the
  atomic write (batchrender's default level). Frames are timed in interleaved rounds (one
  frame of every setting per round), after two warm-up frames each; a round during which
  other processes used more than 10 % of a core is discarded and run again (the output
  says how many).

What each setting is compared against (the reference is anti-aliased the same way):

- no anti-aliasing: the reference at the pixel centres;
- supersampling k×k: the reference at k·W × k·H, rounded to 8 bit, box-filtered with the
  same rounding as batchrender (identical sample positions and filter);
- MSAA n×: what MSAA computes, done exactly: coverage at the context's n sample positions
  (queried with ``glGetMultisamplefv``; llvmpipe's 4× pattern lies on a 1/8-pixel grid, so
  a 4W × 4H reference contains those points exactly), and each surface shaded once per
  pixel — at the pixel centre where that surface covers the centre (the 1× reference),
  else at the sample itself — rounded to 8 bit and averaged. Inside a surface this is the
  1× reference (MSAA adds nothing there); at silhouettes it is the ideal coverage blend.
  The exact sphere with MSAA tests each sample's own ray and shades once, at the centre's
  hit — or, where the centre misses, at the first hit sample's (the reference: at each
  sample), so only pixels whose centre it misses can differ from this reference.

Settings: the tessellations above, and the analytic sphere (``{"builtin": "sphere",
"exact": true}``, rows "exact"), on every scene, in both precision modes 1e5 out.

The reference images are cached under ``--cache`` (default /tmp/batchrender-accuracy).
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import json
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from batchrender import api
from batchrender.gl.resources import Gpu
from batchrender.output import DEFAULT_PNG_LEVEL, write_png
from batchrender.render import SceneRenderer
from batchrender.sizes import parse_size
from bench.support.background import quiet_rounds, wait_quiet
from bench.support.report import machine_line, table
from bench.support.workload import ROOT, SCENES
from tests.reference import render_reference

Image8 = NDArray[np.uint8]
FAR = 1e5  #: offset of the far variant, in x, y and z
#: the recommendation: the cheapest setting with every covered pixel within this many levels
#: (max error) on the four spheres; the cheapest with the *mean* within it is printed too
LEVEL_BUDGET = 1.0
FLOOR = 1e-3  #: where the plot's log axis draws an error of 0


# ---- scenes and settings --------------------------------------------------------------------
def lecture(name: str) -> dict[str, Any]:
    d: dict[str, Any] = json.loads((SCENES / name).read_text())
    d.pop("$schema", None)
    return d


def moved(scene: dict[str, Any], offset: float) -> dict[str, Any]:
    """The scene with everything (objects, camera, lights) moved by ``offset`` in x, y, z:
    the objects become children of a group translated by it."""
    d = copy.deepcopy(scene)
    o = np.array([offset] * 3)
    d["objects"] = [{"name": "moved", "transform": [{"translate": o.tolist()}],
                     "children": d["objects"]}]
    for key in ("eye", "target"):
        d["camera"][key] = (np.array(d["camera"][key], float) + o).tolist()
    for light in d["lights"]:
        light["position"] = (np.array(light["position"], float) + o).tolist()
    return d


@dataclass(frozen=True)
class Setting:
    scene: str  #: key into the base scenes
    label: str
    mesh: dict[str, Any]
    shading: str = "fragment"
    msaa: int = 0
    supersample: int = 1
    precision: str = "float64"

    def apply(self, base: dict[str, Any]) -> dict[str, Any]:
        d = copy.deepcopy(base)
        d["meshes"]["ball"] = dict(self.mesh)
        for m in d["materials"].values():
            m["shading"] = self.shading
        d["render"].update(msaa=self.msaa, supersample=self.supersample,
                           precision=self.precision)
        return d

    @property
    def aa(self) -> str:
        return (f"msaa{self.msaa}" if self.msaa else
                f"ssaa{self.supersample}" if self.supersample > 1 else "none")


def sphere(bands: int, segments: int, decimals: int | None = None) -> dict[str, Any]:
    d: dict[str, Any] = {"builtin": "sphere", "bands": bands, "segments": segments}
    if decimals is not None:
        d["decimals"] = decimals
    return d


#: the analytic sphere (issue 14): no tessellation, the eye ray meets the quadric per fragment
EXACT: dict[str, Any] = {"builtin": "sphere", "exact": True}


def settings(max_samples: int) -> list[Setting]:
    course, fine = sphere(16, 32), sphere(64, 128)
    n = max_samples
    out: list[Setting] = []
    for scene in ("four spheres", "wrong side"):
        out += [
            Setting(scene, "16×32 (course)", course),
            Setting(scene, "16×32, 3 decimals", sphere(16, 32, 3)),
            Setting(scene, "32×64", sphere(32, 64)),
            Setting(scene, "64×128", fine),
            Setting(scene, "128×256", sphere(128, 256)),
            Setting(scene, "16×32, per vertex", course, shading="vertex"),
            Setting(scene, "64×128, per vertex", fine, shading="vertex"),
            Setting(scene, f"16×32, MSAA {n}×", course, msaa=n),
            Setting(scene, "16×32, SSAA 2×2", course, supersample=2),
            Setting(scene, f"64×128, MSAA {n}×", fine, msaa=n),
            Setting(scene, "64×128, SSAA 2×2", fine, supersample=2),
            Setting(scene, f"128×256, MSAA {n}×", sphere(128, 256), msaa=n),
            Setting(scene, "exact", EXACT),
            Setting(scene, f"exact, MSAA {n}×", EXACT, msaa=n),
        ]
    far = "four spheres, 1e5 out"
    out += [
        Setting(far, "16×32, float64", course),
        Setting(far, "16×32, float32", course, precision="float32"),
        Setting(far, "64×128, float64", fine),
        Setting(far, "64×128, float32", fine, precision="float32"),
        Setting(far, "exact, float64", EXACT),
        Setting(far, "exact, float32", EXACT, precision="float32"),
    ]
    return out


# ---- references -----------------------------------------------------------------------------
def box_down(img: Image8, k: int) -> Image8:
    """(k·H, k·W, C) → (H, W, C): each k × k block's mean, rounded half up (as batchrender)."""
    h, w, c = img.shape[0] // k, img.shape[1] // k, img.shape[2]
    s = img.reshape(h, k, w, k, c).sum(axis=(1, 3), dtype=np.uint32)
    out: Image8 = ((s + (k * k) // 2) // (k * k)).astype(np.uint8)
    return out


@dataclass
class Reference:
    image: Image8  #: (H, W, 3) anti-aliased as the setting is
    covered: NDArray[np.bool_]  #: (H, W) pixel centre on an object (from the 1× reference)
    note: str


Ids = NDArray[np.int32]


class References:
    """Reference images per (scene, anti-aliasing), computed once and cached on disk."""

    def __init__(self, cache: Path, size: tuple[int, int], msaa_positions: list[Any]) -> None:
        self.cache = cache
        self.size = size
        self.positions = msaa_positions
        self._memo: dict[tuple[str, str], Reference] = {}

    def _cached(self, scene: dict[str, Any], tag: str,
                make: Callable[[], tuple[Image8, Ids]]) -> tuple[Image8, Ids]:
        """``make() → (8-bit image, node id per pixel)``, cached by scene, tag and size."""
        key = hashlib.sha1(json.dumps([scene, tag, self.size], sort_keys=True).encode())
        path = self.cache / f"{key.hexdigest()[:16]}.npz"
        if path.is_file():
            z = np.load(path)
            return z["image"], z["ids"]
        image, ids = make()
        self.cache.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, image=image, ids=ids)
        return image, ids

    def get(self, name: str, scene: dict[str, Any], aa: str) -> Reference:
        hit = self._memo.get((name, aa))
        if hit is not None:
            return hit
        w, h = self.size

        def plain() -> tuple[Image8, Ids]:
            r = render_reference(scene, w, h)
            return r.to_8bit(), r.ids

        image, ids = self._cached(scene, "none", plain)
        note = "the reference at the pixel centres"
        if aa.startswith("ssaa"):
            k = int(aa[4:])

            def ssaa() -> tuple[Image8, Ids]:
                return box_down(render_reference(scene, k * w, k * h).to_8bit(), k), ids

            image, _ = self._cached(scene, aa, ssaa)
            note = f"the reference at {k}W × {k}H, 8-bit, box-filtered {k}×{k}"
        elif aa.startswith("msaa"):
            image, note = self._msaa(scene, aa, image, ids)
        ref = Reference(image, ids >= 0, note)
        self._memo[(name, aa)] = ref
        return ref

    def _msaa(self, scene: dict[str, Any], aa: str, centre: Image8,
              centre_ids: Ids) -> tuple[Image8, str]:
        w, h = self.size
        grid = 4
        # sample (sx, sy) in GL pixel coordinates (y up) → sub-pixel (column a, row b from
        # the top) of a grid × grid subdivision, when it is exactly that sub-pixel's centre
        subs = [(grid * sx - 0.5, grid * (1.0 - sy) - 0.5) for sx, sy in self.positions]
        exact = all(float(a).is_integer() and float(b).is_integer() and 0 <= a < grid
                    and 0 <= b < grid for a, b in subs)

        def make() -> tuple[Image8, Ids]:
            fine = render_reference(scene, grid * w, grid * h)
            fine8 = fine.to_8bit()
            if not exact:  # not on the grid: the area average instead
                return box_down(fine8, grid), centre_ids
            acc = np.zeros((h, w, 3), np.uint32)
            for a, b in subs:
                sample8 = fine8[int(b)::grid, int(a)::grid]
                same = fine.ids[int(b)::grid, int(a)::grid] == centre_ids  # (H, W)
                # the surface covering the pixel centre is shaded there, once per pixel
                acc += np.where(same[..., None], centre, sample8)
            n = len(subs)
            return ((acc + n // 2) // n).astype(np.uint8), centre_ids

        image, _ = self._cached(scene, f"{aa}:{self.positions}", make)
        if exact:
            pts = ", ".join(f"({x:g}, {y:g})" for x, y in self.positions)
            return image, (f"coverage at the {len(subs)} sample positions {pts}, each surface "
                           "shaded once per pixel (at the centre where it covers it), averaged")
        return image, "sample positions off the 1/8 grid: the reference's 4×4 area average"


# ---- measuring ------------------------------------------------------------------------------
@dataclass
class Row:
    setting: Setting
    mean: float = 0.0
    max: float = 0.0
    silhouette: int = 0
    flip: float = 0.0
    ms: float = 0.0
    ms_png: float = 0.0
    note: str = ""
    times: list[float] = field(default_factory=list)
    times_png: list[float] = field(default_factory=list)


def flip_mean(reference: Image8, test: Image8) -> float:
    import flip_evaluator

    _, mean, _ = flip_evaluator.evaluate(reference.astype(np.float32) / 255.0,
                                         test.astype(np.float32) / 255.0, "LDR",
                                         applyMagma=False)
    return float(mean)


def measure_error(row: Row, renderer: SceneRenderer, ref: Reference,
                  size: tuple[int, int]) -> None:
    frame = renderer.render(*size, ids=True)
    assert frame.ids is not None
    ours = frame.ids >= 0
    both = ours & ref.covered
    err = np.abs(frame.rgb.astype(np.int16) - ref.image.astype(np.int16)).max(axis=2)
    row.mean = float(err[both].mean())
    row.max = float(err[both].max())
    row.silhouette = int((ours != ref.covered).sum())
    row.flip = flip_mean(ref.image, np.ascontiguousarray(frame.rgb))
    row.note = ref.note


def recommend(rows: list[Row]) -> Row | None:
    """The cheapest four-spheres setting whose max error over covered pixels ≤ budget."""
    ok = [r for r in rows if r.setting.scene == "four spheres" and r.max <= LEVEL_BUDGET]
    return min(ok, key=lambda r: r.ms) if ok else None


def pareto(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the points no other point beats in both coordinates (time, error)."""
    keep = []
    for i, (t, e) in enumerate(points):
        if not any((t2 <= t and e2 <= e) and (t2 < t or e2 < e) for t2, e2 in points):
            keep.append(i)
    return sorted(keep, key=lambda i: points[i][0])


def plot(rows: list[Row], scenes: list[str], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    fig, axes = plt.subplots(1, len(scenes), figsize=(15, 4.9), dpi=90)
    for ax, scene in zip(axes, scenes, strict=True):
        rs = [r for r in rows if r.setting.scene == scene]
        pts = [(r.ms, max(r.mean, FLOOR)) for r in rs]  # a log axis: 0 is drawn at FLOOR
        front = pareto(pts)
        ax.plot([pts[i][0] for i in front], [pts[i][1] for i in front], "-", color="tab:red",
                lw=1.2, zorder=1, label="Pareto front")
        for i, (r, (t, e)) in enumerate(zip(rs, pts, strict=True)):
            on = i in front
            ax.scatter([t], [e], s=28, zorder=2, color="tab:red" if on else "white",
                       edgecolors="tab:red" if on else "0.3")
            # points drawn on top of each other: stack their labels downwards
            near = sum(1 for t2, e2 in pts[:i] if abs(np.log10(t2 / t)) < 0.08
                       and abs(np.log10(e2 / e)) < 0.12)
            ax.annotate(r.setting.label, (t, e), fontsize=6.5, xytext=(5, 3 - 9 * near),
                        textcoords="offset points", color="0.1" if on else "0.35")
        best = recommend(rows)
        if best is not None and best.setting.scene == scene:
            ax.scatter([best.ms], [max(best.mean, FLOOR)], s=160, marker="*", color="gold",
                       edgecolors="0.2", zorder=3, label=f"recommended (max ≤ {LEVEL_BUDGET:g})")
        ax.set_xscale("log")
        ax.set_yscale("log")
        for axis in (ax.xaxis, ax.yaxis):  # plain numbers at 1, 2, 5 × 10^k, no minor labels
            axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
            axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            axis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("ms per frame (render + readback, median)")
        ax.set_ylabel(f"mean |error|, 8-bit levels (covered pixels; 0 at {FLOOR:g})")
        ax.set_title(scene, fontsize=10)
        ax.grid(True, which="both", lw=0.3, color="0.85")
        ax.legend(loc="upper right", fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)



def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", default="1920x1080", help="frame size (default 1920x1080)")
    ap.add_argument("--repeat", type=int, default=15, help="timed frames per setting (default 15)")
    ap.add_argument("--plot", type=Path, default=ROOT / "docs" / "accuracy.png",
                    help="where to write the plot (default docs/accuracy.png)")
    ap.add_argument("--json", type=Path, default=None, help="also write the rows as JSON")
    ap.add_argument("--wait-quiet", type=float, default=0, metavar="S",
                    help="first wait up to S seconds for other processes to go quiet")
    ap.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir())
                    / "batchrender-accuracy",
                    help="reference image cache (default $TMPDIR/batchrender-accuracy)")
    args = ap.parse_args(argv)
    size = parse_size(args.size)

    gpu = Gpu()
    n = gpu.info.max_samples
    positions = gpu.sample_positions(n) if n > 1 else []
    bases = {"four spheres": lecture("lecture_1_four_spheres.json"),
             "wrong side": lecture("lecture_2_wrong_side.json")}
    bases["four spheres, 1e5 out"] = moved(bases["four spheres"], FAR)
    refs = References(args.cache, size, positions)
    rows = [Row(s) for s in settings(n)]
    print(f"# python -m bench.accuracy --size {args.size} --repeat {args.repeat}")
    print(f"# {machine_line()}")
    print(f"# {gpu.info.renderer}, {gpu.info.version}; GL_MAX_SAMPLES {n}, sample positions "
          f"{positions}; depth {gpu.depth_format}; PNG level {DEFAULT_PNG_LEVEL}")

    renderers = []
    for row in rows:
        s = row.setting
        scene = s.apply(bases[s.scene])
        renderer = SceneRenderer(gpu, api.load(scene))
        t0 = time.perf_counter()
        ref = refs.get(s.scene, bases[s.scene], s.aa)
        t1 = time.perf_counter()
        measure_error(row, renderer, ref, size)
        print(f"#   {s.scene} / {s.label}: mean {row.mean:.2f}, FLIP {row.flip:.4f} "
              f"(reference {t1 - t0:.1f} s)", file=sys.stderr, flush=True)
        renderers.append(renderer)

    if args.wait_quiet:
        print(f"# waited for a quiet machine: {wait_quiet(args.wait_quiet)}")
    with tempfile.TemporaryDirectory(prefix="batchrender-accuracy-") as tmp:
        png = Path(tmp) / "frame.png"
        for renderer in renderers:  # warm-up: buffers allocated, programs linked
            for _ in range(2):
                renderer.render(*size)

        def one_round() -> list[tuple[float, float]]:
            """One frame of every setting (interleaved: drift hits every setting alike)."""
            out = []
            for renderer in renderers:
                t0 = time.perf_counter()
                frame = renderer.render(*size)
                t1 = time.perf_counter()
                write_png(png, frame.rgb, DEFAULT_PNG_LEVEL)
                t2 = time.perf_counter()
                out.append(((t1 - t0) * 1e3, (t2 - t0) * 1e3))
            return out

        rounds, busy = quiet_rounds(one_round, args.repeat)
    for k, row in enumerate(rows):
        row.times = [r[k][0] for r in rounds]
        row.times_png = [r[k][1] for r in rounds]
        row.ms, row.ms_png = statistics.median(row.times), statistics.median(row.times_png)

    headers = ["scene", "setting", "mean", "max", "silhouette px", "FLIP", "ms", "ms+PNG"]
    print()
    print(table(headers, [[r.setting.scene, r.setting.label, f"{r.mean:.2f}", f"{r.max:.0f}",
                           r.silhouette, f"{r.flip:.4f}", f"{r.ms:.1f}", f"{r.ms_png:.1f}"]
                          for r in rows]))
    print()
    for aa in dict.fromkeys(r.setting.aa for r in rows):
        note = next(r.note for r in rows if r.setting.aa == aa)
        print(f"- {aa}: compared with {note}")

    print()
    best = recommend(rows)
    lecture_rows = [r for r in rows if r.setting.scene == "four spheres"]
    course = lecture_rows[0]
    if best is not None:
        other = next(r for r in rows if r.setting.scene == "wrong side"
                     and r.setting.label == best.setting.label)
        print(f"Recommendation: {best.setting.label} — the cheapest setting with every "
              f"covered pixel within {LEVEL_BUDGET:g} level of the reference on the "
              f"four-spheres scene: mean {best.mean:.2f}, max {best.max:.0f}, "
              f"{best.silhouette} silhouette px, FLIP {best.flip:.4f}, {best.ms:.1f} ms "
              f"({best.ms_png:.1f} ms with PNG), against {course.ms:.1f} ms for the course's "
              f"16×32 sphere (mean {course.mean:.2f}, max {course.max:.0f}, "
              f"{course.silhouette} silhouette px). On the wrong-side scene it gives mean "
              f"{other.mean:.2f}, max {other.max:.0f}, {other.silhouette} silhouette px.")
    else:
        print(f"No setting keeps every covered pixel within {LEVEL_BUDGET:g} level on the four "
              "spheres.")
    mean_ok = [r for r in lecture_rows if r.mean <= LEVEL_BUDGET]
    if mean_ok:
        cheap = min(mean_ok, key=lambda r: r.ms)
        print(f"Cheapest with the mean within {LEVEL_BUDGET:g} level: {cheap.setting.label} "
              f"(mean {cheap.mean:.2f}, max {cheap.max:.0f}, {cheap.ms:.1f} ms).")
    far = {r.setting.label: r for r in rows if r.setting.scene.endswith("out")}
    f64, f32 = far["64×128, float64"], far["64×128, float32"]
    print(f"Precision, 1e5 out (64×128): float64 mean {f64.mean:.2f}, {f64.silhouette} "
          f"silhouette px; float32 mean {f32.mean:.2f}, {f32.silhouette} silhouette px.")
    for key in bases:
        ex = [r for r in rows if r.setting.scene == key and r.setting.mesh == EXACT]
        base = next(r for r in rows if r.setting.scene == key)
        print(f"Exact sphere, {key}: " + "; ".join(
            f"{r.setting.label}: mean {r.mean:.2f}, max {r.max:.0f}, {r.silhouette} "
            f"silhouette px, {r.ms:.1f} ms ({r.ms / base.ms:.2f}× {base.setting.label})"
            for r in ex) + ".")

    title = (f"python -m bench.accuracy --size {args.size} --repeat {args.repeat} · "
             f"{gpu.info.renderer} · {machine_line()}")
    plot(rows, list(bases), args.plot, title)
    kb = args.plot.stat().st_size / 1024
    print(f"Plot: {args.plot} ({kb:.0f} KB)")
    print(f"Timing: {busy}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps([{
            "scene": r.setting.scene, "setting": r.setting.label, "mean": r.mean, "max": r.max,
            "silhouette_px": r.silhouette, "flip": r.flip, "ms": r.ms, "ms_png": r.ms_png,
            "compared_with": r.note} for r in rows], indent=1))
    gpu.release()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
