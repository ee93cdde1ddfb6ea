"""A student's probe image as a combination of the reference's per-term images.

A shader with its coefficients written in (``vec3(0.1)`` ambient, specular strength 1,
``shininess`` 32 as a literal, the object colour itself) exposes no term uniforms, so its
terms cannot be switched on one at a time. Instead its image is *fitted*, per channel and
over the pixels of its bodies that some light reaches (:func:`fit` says why not the unlit
ones), as

    student_c(p) ≈ k_c + d_c · D_c(p) + s_c · S(p)^h

with non-negative ``k`` (ambient: a constant per channel — grey when the three are equal,
the colour times a strength when they follow the colour), ``d`` (diffuse, relative to the
reference's diffuse image ``D``, colour included), ``s`` (specular, relative to the
reference's specular base ``S`` = max(R·V, 0) or max(N·H, 0), where the light falls) and a
shininess ``h`` found by a 1-D search. What the fit cannot explain is the residual: that is
what each term is judged on (docs/grading.md). Pure numpy.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

#: the shininess search: log2(h) in [0, 10], golden-section to this many steps
H_RANGE = (0.0, 10.0)
H_STEPS = 40
#: student levels at or above this are clamped by the 8-bit store: left out of the fit
SATURATED = 254.5
#: an ambient below this in every channel is none; one that neither reading (grey, times
#: the colour) explains within this (scaled by its size) is a colour of its own
NO_AMBIENT = 0.005
OWN_AMBIENT = 0.02


@dataclass(frozen=True)
class Fit:
    """The fitted model, per channel (``(3,)`` arrays, levels 0–1 relative to the bases),
    and what it leaves: ``residual : (H, W, 3) float32`` (student − model, 8-bit levels,
    0 off the bodies), ``rms`` and ``max_abs`` over the fitted pixels."""

    ambient: NDArray[np.float64]
    diffuse: NDArray[np.float64]
    specular: NDArray[np.float64]
    shininess: float
    residual: NDArray[np.float32]
    rms: float
    max_abs: float
    pixels: int

    def ambient_kind(self, colour: NDArray[np.float64]) -> tuple[str, float]:
        """``("grey", g)`` or ``("colour", a)``: which reading of the three ambient
        coefficients explains them better (grey: k_c = g; colour: k_c = a·colour_c)."""
        k = self.ambient
        if float(k.max()) < NO_AMBIENT:
            return "none", 0.0
        g = float(k.mean())
        c = np.asarray(colour, np.float64)
        a = float(k @ c / (c @ c)) if float(c @ c) > 0 else 0.0
        grey, col = float(np.abs(k - g).sum()), float(np.abs(k - a * c).sum())
        if min(grey, col) > OWN_AMBIENT * (1.0 + 5.0 * float(k.max())):
            return "own", float(k.max())  # a colour of its own: vec3(0.1, 0.05, 0.0)
        return ("grey", g) if grey <= col else ("colour", a)

    def describe(self, colour: NDArray[np.float64]) -> str:
        """One line a teacher reads: "ambient 0.10 grey, diffuse 1.00, specular 1.00,
        h ≈ 32" (a coefficient that differs between channels is given per channel)."""
        kind, v = self.ambient_kind(colour)
        d = self.diffuse
        diffuse = (f"diffuse {_triple(d)}" if float(d.max() - d.min()) <= 0.01
                   else f"diffuse colour {_triple(d * np.asarray(colour, np.float64))}")
        ambient = {"none": "no ambient", "own": f"ambient colour {_triple(self.ambient)}",
                   "grey": f"ambient {v:.2f} grey",
                   "colour": f"ambient {v:.2f} times the colour"}[kind]
        parts = [ambient, diffuse, f"specular {_triple(self.specular)}"]
        if float(self.specular.max()) > 0.0:
            h = self.shininess
            parts.append(f"h ≈ {h:.0f}" if h >= 10 else f"h ≈ {h:.2g}")
        return ", ".join(parts)

    def as_dict(self, colour: NDArray[np.float64]) -> dict[str, Any]:
        kind, v = self.ambient_kind(colour)
        return {"ambient": [float(x) for x in self.ambient], "ambient_kind": kind,
                "ambient_value": v, "diffuse": [float(x) for x in self.diffuse],
                "specular": [float(x) for x in self.specular],
                "shininess": float(self.shininess), "rms": self.rms,
                "max_abs": self.max_abs, "pixels": self.pixels,
                "model": self.describe(colour)}


def _triple(v: NDArray[np.float64]) -> str:
    def one(x: float) -> str:
        return f"{x:.2f}" if x <= 100 else "> 100"  # a coefficient past any shader's: the fit's

    if float(v.max() - v.min()) <= 0.01:
        return one(float(v.mean()))
    return "(" + ", ".join(one(float(x)) for x in v) + ")"


