"""Scene records for the contact-sheet tests, built by hand (no rendering, no check run).

Every value the page should show is worked out from these numbers in
tests/test_contact_sheet.py. ``shuffled=True`` builds the same records another way: frames
listed in another order, each frame's bodies reversed, every dict (the bodies, the stored
check, its failures) filled in the reverse key order — none of which may change the page.
"""

from __future__ import annotations

import json
from typing import Any

from batchrender.frame_check import BodyMeasure
from batchrender.records import EXTENT, POSITION, Failure, FrameRecord, SceneCheck, SceneRecord

DIGEST = "0123456789abcdef"  #: the version of scene "alpha" its frames show

#: where the cube's vertex was drawn at 240x100 (error √(1.5² + 2²) = 2.5 px), and the
#: moon's at 100x300 (√(0.6² + 0.8²) = 1 px), as the check words it
CUBE_WHERE = ("vertex drawn at (151.50, 42.00), expected at (150.00, 40.00) px from the "
              "bottom-left corner")
MOON_WHERE = ("vertex drawn at (140.60, 180.80), expected at (140.00, 180.00) px from the "
              "bottom-left corner")

#: (object, size_a, size_b, measure, value_a, value_b, tolerance, detail) of scene "alpha",
#: in the order the check reports them: "ball" fails first, so it is number 1, "cube"
#: number 2 and "moon" number 3. ``extent``: the edge at each size (units of H);
#: ``position``: one size, the error in px and its allowance in px
ALPHA_FAILURES = [
    ("ball", "240x100", "320x240", EXTENT, 0.1, 0.0, 4e-05, "x1"),
    ("cube", "240x100", "240x100", POSITION, 2.5, 0.0, 0.0037, CUBE_WHERE),
    ("cube", "100x300", "320x240", EXTENT, 0.7, 0.125, 1.5e-05, "y1"),
    ("ball", "240x100", "320x240", EXTENT, -0.6, -0.5, 4e-05, "x0"),
    ("moon", "100x300", "100x300", POSITION, 1.0, 0.0, 0.0012, MOON_WHERE),
]

#: size → object → extent (x0, y0, x1, y1) in units of the frame height, y up, from the
#: centre. The cube at 100x300 sticks out of the frame (x ∈ [−1/6, 1/6], y ∈ [−½, ½]) to
#: the right and the top; the moon there lies wholly to the right of it
ALPHA_EXTENTS = {
    "240x100": {"ball": (-0.6, -0.3, 0.1, 0.2), "cube": (0.3, -0.1, 0.5, 0.1),
                "moon": (0.3, 0.1, 0.4, 0.2)},
    "100x300": {"ball": (-0.1, -0.4, 0.1, -0.2), "cube": (-0.1, 0.2, 0.25, 0.7),
                "moon": (0.3, 0.1, 0.4, 0.2)},
    "320x240": {"ball": (-0.5, -0.25, 0.0, 0.25), "cube": (0.25, -0.125, 0.5, 0.125),
                "moon": (0.3, 0.1, 0.4, 0.2)},
}
#: a body no frame measured (the check's "excluded"), its name to be escaped on the page
LAMP = "lamp & <shade>"
BEHIND = "wholly behind the eye"


def _order(d: dict[str, Any], shuffled: bool) -> dict[str, Any]:
    return dict(reversed(list(d.items()))) if shuffled else dict(d)


#: (size, object) → (drawn at, expected at) of the vertex of each position failure
WHERE = {("240x100", "cube"): ((151.5, 42.0), (150.0, 40.0)),
         ("100x300", "moon"): ((140.6, 180.8), (140.0, 180.0))}


