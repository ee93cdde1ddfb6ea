"""The compile-check: a program whose sources are not all batchrender's own (``shaders/``) is
first compiled, linked and drawn once in a child process (:mod:`.compile_child`) with a
bounded address space and a timeout, so that a GL driver that crashes or runs out of memory
on it costs that scene, not the rendering process and the batch. The child lives on between
checks (its start, a Python and a context, costs more than a check); one that died is
replaced at the next check. Verdicts are cached per process by the hash of the expanded
sources: a source the process has seen is not checked again. docs/shaders.md gives the
limits and the cost."""

from __future__ import annotations

import atexit
import hashlib
import json
import os
import select
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from .. import stop
from ..errors import ShaderError
from ..glsl import ProgramSpec, Source, shader_dir
from .compile_child import OUT_OF_MEMORY

#: the child's address-space limit: a context with ordinary shaders fits in 250 MiB, and a
#: child at the limit leaves the rendering process room under 2 GiB (docs/shaders.md)
MEMORY_MB = 1024
TIMEOUT_S = 30.0
#: what C++ and LLVM print on stderr when an allocation fails, before they abort
_OOM_WORDS = ("bad_alloc", "out of memory", "Allocation failed")

#: per process: hash of (limit, expanded sources) → the error line, or None (passed)
_verdicts: dict[str, str | None] = {}


#: a child is replaced after this many checks, so what the driver keeps between programs
#: cannot add up to the memory limit
CHECKS_PER_CHILD = 200


@dataclass
class Counts:
    """Per process (tests, benchmarks): programs that came to the check, programs sent to a
    child, and child processes started."""

    asked: int = 0
    checks: int = 0
    processes: int = 0


counts = Counts()


def is_builtin(source: Source) -> bool:
    """Whether every file of ``source`` is one of batchrender's own shaders."""
    own = shader_dir().resolve()
    return all(f.resolve().is_relative_to(own) for f in source.files)


@dataclass(frozen=True)
class CompileCheck:
    """The check as a :class:`~batchrender.gl.resources.Gpu` calls it, before compiling a
    program in its own process: raises :class:`ShaderError` when the child died."""

    memory_mb: int = MEMORY_MB
    timeout_s: float = TIMEOUT_S

    def __call__(self, spec: ProgramSpec, vertex: Source, fragment: Source) -> None:
        if is_builtin(vertex) and is_builtin(fragment):
            return
        counts.asked += 1
        key = hashlib.sha256(f"{self.memory_mb}\0{self.timeout_s}\0{vertex.text}\0"
                             f"{fragment.text}".encode("utf-8", "surrogatepass")).hexdigest()
        if key not in _verdicts:
            _verdicts[key] = self._run(vertex, fragment)
        if (error := _verdicts[key]) is not None:
            raise ShaderError(error)

    def _run(self, vertex: Source, fragment: Source) -> str | None:
        """The error line for this program when the child died by a signal, ran out of
        memory or out of time; otherwise None (compiled in-process as without the check)."""
        counts.checks += 1
        request = json.dumps({"vertex": vertex.text, "fragment": fragment.text}) + "\n"
        outcome = _ask(self.memory_mb, self.timeout_s, request)
        if outcome is not None and outcome[0] is not None and outcome[1] > 0:
            # a child that had checked others died: once more in a fresh one, so that what
            # the earlier programs left behind cannot be blamed on this one
            outcome = _ask(self.memory_mb, self.timeout_s, request)
        if outcome is None:
            return None
        code, _, err = outcome
        names = _names(vertex, fragment)
        if code is None:
            return (f"{names}: compiling, linking and drawing it once took more than "
                    f"{self.timeout_s:g} s (stopped)")
        if code == OUT_OF_MEMORY or any(w in err for w in _OOM_WORDS):
            return (f"{names}: compiling needed more than {self.memory_mb} MiB (the GL driver "
                    "ran out of memory)")
        if code < 0:
            try:
                how = signal.Signals(-code).name
            except ValueError:
                how = f"signal {-code}"
            return f"{names}: the GL driver crashed compiling, linking or drawing it ({how})"
        # the child's own failure (an exit code): not the program's; compiled in-process
        return None


