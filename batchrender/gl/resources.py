"""GPU resources, cached on the one context: programs, vertex buffers, framebuffers.

Scenes and meshes never hold GL handles; they are keys here. Each program is compiled once
per context, each mesh uploaded once; framebuffers (per kind, size, samples) and the numpy
readback buffers (per kind and shape) are kept in least-recently-used caches bounded by
count and bytes, large enough for a batch's working set (every size of a scene, MSAA and
the id pass included) so that a frame never allocates (a fresh buffer is faulted in page
by page during glReadPixels) and small enough that a long batch of many sizes keeps its
memory flat. :meth:`Gpu.trim` releases the programs and vertex buffers no live scene uses
beyond a bound (a batch of many submissions with their own shaders or meshes would
otherwise grow).

Depth: where the context allows (OpenGL 4.5, or ARB_clip_control with direct state
access), depth is "reversed Z" — ``glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE)``, a
float32 depth buffer cleared to 0, ``GL_GREATER`` and
:func:`~batchrender.transforms.perspective_reversed_z` — so surfaces 1 % apart keep their
order from near = 1e-4 to far = 1e6 (docs/architecture.md). Otherwise the standard 24-bit
depth.
"""

from __future__ import annotations

import ctypes
import weakref
from collections import OrderedDict
from typing import Any

import moderngl
import numpy as np

from ..errors import ShaderError
from ..glsl import DEFAULT_ALIASES, ProgramSpec
from ..meshes import MeshData
from . import context
from .calls import DirectCalls, FeedbackCalls
from .compile_check import CompileCheck
from .entry_points import gl_function
from .lru import LruCache
from .programs import Program, build_program


