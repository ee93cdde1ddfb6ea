"""GPU resources, cached on the one context: programs, vertex buffers, framebuffers.

Scenes and meshes never hold GL handles; they are keys here. Each program is compiled once
per context, each mesh uploaded once, framebuffers kept per (kind, size, samples) with a
small LRU so a batch of many sizes does not hoard memory.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any

import moderngl
import numpy as np

from . import gl
from .errors import ShaderError
from .meshes import MeshData
from .shaders import ProgramSpec, Source, compile_error, expand, shader_dir

#: Canonical uniform → the names a course shader may use for it (first found wins).
DEFAULT_ALIASES: dict[str, tuple[str, ...]] = {
    "modelMatrix": ("modelMatrix", "model", "uModel"),
    "viewMatrix": ("viewMatrix", "view", "uView"),
    "projectionMatrix": ("projectionMatrix", "projectMatrix", "projection", "uProjection"),
    "normalMatrix": ("normalMatrix", "uNormalMatrix"),
    "cameraPosition": ("cameraPosition", "viewPosition", "eyePosition", "cameraPos", "viewPos",
                       "eyePos"),
    "lightPosition": ("lightPosition", "lightPos"),
    "lightColor": ("lightColor", "lightColour"),
    "lightAttenuation": ("lightAttenuation",),
    "materialColor": ("materialColor", "objectColor", "color"),
    "materialAmbient": ("materialAmbient", "ambientStrength", "ambient"),
    "materialDiffuse": ("materialDiffuse", "diffuseStrength", "diffuse"),
    "materialSpecular": ("materialSpecular", "specularStrength", "specular"),
    "materialShininess": ("materialShininess", "shininess"),
    "objectId": ("objectId",),
}


@dataclass(eq=False)
class Program:
    """A linked program and how to feed it: the attribute names at locations 0 and 1, and
    the uniform name each canonical input maps to (absent ones are simply not set)."""

    spec: ProgramSpec
    glo: moderngl.Program
    attributes: tuple[str | None, str | None]
    uniforms: dict[str, moderngl.Uniform]
    sources: tuple[Source, ...] = field(default=())

    def set(self, canonical: str, data: bytes) -> None:
        """Write ``data`` (float32 bytes) to the uniform, truncated to its declared size."""
        u = self.uniforms.get(canonical)
        if u is not None:
            nbytes = _uniform_bytes(u)
            u.write(data[:nbytes] if len(data) > nbytes else data)

    def has(self, canonical: str) -> bool:
        return canonical in self.uniforms


_FLOAT_SIZES = {"f": 4, "i": 4, "I": 4, "d": 8, "?": 4}


def _uniform_bytes(u: moderngl.Uniform) -> int:
    # dimension: components per element (mat4 = 16); array_length: elements
    return int(u.dimension) * 4 * max(int(u.array_length), 1)


class Gpu:
    """Everything GL for one context. Create one per process (or worker) and reuse it."""

    FRAMEBUFFERS_KEPT = 6

    def __init__(self, ctx: moderngl.Context | None = None,
                 aliases: dict[str, tuple[str, ...]] | None = None) -> None:
        self.ctx = ctx or gl.create_context()
        self.info = gl.info(self.ctx)
        self.aliases = aliases or DEFAULT_ALIASES
        self._programs: dict[tuple[ProgramSpec, str], Program | ShaderError] = {}
        self._vbos: dict[str, moderngl.Buffer] = {}
        self._vaos: dict[tuple[str, int], moderngl.VertexArray] = {}
        self._fbos: OrderedDict[tuple[Any, ...], tuple[moderngl.Framebuffer, list[Any]]] = (
            OrderedDict())
        self.compiled: list[str] = []  #: labels of programs compiled, in order (for the report)

    # ---- programs ---------------------------------------------------------------------------
    def program(self, spec: ProgramSpec, fragment_override: str | None = None) -> Program:
        """The linked program for ``spec`` (compiled once; a failure is cached and re-raised).

        ``fragment_override`` names a built-in fragment shader (``"id.frag"``) to pair with
        the spec's vertex shader — the id pass uses each material's own vertex shader.
        """
        key = (spec, fragment_override or "")
        hit = self._programs.get(key)
        if hit is None:
            try:
                hit = self._build(spec, fragment_override)
            except ShaderError as e:
                hit = e
            self._programs[key] = hit
        if isinstance(hit, ShaderError):
            raise hit
        return hit

    def _build(self, spec: ProgramSpec, fragment_override: str | None) -> Program:
        root = spec.root or spec.vertex.parent
        vs = expand(spec.vertex, spec.defines, root)
        frag = shader_dir() / fragment_override if fragment_override else spec.fragment
        fs = expand(frag, spec.defines, shader_dir() if fragment_override else root)
        try:
            glo = self.ctx.program(vertex_shader=vs.text, fragment_shader=fs.text)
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
        unknown = sorted(loc for loc in attrs if loc not in (0, 1))
        if unknown:
            raise ShaderError(f"{spec.vertex}: inputs at locations {unknown}; only 0 (position) "
                              "and 1 (normal) are provided")
        uniforms = {}
        for canonical, names in self.aliases.items():
            found = next((n for n in names if n in uniforms_by_name), None)
            if found is not None:
                uniforms[canonical] = uniforms_by_name[found]
        self.compiled.append(spec.label + (f" ({fragment_override})" if fragment_override else ""))
        return Program(spec, glo, (attrs.get(0), attrs.get(1)), uniforms, (vs, fs))

    # ---- meshes -----------------------------------------------------------------------------
    def vertex_array(self, mesh: MeshData, program: Program) -> moderngl.VertexArray:
        """The VAO for this mesh in this program; the vertex buffer is shared by all programs."""
        key = (mesh.key, id(program))
        vao = self._vaos.get(key)
        if vao is None:
            vbo = self._vbos.get(mesh.key)
            if vbo is None:
                vbo = self._vbos[mesh.key] = self.ctx.buffer(mesh.vertices.tobytes())
            pos, nrm = program.attributes
            if pos is None:
                raise ShaderError(f"{program.spec.vertex}: no input at location 0 (position)")
            fmt, names = ("3f 3f", [pos, nrm]) if nrm else ("3f 12x", [pos])
            vao = self.ctx.vertex_array(program.glo, [(vbo, fmt, *names)])
            self._vaos[key] = vao
        return vao

    # ---- framebuffers -----------------------------------------------------------------------
    def framebuffer(self, kind: str, width: int, height: int,
                    samples: int = 0) -> moderngl.Framebuffer:
        """``kind``: ``"color"`` (RGBA8 + depth, optionally multisampled) or ``"id"`` (one
        float channel + depth, never multisampled). Cached; least recently used released."""
        key = (kind, width, height, samples)
        hit = self._fbos.get(key)
        if hit is not None:
            self._fbos.move_to_end(key)
            return hit[0]
        ctx = self.ctx
        if kind == "color":
            color = ctx.renderbuffer((width, height), 4, samples=samples)
        elif kind == "id":
            color = ctx.renderbuffer((width, height), 1, dtype="f4")
        else:
            raise ValueError(kind)
        depth = ctx.depth_renderbuffer((width, height), samples=samples)
        fbo = ctx.framebuffer(color_attachments=[color], depth_attachment=depth)
        self._fbos[key] = (fbo, [color, depth])
        while len(self._fbos) > self.FRAMEBUFFERS_KEPT:
            _, (old, parts) = self._fbos.popitem(last=False)
            old.release()
            for p in parts:
                p.release()
        return fbo

    def release(self) -> None:
        for vao in self._vaos.values():
            vao.release()
        for vbo in self._vbos.values():
            vbo.release()
        for fbo, parts in self._fbos.values():
            fbo.release()
            for p in parts:
                p.release()
        for p in self._programs.values():
            if isinstance(p, Program):
                p.glo.release()
        self._vaos.clear()
        self._vbos.clear()
        self._fbos.clear()
        self._programs.clear()
        self.ctx.release()


def f32(*values: Any) -> bytes:
    """Numbers or arrays → packed float32 bytes (row order as given)."""
    return np.asarray(values if len(values) != 1 else values[0], dtype=np.float32).tobytes()
