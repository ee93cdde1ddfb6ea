"""A linked GL program and how to feed it: built from a :class:`~batchrender.glsl.ProgramSpec`,
its active inputs read from the driver and bound to canonical inputs (:mod:`.binding`: the
alias table, then normalised names, then roles by type)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import moderngl

from ..glsl import ProgramSpec, Source, compile_error, expand, shader_dir
from .binding import (
    ATTRIBUTES,
    MV,
    MVP,
    ONE,
    PRODUCTS,
    VP,
    BlockData,
    ConstantWriter,
    Feed,
    Row,
    Slot,
    Writer,
    bind,
    binding_rows,
    unfed,
)

__all__ = ["Program", "binding_rows", "build_program", "unfed"]


@dataclass(eq=False)
class Program:
    """A linked program and how to feed it: the attribute names of position and normal, the
    whole uniform each canonical input feeds by name (``uniforms``, for checks), and the
    binding table (``binding``: every active input and what feeds it; ``unfed``: the rows
    nothing feeds). :meth:`set` writes a canonical input (or a product: ``binding.VP``,
    ``MVP``, ``MV``) into every input it feeds, converted to each one's type."""

    spec: ProgramSpec
    glo: moderngl.Program
    attributes: tuple[str | None, str | None]
    uniforms: dict[str, moderngl.Uniform]
    sources: tuple[Source, ...] = field(default=())
    #: whose scene uniforms (lights, camera) the program holds now: programs are shared by
    #: every scene using the variant, so a renderer re-uploads when it is not the owner
    owner: object | None = field(default=None, repr=False)
    binding: tuple[Row, ...] = field(default=(), repr=False)
    writers: Mapping[str, tuple[_Writes, ...]] = field(default_factory=dict, repr=False)
    blocks: tuple[BlockData, ...] = field(default=(), repr=False)
    #: canonical inputs the program reads: directly, inside a product, or as a member
    reads: frozenset[str] = field(default=frozenset(), repr=False)
    #: every uniform and block member by name (what :meth:`feed` writes into)
    slots: Mapping[str, Slot] = field(default_factory=dict, repr=False)
    #: the products the renderer computes for this program: per camera (VP), per draw (MVP, MV)
    per_camera: bool = field(default=False, init=False, repr=False)
    per_draw: bool = field(default=False, init=False, repr=False)

    def __post_init__(self) -> None:
        if not self.writers and self.uniforms:  # built by hand: plain, same-type uniforms
            self.writers = {c: (_PlainWriter(u),) for c, u in self.uniforms.items()}
        if not self.reads:
            self.reads = frozenset(self.writers) | frozenset(self.uniforms)
        self.per_camera = VP in self.writers
        self.per_draw = MVP in self.writers or MV in self.writers

    def set(self, canonical: str, data: bytes) -> None:
        """Write ``data`` (float32 or int32 bytes, as the renderer packs the canonical input:
        ``binding.SOURCES``) into every input it feeds, as that input's type: truncated to
        its declared size, or zero-padded when an array holds more elements than given."""
        for w in self.writers.get(canonical, ()):
            w.write(data)

    def feed(self, names: Sequence[str], feeds: Sequence[Feed | ConstantWriter | None],
             row: Callable[[Row], Row]) -> None:
        """Feed the inputs ``names`` anew, each by its ``feeds`` entry: a source (a
        :class:`~.binding.Feed`, written by the renderer from now on), a constant (written
        now), or None (its bytes as linked: its initializer, else 0); ``row`` makes each
        one's new row of the binding table from its old one. Nothing else changes; the
        next render re-uploads (``owner`` forgotten)."""
        gone = {id(self.slots[n].input) for n in names}
        writers = {src: tuple(w for w in ws if id(getattr(w, "input", None)) not in gone)
                   for src, ws in self.writers.items()}
        for name, f in zip(names, feeds, strict=True):
            slot = self.slots[name]
            if isinstance(f, Feed):
                writers[f.source] = (*writers.get(f.source, ()),
                                     Writer(slot.input, f, slot.uniform, slot.block))
            elif isinstance(f, ConstantWriter):
                f.write()
            else:
                ConstantWriter(slot.input, slot.uniform, slot.block, None,
                               raw=slot.initial or None).write()
        if ONE in writers:
            for w in writers.pop(ONE):
                w.write(b"\0\0\x80?")  # float32 1.0
        self.writers = {k: v for k, v in writers.items() if v}
        self.reads = frozenset(s for src in self.writers for s in (PRODUCTS.get(src) or (src,))
                               ) | {r for r in ("position", "normal")
                                    if self.attributes[ATTRIBUTES.index(r)]}
        self.per_camera = VP in self.writers
        self.per_draw = MVP in self.writers or MV in self.writers
        wanted = set(names)
        self.binding = tuple(row(r) if r.input in wanted else r for r in self.binding)
        self.owner = None

    def has(self, canonical: str) -> bool:
        """Whether the program reads ``canonical`` (as itself, inside a combined matrix, or
        as a member of a struct, array or uniform block)."""
        return canonical in self.reads

    def flush(self) -> None:
        """Before a draw: upload the uniform blocks written since and bind each to its
        binding point (other programs use the same points). Nothing without blocks."""
        for b in self.blocks:
            b.bind()

    def release(self) -> None:
        """Release the GL program and its uniform blocks' buffers (the context current)."""
        for b in self.blocks:
            b.buffer.release()
        self.glo.release()

    @property
    def unfed(self) -> list[Row]:
        """The rows of active inputs nothing feeds (they stay 0)."""
        return [r for r in self.binding if r.fed_by is None]


