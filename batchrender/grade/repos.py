"""A student's git repository, read at a deadline with git's plumbing only.

- **The repository**: a folder holding ``.git`` (a clone) or itself a git directory (a bare
  mirror: ``HEAD``, ``objects/``, ``refs/``). A ``.git`` *file* (a worktree's or a
  submodule's pointer), alternates, a ``commondir`` or a config ``include`` would make git
  read outside the student's folder: refused (:class:`RepoError` ``repo_error``).
- **The branch**: ``refs/remotes/origin/HEAD`` when a clone has it (the remote's default
  branch), else ``HEAD``.
- **The commit** (:func:`commit_at`): the newest commit on the branch's first-parent chain
  whose *committer* date is at or before the deadline (a commit merged after the deadline
  whose own date is earlier was not on the branch at the deadline; first parents were).
- **Its tree** (:func:`read_tree`): ``ls-tree -r -z -l`` (every entry's size known before a
  byte of it is read), then ``cat-file --batch`` for the wanted blobs only. Bounded: the
  entries (:data:`MAX_ENTRIES`), the path depth (:data:`MAX_DEPTH`), the bytes read
  (:data:`MAX_BYTES`), each file (:data:`MAX_FILE_BYTES`; a larger one is skipped and named).
  A wanted file whose object is absent (a partial clone's, or a corrupt repository's) is
  named in ``missing``; a missing commit or tree is a ``repo_error``.
  Links (mode 120000) and submodules (160000) are never followed.

Git runs with a clean environment (no system or global config, no replace objects, no
prompt, no pager, no hooks, no fsmonitor, every transport protocol refused), with the
repository named ``safe.directory`` (it may be owned by someone else), its output read in
bounded pieces and its time bounded. Nothing is written into the repository: every command
here only reads (``rev-list``, ``ls-tree``, ``cat-file``).
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import tempfile
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path

MAX_ENTRIES = 50_000  #: entries in a commit's tree (files, links, submodules)
MAX_DEPTH = 16  #: folder levels of a path in the tree
MAX_BYTES = 64 * 1024 * 1024  #: bytes of blobs read from one tree
MAX_FILE_BYTES = 1024 * 1024  #: one file; larger ones are skipped (and named)
MAX_FILES = 10_000  #: wanted files read from one tree (a project carries its libraries' headers)
MAX_OUTPUT = 16 * 1024 * 1024  #: bytes of one git command's output (ls-tree of a huge tree)
GIT_SECONDS = 120.0  #: one git command's wall-clock limit
MAX_MESSAGE = 2000  #: characters of a commit message kept


class RepoError(Exception):
    """A repository that cannot be graded; ``kind`` is the finding's code: ``no_commit``
    (none at or before the deadline), ``repo_error`` (not a repository, corrupt, or one that
    points outside itself), ``repo_limit`` (over a limit)."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


@dataclass(frozen=True)
class Commit:
    sha: str
    committed: str  #: ISO 8601 with the committer's own offset
    authored: str
    subject: str
    message: str  #: the whole message, at most MAX_MESSAGE characters

    @property
    def short(self) -> str:
        return self.sha[:10]

    def as_dict(self) -> dict[str, str]:
        return {"sha": self.sha, "committed": self.committed, "authored": self.authored,
                "subject": self.subject, "message": self.message}


@dataclass(frozen=True)
class Repo:
    folder: Path  #: the student's folder
    git_dir: Path
    ref: str  #: the branch read: refs/remotes/origin/HEAD or HEAD
    shallow: bool  #: a shallow clone: its history stops where it was cut

    def describe_ref(self) -> str:
        """The branch, for the page (``main`` rather than ``HEAD``)."""
        out = _git(self, ["symbolic-ref", "-q", "--short", self.ref], check=False)
        return out.decode(errors="replace").strip() or self.ref


