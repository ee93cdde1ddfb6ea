"""Students' git repositories made in a test: commits with set dates, files as given."""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Mapping
from pathlib import Path

from conftest import ROOT

CORRECT = ROOT / "tests" / "submissions" / "correct"
LEAK = ROOT / "tests" / "submissions" / "leak"
HAS_GIT = shutil.which("git") is not None


def shader(name: str, source: Path = CORRECT) -> str:
    """One of the class's own shaders (tests/submissions) as text."""
    return (source / name).read_text()


def git(repo: Path, *args: str, date: str | None = None, author_date: str | None = None
        ) -> str:
    """git in ``repo``, without the user's configuration; ``date`` the committer's (and,
    unless ``author_date``, the author's) date."""
    env = {"PATH": os.environ["PATH"], "HOME": str(repo), "GIT_CONFIG_NOSYSTEM": "1",
           "GIT_CONFIG_GLOBAL": "/dev/null", "GIT_AUTHOR_NAME": "Student",
           "GIT_AUTHOR_EMAIL": "student@example.org", "GIT_COMMITTER_NAME": "Student",
           "GIT_COMMITTER_EMAIL": "student@example.org", "LC_ALL": "C"}
    if date:
        env["GIT_COMMITTER_DATE"] = date
        env["GIT_AUTHOR_DATE"] = author_date or date
    out = subprocess.run(["git", *args], cwd=repo, env=env, capture_output=True, text=True,
                         check=True)
    return out.stdout.strip()


def commit(repo: Path, files: Mapping[str, str | None], message: str, date: str,
           author_date: str | None = None) -> str:
    """Write (or, for None, delete) ``files`` and commit them at ``date``; the commit's sha."""
    if not (repo / ".git").exists():
        repo.mkdir(parents=True, exist_ok=True)
        git(repo, "init", "-q", "-b", "main")
    for rel, text in files.items():
        path = repo / rel
        if text is None:
            path.unlink()
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    git(repo, "add", "-A")
    git(repo, "commit", "-q", "--allow-empty", "-m", message, date=date,
        author_date=author_date)
    return git(repo, "rev-parse", "HEAD")


def course_shaders(prefix: str, source: Path = CORRECT,
                   rename: Mapping[str, str] | None = None) -> dict[str, str]:
    """The six shader files of a class submission under ``prefix`` (names changed by
    ``rename``)."""
    rename = rename or {}
    return {f"{prefix}{rename.get(n, n)}": shader(n, source)
            for n in ("constant.vert", "lit.vert", "constant.frag", "lambert.frag",
                      "phong.frag", "blinn.frag")}


def snapshot(folder: Path) -> dict[str, tuple[int, int, bytes]]:
    """Every file under ``folder`` with its mode, modification time and bytes (links as
    their target): what must not change when a repository is read."""
    out = {}
    for p in sorted(folder.rglob("*")):
        st = p.lstat()
        data = str(p.readlink()).encode() if p.is_symlink() else (
            p.read_bytes() if p.is_file() else b"")
        out[p.relative_to(folder).as_posix()] = (st.st_mode, st.st_mtime_ns, data)
    return out
