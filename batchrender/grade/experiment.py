"""Binding by experiment: the inputs of a student's program that the name rules leave unfed
or unsure, each fed in turn the candidates its type allows on the lecture's probe; the feed
under which the lecture's model explains the student's image best is kept, and the binding
table says so with its evidence (docs/grading.md, "Binding by experiment").

The probe is the rubric's first match probe (the four spheres around the light, its own
material: every term on), rendered small (:data:`SIZE`). A feed's score is what the fitted
lecture model (:mod:`.fit`) leaves unexplained — the bodies' pixels off by more than
:data:`PIXEL` levels, and those covered in only one of the student's and the reference's
images — plus a tenth of how far the fitted coefficients are from the probe's material
(either ambient reading, a white or a tinted highlight): so an ambient strength fed the
ambient explains as well as one fed 1 but is nearer the material. One pass over the open
inputs, each tried with the others at their choice so far, at most :data:`MAX_RENDERS`
renders per program.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..gl.binding import (
    LIGHT_INPUTS,
    MV,
    MVP,
    ONE,
    PRODUCTS,
    SOURCES,
    VP,
    ConstantWriter,
    Feed,
    Row,
)
from ..gl.programs import Program
from . import fit, probes

SIZE = "320x240"  #: the experiment's renders (at 160x120 the highlight's fit is 10 % off)
PIXEL = 16  #: levels: a pixel the model misses by more is unexplained
MAX_RENDERS = 60  #: per program, the first render (the names' feeds) included
RULE = "experiment"
ABSENT = 0.5  #: a term of the probe's material the fit finds absent: its cost in the score
#: sources never tried: the renderer's own bookkeeping
_NOT_TRIED = {"objectId", "specularModel", "unlitMaterial", "lightCount"}
_ELEMENT = re.compile(r"\[(\d+)\]")
_COLOURISH = re.compile(r"col|amb|diff|spec|rgb|tint|albedo|intens|strength")


@dataclass(frozen=True)
class Candidate:
    """One feed to try: a canonical source (``source``; a light's by its element), a
    constant ``value``, or neither: the input as linked (its initializer, else 0)."""

    label: str
    source: str | None = None
    value: tuple[float, ...] | None = None


AS_LINKED = Candidate("as declared")


@dataclass
class Open:
    """Inputs decided together: one uniform, or the same member of every element of an
    array of structs (``lights[i].type``)."""

    key: str
    names: list[str]
    elements: list[int | None]
    current: Candidate
    candidates: list[Candidate]
    why: str
    tried: dict[str, float] = field(default_factory=dict)
    choice: Candidate | None = None


@dataclass
class Outcome:
    """What the experiment decided for one program: every open input's choice and the
    scores behind it (for the report), and the score of the final binding."""

    decided: list[Open]
    score: float
    renders: int
    skipped: list[str]

    def as_dict(self) -> dict[str, Any]:
        return {"decided": {o.key: {"fed_by": o.choice.label if o.choice else None,
                                    "why": o.why, "scores": o.tried} for o in self.decided},
                "score": self.score, "renders": self.renders, "not_tried": self.skipped}


def _candidates(shape: tuple[str, int, int]) -> list[Candidate]:
    kind, cols, rows = shape
    if cols > 1:
        return [Candidate(s, s) for s in ("modelMatrix", "viewMatrix", "projectionMatrix",
                                          VP, MVP, MV, "normalMatrix")]
    if rows == 1:
        if kind == "b":
            return [Candidate("true", value=(1.0,))]
        if kind in "iu":  # a count, an enum's values, an int shininess
            return [*(Candidate(f"{v}", value=(float(v),)) for v in (1, 2, 3)),
                    Candidate("materialShininess", "materialShininess")]
        return [Candidate("1", value=(1.0,)),
                *(Candidate(s, s) for s in ("materialAmbient", "materialDiffuse",
                                            "materialSpecular", "materialShininess"))]
    if kind != "f":
        return []
    return [Candidate(f"{s}[0]" if s in LIGHT_INPUTS else s, s)
            for s in ("lightPosition", "lightColor", "cameraPosition", "materialColor",
                      "lightAttenuation", "materialAmbient")] + [
        Candidate("(1, 1, 1)", value=(1.0, 1.0, 1.0))]


def open_inputs(program: Program) -> list[Open]:
    """The program's inputs to decide by experiment: unfed ones of a type something can feed,
    and unsure ones (a scalar broadcast into a vector: ``ambientColor`` fed the ambient
    strength), grouped by array pattern."""
    groups: dict[str, Open] = {}
    fed = {r.fed_by for r in program.binding}
    for r in program.binding:
        if r.kind not in ("uniform", "block member") or r.input not in program.slots:
            continue
        slot = program.slots[r.input]
        shape = slot.input.shape
        if shape is None:
            continue
        # a scalar broadcast into a vector (ambientColor fed the ambient strength); a
        # product whose factors the shader also takes (a model matrix called MVP)
        unsure = r.rule != RULE and r.fed_by is not None and (
            ("broadcast" in r.note and shape[2] > 1)
            or (r.fed_by in PRODUCTS and bool(fed & set(PRODUCTS[r.fed_by]))))
        if r.fed_by is not None and not unsure:
            continue
        cands = _candidates(shape)
        if _COLOURISH.search(r.input.lower()):  # a colour or strength is no point's position
            cands = [c for c in cands if c.source not in ("lightPosition", "cameraPosition")]
        if not cands:
            continue
        key = _ELEMENT.sub("[i]", r.input)
        m = _ELEMENT.search(r.input)
        element = int(m.group(1)) if m and (slot.input.array == 1) else None
        if key not in groups:
            current = (Candidate(r.fed_by, _source_of(r.fed_by)) if unsure and r.fed_by
                       else AS_LINKED)
            rest = [c for c in cands if c.label != current.label
                    and (current.source is None or c.source != current.source)]
            why = (f"unsure: {r.fed_by} ({r.note})" if unsure else
                   f"unfed: {r.note or 'no input matches'}")
            groups[key] = Open(key, [], [], current, [current, *rest]
                               if current is not AS_LINKED else [AS_LINKED, *rest], why)
        groups[key].names.append(r.input)
        groups[key].elements.append(element)
    return list(groups.values())


def _source_of(label: str) -> str | None:
    base = label.split("[", 1)[0].split(".", 1)[0]
    return base if base in SOURCES else None


def _feeds(program: Program, o: Open, c: Candidate) -> list[Feed | ConstantWriter | None]:
    """Each of ``o``'s inputs' feed for candidate ``c``: a light's source by its element; a
    material source or constant into the first element only (the lights beyond the probe's
    one stay 0, as an app leaves them)."""
    out: list[Feed | ConstantWriter | None] = []
    for name, element in zip(o.names, o.elements, strict=True):
        first = element in (None, 0)
        if c.source is not None and c.source in LIGHT_INPUTS:
            out.append(Feed(c.source, RULE, element or 0))
        elif c.source is not None and c.source != ONE:
            out.append(Feed(c.source, RULE) if first else None)
        elif c.value is not None and (first or _is_int(program, name)):
            # an enum's value goes to every light (an unused one then is the same kind, with
            # no colour); other constants to the first only
            slot = program.slots[name]
            out.append(ConstantWriter(slot.input, slot.uniform, slot.block, c.value))
        else:
            out.append(None)
    return out


def _is_int(program: Program, name: str) -> bool:
    shape = program.slots[name].input.shape
    return shape is not None and shape[0] in "iu" and shape[1:] == (1, 1)


def _apply(programs: Sequence[Program], o: Open, c: Candidate, note: str = "") -> None:
    for p in programs:
        names = [n for n in o.names if n in p.slots]
        if not names:
            continue
        sub = replace(o, names=names, elements=[o.elements[o.names.index(n)] for n in names])
        label = c.label if c is not AS_LINKED else "0 (as declared)"

        def row(r: Row, label: str = label) -> Row:
            return replace(r, fed_by=label, rule=RULE, note=note)

        p.feed(names, _feeds(p, sub, c), row)


def expected(materials: dict[str, Any]) -> dict[str, float]:
    """The probe material's coefficients (a probe's first material, as the rubric has it)."""
    m: dict[str, Any] = next(iter(materials.values()), {})
    return {"ambient": float(m.get("ambient", 0.1)), "diffuse": float(m.get("diffuse", 1.0)),
            "specular": float(m.get("specular", 1.0)),
            "shininess": float(m.get("shininess", 40.0))}


def distance(f: fit.Fit, colour: NDArray[np.float64], want: dict[str, float]) -> float:
    """How far the fitted coefficients are from the probe's material: either ambient reading
    (grey or times the colour), the diffuse strength, a white or a tinted highlight, the
    shininess (log₂, a fifth per octave); a term the fit finds absent costs its whole
    strength."""
    col = np.asarray(colour, np.float64)
    ka, kd, ks = want["ambient"], want["diffuse"], want["specular"]
    amb = min(float(np.abs(f.ambient - ka * col).sum()), float(np.abs(f.ambient - ka).sum()))
    dif = float(np.abs(f.diffuse - kd).sum())
    spe = min(float(np.abs(f.specular - ks).sum()), float(np.abs(f.specular - ks * col).sum()))
    h = (abs(math.log2(max(f.shininess, 1.0) / want["shininess"])) / 5.0
         if float(f.specular.max()) > 0.02 else 1.0)
    return amb + dif + spe + h


def settle(programs: Sequence[Program], render: Callable[[], probes.Shot],
           bases: probes.Bases, covered_ref: NDArray[np.bool_], want: dict[str, float]
           ) -> Outcome | None:
    """Decide the open inputs of ``programs[0]`` (the others: the same vertex stage's, e.g.
    the id pass's, fed alike) by experiment: ``render`` draws the probe with the student's
    program as fed now; ``bases``, ``covered_ref`` and ``want`` are the reference's."""
    opens = open_inputs(programs[0])
    if not opens:
        return None
    renders = 0

    def score() -> float:
        nonlocal renders
        renders += 1
        return _score(render(), bases, covered_ref, want)

    best = score()
    skipped: list[str] = []
    # switches first (a bool, an enum): they gate what the others can show; a second pass
    # for the inputs no candidate changed anything for the first time (behind a switch)
    order = sorted(opens, key=lambda o: len(o.candidates))
    passes: list[list[Open]] = [order, []]
    for k, todo in enumerate(passes):
        for o in todo:
            if renders + len(o.candidates) - 1 > MAX_RENDERS:
                if o.choice is None:
                    skipped.append(o.key)
                continue
            current = o.choice or o.current
            o.tried = {current.label: best}
            choice = current
            for c in o.candidates:
                if c.label == current.label:
                    continue
                _apply(programs, o, c)
                s = score()
                o.tried[c.label] = s
                if s < best - 1e-4:
                    best, choice = s, c
            o.choice = choice
            _apply(programs, o, choice)
            if k == 0 and max(o.tried.values()) - min(o.tried.values()) <= 1e-4:
                passes[1].append(o)  # inert so far
    for o in opens:
        if o.choice is None:
            continue
        choice = o.choice
        runner = min((v for k, v in o.tried.items() if k != choice.label), default=None)
        other = next((k for k, v in o.tried.items() if v == runner and k != choice.label), "")
        note = (f"by experiment: score {o.tried[choice.label]:.3f} fed {choice.label}"
                + (f", {runner:.3f} fed {other}" if runner is not None else "")
                + " (what the lecture's model leaves unexplained + 0.1 × its distance from "
                "the probe's material + 0.5 per absent term)")
        _apply(programs, o, choice, note)
    return Outcome(opens, best, renders, skipped)


def _score(shot: probes.Shot, bases: probes.Bases, covered_ref: NDArray[np.bool_],
           want: dict[str, float]) -> float:
    f = fit.fit(shot.rgb, shot.covered, bases.diffuse, bases.specular)
    off = shot.covered & (np.abs(f.residual).max(axis=2) > PIXEL)
    n = max(int(covered_ref.sum()), 1)
    unexplained = (int(off.sum()) + int((shot.covered ^ covered_ref).sum())) / n
    absent = sum(float(v.max()) <= 0.005 for v, w in ((f.ambient, want["ambient"]),
                 (f.diffuse, want["diffuse"]), (f.specular, want["specular"])) if w > 0)
    return unexplained + 0.1 * distance(f, bases.colour, want) + ABSENT * absent

