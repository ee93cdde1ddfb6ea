"""A linked GL program and how to feed it: built from a :class:`~batchrender.glsl.ProgramSpec`,
its attributes and uniforms bound to canonical inputs through an alias table."""

from __future__ import annotations

from dataclasses import dataclass, field

import moderngl

from ..errors import ShaderError
from ..glsl import ProgramSpec, Source, compile_error, expand, shader_dir


@dataclass(eq=False)
class Program:
    """A linked program and how to feed it: the attribute names at locations 0 and 1, and
    the uniform name each canonical input maps to (absent ones are simply not set)."""

    spec: ProgramSpec
    glo: moderngl.Program
    attributes: tuple[str | None, str | None]
    uniforms: dict[str, moderngl.Uniform]
    sources: tuple[Source, ...] = field(default=())
    #: whose scene uniforms (lights, camera) the program holds now: programs are shared by
    #: every scene using the variant, so a renderer re-uploads when it is not the owner
    owner: object | None = field(default=None, repr=False)

    def set(self, canonical: str, data: bytes) -> None:
        """Write ``data`` (float32 or int32 bytes) to the uniform, truncated to its declared
        size, or zero-padded when an array holds more elements than given."""
        u = self.uniforms.get(canonical)
        if u is not None:
            nbytes = _uniform_bytes(u)
            u.write(data[:nbytes] if len(data) > nbytes else data.ljust(nbytes, b"\0"))

    def has(self, canonical: str) -> bool:
        return canonical in self.uniforms


def _uniform_bytes(u: moderngl.Uniform) -> int:
    # dimension: components per element (mat4 = 16); array_length: elements
    return int(u.dimension) * 4 * max(int(u.array_length), 1)


def build_program(ctx: moderngl.Context, spec: ProgramSpec, fragment_override: str | None,
                  aliases: dict[str, tuple[str, ...]]) -> Program:
    """Compile and link ``spec`` on ``ctx`` (``fragment_override``: a built-in fragment
    shader, such as ``"id.frag"``, paired with the spec's vertex shader) and bind its
    attributes and uniforms to canonical inputs by ``aliases``. A compile or link error is a
    :class:`ShaderError` at the shader's own file and line."""
    root = spec.root or spec.vertex.parent
    vs = expand(spec.vertex, spec.defines, root)
    frag = shader_dir() / fragment_override if fragment_override else spec.fragment
    fs = expand(frag, spec.defines, shader_dir() if fragment_override else root)
    try:
        # every program can write gl_Position to a feedback buffer (the resolution check)
        glo = ctx.program(vertex_shader=vs.text, fragment_shader=fs.text,
                          varyings=("gl_Position",))
    except moderngl.Error as e:
        msg = str(e)
        stage_src = vs if "vertex_shader" in msg else fs if "fragment_shader" in msg else None
        stage = "linking" if "Linker" in msg else "compiling"
        raise compile_error(stage, msg, stage_src, spec) from None
    attrs: dict[int, str] = {}
    uniforms_by_name: dict[str, moderngl.Uniform] = {}
    for name in glo:
        member = glo[name]
        if isinstance(member, moderngl.Attribute):
            attrs[int(member.location)] = name
        elif isinstance(member, moderngl.Uniform):
            uniforms_by_name[name.removesuffix("[0]")] = member
    # attributes by location (0 position, 1 normal); by name first when the alias table
    # lists "position"/"normal" (the grader's, for shaders without layout qualifiers)
    present = set(attrs.values())
    pos = next((n for n in aliases.get("position", ()) if n in present), None)
    nrm = next((n for n in aliases.get("normal", ()) if n in present and n != pos), None)
    pos = pos if pos is not None else (attrs.get(0) if attrs.get(0) != nrm else None)
    nrm = nrm if nrm is not None else (attrs.get(1) if attrs.get(1) != pos else None)
    unknown = sorted(loc for loc, n in attrs.items() if n not in (pos, nrm))
    if unknown:
        raise ShaderError(f"{spec.vertex}: inputs at locations {unknown}; only 0 (position) "
                          "and 1 (normal) are provided")
    uniforms = {}
    for canonical, names in aliases.items():
        if canonical in ("position", "normal"):
            continue  # attributes, bound above
        found = next((n for n in names if n in uniforms_by_name), None)
        if found is not None:
            uniforms[canonical] = uniforms_by_name[found]
    return Program(spec, glo, (pos, nrm), uniforms, (vs, fs))