def _bodies(size: str, extents: dict[str, tuple[float, float, float, float]],
            shuffled: bool, lamp: bool = False) -> list[BodyMeasure]:
    """The frame's measures: every body drawn right (a tiny error within its allowance)
    but for the position failures of ALPHA_FAILURES at ``size``; the lamp unmeasured."""
    out = []
    for index, (name, ext) in enumerate(extents.items()):
        w, h = (int(v) for v in size.split("x"))
        inside = ext[0] >= -w / (2 * h) and ext[2] <= w / (2 * h) and ext[1] >= -0.5 \
            and ext[3] <= 0.5
        bad = [f for f in ALPHA_FAILURES if f[:2] == (name, size) and f[3] == POSITION]
        if bad:
            (_, _, _, _, err, _, slack, _), = bad
            b = BodyMeasure(index, name, 8, err, slack, err / slack, ext, inside,
                            *WHERE[size, name])
        else:
            b = BodyMeasure(index, name, 482, 0.0005, 0.002, 0.25, ext, inside,
                            (10.0, 20.0), (10.0005, 20.0))
        out.append(b)
    if lamp:
        out.append(BodyMeasure(len(out), LAMP, 0, 0.0, 0.0, 0.0, None, False, note=BEHIND))
    # through the JSON form, as read back from <W>x<H>.json, keys in another order when
    # shuffled
    out = [BodyMeasure.from_dict(json.loads(json.dumps(_order(b.as_dict(), shuffled))))
           for b in out]
    return out[::-1] if shuffled else out


def _positions(frames: list[FrameRecord]) -> dict[str, dict[str, dict[str, Any]]]:
    """The check's ``positions``: body → size → the frame check's numbers."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for fr in frames:
        for b in sorted(fr.bodies or [], key=lambda b: b.index):
            if b.vertices:
                out.setdefault(b.name, {})[fr.size] = {
                    "error_px": b.error_px, "slack_px": b.slack_px, "worst": b.worst,
                    "ok": b.ok}
    return out


def _check(c: SceneCheck, shuffled: bool) -> SceneCheck:
    d = c.as_dict()
    d["failures"] = [_order(f, shuffled) for f in d["failures"]]
    return SceneCheck.from_dict(c.scene, _order(d, shuffled))


def records(shuffled: bool = False) -> list[SceneRecord]:
    """Four scenes: "alpha" with five failed checks (three extents, two positions) on three
    bodies, a body never measured and one frame whose render failed; "beta" checked and
    passing; "gamma" rendered but not checked; "broken" which did not load."""
    ok = {size: FrameRecord("alpha", size, "ok", png=f"alpha/{size}.png",
                            bodies=_bodies(size, extents, shuffled, lamp=True),
                            scene_digest=DIGEST)
          for size, extents in ALPHA_EXTENTS.items()}
    oom = FrameRecord("alpha", "1920x1080", "failed",
                      error="GL_OUT_OF_MEMORY: framebuffer\nwhile allocating 8 samples",
                      scene_digest=DIGEST)
    frames = ([oom, ok["100x300"], ok["320x240"], ok["240x100"]] if shuffled
              else [ok["320x240"], oom, ok["240x100"], ok["100x300"]])
    alpha_check = SceneCheck(
        "alpha", ["240x100", "100x300", "320x240"], measured=["ball", "cube", "moon"],
        compared=["ball", "cube", "moon"], excluded={LAMP: BEHIND},
        positions=_positions([ok[z] for z in ALPHA_EXTENTS]),
        failures=[Failure("alpha", *f) for f in ALPHA_FAILURES],
        unmeasured={"1920x1080": "the frame failed to render"}, digest=DIGEST)
    alpha = SceneRecord("alpha", "scenes/alpha.json", "failed",
                        sizes=["320x240", "1920x1080", "240x100", "100x300"], frames=frames,
                        check=_check(alpha_check, shuffled), digest=DIGEST)

    sun = {"sun": (-0.1, -0.1, 0.1, 0.1)}
    beta_frames = [FrameRecord("beta", size, "ok", png=f"beta/{size}.png",
                               bodies=_bodies(size, sun, shuffled))
                   for size in ("4000x10", "64x48")]
    beta = SceneRecord("beta", "scenes/beta.json", "ok", sizes=["64x48", "4000x10"],
                       frames=beta_frames[::-1] if shuffled else beta_frames,
                       check=_check(SceneCheck("beta", ["64x48", "4000x10"],
                                               measured=["sun"], compared=["sun"],
                                               positions=_positions(beta_frames)),
                                    shuffled))

    gamma = SceneRecord("gamma", "scenes/gamma.json", "ok", sizes=["300x300"], frames=[
        FrameRecord("gamma", "300x300", "ok", png="gamma/my frame.png")])

    broken = SceneRecord("broken", "scenes/broken.json", "failed",
                         error="camera: eye and target must differ <b>&</b>")
    return [alpha, beta, gamma, broken]
