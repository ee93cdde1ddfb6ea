"""The sandbox for untrusted input: a scene reads only inside its own folder."""

from __future__ import annotations

from pathlib import Path, PurePosixPath


class UnsafePath(ValueError):
    """A path that would leave the scene's folder."""


def check_relative(rel: str) -> PurePosixPath:
    """Syntax check done at validation time: relative, forward slashes, no ``..``."""
    if not rel or "\x00" in rel:
        raise UnsafePath("must be a non-empty relative path")
    if "\\" in rel:
        raise UnsafePath("use forward slashes")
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
    full = (root / p).resolve()
    if not full.is_relative_to(root):
        raise UnsafePath("leads outside the scene's folder (through a link)")
    if not full.is_file():
        raise UnsafePath("no such file" if not full.exists() else "not a regular file")
    return full
