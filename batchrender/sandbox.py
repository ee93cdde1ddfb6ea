"""The sandbox for untrusted input: a scene reads only inside its own folder, and what the
GL driver writes for it (its shader cache) stays inside the output folder."""

from __future__ import annotations

import contextlib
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


#: the cache switched off (for this process and the ones it starts)
CACHE_OFF = {"MESA_SHADER_CACHE_DISABLE": "true"}
#: Mesa's index of its cache (``<dir>/mesa_shader_cache/index``): a uint64 and 65536 keys
#: of 20 bytes, made by ``ftruncate`` and written through ``mmap`` — a page the full disk
#: cannot back kills the process with SIGBUS. Made here first, its blocks allocated
#: (zeros: the empty index Mesa makes itself), so Mesa's writes into it never need a block
MESA_INDEX = ("mesa_shader_cache", "index")
MESA_INDEX_BYTES = 8 + 65536 * 20


def driver_cache_env(out_dir: Path, environ: Mapping[str, str]) -> dict[str, str]:
    """The environment that puts Mesa's shader cache in ``out_dir/.cache`` (instead of
    ``~/.cache``), for this process and the ones it starts; nothing when ``environ``
    already chooses where it goes or switches it off. When ``out_dir/.cache`` is a link or
    not a folder, the cache is off: nothing is written through a link, as for a scene's
    folder."""
    if any(v in environ for v in _MESA_CACHE_VARS):
        return {}
    cache = out_dir / DRIVER_CACHE
    if cache.is_symlink() or (os.path.lexists(cache) and not cache.is_dir()):
        return dict(CACHE_OFF)
    return {"MESA_SHADER_CACHE_DIR": str(out_dir.resolve() / DRIVER_CACHE)}


def reserve_driver_cache(folder: Path) -> bool:
    """Make Mesa's cache index in ``folder`` with its blocks allocated (see
    :data:`MESA_INDEX`); False when the disk cannot hold it (or the folder holds a link
    where the index goes): then the cache must be switched off."""
    sub = folder / MESA_INDEX[0]
    index = sub / MESA_INDEX[1]
    created = False
    try:
        if sub.is_symlink() or index.is_symlink():
            return False
        sub.mkdir(exist_ok=True)
        created = not os.path.lexists(index)
        fd = os.open(index, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        try:
            st = os.fstat(fd)
            if not stat.S_ISREG(st.st_mode) or st.st_size > MESA_INDEX_BYTES:
                return False
            os.posix_fallocate(fd, 0, MESA_INDEX_BYTES)  # allocates holes, keeps the data
        finally:
            os.close(fd)
    except OSError:
        if created:  # not Mesa's: a part-made index goes
            with contextlib.suppress(OSError):
                index.unlink()
        return False
    return True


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


def release_driver_cache(folder: Path) -> None:
    """Remove the index :func:`reserve_driver_cache` made in ``folder`` when no cache entry
    sits beside it (the run made no context): the folder is then as empty as it was."""
    sub = folder / MESA_INDEX[0]
    with contextlib.suppress(OSError):
        if [p.name for p in sub.iterdir()] == [MESA_INDEX[1]]:
            (sub / MESA_INDEX[1]).unlink()
            sub.rmdir()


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
    if stat.S_ISDIR(st.st_mode):
        return "is a folder: expected a new file or a regular one"
    if not stat.S_ISREG(st.st_mode):
        return "is not a regular file (a device or FIFO): expected a new file or a regular one"
    return None