# ---- the deadline ------------------------------------------------------------------------------
def parse_deadline(text: str) -> tuple[datetime, bool]:
    """``"2024-11-05 23:59"`` (or with ``T``, seconds, an offset ``+01:00`` or ``Z``) → an
    aware datetime, and whether the zone was the local one (no offset given). Raises
    ValueError with what was expected."""
    raw = text.strip()
    if raw.endswith(("Z", "z")):
        raw = raw[:-1] + "+00:00"
    try:
        when = datetime.fromisoformat(raw)
    except ValueError:
        raise ValueError(f"--at: expected a date and time like '2024-11-05 23:59' or "
                         f"'2024-11-05 23:59+01:00', got {text!r}") from None
    if when.tzinfo is None:
        return when.astimezone(), True  # the local zone, as at that date (summer time too)
    return when, False


def zone_name(when: datetime) -> str:
    """``UTC+01:00 (CET)`` for the report and the command's line."""
    offset = when.utcoffset() or timedelta(0)
    sign = "-" if offset < timedelta(0) else "+"
    minutes = abs(int(offset.total_seconds())) // 60
    name = when.tzname() or ""
    label = f"UTC{sign}{minutes // 60:02d}:{minutes % 60:02d}"
    return label + (f" ({name})" if name and not name.startswith(("UTC", "+", "-")) else "")


# ---- running git -------------------------------------------------------------------------------
def _env() -> dict[str, str]:
    """A clean environment: nothing of the user's, the system's or the caller's git setup."""
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "LC_ALL": "C",
           "HOME": "/nonexistent", "GIT_CONFIG_NOSYSTEM": "1", "GIT_CONFIG_GLOBAL": "/dev/null",
           "GIT_NO_REPLACE_OBJECTS": "1", "GIT_TERMINAL_PROMPT": "0", "GIT_PAGER": "cat",
           "PAGER": "cat", "GIT_ATTR_NOSYSTEM": "1", "GIT_OPTIONAL_LOCKS": "0",
           "GIT_PROTOCOL_FROM_USER": "0", "GIT_NO_LAZY_FETCH": "1",
           "GIT_GRAFT_FILE": "/dev/null"}  # no info/grafts rewriting the history
    return env


def _argv(repo: Repo, args: list[str]) -> list[str]:
    return ["git", "-c", f"safe.directory={repo.git_dir}", "-c", f"safe.directory={repo.folder}",
            "-c", "core.fsmonitor=",
            "-c", "protocol.allow=never", "-c", "core.hooksPath=/dev/null",
            "-c", "core.untrackedCache=false", "-c", "gc.auto=0", "-c", "maintenance.auto=0",
            "--no-replace-objects", f"--git-dir={repo.git_dir}", *args]


def _git(repo: Repo, args: list[str], *, check: bool = True,
         limit: int = MAX_OUTPUT) -> bytes:
    """One read-only git command's output (at most ``limit`` bytes, else ``repo_limit``),
    killed after :data:`GIT_SECONDS`; its errors go to a file (a pipe could fill and stall
    it)."""
    with tempfile.TemporaryFile() as errors:
        try:
            proc = subprocess.Popen(_argv(repo, args), stdin=subprocess.DEVNULL,
                                    stdout=subprocess.PIPE, stderr=errors, env=_env(),
                                    cwd="/", start_new_session=True)
        except OSError as e:
            raise RepoError("repo_error", f"cannot run git: {e.strerror or e}") from None
        assert proc.stdout is not None
        fired = threading.Event()

        def stop() -> None:
            fired.set()
            proc.kill()

        watchdog = threading.Timer(GIT_SECONDS, stop)
        watchdog.start()
        try:
            out = proc.stdout.read(limit + 1)
            if len(out) > limit:
                raise RepoError("repo_limit", f"git {args[0]}: more than {limit} bytes of "
                                "output")
            code = proc.wait()
        finally:
            watchdog.cancel()
            if proc.poll() is None:
                proc.kill()
            proc.wait()
            proc.stdout.close()
        if fired.is_set():
            raise RepoError("repo_limit", f"git {args[0]} took longer than {GIT_SECONDS:g} s")
        errors.seek(0)
        err = errors.read(64 * 1024)
    if code != 0 and check:
        first = err.decode(errors="replace").strip().splitlines()
        raise RepoError("repo_error", f"git {args[0]} failed: "
                        + (first[0] if first else f"exit code {code}"))
    return out


