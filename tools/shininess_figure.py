"""The lecture's shininess figure: cos^h(α) for h = 1, 2, 4, …, 256, above the rendered row.

    python tools/shininess_figure.py [docs/shininess.png]

Renders ``scenes/lecture_shininess_ladder.json`` (spheres with those shininess values under
one light) at 1920×1080 with batchrender, crops the row of spheres, and draws above it the
curve f(α) = cos^h(α) of each sphere's h — the specular term's fall-off with the angle α
between the reflected light and the view (docs/lighting.md) — in the same order. Needs
matplotlib (pip install -e '.[bench]').
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "scenes" / "lecture_shininess_ladder.json"


def main() -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from batchrender import api

    out = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "shininess.png"
    resolved = api.load(SCENE)
    hs = [float(it.material.shininess) for it in resolved.items]
    (frame,) = api.render(resolved, [(1920, 1080)])
    rgb = frame.rgba[..., :3]
    rows = np.flatnonzero(rgb.max(axis=(1, 2)) > 0)
    cols = np.flatnonzero(rgb.max(axis=(0, 2)) > 0)
    pad = 12
    crop = rgb[max(rows[0] - pad, 0):rows[-1] + pad, max(cols[0] - pad, 0):cols[-1] + pad]

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 6.2),
                                      gridspec_kw={"height_ratios": [3, 1.1]})
    alpha = np.linspace(0.0, np.pi / 2, 400)
    for h, colour in zip(hs, plt.cm.viridis(np.linspace(0, 0.9, len(hs))), strict=True):
        top.plot(np.degrees(alpha), np.cos(alpha) ** h, color=colour, label=f"h = {h:g}")
    top.set_xlabel("α (degrees): the angle between the reflected light R and the view V")
    top.set_ylabel("cos^h(α)")
    top.set_xlim(0, 90)
    top.set_ylim(0, 1.02)
    top.legend(ncol=3, fontsize=8, frameon=False)
    top.set_title("Phong's specular fall-off: f(α) = cos^h(α) = max(R·V, 0)^h")
    bottom.imshow(crop)
    bottom.set_axis_off()
    bottom.set_title("the same h, left to right: " + ", ".join(f"{h:g}" for h in hs),
                     fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
