"""Errors that reach users (each names the file, the JSON path and what was expected), and
the exit codes every command ends with."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

#: every command's exit codes: 0 all done and every check passed; 1 some scene, frame, check
#: or submission failed (the rest was still done and reported); 2 a usage error, or nothing
#: could be done at all (no such folder, no OpenGL context)
EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


def exit_for_signal(signum: int) -> int:
    """The exit code of a command a signal stopped (after its report): 128 + the signal's
    number, as a shell shows it (SIGINT 130, SIGTERM 143)."""
    return 128 + int(signum)


@dataclass(frozen=True)
class Issue:
    """One problem at one place: ``path`` is a JSON path such as ``objects[2].transform[0]``."""

    path: str
    message: str

    def __str__(self) -> str:
        return f"{self.path}: {self.message}" if self.path else self.message


class BatchrenderError(Exception):
    """Base for the errors batchrender reports instead of a traceback."""


class SceneError(BatchrenderError):
    """A scene that cannot be loaded, validated or resolved. Never stops the batch."""

    def __init__(self, file: str, issues: Sequence[Issue] | str) -> None:
        self.file = file
        self.issues: tuple[Issue, ...] = (
            (Issue("", issues),) if isinstance(issues, str) else tuple(issues)
        )
        super().__init__(str(self))

    def __str__(self) -> str:
        return "\n".join(f"{self.file}: {i}" for i in self.issues)


class ShaderError(BatchrenderError):
    """A GLSL compile or link error, already mapped to the shader's own file and line."""


class ContextUnavailable(BatchrenderError):
    """No headless OpenGL 3.3 context could be made (no EGL, no Mesa driver, too old)."""


class OutputError(BatchrenderError):
    """A file of the run's output could not be written (a full disk, something in the way)."""


class LimitExceeded(BatchrenderError):
    """A request beyond what this context or the configured limits allow."""


def json_path(loc: Sequence[int | str]) -> str:
    """``('objects', 2, 'transform', 0)`` → ``objects[2].transform[0]``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out
