"""SIGINT and SIGTERM as a clean stop, from a process's first moment.

A signal is never raised where it lands: it is *held* (noted), and the program stops at the
next point where it can stop cleanly (:func:`check`: before and after planning, between
frames). Raised anywhere, it could interrupt an import (a half-imported module cannot be
imported again, and the report needs them) or a GL call (moderngl's C code does not survive
an exception from inside it: a segmentation fault). ``batchrender.launch`` holds both
signals before any heavy import; a child process is started with them blocked and holds
(or ignores) them from its first line (:func:`blocked`, :func:`unblock_into`). Only the
stdlib: this module is imported first.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Iterator
from types import FrameType

#: the signals a command stops cleanly on
SIGNALS = (signal.SIGINT, signal.SIGTERM)

_held: list[int] = []  #: the first signal that arrived while held, if any


class Stopped(KeyboardInterrupt):
    """SIGINT or SIGTERM, raised where the command can stop and report what it did."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _note(signum: int, _frame: FrameType | None) -> None:
    if not _held:
        _held.append(signum)  # the first one decides the exit code


def hold() -> None:
    """From now on SIGINT and SIGTERM are only noted (:func:`held`, :func:`check`)."""
    for s in SIGNALS:
        signal.signal(s, _note)


def seal() -> None:
    """Both signals blocked for the rest of the process: the command is over and has said
    what it will say. Python's shutdown puts back the default action of each signal it has
    a handler for, so one landing then would end the process by the signal, silently; a
    blocked one waits and ends with the process. What was held before stays held."""
    signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)


def held() -> int | None:
    """The signal that arrived while held, if any: the run is stopping."""
    return _held[0] if _held else None


def check() -> None:
    """A point where the program can stop: raises :class:`Stopped` when a signal is held."""
    if _held:
        raise Stopped(_held[0])


def name(signum: int) -> str:
    return signal.Signals(signum).name


@contextlib.contextmanager
def holding() -> Iterator[None]:
    """Signals held within, for a caller in a process of its own (tests, notebooks): its
    handlers come back afterwards, and nothing held lingers. In the program, which holds
    them from its start, nothing changes. Only in the main thread (Python runs handlers
    there alone; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread() or all(
            signal.getsignal(s) is _note for s in SIGNALS):
        yield
        return
    before = {s: signal.getsignal(s) for s in SIGNALS}
    hold()
    try:
        yield
    finally:
        for s, h in before.items():
            signal.signal(s, h)
        _held.clear()


@contextlib.contextmanager
def wakeup() -> Iterator[int | None]:
    """A pipe's read end that becomes readable when a signal arrives (``set_wakeup_fd``): a
    loop that waits on pipes waits on it too, and calls :func:`check` when woken. None off
    the main thread (there the loop waits as before)."""
    if threading.current_thread() is not threading.main_thread():
        yield None
        return
    r, w = os.pipe()
    os.set_blocking(w, False)
    old = signal.set_wakeup_fd(w)
    try:
        yield r
    finally:
        signal.set_wakeup_fd(old)
        os.close(r)
        os.close(w)


@contextlib.contextmanager
def blocked() -> Iterator[None]:
    """SIGINT and SIGTERM blocked in this thread within: a process started here inherits
    the mask, so it cannot be stopped before it has handlers of its own
    (:func:`unblock_into` at its start). A signal meanwhile waits and is delivered after."""
    old = signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def unblock_into(*, ignore: bool = False) -> None:
    """A child started inside :func:`blocked`: both signals held (or, with ``ignore``,
    ignored: its parent stops it), then taken, any that waited first."""
    if ignore:
        for s in SIGNALS:
            signal.signal(s, signal.SIG_IGN)
    else:
        hold()
    signal.pthread_sigmask(signal.SIG_UNBLOCK, SIGNALS)
