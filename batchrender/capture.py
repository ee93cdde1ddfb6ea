"""What the draws that wrote a frame's colour put where: every vertex's ``gl_Position``,
captured by transform feedback in those same draws
(:meth:`batchrender.render.SceneRenderer.render` with ``capture=True``), and the viewport
each draw used. The resolution check measures it
(:mod:`batchrender.frame_check`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class CapturedDraw:
    """One object's draw in the colour pass: node ``index``; its vertices' ``gl_Position``
    are ``Capture.positions[first:first + count]`` (``count`` 0: not captured, beyond the
    capture budget); ``viewport`` (x, y, width, height) as GL held it for the draw."""

    index: int
    first: int
    count: int
    viewport: tuple[float, float, float, float]


@dataclass(frozen=True)
class Capture:
    """What the draws that wrote the colour put where, captured by transform feedback:
    ``positions : (N, 4) float32`` clip coordinates, draw after draw (its own array);
    ``width``, ``height``: the framebuffer the draws went to (supersampled size)."""

    positions: NDArray[np.float32]
    draws: tuple[CapturedDraw, ...]
    width: int
    height: int
    #: node indices of objects drawn but not captured (beyond the capture budget)
    skipped: tuple[int, ...] = ()
    #: ``(height, width) int32``, bottom row first: the node index each pixel's fragment
    #: came from in those same draws (-1: none; with MSAA one sample's), written by the
    #: built-in fragment shaders beside the colour (a scene's own ones leave it undefined);
    #: a view of the context's readback buffer, valid until its next frame. None: not read
    ids: NDArray[np.int32] | None = None
    #: with MSAA, where each sample of a pixel lies ((x, y) in [0, 1], from its corner)
    sample_positions: tuple[tuple[float, float], ...] = ()
    reversed_z: bool = True  #: the depth mode (float32 reversed Z, else 24-bit standard)