class _Child:
    """A running child: requests on its stdin, answers on its stdout; its stderr drained by a
    thread into memory (the last 64 KiB: a pipe, not a file, so a process that may not write
    files, a grading worker, can run it too)."""

    ERR_KEPT = 1 << 16

    def __init__(self, memory_mb: int) -> None:
        env = dict(os.environ)
        top = str(Path(__file__).resolve().parents[2])  # the batchrender the parent runs
        env["PYTHONPATH"] = os.pathsep.join(p for p in (top, env.get("PYTHONPATH")) if p)
        env["PYTHONDONTWRITEBYTECODE"] = "1"  # it writes no file (a grading worker may not)
        with stop.blocked():  # a Ctrl-C is for the parent: the child ignores it (its main)
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "batchrender.gl.compile_child", str(memory_mb)],
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
        self.err = bytearray()
        self.err_total = 0  #: bytes the child wrote to stderr so far (kept or not)
        self.drain = threading.Thread(target=self._drain, daemon=True)
        self.drain.start()
        self.checks = 0
        self.pending = b""
        counts.processes += 1

    def _drain(self) -> None:
        assert self.proc.stderr is not None
        fd = self.proc.stderr.fileno()
        while chunk := os.read(fd, 1 << 16):
            self.err += chunk
            self.err_total += len(chunk)
            del self.err[:-self.ERR_KEPT]

    def ask(self, request: str, timeout_s: float) -> tuple[int | None, str] | None:
        """None: answered (passed, a compile error, no context); else the child is gone:
        (its exit status, or None when it ran out of time; its stderr since the request)."""
        assert self.proc.stdin is not None and self.proc.stdout is not None
        err_at = self.err_total  # the child's writes so far
        self.checks += 1
        try:
            self.proc.stdin.write(request.encode("utf-8", "surrogatepass"))
            self.proc.stdin.flush()
            fd, deadline = self.proc.stdout.fileno(), time.monotonic() + timeout_s
            while b"\n" not in self.pending:
                left = deadline - time.monotonic()
                if left <= 0 or not select.select([fd], [], [], left)[0]:
                    self.proc.kill()
                    self.proc.wait()
                    return None, ""
                if not (chunk := os.read(fd, 1 << 16)):
                    break  # the child is gone
                self.pending += chunk
        except (BrokenPipeError, OSError):
            pass
        if b"\n" in self.pending:
            self.pending = self.pending.split(b"\n", 1)[1]
            return None
        code = self.proc.wait()
        self.drain.join(timeout=5)
        since = bytes(self.err[-min(len(self.err), self.err_total - err_at):]) \
            if self.err_total > err_at else b""
        return code, since.decode("utf-8", "replace")

    def close(self) -> None:
        if self.proc.stdin is not None:
            self.proc.stdin.close()
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.drain.join(timeout=5)


#: per process and memory limit: the running child
_children: dict[int, _Child] = {}


def _ask(memory_mb: int, timeout_s: float, request: str) -> tuple[int | None, int, str] | None:
    """Send ``request`` to the child (started when there is none). None: it answered; else
    (its exit status or None for the timeout, the checks it had done before, its stderr)."""
    child = _children.get(memory_mb)
    if child is None or child.checks >= CHECKS_PER_CHILD:
        if child is not None:
            child.close()
        try:
            child = _children[memory_mb] = _Child(memory_mb)
        except OSError:  # no process could be started: compiled in-process as before
            return None
    before = child.checks
    gone = child.ask(request, timeout_s)
    if gone is None:
        return None
    del _children[memory_mb]
    return gone[0], before, gone[1]


@atexit.register
def _close_children() -> None:
    for child in _children.values():
        child.close()
    _children.clear()


def _names(vertex: Source, fragment: Source) -> str:
    """The program's own files (not batchrender's), in order, once each."""
    own = shader_dir().resolve()
    files = dict.fromkeys(f for s in (vertex, fragment) for f in s.files
                          if not f.resolve().is_relative_to(own))
    return " + ".join(str(f) for f in files) or "the shaders"
