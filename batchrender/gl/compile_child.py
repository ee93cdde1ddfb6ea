"""The compile-check's child process (``python -m batchrender.gl.compile_child MiB``): confines
itself (address space, no core file, no rasteriser threads), then for each request — one
JSON line on stdin with a vertex and a fragment source — compiles, links and draws the
program once into a 4×4 framebuffer and answers one JSON line on stdout. llvmpipe generates
a variant's machine code at its first draw, so compiling alone would not reach LLVM. A
driver crash or an allocation failure ends the process; the parent (:mod:`.compile_check`)
reads that from the exit status and the stderr it captured."""

from __future__ import annotations

import json
import os
import resource
import struct
import sys
from typing import Any

#: answers besides 0 (compiled, linked and drawn), and the exit status of a MemoryError
COMPILE_ERROR, NO_CONTEXT, OUT_OF_MEMORY = 3, 4, 5
#: the child's CPU seconds over its life (RLIMIT_CPU)
CPU_S = 300


def confine(memory_mb: int) -> None:
    """Before the driver loads: the address-space limit, no core file, and llvmpipe's
    rasteriser in the calling thread (a 4×4 draw needs no threads; each would map a stack)."""
    limit = memory_mb << 20
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    # CPU over its life: a child its parent left (killed mid-check) cannot spin on for ever;
    # a live one is replaced long before (CHECKS_PER_CHILD), or a check times out first
    hard = resource.getrlimit(resource.RLIMIT_CPU)[1]
    cpu = CPU_S if hard == resource.RLIM_INFINITY else min(CPU_S, hard)
    resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    os.environ["LP_NUM_THREADS"] = "0"


class Checker:
    """One context for the process's life; each program released after its draw."""

    def __init__(self) -> None:
        from .context import create_context

        self.ctx = ctx = create_context()
        # a triangle covering the frame, position then normal: with the uniforms all zero
        # the vertex shader may collapse it, but the draw builds both stages' code regardless
        self.tri = ctx.buffer(b"".join(struct.pack("6f", x, y, 0.5, 0.0, 0.0, 1.0)
                                       for x, y in ((-1, -1), (3, -1), (-1, 3))))
        self.fbo = ctx.framebuffer(color_attachments=[ctx.renderbuffer((4, 4), 4)],
                                   depth_attachment=ctx.depth_renderbuffer((4, 4)))

    def check(self, vertex: str, fragment: str) -> tuple[int, str]:
        """Compile, link and draw once: (0 or COMPILE_ERROR, the driver's message)."""
        import moderngl

        ctx = self.ctx
        try:
            prog = ctx.program(vertex_shader=vertex, fragment_shader=fragment,
                               varyings=("gl_Position",))
        except moderngl.Error as e:
            return COMPILE_ERROR, str(e)
        attrs = sorted((int(a.location), n) for n in prog
                       if isinstance(a := prog[n], moderngl.Attribute))
        content: list[Any] = [(self.tri, "3f 12x" if loc == 0 else "12x 3f", name)
                              for loc, name in attrs if loc in (0, 1)]
        try:
            vao = ctx.vertex_array(prog, content)
        except moderngl.Error:  # an input of another type (ivec3, say): draw with none bound
            vao = ctx.vertex_array(prog, [])
        self.fbo.use()
        self.fbo.clear()
        vao.render(moderngl.TRIANGLES, vertices=3)
        self.fbo.read()  # the draw has run (llvmpipe rasterises at the flush)
        vao.release()
        prog.release()
        return 0, ""


def main(argv: list[str]) -> int:
    from ..errors import ContextUnavailable

    confine(int(argv[0]))
    checker: Checker | None = None
    for line in sys.stdin:
        req = json.loads(line)
        try:
            if checker is None:
                checker = Checker()
            status, message = checker.check(str(req["vertex"]), str(req["fragment"]))
        except ContextUnavailable as e:
            status, message = NO_CONTEXT, str(e)
        except MemoryError:
            return OUT_OF_MEMORY
        sys.stdout.write(json.dumps({"status": status, "message": message[:4000]}) + "\n")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    from .. import stop

    stop.unblock_into(ignore=True)  # started with them blocked: never a verdict on a Ctrl-C
    # os._exit: no teardown of a driver that may be in a bad state
    os._exit(main(sys.argv[1:]))