# ---- the repository ----------------------------------------------------------------------------
def _inside(path: Path, root: Path) -> bool:
    try:
        path.resolve().relative_to(root)
        return True
    except (ValueError, OSError):
        return False


def open_repo(folder: Path) -> Repo:
    """The repository in a student's folder (see the module docstring); :class:`RepoError`
    when there is none or it points outside the folder."""
    if folder.is_symlink():
        raise RepoError("repo_error", "the folder is a link; grade the folder it points to")
    root = folder.resolve()
    dot = folder / ".git"
    if dot.is_symlink() or dot.is_file():
        raise RepoError("repo_error", ".git is a link or a file pointing elsewhere (a worktree "
                        "or a submodule's checkout): clone the repository itself")
    if dot.is_dir():
        git_dir = dot
    elif (folder / "HEAD").is_file() and (folder / "objects").is_dir() \
            and (folder / "refs").is_dir():
        git_dir = folder
    else:
        raise RepoError("repo_error", "not a git repository (no .git folder, and not a bare "
                        "repository: HEAD, objects/, refs/)")
    for rel in ("objects/info/alternates", "objects/info/http-alternates", "commondir"):
        p = git_dir / rel
        if p.is_symlink() or (p.exists() and p.stat().st_size > 0):
            raise RepoError("repo_error", f"{p.relative_to(folder).as_posix()}: the repository "
                            "borrows objects from elsewhere; clone it without --reference or "
                            "--shared")
    for rel in ("config", "HEAD", "objects", "refs", "packed-refs", "shallow"):
        p = git_dir / rel
        if (p.exists() or p.is_symlink()) and (p.is_symlink() or not _inside(p, root)):
            raise RepoError("repo_error", f"{p.relative_to(folder).as_posix()} is a link "
                            "(git would read outside the student's folder)")
    _no_links(folder, git_dir)
    config = git_dir / "config"
    if config.is_file():
        text = config.read_bytes()[:256 * 1024].decode(errors="replace")
        if re.search(r"^\s*\[\s*include", text, re.M | re.I):
            raise RepoError("repo_error", "its config includes other files (include.path): "
                            "git would read outside the student's folder")
    ref = "HEAD"
    repo = Repo(folder, git_dir, ref, (git_dir / "shallow").is_file())
    remote_head = _git(repo, ["rev-parse", "-q", "--verify", "refs/remotes/origin/HEAD"],
                       check=False)
    if remote_head.strip():
        repo = Repo(folder, git_dir, "refs/remotes/origin/HEAD", repo.shallow)
    return repo


MAX_GIT_ENTRIES = 200_000  #: files under refs/ and objects/ looked at for links


def _no_links(folder: Path, git_dir: Path) -> None:
    """No link among the refs and objects git reads (a ref or a pack that is a link would
    be read wherever it points)."""
    seen = 0
    for sub in ("refs", "objects"):
        for top, dirs, names in os.walk(git_dir / sub):
            for name in dirs + names:
                seen += 1
                if seen > MAX_GIT_ENTRIES:
                    raise RepoError("repo_limit", f"more than {MAX_GIT_ENTRIES} files in its "
                                    "refs and objects (git gc would pack them)")
                p = Path(top) / name
                if p.is_symlink():
                    raise RepoError("repo_error", f"{p.relative_to(folder).as_posix()} is a "
                                    "link (git would read outside the student's folder)")


_SEP = "\x1f"
_FORMAT = _SEP.join(("%H", "%cI", "%aI", "%s", "%B")) + "\x1e"


