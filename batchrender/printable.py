"""Text that any output can take: a file or folder name of any bytes (Python holds the
undecodable ones as lone surrogates, ``\\udce9``) is shown escaped, as ``\\xe9``; a stream
whose encoding lacks the progress marks (``PYTHONIOENCODING=ascii``) gets ASCII ones. One
codec error handler does both, so every ``print`` and every page written is covered."""

from __future__ import annotations

import codecs
import contextlib
import io
import os
import sys
from collections.abc import Iterator
from typing import Any, TextIO, cast

HANDLER = "batchrender.printable"
#: the marks the progress lines, tables and pages use, and what an ASCII stream shows
ASCII_MARKS = {"✓": "+", "✗": "x", "–": "-", "─": "-", "·": "*", "→": "->", "≤": "<=",
               "≥": ">=", "×": "x", "Δ": "d", "…": "..."}


def _escaped(ch: str) -> str:
    cp = ord(ch)
    if 0xDC80 <= cp <= 0xDCFF:  # an undecodable byte of a name (surrogateescape)
        return f"\\x{cp - 0xDC00:02x}"
    if cp <= 0xFF:
        return f"\\x{cp:02x}"
    return f"\\u{cp:04x}" if cp <= 0xFFFF else f"\\U{cp:08x}"


def _handle(err: UnicodeError) -> tuple[str, int]:
    if not isinstance(err, UnicodeEncodeError):
        raise err
    part = err.object[err.start:err.end]
    return "".join(ASCII_MARKS.get(ch) or _escaped(ch) for ch in part), err.end


codecs.register_error(HANDLER, _handle)


def shown(text: str) -> str:
    """``text`` as UTF-8 can hold it: each lone surrogate (an undecodable byte of a name,
    or JSON's ``\\ud800``) written as its escape, ``\\xe9`` or ``\\ud800``; the rest as
    it is."""
    if text.isascii():
        return text
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return "".join(_escaped(ch) if 0xD800 <= ord(ch) <= 0xDFFF else ch for ch in text)
    return text


def encoded(text: str) -> bytes:
    """``text`` as UTF-8 bytes, names of any bytes escaped (a page, a CSV)."""
    return text.encode("utf-8", HANDLER)


def printable_streams(*streams: Any) -> None:
    """Let ``streams`` (stdout and stderr by default) take any text: what their encoding
    cannot hold is shown escaped, or as an ASCII mark."""
    for s in streams or (sys.stdout, sys.stderr):
        if isinstance(s, io.TextIOWrapper):
            s.reconfigure(errors=HANDLER)


class GuardedStream:
    """A text stream whose ``write`` and ``flush`` never raise OSError (stdout on a full
    disk, ``/dev/full``, a closed pipe): the first error is kept in :attr:`error`, later
    text dropped, so a batch is finished and reported and its caller says it in one line."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.error: OSError | None = None

    def write(self, text: str) -> int:
        if self.error is None:
            try:
                return int(self.inner.write(text))
            except OSError as e:
                self._fail(e)
        return len(text)

    def flush(self) -> None:
        if self.error is None:
            try:
                self.inner.flush()
            except OSError as e:
                self._fail(e)

    def _fail(self, e: OSError) -> None:
        self.error = e
        # what the stream still holds would fail again at exit ("Exception ignored"): its
        # descriptor now writes nowhere
        with contextlib.suppress(OSError, ValueError, AttributeError, io.UnsupportedOperation):
            fd = self.inner.fileno()
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, fd)
            os.close(null)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


@contextlib.contextmanager
def guarded_stdout() -> Iterator[GuardedStream]:
    """``sys.stdout`` as a :class:`GuardedStream` for the block (and flushed at its end)."""
    guard = GuardedStream(sys.stdout)
    sys.stdout = cast(TextIO, guard)  # a text stream by duck typing (write, flush, …)
    try:
        yield guard
    finally:
        guard.flush()
        sys.stdout = guard.inner
