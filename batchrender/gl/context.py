"""The one place that creates OpenGL contexts: headless EGL, OpenGL 3.3 core or newer."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..errors import ContextUnavailable

if TYPE_CHECKING:
    import moderngl

PACKAGES_HINT = (
    "install Debian's libegl1 and libgl1-mesa-dri (apt-get install libegl1 libgl1-mesa-dri), "
    "which provide EGL and Mesa's llvmpipe software OpenGL"
)


@dataclass(frozen=True)
class GLInfo:
    """What the context can do; the report records it with every frame."""

    renderer: str
    version: str
    max_samples: int  #: GL_MAX_SAMPLES (llvmpipe: 4)
    max_size: int  #: largest frame side: min(GL_MAX_RENDERBUFFER_SIZE, GL_MAX_VIEWPORT_DIMS)

    def as_dict(self) -> dict[str, object]:
        return {"renderer": self.renderer, "version": self.version,
                "max_samples": self.max_samples, "max_size": self.max_size}


def create_context() -> moderngl.Context:
    """A standalone EGL context (no window, no display server), or :class:`ContextUnavailable`
    with one line saying what is missing and which packages provide it."""
    try:
        import moderngl
    except ImportError as e:  # pragma: no cover - a broken install
        raise ContextUnavailable(f"moderngl is not importable ({e}); pip install moderngl") \
            from None
    try:
        ctx = moderngl.create_context(standalone=True, backend="egl",  # type: ignore[arg-type]
                                      require=330)
    except Exception as e:  # glcontext raises plain Exceptions with the loader's message
        reason = " ".join(str(e).split()) or type(e).__name__
        raise ContextUnavailable(
            f"no headless OpenGL 3.3 context through EGL ({reason}); {PACKAGES_HINT}"
        ) from None
    if ctx.version_code < 330:
        ver = ctx.info.get("GL_VERSION", "?")
        ctx.release()
        raise ContextUnavailable(f"OpenGL 3.3 core is needed, the driver offers {ver}; "
                                 f"{PACKAGES_HINT}")
    return ctx


def info(ctx: moderngl.Context) -> GLInfo:
    i = ctx.info
    vp = i.get("GL_MAX_VIEWPORT_DIMS", (16384, 16384))
    return GLInfo(
        renderer=str(i.get("GL_RENDERER", "?")),
        version=str(i.get("GL_VERSION", "?")),
        max_samples=int(ctx.max_samples),
        max_size=int(min(i.get("GL_MAX_RENDERBUFFER_SIZE", 16384), *vp)),
    )
