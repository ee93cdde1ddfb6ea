"""Binding by introspection: every active input of a linked program — attributes, uniforms,
struct and array members, uniform-block members — and what feeds it. The driver's inputs
come from :mod:`.introspection`, the canonical inputs and the words for them from
:mod:`.names`, the conversions into each input's type from :mod:`.writers`; here are the
rules that join them, the binding table and its later changes (the grader's experiment).

A program's inputs are read from the driver (moderngl's members; the members of uniform
blocks, with their offsets and strides, through ``glGetActiveUniformsiv``) and each is bound
to a canonical input (the keys of :data:`batchrender.glsl.DEFAULT_ALIASES`), to a product
of them (:data:`VP`, :data:`MVP`, :data:`MV`, computed per camera or per draw by the
renderer) or to :data:`ONE`, by the first rule that gives an input its type can hold:

1. **alias**: the name is one the alias table lists (the rubric's, then the built-in one:
   :class:`~batchrender.gl.resources.Gpu` merges them), exactly as written;
2. **name**: the name normalised — case, underscores, the prefixes ``u_ m_ a_ in_`` and a
   camel-case ``u``/``m``/``a`` (``uModel``), a trailing ``Matrix``/``Mat`` — is a known
   word for an input (``model_matrix``, ``transform``, ``u_ViewProj``, ``MVP``, ``viewPos``);
3. **role**: what the name and type say together — a member of a struct or block that is a
   light (``u_Lights[1].Pos`` is light 1's position, ``.Color`` its colour,
   ``.constant``/``.linear``/``.quadratic`` its attenuation), a light count
   (``u_LightCount``, ``numLights``), an intensity scalar (``lightIntensity`` = 1), a
   camera position (``u_CameraPos``, ``eye``).

Attributes: alias, then name (``a_Pos``, ``in_position``, ``a_Normal``), then location 0
(position) and 1 (normal).

Every write is converted to the input's own type: ``int``/``bool``/``uint`` as 32-bit
integers (``int shininess`` = 40, not a float's bits), floats as float32; a scalar into a
vector is broadcast (``vec4`` → ``(x, x, x, 1)``), a ``vec3`` into a ``vec4`` gets
``w = 1`` (a colour's alpha, a point's w), a ``mat4`` into a ``mat3`` is its upper-left
block, a ``mat3`` into a ``mat4`` is embedded (GLSL's constructors). An input of the
canonical input's own type gets the bytes unchanged (the built-in shaders' case). The
binding table (:class:`Row`, :func:`binding_rows`) says for every active input what feeds
it; :func:`unfed` names those nothing feeds (they stay 0).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import moderngl
import numpy as np

from .introspection import (
    ActiveInput,
    BlockInfo,
    _shape_name,
    compatible,
    introspect,
)
from .names import (
    _CAM,
    _PART,
    ATTRIBUTES,
    EXTRA_ATTRIBUTE,
    INITIALIZER,
    LIGHT_INPUTS,
    LIGHT_MEMBERS,
    MV,
    MVP,
    NAMES,
    ONE,
    PADDING,
    PRODUCTS,
    SOURCES,
    VP,
    Feed,
    _light_member,
    _name_inputs,
    _role_inputs,
    normalise,
)
from .writers import BlockData, ConstantWriter, Writer, _conversion_note


@dataclass(frozen=True)
class Row:
    """One row of the binding table: an active input and what feeds it (``fed_by`` None:
    nothing, it stays 0; ``note`` says why, or how the value is converted)."""

    input: str
    kind: str
    type: str
    array: int
    block: str | None
    fed_by: str | None
    rule: str | None
    note: str = ""
    label: str = field(default="", compare=False)

    def as_dict(self) -> dict[str, Any]:
        return {"input": self.input, "kind": self.kind, "type": self.type, "array": self.array,
                "block": self.block, "fed_by": self.fed_by, "rule": self.rule,
                "note": self.note}

    @property
    def message(self) -> str:
        """For an unfed input: ``u_Foo (vec3) was left at 0: no input matches``."""
        return f"{self.label or self.input} was left at 0: {self.note or 'no input matches'}"


def _split(inp: ActiveInput) -> list[tuple[str, int | None]]:
    """``u_Lights[1].Pos`` → ``[("u_Lights", 1), ("Pos", None)]``."""
    return [(m.group(1), int(m.group(2)) if m.group(2) else None)
            for m in _PART.finditer(inp.name)]


def _a(noun: str) -> str:
    return ("an " if noun[:1] in "aeiou" else "a ") + noun


def _is_light(word: str) -> bool:
    n = normalise(word)
    return "light" in n or "lamp" in n


def _choose(inp: ActiveInput, rule: str, inputs: Iterable[str], element: int | None = None,
            component: int | None = None) -> tuple[Feed | None, str | None]:
    """The first of ``inputs`` the input's type can hold; else (None, why not)."""
    shape = inp.shape
    refused = None
    for source in inputs:
        feed = Feed(source, rule, element, component)
        if shape is not None and compatible(feed.shape, shape):
            return feed, None
        refused = refused or feed
    if refused is None:
        return None, None
    return None, (f"its name says {refused.label} ({_a(_shape_name(refused.shape))}), which "
                  f"{_a(inp.type)} cannot hold")