def _commits(out: bytes) -> list[Commit]:
    found = []
    for chunk in out.decode("utf-8", errors="replace").split("\x1e"):
        chunk = chunk.lstrip("\n")
        body = chunk.split("\n", 1)[1] if chunk.startswith("commit ") else chunk
        parts = body.split(_SEP)
        if len(parts) < 5:
            continue
        sha, committed, authored, subject, message = parts[:5]
        found.append(Commit(sha, committed, authored, subject[:MAX_MESSAGE],
                            message.strip()[:MAX_MESSAGE]))
    return found


def _branch(repo: Repo) -> str:
    out = _git(repo, ["rev-parse", "-q", "--verify", f"{repo.ref}^{{commit}}"], check=False)
    if not out.strip():
        if _git(repo, ["rev-parse", "-q", "--verify", repo.ref], check=False).strip():
            raise RepoError("repo_error", f"{repo.ref} names a commit that is missing or "
                            "corrupt")
        raise RepoError("no_commit", f"the repository has no commits on {repo.ref}")
    return out.decode().strip()


def commit_at(repo: Repo, deadline: datetime) -> Commit:
    """The newest first-parent commit of the branch whose committer date is at or before
    ``deadline``; :class:`RepoError` ``no_commit`` when there is none (saying where a
    shallow clone's history stops)."""
    tip = _branch(repo)
    stamp = _git_date(deadline)
    out = _git(repo, ["rev-list", "--first-parent", "-n", "1", f"--before={stamp}",
                      f"--format={_FORMAT}", tip])
    found = _commits(out)
    if found:
        return found[0]
    first = _commits(_git(repo, ["rev-list", "--first-parent", "--max-parents=0",
                                 f"--format={_FORMAT}", tip]))
    oldest = _commits(_git(repo, ["rev-list", "--first-parent", "--reverse",
                                  f"--format={_FORMAT}", tip]))[:1]
    seen = (oldest or first)
    when = f" (the oldest is {seen[0].short} of {seen[0].committed})" if seen else ""
    cut = (" in the history this shallow clone holds: its history was cut there, so an "
           "earlier commit may exist (fetch it with git fetch --unshallow)"
           if repo.shallow else "")
    raise RepoError("no_commit", f"no commit on {repo.describe_ref()} at or before the "
                    f"deadline{cut}{when}")


def shader_commits(repo: Repo, deadline: datetime, pathspecs: list[str], limit: int
                   ) -> tuple[list[Commit], int]:
    """The first-parent commits up to the deadline that changed a file matching
    ``pathspecs`` (glob patterns), oldest first: the newest ``limit`` of them, and how many
    there were in all."""
    tip = _branch(repo)
    stamp = _git_date(deadline)
    specs = [f":(glob,icase){p}" for p in pathspecs]
    shas = _git(repo, ["rev-list", "--first-parent", f"--before={stamp}", tip, "--", *specs]
                ).decode().split()
    keep = shas[:limit]
    found = []
    for sha in reversed(keep):
        found += _commits(_git(repo, ["rev-list", "-n", "1", "--no-walk",
                                      f"--format={_FORMAT}", sha]))
    return found, len(shas)


# ---- the tree ----------------------------------------------------------------------------------
@dataclass
class TreeFiles:
    """What :func:`read_tree` read: wanted files by path, and what it left out."""

    files: dict[str, bytes]
    entries: int  #: entries in the tree
    skipped_large: list[str]  #: wanted files over MAX_FILE_BYTES (not read)
    links: list[str]  #: wanted names that are symbolic links (never followed)
    submodules: list[str]
    missing: list[str]  #: wanted files whose object is not in the repository


def _safe_path(path: str) -> bool:
    parts = path.split("/")
    return all(p not in ("", ".", "..") and "\x00" not in p for p in parts) \
        and parts[0].lower() != ".git"


