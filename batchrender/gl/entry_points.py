"""GL entry points moderngl does not wrap, looked up once each through
``eglGetProcAddress`` (every context here is EGL's: :mod:`batchrender.gl.context`). They act
on the context current on the calling thread."""

from __future__ import annotations

import ctypes
from functools import cache
from typing import Any


@cache
def _get_proc_address() -> Any:
    try:  # the usual soname first: find_library runs ldconfig in a subprocess
        egl = ctypes.CDLL("libEGL.so.1")
    except OSError:
        from ctypes.util import find_library  # imports subprocess: only when needed

        egl = ctypes.CDLL(find_library("EGL") or "libEGL.so.1")
    get = egl.eglGetProcAddress
    get.restype, get.argtypes = ctypes.c_void_p, [ctypes.c_char_p]
    return get


@cache
def gl_function(name: str, *argtypes: Any) -> Any:
    """The entry point ``name`` as a ctypes function returning nothing, taking
    ``argtypes``; OSError when the driver has none."""
    addr = _get_proc_address()(name.encode())
    if not addr:
        raise OSError(f"{name} is not available")
    return ctypes.CFUNCTYPE(None, *argtypes)(addr)