def feed_for(inp: ActiveInput, aliases: Mapping[str, Sequence[str]]) -> tuple[Feed | None, str]:
    """The feed of one uniform (or block member) by the rules of the module docstring, or
    (None, why not)."""
    parts = _split(inp)
    if inp.block is not None and len(parts) > 1 and parts[0][0] == inp.block:
        parts = parts[1:]  # "Block.member": GL's name for a member of an instance-named block
    if not parts:
        return None, "no input matches"
    leaf = parts[-1][0]
    why: str | None = None
    if len(parts) > 1 or (inp.block is not None and _is_light(inp.block)):
        base, index = parts[-2] if len(parts) > 1 else (inp.block or "", None)
        # a member of a struct inside a light (pointLights[0].attenuation.constant): the light
        outer = next((p for p in reversed(parts[:-2]) if _is_light(p[0])), None)
        if not _is_light(base) and outer is not None:
            base, index = outer
        if _is_light(base):  # a member of a light: which property, of which light
            options = LIGHT_MEMBERS.get(normalise(leaf), ()) or _light_member(leaf)
            shape = inp.shape
            for source, comp in options:
                element = (index or 0) if source in LIGHT_INPUTS else None
                member = Feed(source, "role", element, comp)
                if shape is not None and compatible(member.shape, shape):
                    return member, ""
            if options:
                return None, f"a light's {leaf}, which {_a(inp.type)} cannot hold"
            # not a property of a light: by its own name below (a "Lighting" block's view)
        if (re.search(r"cam|eye|viewer", normalise(base))
                and normalise(leaf) in ("pos", "position", "location", "eye", "origin")):
            camera, _ = _choose(inp, "role", (_CAM,))  # a camera struct's position
            if camera is not None:
                return camera, ""
    # a plain uniform, or a member of a struct or block that is not a light: by its own name
    alias = [c for c, names in aliases.items()
             if c not in ATTRIBUTES and c in SOURCES and leaf in names]
    for rule, inputs in (("alias", alias), ("name", _name_inputs(leaf)),
                         ("role", _role_inputs(leaf))):
        feed, no = _choose(inp, rule, inputs)
        if feed is not None:
            return feed, ""
        why = why or no
    return None, why or "no input matches"