def _entries(out: bytes) -> Iterator[tuple[str, str, str, int | None, str]]:
    """(mode, type, sha, size, path) per entry of ``ls-tree -r -z -l``."""
    for rec in out.split(b"\x00"):
        if not rec:
            continue
        meta, _, raw = rec.partition(b"\t")
        fields = meta.split()
        if len(fields) != 4:
            raise RepoError("repo_error", "git ls-tree: an entry it could not read")
        mode, kind, sha, size = (f.decode() for f in fields)
        yield mode, kind, sha, (int(size) if size.isdigit() else None), \
            raw.decode("utf-8", errors="replace")


def read_tree(repo: Repo, commit: str, wanted: Callable[[str], bool], *,
              max_files: int = MAX_FILES) -> TreeFiles:
    """The blobs of ``commit``'s tree whose path ``wanted`` accepts (see the module
    docstring for the bounds; over one: :class:`RepoError` ``repo_limit``)."""
    out = _git(repo, ["ls-tree", "-r", "-z", "-l", "--full-tree", commit])
    want: list[tuple[str, str, int]] = []
    large: list[str] = []
    links: list[str] = []
    subs: list[str] = []
    missing: list[str] = []
    total = 0
    n = 0
    for mode, kind, sha, size, path in _entries(out):
        n += 1
        if n > MAX_ENTRIES:
            raise RepoError("repo_limit", f"its tree has more than {MAX_ENTRIES} files")
        depth = path.count("/")
        if depth > MAX_DEPTH:
            raise RepoError("repo_limit", f"{path[:120]}: deeper than {MAX_DEPTH} folders")
        if kind == "commit":
            subs.append(path)
            continue
        if kind != "blob" or not _safe_path(path) or not wanted(path):
            continue
        if mode == "120000":
            links.append(path)
            continue
        if size is None:  # the object is not there (a partial clone, or corrupt)
            missing.append(path)
            continue
        if size > MAX_FILE_BYTES:
            large.append(path)
            continue
        total += size
        if total > MAX_BYTES:
            raise RepoError("repo_limit", f"its shader and source files hold more than "
                            f"{MAX_BYTES // (1024 * 1024)} MiB")
        want.append((path, sha, size))
        if len(want) > max_files:
            raise RepoError("repo_limit", f"more than {max_files} shader and source files")
    return TreeFiles(_cat(repo, want), n, large, links, subs, missing)


def _cat(repo: Repo, want: list[tuple[str, str, int]]) -> dict[str, bytes]:
    """The blobs, by ``cat-file --batch`` (one request at a time: no pipe can fill)."""
    if not want:
        return {}
    proc = subprocess.Popen(_argv(repo, ["cat-file", "--batch"]), stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=_env(),
                            cwd="/", start_new_session=True)
    assert proc.stdin is not None and proc.stdout is not None
    files: dict[str, bytes] = {}
    watchdog = threading.Timer(GIT_SECONDS, proc.kill)
    watchdog.start()
    try:
        for path, sha, size in want:
            proc.stdin.write(sha.encode() + b"\n")
            proc.stdin.flush()
            head = proc.stdout.readline(200).split()
            if len(head) != 3 or head[1] != b"blob" or int(head[2]) != size:
                raise RepoError("repo_error", f"{path}: its object {sha[:10]} is missing or "
                                "corrupt (git cat-file: "
                                f"{b' '.join(head).decode(errors='replace') or 'no answer'})")
            data = proc.stdout.read(size + 1)
            if len(data) != size + 1:
                raise RepoError("repo_error", f"{path}: its object {sha[:10]} is cut short")
            files[path] = data[:size]
    except (BrokenPipeError, ValueError):
        raise RepoError("repo_error", "git cat-file stopped answering (a corrupt "
                        "repository?)") from None
    finally:
        watchdog.cancel()
        proc.stdin.close()
        proc.kill()
        proc.wait()
        proc.stdout.close()
    return files


def _git_date(when: datetime) -> str:
    """The deadline as git reads a date without guessing: ``@`` and the Unix time, in whole
    seconds (git's dates have no fractions; a written date past 2099 it would misread)."""
    return f"@{math.floor(when.timestamp())}"