def _nnls_normal(ata: NDArray[np.float64], atb: NDArray[np.float64],
                 btb: float) -> tuple[NDArray[np.float64], float]:
    """Non-negative least squares from the normal equations (AᵀA, Aᵀb, bᵀb) of at most
    three columns: the best non-negative solution over every subset of the columns (exact
    for so few). Returns the solution and its squared residual."""
    n = len(atb)
    best, best_err = np.zeros(n), btb
    for k in range(1, n + 1):
        for cols in itertools.combinations(range(n), k):
            c = list(cols)
            sub = ata[np.ix_(c, c)]
            try:
                x = np.linalg.solve(sub, atb[c])
            except np.linalg.LinAlgError:
                continue
            if (x < 0).any():
                continue
            err = btb - float(x @ atb[c])  # at the least-squares optimum of these columns
            if err < best_err:
                best_err = err
                best = np.zeros(n)
                best[c] = x
    return best, best_err


def fit(student: NDArray[np.uint8], covered: NDArray[np.bool_],
        diffuse: NDArray[np.float32], specular_base: NDArray[np.float32]) -> Fit:
    """Fit ``student : (H, W, 3) uint8`` over ``covered`` with the reference's float
    ``diffuse : (H, W, 3)`` (its diffuse term at strength 1, 0–1) and ``specular_base :
    (H, W)`` (the specular base where the light falls, 0–1). Saturated student pixels are
    left out (the store clamped them), and so are the pixels no light reaches when any is
    lit: there the image is one constant, rounded to a level once for all of them (0.1 is
    25.5 levels, stored as 26), an error that does not average out and, over most of the
    pixels, would pull the ambient and through it the diffuse and the specular; where the
    light falls the rounding varies from pixel to pixel and averages out. The residual
    covers every covered pixel, the unlit ones included."""
    st = student.astype(np.float64)
    mask = covered & (st.max(axis=2) < SATURATED)
    reached = (diffuse.max(axis=2) > 0.0) | (specular_base > 0.0)
    if (mask & reached).any():
        mask &= reached
    idx = np.flatnonzero(mask)
    y = st.reshape(-1, 3)[idx] / 255.0
    dif = diffuse.reshape(-1, 3)[idx].astype(np.float64)
    sb = np.clip(specular_base.reshape(-1)[idx].astype(np.float64), 0.0, 1.0)
    n = float(len(idx))
    lit = sb > 0.0
    sb_lit = sb[lit]
    # the normal equations' parts that do not depend on h, per channel
    sum_d, dd = dif.sum(axis=0), (dif * dif).sum(axis=0)
    sum_y, dy, yy = y.sum(axis=0), (dif * y).sum(axis=0), (y * y).sum(axis=0)
    dif_lit, y_lit = dif[lit], y[lit]

    def solve(h: float) -> tuple[float, list[NDArray[np.float64]]]:
        sh = sb_lit ** h
        s1, ss = float(sh.sum()), float(sh @ sh)
        sd, sy = sh @ dif_lit, sh @ y_lit
        total, coefs = 0.0, []
        for c in range(3):
            ata = np.array([[n, sum_d[c], s1], [sum_d[c], dd[c], sd[c]], [s1, sd[c], ss]])
            atb = np.array([sum_y[c], dy[c], sy[c]])
            x, err = _nnls_normal(ata, atb, float(yy[c]))
            total += err
            coefs.append(x)
        return total, coefs

    # golden-section search over log2(h); the error is unimodal in h for one highlight
    lo, hi = H_RANGE
    g = (math.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f1, f2 = solve(2.0**x1)[0], solve(2.0**x2)[0]
    for _ in range(H_STEPS):
        if f1 <= f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - g * (hi - lo)
            f1 = solve(2.0**x1)[0]
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + g * (hi - lo)
            f2 = solve(2.0**x2)[0]
    h = 2.0 ** ((lo + hi) / 2.0)
    _, coefs = solve(h)
    k = np.array([c[0] for c in coefs])
    d = np.array([c[1] for c in coefs])
    s = np.array([c[2] for c in coefs])
    if float(s.max()) <= 1e-6:
        h = 0.0  # no highlight: no shininess to speak of
    model = (k[None, None, :] + d[None, None, :] * diffuse
             + s[None, None, :] * (np.clip(specular_base, 0.0, 1.0) ** max(h, 1e-9))[..., None])
    residual = np.where(covered[..., None], st - np.clip(model, 0.0, 1.0) * 255.0, 0.0)
    fitted = residual.reshape(-1, 3)[idx]
    rms = float(np.sqrt((fitted**2).mean())) if idx.size else 0.0
    max_abs = float(np.abs(fitted).max()) if idx.size else 0.0
    return Fit(k, d, s, float(h), residual.astype(np.float32), rms, max_abs, int(idx.size))