def attribute_roles(attrs: Sequence[ActiveInput], aliases: Mapping[str, Sequence[str]]
                    ) -> tuple[str | None, str | None, dict[str, str]]:
    """``(position, normal, rule by attribute name)``: by the alias table's ``position`` and
    ``normal`` lists, then normalised names, then locations 0 and 1."""
    names = [a.name for a in attrs]
    rules: dict[str, str] = {}
    words = {"position": {"position", "pos", "vertex", "vertexposition", "vertexpos", "vert",
                          "vertpos", "p", "positions", "vertices", "point", "coord",
                          "coords", "xyz", "objectposition", "modelposition", "localposition"},
             "normal": {"normal", "norm", "nrm", "n", "normals", "vertexnormal", "vertnormal",
                        "objectnormal", "modelnormal", "localnormal", "nor"}}
    found: dict[str, str | None] = {}
    for role in ATTRIBUTES:
        taken = set(found.values())
        hit = next((n for n in aliases.get(role, ()) if n in names and n not in taken), None)
        rule = "alias"
        if hit is None:
            hit = next((n for n in names if n not in taken
                        and normalise(n, attribute=True) in words[role]), None)
            rule = "name"
        if hit is not None:
            rules[hit] = rule
        found[role] = hit
    by_loc = {a.location: a.name for a in attrs
              if a.shape is not None and a.shape[0] == "f" and a.shape[2] in (3, 4)}
    pos, nrm = found["position"], found["normal"]
    if pos is None and by_loc.get(0) is not None and by_loc[0] != nrm:
        pos = by_loc[0]
        rules[pos] = "location"
    if nrm is None and by_loc.get(1) is not None and by_loc[1] != pos:
        nrm = by_loc[1]
        rules[nrm] = "location"
    return pos, nrm, rules


@dataclass
class Binding:
    """A program's binding: the table, the writers per source, the blocks' buffers, and the
    canonical inputs the program reads (directly, inside a product, or as a member)."""

    rows: tuple[Row, ...]
    writers: dict[str, tuple[Writer, ...]]
    blocks: tuple[BlockData, ...]
    reads: frozenset[str]
    attributes: tuple[str | None, str | None]
    #: canonical input → the whole uniform it feeds by name (the first; for checks)
    uniforms: dict[str, moderngl.Uniform]
    #: every uniform and block member by name: what a later feed writes into
    slots: dict[str, Slot] = field(default_factory=dict)


@dataclass(frozen=True)
class Slot:
    """An active uniform or block member and where its bytes go; ``initial``: a uniform's
    bytes as linked (its GLSL initializer, else zeros)."""

    input: ActiveInput
    uniform: moderngl.Uniform | None
    block: BlockData | None
    initial: bytes = b""


