"""GPU resources, cached on the one context: programs, vertex buffers, framebuffers.

Scenes and meshes never hold GL handles; they are keys here. Each program is compiled once
per context, each mesh uploaded once, framebuffers kept per (kind, size, samples) with a
small LRU so a batch of many sizes does not hoard memory.

Depth: where the context allows (OpenGL 4.5, or ARB_clip_control with direct state
access), depth is "reversed Z" — ``glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE)``, a
float32 depth buffer cleared to 0, ``GL_GREATER`` and
:func:`~batchrender.transforms.perspective_reversed_z` — so two surfaces 1 % apart keep
their order from near = 1e-4 to far = 1e6 (a 24-bit ``1 - near/distance`` depth loses
them from about 20 units on: bench/hard_cases.py). Otherwise the standard 24-bit depth.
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
    "lightCount": ("lightCount",),  # int: lights in use (the all-effects program's loop bound)
    "specularModel": ("specularModel",),  # int: 0 none, 1 phong, 2 blinn (SPECULAR == 3)
    "unlitMaterial": ("unlitMaterial",),  # int: 1 for a constant material (all-effects)
}

GL_LOWER_LEFT = 0x8CA1
GL_ZERO_TO_ONE = 0x935F
GL_NEGATIVE_ONE_TO_ONE = 0x935E
GL_CLIP_DEPTH_MODE = 0x935D
GL_DEPTH_COMPONENT32F = 0x8CAC


class _DepthControl:
    """The two GL 4.5 entry points reversed Z needs and moderngl does not wrap —
    ``glClipControl`` and ``glNamedRenderbufferStorageMultisample`` — loaded through
    ``eglGetProcAddress`` (the context is EGL's, :mod:`batchrender.gl`). They act on the
    context current on this thread, which is the one context of this process."""

    def __init__(self, ctx: moderngl.Context) -> None:
        import ctypes
        import ctypes.util

        exts = ctx.extensions
        if ctx.version_code < 450 and not {"GL_ARB_clip_control",
                                           "GL_ARB_direct_state_access"} <= exts:
            raise OSError("needs OpenGL 4.5 or GL_ARB_clip_control + direct state access")
        egl = ctypes.CDLL(ctypes.util.find_library("EGL") or "libEGL.so.1")
        get = egl.eglGetProcAddress
        get.restype, get.argtypes = ctypes.c_void_p, [ctypes.c_char_p]
        u, i = ctypes.c_uint, ctypes.c_int

        def load(name: str, *args: Any) -> Any:
            addr = get(name.encode())
            if not addr:
                raise OSError(f"{name} is not available")
            return ctypes.CFUNCTYPE(None, *args)(addr)

        self._clip_control = load("glClipControl", u, u)
        self._storage = load("glNamedRenderbufferStorageMultisample", u, i, u, i, i)
        self._get_integer = load("glGetIntegerv", u, ctypes.POINTER(i))
        self._int = i

    def set(self, reversed_z: bool) -> bool:
        """Clip depth [0, 1] (reversed Z) or OpenGL's default [-1, 1]; True when the driver
        reports the mode asked for."""
        import ctypes

        want = GL_ZERO_TO_ONE if reversed_z else GL_NEGATIVE_ONE_TO_ONE
        self._clip_control(GL_LOWER_LEFT, want)
        mode = self._int(0)
        self._get_integer(GL_CLIP_DEPTH_MODE, ctypes.byref(mode))
        return mode.value == want

    def float_depth(self, rb: moderngl.Renderbuffer, width: int, height: int,
                    samples: int) -> None:
        """Re-specify a depth renderbuffer's storage as 32-bit float (same size, samples)."""
        self._storage(int(rb.glo), samples, GL_DEPTH_COMPONENT32F, width, height)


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


_FLOAT_SIZES = {"f": 4, "i": 4, "I": 4, "d": 8, "?": 4}


def _uniform_bytes(u: moderngl.Uniform) -> int:
    # dimension: components per element (mat4 = 16); array_length: elements
    return int(u.dimension) * 4 * max(int(u.array_length), 1)


class Gpu:
    """Everything GL for one context. Create one per process (or worker) and reuse it."""

    FRAMEBUFFERS_KEPT = 6

    def __init__(self, ctx: moderngl.Context | None = None,
                 aliases: dict[str, tuple[str, ...]] | None = None,
                 reversed_z: bool | None = None) -> None:
        """``reversed_z``: None = whenever the context supports it (see the module
        docstring); False = the standard 24-bit depth (benchmarks and tests compare)."""
        self.ctx = ctx or gl.create_context()
        self.activate()  # a context passed in may not be the current one
        self.info = gl.info(self.ctx)
        try:
            self._control: _DepthControl | None = _DepthControl(self.ctx)
        except OSError:
            self._control = None
        #: near → depth 1, far → 0 in a float32 buffer; the renderer clears and tests to match
        self.reversed_z = (reversed_z is not False and self._control is not None
                           and self._control.set(True))
        if reversed_z and not self.reversed_z:
            raise ValueError("this context cannot do reversed Z (no glClipControl)")
        self.depth_format = ("float32, reversed Z" if self.reversed_z
                             else "24-bit fixed point, standard")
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
        # attributes by location (0 position, 1 normal); by name first when the alias table
        # lists "position"/"normal" (the grader's, for shaders without layout qualifiers)
        present = set(attrs.values())
        pos = next((n for n in self.aliases.get("position", ()) if n in present), None)
        nrm = next((n for n in self.aliases.get("normal", ()) if n in present and n != pos), None)
        pos = pos if pos is not None else (attrs.get(0) if attrs.get(0) != nrm else None)
        nrm = nrm if nrm is not None else (attrs.get(1) if attrs.get(1) != pos else None)
        unknown = sorted(loc for loc, n in attrs.items() if n not in (pos, nrm))
        if unknown:
            raise ShaderError(f"{spec.vertex}: inputs at locations {unknown}; only 0 (position) "
                              "and 1 (normal) are provided")
        uniforms = {}
        for canonical, names in self.aliases.items():
            if canonical in ("position", "normal"):
                continue  # attributes, bound above
            found = next((n for n in names if n in uniforms_by_name), None)
            if found is not None:
                uniforms[canonical] = uniforms_by_name[found]
        self.compiled.append(spec.label + (f" ({fragment_override})" if fragment_override else ""))
        return Program(spec, glo, (pos, nrm), uniforms, (vs, fs))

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
    def begin_pass(self, fbo: moderngl.Framebuffer,
                   rgba: tuple[float, float, float, float]) -> None:
        """Bind ``fbo``, clear it to ``rgba`` and the far depth, and set this Gpu's depth
        mode (clip control, test) — every pass, since another Gpu may share the context."""
        ctx = self.ctx
        if self._control is not None:
            self._control.set(self.reversed_z)
        fbo.use()
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = ">" if self.reversed_z else "<"
        fbo.clear(color=rgba, depth=0.0 if self.reversed_z else 1.0)

    def framebuffer(self, kind: str, width: int, height: int,
                    samples: int = 0) -> moderngl.Framebuffer:
        """``kind``: ``"color"`` (RGBA8 + depth, optionally multisampled), ``"float"`` (RGBA
        float32 + depth: the shader's output before 8-bit rounding, for tests) or ``"id"``
        (one float channel + depth, never multisampled). The depth buffer is float32 with
        reversed Z, else 24-bit. Cached; least recently used released."""
        key = (kind, width, height, samples)
        hit = self._fbos.get(key)
        if hit is not None:
            self._fbos.move_to_end(key)
            return hit[0]
        ctx = self.ctx
        if kind == "color":
            color = ctx.renderbuffer((width, height), 4, samples=samples)
        elif kind == "float":
            color = ctx.renderbuffer((width, height), 4, samples=samples, dtype="f4")
        elif kind == "id":
            color = ctx.renderbuffer((width, height), 1, dtype="f4")
        else:
            raise ValueError(kind)
        depth = ctx.depth_renderbuffer((width, height), samples=samples)
        if self.reversed_z and self._control is not None:
            self._control.float_depth(depth, width, height, samples)
        fbo = ctx.framebuffer(color_attachments=[color], depth_attachment=depth)
        self._fbos[key] = (fbo, [color, depth])
        while len(self._fbos) > self.FRAMEBUFFERS_KEPT:
            _, (old, parts) = self._fbos.popitem(last=False)
            self._unbind(old)
            old.release()
            for p in parts:
                p.release()
        return fbo

    def _unbind(self, fbo: moderngl.Framebuffer) -> None:
        """Bind the default framebuffer (0) instead of ``fbo`` before it is released:
        moderngl re-binds the last bound framebuffer after creating one, which would be
        GL_INVALID_OPERATION on a deleted name."""
        if self.ctx.fbo is fbo:
            self.ctx.detect_framebuffer(0).use()

    def activate(self) -> None:
        """Make this context current. Every entry point that issues GL calls does this first:
        with several contexts in one process (tests, an embedding program), whichever was
        made last is current, and GL calls would silently go to — or release names in — it."""
        self.ctx.__enter__()  # type: ignore[no-untyped-call]  # eglMakeCurrent, never exited

    def release(self) -> None:
        """Release every resource and the context."""
        self.activate()
        self.release_resources()
        self.ctx.release()

    def release_resources(self) -> None:
        """Release programs, buffers and framebuffers, keeping the context (shared)."""
        for vao in self._vaos.values():
            vao.release()
        for vbo in self._vbos.values():
            vbo.release()
        for fbo, parts in self._fbos.values():
            self._unbind(fbo)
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


def f32(*values: Any) -> bytes:
    """Numbers or arrays → packed float32 bytes (row order as given)."""
    return np.asarray(values if len(values) != 1 else values[0], dtype=np.float32).tobytes()


def i32(*values: Any) -> bytes:
    """Integers → packed int32 bytes, for ``int`` uniforms."""
    return np.asarray(values if len(values) != 1 else values[0], dtype=np.int32).tobytes()
