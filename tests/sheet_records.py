"""Scene records for the contact-sheet tests, built by hand (no rendering, no check run).

Every value the page should show is worked out from these numbers in
tests/test_contact_sheet.py. ``shuffled=True`` builds the same records another way: frames
listed in another order, silhouettes reversed, every dict (silhouettes, the stored check,
its failures) filled in the reverse key order — none of which may change the page.
"""

from __future__ import annotations

from typing import Any

from batchrender.records import Failure, FrameRecord, SceneCheck, SceneRecord
from batchrender.silhouettes import Silhouette

#: (object, size_a, size_b, measure, value_a, value_b, tolerance) of scene "alpha", in the
#: order the check reports them: "ball" fails first, so it is number 1 and "cube" number 2
ALPHA_FAILURES = [
    ("ball", "240x100", "320x240", "x1", 0.1, 0.0, 0.0125),
    ("cube", "100x300", "320x240", "area", 0.05, 0.04, 0.002),
    ("ball", "240x100", "320x240", "x0", -0.6, -0.5, 0.0125),
]

#: size → object → bbox (x0, y0, x1, y1) in units of the frame height, y up, from the centre
ALPHA_BBOXES = {
    "240x100": {"ball": (-0.6, -0.3, 0.1, 0.2), "cube": (0.3, -0.1, 0.5, 0.1)},
    "100x300": {"ball": (-0.1, -0.4, 0.1, -0.2), "cube": (-0.1, 0.0, 0.1, 0.3)},
    "320x240": {"ball": (-0.5, -0.25, 0.0, 0.25), "cube": (0.25, -0.125, 0.5, 0.125)},
}


def _order(d: dict[str, Any], shuffled: bool) -> dict[str, Any]:
    return dict(reversed(list(d.items()))) if shuffled else dict(d)


def _silhouettes(boxes: dict[str, tuple[float, float, float, float]],
                 shuffled: bool) -> list[Silhouette]:
    out = []
    for index, (name, (x0, y0, x1, y1)) in enumerate(boxes.items()):
        s = Silhouette(index=index, name=name, inside=True, pixels=100, area=0.01,
                       bbox=(x0, y0, x1, y1), centroid=((x0 + x1) / 2, (y0 + y1) / 2),
                       major=x1 - x0, minor=y1 - y0, angle=0.0, perimeter=0.4)
        # through the JSON form, with its keys in another order when shuffled
        out.append(Silhouette.from_dict(_order(s.as_dict(), shuffled)))
    return out[::-1] if shuffled else out


def _check(c: SceneCheck, shuffled: bool) -> SceneCheck:
    d = c.as_dict()
    d["failures"] = [_order(f, shuffled) for f in d["failures"]]
    return SceneCheck.from_dict(c.scene, _order(d, shuffled))


def records(shuffled: bool = False) -> list[SceneRecord]:
    """Four scenes: "alpha" with three failed checks on two objects and one frame whose
    render failed, "beta" checked and passing, "gamma" rendered but not checked, "broken"
    which did not load."""
    ok = {size: FrameRecord("alpha", size, "ok", png=f"alpha/{size}.png",
                            silhouettes=_silhouettes(boxes, shuffled))
          for size, boxes in ALPHA_BBOXES.items()}
    oom = FrameRecord("alpha", "1920x1080", "failed",
                      error="GL_OUT_OF_MEMORY: framebuffer\nwhile allocating 8 samples")
    frames = ([oom, ok["100x300"], ok["320x240"], ok["240x100"]] if shuffled
              else [ok["320x240"], oom, ok["240x100"], ok["100x300"]])
    alpha_check = SceneCheck(
        "alpha", ["240x100", "100x300", "320x240"], compared=["ball", "cube"],
        failures=[Failure("alpha", *f) for f in ALPHA_FAILURES])
    alpha = SceneRecord("alpha", "scenes/alpha.json", "failed",
                        sizes=["320x240", "1920x1080", "240x100", "100x300"], frames=frames,
                        check=_check(alpha_check, shuffled))

    sun = {"sun": (-0.1, -0.1, 0.1, 0.1)}
    beta_frames = [FrameRecord("beta", size, "ok", png=f"beta/{size}.png",
                               silhouettes=_silhouettes(sun, shuffled))
                   for size in ("4000x10", "64x48")]
    beta = SceneRecord("beta", "scenes/beta.json", "ok", sizes=["64x48", "4000x10"],
                       frames=beta_frames[::-1] if shuffled else beta_frames,
                       check=_check(SceneCheck("beta", ["64x48", "4000x10"],
                                               compared=["sun"]), shuffled))

    gamma = SceneRecord("gamma", "scenes/gamma.json", "ok", sizes=["300x300"], frames=[
        FrameRecord("gamma", "300x300", "ok", png="gamma/my frame.png")])

    broken = SceneRecord("broken", "scenes/broken.json", "failed",
                         error="camera: eye and target must differ <b>&</b>")
    return [alpha, beta, gamma, broken]