class _Writes(Protocol):
    def write(self, data: bytes) -> None: ...


class _PlainWriter:
    """A uniform written as given (a Program built by hand, without a binding)."""

    def __init__(self, u: moderngl.Uniform) -> None:
        self.u = u

    def write(self, data: bytes) -> None:
        nbytes = _uniform_bytes(self.u)
        self.u.write(data[:nbytes] if len(data) > nbytes else data.ljust(nbytes, b"\0"))


def _uniform_bytes(u: moderngl.Uniform) -> int:
    # dimension: components per element (mat4 = 16); array_length: elements
    return int(u.dimension) * 4 * max(int(u.array_length), 1)


def build_program(ctx: moderngl.Context, spec: ProgramSpec, fragment_override: str | None,
                  aliases: dict[str, tuple[str, ...]],
                  check: Callable[[ProgramSpec, Source, Source], None] | None = None
                  ) -> Program:
    """Compile and link ``spec`` on ``ctx`` (``fragment_override``: a built-in fragment
    shader, such as ``"id.frag"``, paired with the spec's vertex shader) and bind its
    attributes and uniforms to canonical inputs by ``aliases``. A compile or link error is a
    :class:`ShaderError` at the shader's own file and line. ``check`` (the compile-check,
    :mod:`.compile_check`) sees the expanded sources first and may raise a ShaderError."""
    root = spec.root or spec.vertex.parent
    vs = expand(spec.vertex, spec.defines, root, stage="vertex")  # a #type file's section
    frag = shader_dir() / fragment_override if fragment_override else spec.fragment
    defines = spec.defines
    if fragment_override == "id.frag" and spec.exact_sphere:
        # the analytic sphere's id: its own fragment shader (the bound would cover the
        # whole cube), writing objectId where the ray hits
        frag, defines = spec.fragment, (*defines, ("EXACT_ID", 1))
    fs = expand(frag, defines, shader_dir() if fragment_override else root,
                stage="fragment")
    if check is not None:
        check(spec, vs, fs)
    try:
        # every program can write gl_Position to a feedback buffer (the resolution check)
        glo = ctx.program(vertex_shader=vs.text, fragment_shader=fs.text,
                          varyings=("gl_Position",))
    except moderngl.Error as e:
        msg = str(e)
        stage_src = vs if "vertex_shader" in msg else fs if "fragment_shader" in msg else None
        stage = "linking" if "Linker" in msg else "compiling"
        raise compile_error(stage, msg, stage_src, spec) from None
    b = bind(ctx, glo, aliases)
    pos, nrm = b.attributes
    # attributes beyond position and normal (uv, tangent, colour) get no buffer: GL's
    # current value, (0, 0, 0, 1) for every vertex; the binding table lists them
    return Program(spec, glo, (pos, nrm), b.uniforms, (vs, fs), binding=b.rows,
                   writers=b.writers, blocks=b.blocks, reads=b.reads, slots=b.slots)