class Gpu:
    """Everything GL for one context. Create one per process (or worker) and reuse it."""

    #: framebuffers and readback buffers kept: enough for a scene at five sizes with MSAA
    #: and the id pass (15 framebuffers, 10 buffers)
    FRAMEBUFFERS_KEPT = 24
    FRAMEBUFFER_BYTES = 512 << 20
    BUFFERS_KEPT = 16
    BUFFER_BYTES = 256 << 20
    #: beyond those a live scene uses, :meth:`trim` keeps this many programs (the built-in
    #: variants are a few dozen; each submission's own shaders are more) and vertex buffers
    PROGRAMS_KEPT = 64
    #: the transform-feedback buffer's bound: 16 bytes a vertex, so 4 Mi vertices a frame
    MAX_CAPTURE_BYTES = 64 << 20
    MESHES_KEPT = 64
    MESH_BYTES_KEPT = 256 << 20

    def __init__(self, ctx: moderngl.Context | None = None,
                 aliases: dict[str, tuple[str, ...]] | None = None,
                 reversed_z: bool | None = None, compile_check: bool = True) -> None:
        """``reversed_z``: None = whenever the context supports it (see the module
        docstring); False = the standard 24-bit depth (benchmarks and tests compare).
        ``compile_check``: compile a program with shaders other than batchrender's own in a
        child process first (:mod:`.compile_check`); False: straight in this process."""
        self.ctx = ctx or context.create_context()
        self.activate()  # a context passed in may not be the current one
        self.info = context.info(self.ctx)
        try:
            self._control: DirectCalls | None = DirectCalls(self.ctx)
        except OSError:
            self._control = None
        try:  #: transform feedback for the resolution check (None: frames are not measured)
            self.feedback: FeedbackCalls | None = FeedbackCalls()
        except OSError:
            self.feedback = None
        self._capture: moderngl.Buffer | None = None
        #: near → depth 1, far → 0 in a float32 buffer; the renderer clears and tests to match
        self.reversed_z = (reversed_z is not False and self._control is not None
                           and self._control.set(True))
        if reversed_z and not self.reversed_z:
            raise ValueError("this context cannot do reversed Z (no glClipControl)")
        self.depth_format = ("float32, reversed Z" if self.reversed_z
                             else "24-bit fixed point, standard")
        self.aliases = aliases or DEFAULT_ALIASES
        self.compile_check: CompileCheck | None = CompileCheck() if compile_check else None
        #: in order of last use (least recent first), for :meth:`trim`
        self._programs: OrderedDict[tuple[ProgramSpec, str], Program | ShaderError] = (
            OrderedDict())
        self._vbos: OrderedDict[str, moderngl.Buffer] = OrderedDict()
        self._vaos: dict[tuple[str, int], moderngl.VertexArray] = {}
        self._fbos: LruCache[tuple[moderngl.Framebuffer, list[Any]]] = LruCache(
            self.FRAMEBUFFERS_KEPT, self.FRAMEBUFFER_BYTES, self._release_framebuffer)
        self._scratch: LruCache[np.ndarray[Any, Any]] = LruCache(
            self.BUFFERS_KEPT, self.BUFFER_BYTES, lambda _buf: None)
        self._renderers: weakref.WeakSet[Any] = weakref.WeakSet()
        self._positions: dict[int, tuple[tuple[float, float], ...]] = {}
        self.compiled: list[str] = []  #: labels of programs compiled, in order (for the report)

    def describe(self) -> dict[str, object]:
        """The context for the report: renderer, version, limits, and the depth mode (the
        same scene's frames can differ between the two modes where surfaces nearly touch)."""
        return {**self.info.as_dict(), "depth": self.depth_format}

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
        else:
            self._programs.move_to_end(key)
        if isinstance(hit, ShaderError):
            raise hit
        return hit

    def _build(self, spec: ProgramSpec, fragment_override: str | None) -> Program:
        self.activate()  # a caller may build before rendering (tests, the grader's probes)
        program = build_program(self.ctx, spec, fragment_override, self.aliases,
                                check=self.compile_check)
        self.compiled.append(spec.label + (f" ({fragment_override})" if fragment_override else ""))
        return program

    # ---- meshes -----------------------------------------------------------------------------
    def vertex_array(self, mesh: MeshData, program: Program) -> moderngl.VertexArray:
        """The VAO for this mesh in this program; the vertex buffer is shared by all programs."""
        key = (mesh.key, id(program))
        vao = self._vaos.get(key)
        if vao is None:
            vbo = self._vbos.get(mesh.key)
            if vbo is None:
                vbo = self._vbos[mesh.key] = self.ctx.buffer(mesh.vertices.tobytes())
            else:
                self._vbos.move_to_end(mesh.key)
            pos, nrm = program.attributes
            if pos is None:
                raise ShaderError(f"{program.spec.vertex}: no input at location 0 (position)")
            fmt, names = ("3f 3f", [pos, nrm]) if nrm else ("3f 12x", [pos])
            vao = self.ctx.vertex_array(program.glo, [(vbo, fmt, *names)])
            self._vaos[key] = vao
        return vao

    def register(self, renderer: Any) -> None:
        """A scene renderer on this context (it has ``bound_programs`` and ``mesh_keys``):
        :meth:`trim` never releases what it uses, until it is closed or collected."""
        self._renderers.add(renderer)

    def unregister(self, renderer: Any) -> None:
        self._renderers.discard(renderer)

    def trim(self) -> None:
        """Release what no registered renderer uses, beyond the bounds: programs beyond
        :attr:`PROGRAMS_KEPT` (least recently fetched first; a cached compile error counts
        as one), vertex buffers beyond :attr:`MESHES_KEPT` or :attr:`MESH_BYTES_KEPT`, with
        the vertex arrays that use either. A program or mesh needed again later is simply
        built again."""
        self.activate()
        live = list(self._renderers)
        live_programs = {id(p) for r in live for p in r.bound_programs}
        live_meshes = {k for r in live for k in r.mesh_keys}
        idle = [k for k, p in self._programs.items() if id(p) not in live_programs]
        for key in idle[:max(0, len(idle) - self.PROGRAMS_KEPT)]:
            p = self._programs.pop(key)
            if isinstance(p, Program):
                for vk in [vk for vk in self._vaos if vk[1] == id(p)]:
                    self._vaos.pop(vk).release()
                p.release()
                p.owner = None
        idle_meshes = [k for k in self._vbos if k not in live_meshes]
        kept, count = sum(self._vbos[k].size for k in idle_meshes), len(idle_meshes)
        for mesh_key in idle_meshes:
            if kept <= self.MESH_BYTES_KEPT and count <= self.MESHES_KEPT:
                break
            vbo = self._vbos.pop(mesh_key)
            kept, count = kept - vbo.size, count - 1
            for vk in [vk for vk in self._vaos if vk[0] == mesh_key]:
                self._vaos.pop(vk).release()
            vbo.release()

    @property
    def resources(self) -> dict[str, int]:
        """How many of each GL resource are alive, and the bytes the caches hold (tests)."""
        return {"programs": sum(isinstance(p, Program) for p in self._programs.values()),
                "vertex_buffers": len(self._vbos), "vertex_arrays": len(self._vaos),
                "framebuffers": len(self._fbos), "framebuffer_bytes": self._fbos.bytes,
                "buffers": len(self._scratch), "buffer_bytes": self._scratch.bytes}

    # ---- readback buffers -------------------------------------------------------------------
    def scratch(self, kind: str, shape: tuple[int, ...], dtype: Any) -> np.ndarray[Any, Any]:
        """A numpy buffer to read a frame back into, reused per (kind, shape, dtype) on this
        context: its contents are overwritten by the next frame of that kind and shape."""
        key = (kind, shape, np.dtype(dtype).str)
        buf = self._scratch.get(key)
        if buf is None:
            buf = np.empty(shape, dtype=dtype)
            self._scratch.put(key, buf, buf.nbytes)
        return buf

    def capture_buffer(self, nbytes: int) -> moderngl.Buffer:
        """The context's transform-feedback buffer, at least ``nbytes`` long (it grows to the
        largest frame's capture and stays; :data:`MAX_CAPTURE_BYTES` bounds it)."""
        buf = self._capture
        if buf is None or buf.size < nbytes:
            if buf is not None:
                buf.release()
            buf = self._capture = self.ctx.buffer(reserve=max(nbytes, 1 << 16))
        return buf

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
        (one 16-bit unsigned integer channel + depth, never multisampled). The depth buffer
        is float32 with reversed Z, else 24-bit. Cached; least recently used released."""
        key = (kind, width, height, samples)
        hit = self._fbos.get(key)
        if hit is not None:
            return hit[0]
        ctx = self.ctx
        #: bytes per colour sample
        texel = {"color": 4, "checked": 8, "float": 16, "id": 2, "bodies": 4}.get(kind)
        if texel is None:
            raise ValueError(kind)
        extra = []
        if kind == "bodies":  # an MSAA colour pass's body ids resolved: no depth
            color = ctx.renderbuffer((width, height), 1, dtype="i4")
            fbo = ctx.framebuffer(color_attachments=[color])
            self._fbos.put(key, (fbo, [color]), width * height * texel)
            return fbo
        if kind in ("color", "checked"):
            color = ctx.renderbuffer((width, height), 4, samples=samples)
            if kind == "checked":  # + each fragment's body (the check's pixel spots)
                extra = [ctx.renderbuffer((width, height), 1, samples=samples, dtype="i4")]
        elif kind == "float":
            color = ctx.renderbuffer((width, height), 4, samples=samples, dtype="f4")
        else:
            color = ctx.renderbuffer((width, height), 1, dtype="u2")
        depth = ctx.depth_renderbuffer((width, height), samples=samples)
        if self.reversed_z and self._control is not None:
            self._control.float_depth(depth, width, height, samples)
        fbo = ctx.framebuffer(color_attachments=[color, *extra], depth_attachment=depth)
        size = width * height * max(samples, 1) * (texel + 4)  # colour + depth per sample
        self._fbos.put(key, (fbo, [color, *extra, depth]), size)
        return fbo

    def sample_positions(self, samples: int) -> list[tuple[float, float]]:
        """Where this context puts the samples of a ``samples``-times multisampled pixel:
        (x right, y up) in [0, 1] each, in sample order (``GL_SAMPLE_POSITION``; for the
        benchmarks' and tests' references of a per-sample edge)."""
        self.activate()
        get = gl_function("glGetMultisamplefv", ctypes.c_uint, ctypes.c_uint,
                          ctypes.POINTER(ctypes.c_float))
        self.framebuffer("color", 8, 8, samples).use()
        pos = (ctypes.c_float * 2)()
        out = []
        for i in range(samples):
            get(0x8E50, i, pos)  # GL_SAMPLE_POSITION
            out.append((float(pos[0]), float(pos[1])))
        return out

    def resolve(self, dst: moderngl.Framebuffer, src: moderngl.Framebuffer) -> None:
        """Resolve the multisampled ``src`` into ``dst`` (same size): the colour alone where
        the context has ``glBlitNamedFramebuffer``, else moderngl's copy (colour + depth)."""
        if self._control is not None:
            self._control.resolve_color(dst, src, *src.size)
        else:
            self.ctx.copy_framebuffer(dst, src)

    @property
    def can_resolve_bodies(self) -> bool:
        """Whether a colour pass can carry its body ids (the GL 4.5 calls to clear and
        resolve an integer attachment)."""
        return self._control is not None

    def resolve_bodies(self, src: moderngl.Framebuffer) -> moderngl.Framebuffer:
        """A multisampled "checked" framebuffer's body ids, resolved (one sample's value per
        pixel) into a "bodies" framebuffer of its size."""
        w, h = src.size
        dst = self.framebuffer("bodies", w, h)
        if self._control is None:
            raise OSError("resolving an integer attachment needs glBlitNamedFramebuffer")
        self._control.resolve_attachment(dst, src, 1, w, h)
        return dst

    def clear_bodies(self, fbo: moderngl.Framebuffer) -> None:
        """A "checked" framebuffer's body ids to -1 (none)."""
        if self._control is None:
            raise OSError("clearing an integer attachment needs glClearNamedFramebufferiv")
        self._control.clear_int(fbo, 1)

    def sample_positions_cached(self, samples: int) -> tuple[tuple[float, float], ...]:
        """:meth:`sample_positions`, asked once per sample count."""
        hit = self._positions.get(samples)
        if hit is None:
            hit = self._positions[samples] = tuple(self.sample_positions(samples))
        return hit

    def _release_framebuffer(self, entry: tuple[moderngl.Framebuffer, list[Any]]) -> None:
        fbo, parts = entry
        self._unbind(fbo)
        fbo.release()
        for p in parts:
            p.release()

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
        self._fbos.clear()
        for p in self._programs.values():
            if isinstance(p, Program):
                p.release()
                p.owner = None
        self._vaos.clear()
        self._vbos.clear()
        self._programs.clear()
        self._scratch.clear()
        if self._capture is not None:
            self._capture.release()
            self._capture = None


def f32(*values: Any) -> bytes:
    """Numbers or arrays → packed float32 bytes (row order as given)."""
    return np.asarray(values if len(values) != 1 else values[0], dtype=np.float32).tobytes()


def i32(*values: Any) -> bytes:
    """Integers → packed int32 bytes, for ``int`` uniforms."""
    return np.asarray(values if len(values) != 1 else values[0], dtype=np.int32).tobytes()
