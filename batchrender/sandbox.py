"""The sandbox for untrusted input: a scene reads only inside its own folder, and what the
GL driver writes for it (its shader cache) stays inside the output folder."""

from __future__ import annotations

import os
import stat
from collections.abc import Mapping
from pathlib import Path, PurePosixPath

#: Mesa's on-disk shader cache, inside the output folder: nothing outside it is written,
#: and a rerun into the same folder still starts warm. No scene's folder starts with a dot
#: (plan.scene_names), and outdir.gather() skips folders without records
DRIVER_CACHE = ".cache"
#: what the user may set to choose Mesa's cache themselves (then it is left as they set it)
_MESA_CACHE_VARS = ("MESA_SHADER_CACHE_DIR", "MESA_GLSL_CACHE_DIR",
                    "MESA_SHADER_CACHE_DISABLE", "MESA_GLSL_CACHE_DISABLE")


def driver_cache_env(out_dir: Path, environ: Mapping[str, str]) -> dict[str, str]:
    """The environment that puts Mesa's shader cache in ``out_dir/.cache`` (instead of
    ``~/.cache``), for this process and the ones it starts; nothing when ``environ``
    already chooses where it goes or switches it off."""
    if any(v in environ for v in _MESA_CACHE_VARS):
        return {}
    return {"MESA_SHADER_CACHE_DIR": str(out_dir.resolve() / DRIVER_CACHE)}


class UnsafePath(ValueError):
    """A path that would leave the scene's folder."""


def check_relative(rel: str) -> PurePosixPath:
    """Syntax check done at validation time: relative, forward slashes, no ``..``."""
    if not rel or "\x00" in rel:
        raise UnsafePath("must be a non-empty relative path")
    if "\\" in rel:
        raise UnsafePath("use forward slashes")
    try:
        rel.encode("utf-8")
    except UnicodeEncodeError:  # a lone surrogate (JSON's \ud800): names no file
        raise UnsafePath("must be valid Unicode (it holds a lone surrogate, such as "
                         "\\ud800, which names no file)") from None
    p = PurePosixPath(rel)
    if p.is_absolute() or (len(rel) > 1 and rel[1] == ":"):
        raise UnsafePath("must be relative to the scene's folder, not absolute")
    if ".." in p.parts:
        raise UnsafePath("must stay inside the scene's folder (no '..')")
    return p


def resolve_inside(base: Path, rel: str) -> Path:
    """``base / rel`` with every symlink resolved; refused unless it stays inside ``base``."""
    p = check_relative(rel)
    root = base.resolve()
    try:
        full = (root / p).resolve()
    except (RuntimeError, OSError) as e:  # RuntimeError: a symlink loop (before Python 3.13)
        raise UnsafePath("a symlink loop" if isinstance(e, RuntimeError) or
                         "loop" in str(e).lower() else f"cannot resolve: {e}") from None
    if not full.is_relative_to(root):
        raise UnsafePath("leads outside the scene's folder (through a link)")
    try:
        regular, exists = full.is_file(), full.exists()
    except OSError as e:  # a name too long for the filesystem, and the like
        raise UnsafePath(f"cannot be opened: {e.strerror or e}") from None
    if not regular:
        raise UnsafePath("no such file" if not exists else "not a regular file")
    return full


def read_limited(path: Path, limit: int) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them: a FIFO, a device or
    a folder is refused before reading (opened without blocking, checked with ``fstat``), and
    a file that grows past ``limit`` while being read is refused after reading ``limit + 1``
    bytes. ``ValueError`` says what was expected; ``OSError`` is the system's."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    fd = os.open(path, flags)
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ValueError("not a regular file (a FIFO, device or folder cannot be a scene "
                             "or mesh)")
        if st.st_size > limit:
            raise ValueError(f"file is {st.st_size} bytes; at most {limit}")
        chunks: list[bytes] = []
        got = 0
        while got <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - got))
            if not chunk:
                break
            chunks.append(chunk)
            got += len(chunk)
        if got > limit:
            raise ValueError(f"file is more than {limit} bytes; at most {limit}")
        return b"".join(chunks)
    finally:
        os.close(fd)


def output_path(text: str) -> Path:
    """An output path given on the command line (``--out``, ``--junit``, ``check OUT``),
    for argparse: not empty (``--out ''`` would mean the current folder)."""
    if not text:
        import argparse

        raise argparse.ArgumentTypeError("expected a path, got ''")
    return Path(text)


def file_target_problem(path: Path) -> str | None:
    """Why the file ``path`` a user named (``--junit``) is not ours to write, or None: it is
    written (as a temp file renamed over it) only when new or a regular file — never over a
    device (``/dev/full``, ``/dev/null``), a FIFO, a folder, or through a link (``/dev/stdout``)."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return None
    except OSError as e:
        return f"cannot be written: {e.strerror or e}"
    if stat.S_ISLNK(st.st_mode):
        return "is a link: expected a new file or a regular one (a link is not replaced)"
    if not stat.S_ISREG(st.st_mode):
        return ("is not a regular file (a device, FIFO or folder): expected a new file or a "
                "regular one")
    return None
