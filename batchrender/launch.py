"""The program's entry point (the ``batchrender`` command and ``python -m batchrender``):
SIGINT and SIGTERM are held (:mod:`batchrender.stop`) before anything heavy is imported,
then the command line runs and acts on a held signal where it can stop and report. Whatever
the moment a signal lands, the command ends with one line and the README's exit code
(130, 143), never a traceback or a silent death."""

from __future__ import annotations

import sys

from . import stop


def main() -> int:
    stop.hold()  # first: the command line's imports below take most of the first second
    from .errors import exit_for_signal

    try:
        from .cli import main as command

        code = command()
    except KeyboardInterrupt as e:  # a command that let its stop through: one line still
        stop.seal()
        signum = getattr(e, "signum", None) or stop.held() or stop.SIGNALS[0]
        print(f"batchrender: interrupted by {stop.name(signum)}", file=sys.stderr)
        return exit_for_signal(signum)
    stop.seal()  # Python's shutdown puts the default actions back: a late signal must wait
    signum = stop.held()
    if signum is not None and code != exit_for_signal(signum):  # held, never acted on
        print(f"batchrender: interrupted by {stop.name(signum)}", file=sys.stderr)
        return exit_for_signal(signum)
    return code
