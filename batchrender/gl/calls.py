"""The OpenGL 4.5 entry points moderngl does not wrap, loaded through EGL.

Reversed-Z depth needs ``glClipControl`` and float32 depth renderbuffers
(``glNamedRenderbufferStorageMultisample``); an MSAA resolve of the colour alone needs
``glBlitNamedFramebuffer``. Why reversed Z: docs/architecture.md.
"""

from __future__ import annotations

import moderngl

from .entry_points import gl_function

GL_LOWER_LEFT = 0x8CA1
GL_ZERO_TO_ONE = 0x935F
GL_NEGATIVE_ONE_TO_ONE = 0x935E
GL_CLIP_DEPTH_MODE = 0x935D
GL_DEPTH_COMPONENT32F = 0x8CAC
GL_COLOR_BUFFER_BIT = 0x4000
GL_NEAREST = 0x2600
GL_COLOR = 0x1800
GL_COLOR_ATTACHMENT0 = 0x8CE0


class DirectCalls:
    """The GL 4.5 entry points moderngl does not wrap — for reversed Z ``glClipControl`` and
    ``glNamedRenderbufferStorageMultisample``; ``glBlitNamedFramebuffer`` for an MSAA resolve
    of the colour alone — loaded through ``eglGetProcAddress`` (the context is EGL's,
    :mod:`batchrender.gl.context`). They act on the context current on this thread, which is the
    one context of this process."""

    def __init__(self, ctx: moderngl.Context) -> None:
        import ctypes

        exts = ctx.extensions
        if ctx.version_code < 450 and not {"GL_ARB_clip_control",
                                           "GL_ARB_direct_state_access"} <= exts:
            raise OSError("needs OpenGL 4.5 or GL_ARB_clip_control + direct state access")
        u, i = ctypes.c_uint, ctypes.c_int
        load = gl_function

        self._clip_control = load("glClipControl", u, u)
        self._storage = load("glNamedRenderbufferStorageMultisample", u, i, u, i, i)
        self._get_integer = load("glGetIntegerv", u, ctypes.POINTER(i))
        self._blit = load("glBlitNamedFramebuffer", u, u, i, i, i, i, i, i, i, i, u, u)
        self._read_buffer = load("glNamedFramebufferReadBuffer", u, u)
        self._clear_int = load("glClearNamedFramebufferiv", u, u, i, ctypes.POINTER(i))
        self._minus_one = (i * 4)(-1, -1, -1, -1)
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

    def resolve_color(self, dst: moderngl.Framebuffer, src: moderngl.Framebuffer,
                      width: int, height: int) -> None:
        """Resolve ``src``'s samples into ``dst``: the colour only (moderngl's
        ``copy_framebuffer`` resolves the depth too, which a frame never reads)."""
        self._blit(int(src.glo), int(dst.glo), 0, 0, width, height, 0, 0, width, height,
                   GL_COLOR_BUFFER_BIT, GL_NEAREST)

    def resolve_attachment(self, dst: moderngl.Framebuffer, src: moderngl.Framebuffer,
                           attachment: int, width: int, height: int) -> None:
        """Resolve ``src``'s colour ``attachment`` into ``dst``'s first: for an integer
        attachment GL takes one sample's value per pixel (no average)."""
        self._read_buffer(int(src.glo), GL_COLOR_ATTACHMENT0 + attachment)
        self._blit(int(src.glo), int(dst.glo), 0, 0, width, height, 0, 0, width, height,
                   GL_COLOR_BUFFER_BIT, GL_NEAREST)
        self._read_buffer(int(src.glo), GL_COLOR_ATTACHMENT0)

    def clear_int(self, fbo: moderngl.Framebuffer, attachment: int) -> None:
        """Clear an integer colour attachment to -1 (glClear's float colour is undefined on
        an integer buffer)."""
        self._clear_int(int(fbo.glo), GL_COLOR, attachment, self._minus_one)


GL_TRANSFORM_FEEDBACK_BUFFER = 0x8C8E
GL_TRIANGLES = 0x0004
GL_VIEWPORT = 0x0BA2


class FeedbackCalls:
    """Transform feedback (OpenGL 3.0) around a draw moderngl makes no room for: the draw
    that writes the colour also writes every vertex's ``gl_Position`` into a buffer, and
    the viewport that draw used is read back (the resolution check measures both:
    docs/resolution-check.md). moderngl binds the program on every render, which GL refuses
    while feedback is active, so the draw itself is made here."""

    def __init__(self) -> None:
        import ctypes

        load = gl_function
        u, i = ctypes.c_uint, ctypes.c_int
        self._use = load("glUseProgram", u)
        self._bind_vao = load("glBindVertexArray", u)
        self._range = load("glBindBufferRange", u, u, u, ctypes.c_ssize_t, ctypes.c_ssize_t)
        self._begin = load("glBeginTransformFeedback", u)
        self._end = load("glEndTransformFeedback")
        self._draw = load("glDrawArrays", u, i, i)
        self._get_float = load("glGetFloatv", u, ctypes.POINTER(ctypes.c_float))
        self._viewport = (ctypes.c_float * 4)()

    def draw(self, program: moderngl.Program, vao: moderngl.VertexArray, vertices: int,
             into: moderngl.Buffer, offset: int) -> tuple[float, float, float, float]:
        """Draw ``vertices`` vertices of ``vao`` as triangles with ``program``, capturing
        ``gl_Position`` (4 float32 each) into ``into`` at byte ``offset``; returns the
        viewport (x, y, width, height) the draw used."""
        self._use(int(program.glo))
        self._bind_vao(int(vao.glo))
        self._range(GL_TRANSFORM_FEEDBACK_BUFFER, 0, int(into.glo), offset, vertices * 16)
        self._begin(GL_TRIANGLES)
        self._draw(GL_TRIANGLES, 0, vertices)
        self._end()
        self._range(GL_TRANSFORM_FEEDBACK_BUFFER, 0, 0, 0, 0)
        self._get_float(GL_VIEWPORT, self._viewport)
        x, y, w, h = self._viewport
        return (float(x), float(y), float(w), float(h))