def bind(ctx: moderngl.Context, glo: moderngl.Program,
         aliases: Mapping[str, Sequence[str]]) -> Binding:
    """Introspect ``glo`` and bind every active input (the context current)."""
    inputs, block_infos = introspect(glo)
    attrs = [a for a in inputs if a.kind == "attribute"]
    pos, nrm, attr_rules = attribute_roles(attrs, aliases)
    rows: list[Row] = []
    for a in attrs:
        role = "position" if a.name == pos else "normal" if a.name == nrm else None
        if role is None:  # uv, tangent, colour: GL's current value, the same for every vertex
            rows.append(Row(a.name, a.kind, a.type, a.array, None, EXTRA_ATTRIBUTE, "constant",
                            "no vertex data of this kind: every vertex gets (0, 0, 0, 1)",
                            a.label))
            continue
        rows.append(Row(a.name, a.kind, a.type, a.array, None, role, attr_rules.get(a.name),
                        "", a.label))
    writers: dict[str, list[Writer]] = {}
    slots: dict[str, Slot] = {}
    uniforms: dict[tuple[int, str], moderngl.Uniform] = {}
    blocks: list[BlockData] = []
    rule_rank = {"alias": 0, "name": 1, "role": 2}

    def add(inp: ActiveInput, uniform: moderngl.Uniform | None,
            block: BlockData | None) -> None:
        feed, why = feed_for(inp, aliases)
        initial = uniform.read() if uniform is not None else b""
        slots[inp.name] = Slot(inp, uniform, block, initial)
        if feed is None:
            if initial.strip(b"\0") and inp.shape is not None:  # the GLSL initializer stays
                rows.append(Row(inp.name, inp.kind, inp.type, inp.array, inp.block,
                                INITIALIZER, "initializer",
                                f"= {_format_value(uniform, inp)}", inp.label))
                return
            rows.append(Row(inp.name, inp.kind, inp.type, inp.array, inp.block, None, None,
                            why, inp.label))
            return
        shape = inp.shape
        assert shape is not None
        w = Writer(inp, feed, uniform, block)
        writers.setdefault(feed.source, []).append(w)
        rows.append(Row(inp.name, inp.kind, inp.type, inp.array, inp.block, feed.label,
                        feed.rule, _conversion_note(feed.shape, shape), inp.label))
        if (uniform is not None and feed.element is None and feed.component is None
                and feed.source in SOURCES and feed.source not in PRODUCTS
                and feed.source != ONE):
            key = (rule_rank[feed.rule], feed.source)
            uniforms.setdefault(key, uniform)

    for inp in inputs:
        if inp.kind == "uniform":
            u = glo[inp.name] if inp.name in glo else glo[inp.name + "[0]"]
            assert isinstance(u, moderngl.Uniform)
            add(inp, u, None)
    for k, info in enumerate(block_infos):
        if not info.known:
            rows.append(Row(info.name, "uniform block", "block", 1, info.name, None, None,
                            "its members could not be read from the driver",
                            f"uniform block {info.name}"))
            continue
        data = BlockData(ctx, glo, info, k)
        blocks.append(data)
        for member in info.members:
            add(member, None, data)
    for w in writers.pop(ONE, []):
        w.write(np.float32(1.0).tobytes())
    reads = {s for s in writers for s in (PRODUCTS.get(s) or (s,))}
    reads |= {r for r in ("position", "normal") if (pos, nrm)[ATTRIBUTES.index(r)]}
    by_source: dict[str, moderngl.Uniform] = {}
    for (_, source), u in sorted(uniforms.items(), key=lambda kv: kv[0][0]):
        by_source.setdefault(source, u)
    return Binding(tuple(rows), {k: tuple(v) for k, v in writers.items()}, tuple(blocks),
                   frozenset(reads), (pos, nrm), by_source, slots)


def _format_value(uniform: moderngl.Uniform | None, inp: ActiveInput) -> str:
    """An input's value as the driver holds it: ``(0.3, 0.3, 1)``, ``2``."""
    if uniform is None or inp.shape is None:
        return "?"
    kind = inp.shape[0]
    vals = np.frombuffer(uniform.read(), np.float32 if kind == "f" else
                         np.uint32 if kind == "u" else np.int32)
    text = [f"{float(v):.4g}" for v in vals[:16]]
    return text[0] if len(text) == 1 else "(" + ", ".join(text) + ")"


# ---- for the grader -----------------------------------------------------------------------
class HasBinding(Protocol):
    @property
    def binding(self) -> Sequence[Row]: ...


def binding_rows(program: HasBinding) -> list[dict[str, Any]]:
    """The binding table as JSON-ready rows: ``input``, ``kind`` (attribute, uniform, block
    member), GLSL ``type``, ``array`` size, ``block``, ``fed_by`` (a canonical input, a
    product such as ``projectionMatrix·viewMatrix``, ``constant 1``, or None), ``rule``
    (alias, name, role, location) and ``note`` (a conversion, or why it is unfed)."""
    return [r.as_dict() for r in program.binding]


def unfed(program: HasBinding) -> list[str]:
    """One message per active input nothing feeds:
    ``u_Foo (vec3) was left at 0: no input matches``."""
    return [r.message for r in program.binding if r.fed_by is None]


__all__ = ["ATTRIBUTES", "EXTRA_ATTRIBUTE", "INITIALIZER", "LIGHT_INPUTS", "LIGHT_MEMBERS",
           "MV", "MVP", "NAMES", "ONE", "PADDING", "PRODUCTS", "SOURCES", "VP", "ActiveInput",
           "Binding", "BlockData", "BlockInfo", "ConstantWriter", "Feed", "Row", "Slot",
           "Writer", "bind", "binding_rows", "compatible", "feed_for", "introspect",
           "normalise", "unfed"]
