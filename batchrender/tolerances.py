"""The resolution check's tolerances: how far rasterising at a finite resolution can move
each measure of a silhouette between two frame sizes. Derivations: docs/resolution-check.md.
"""

from __future__ import annotations

import math

from .silhouettes import Silhouette

#: the rasterisation bound, in pixels of the smaller frame
POSITION_PX = 1.5
#: bodies thinner than this (equivalent-ellipse minor semi-axis, pixels) at some size are
#: not compared: the rasterisation bound needs every row and column across a body to hold a
#: pixel centre (1 px across); twice that leaves room for the measured axis's own error
MIN_SEMI_MINOR_PX = 1.0
#: an orientation tolerance above this many degrees means "too round to have one"
ANGLE_MEANINGLESS_DEG = 45.0

MEASURES = ("area", "x0", "y0", "x1", "y1", "cx", "cy", "major", "minor", "angle")


def tolerance(measure: str, a: Silhouette, b: Silhouette, h_a: int, h_b: int) -> float | None:
    """The tolerance for ``measure`` between two frames (module docstring); None when the
    measure is not comparable (the orientation of a body too round to have one)."""
    t = POSITION_PX / min(h_a, h_b)
    if measure == "area":
        return t * max(a.perimeter, b.perimeter)
    if measure == "angle":
        major = max(a.major, b.major)
        spread = min(a.major ** 2 - a.minor ** 2, b.major ** 2 - b.minor ** 2)
        if not spread > 0.0:
            return None
        tol = math.degrees(2.0 * major * t / spread)
        return tol if tol < ANGLE_MEANINGLESS_DEG else None
    return t


def difference(measure: str, a: float, b: float) -> float:
    d = abs(a - b)
    return min(d, 180.0 - d) if measure == "angle" else d  # an axis is a line: mod 180°
