"""Headless Chromium for tests: screenshots and the DOM after load, from a file:// URL.

Debian's ``chromium`` package (``apt-get install chromium``); when it is absent the tests
that need it skip with the reason (:func:`chromium_or_skip`). Every call starts a fresh
browser with a fresh profile in a temporary folder and every network-facing feature off, so
a page that tried to load anything from the network would simply show without it.

    png = tmp_path / "page.png"
    screenshot(out / "index.html", png)              # then look at it
    dom = dump_dom(out / "index.html")               # the serialised DOM after load
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from conftest import HANG_S

#: Where Debian puts the browser: the real binary first (the /usr/bin wrapper only adds
#: flags from /etc/chromium.d and, in some versions, prints a harmless shell warning).
CANDIDATES = ("/usr/lib/chromium/chromium", "chromium", "chromium-browser", "google-chrome")

FLAGS = (
    "--headless",
    "--no-sandbox",  # root in a container: the setuid sandbox is unavailable
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
    "--mute-audio",
)

TIMEOUT_S = HANG_S


def find_chromium() -> str | None:
    """The Chromium executable, or None."""
    for c in CANDIDATES:
        path = c if Path(c).is_absolute() and os.access(c, os.X_OK) else shutil.which(c)
        if path:
            return path
    return None


def chromium_or_skip() -> str:
    """The executable's path; ``pytest.skip`` with the reason when there is none."""
    import pytest

    exe = find_chromium()
    if exe is None:
        pytest.skip("no Chromium (Debian: apt-get install chromium); tried "
                    + ", ".join(CANDIDATES))
    return exe


def _run(args: list[str], *, timeout: float = TIMEOUT_S) -> subprocess.CompletedProcess[str]:
    exe = find_chromium()
    if exe is None:
        raise FileNotFoundError("no Chromium executable (apt-get install chromium)")
    with tempfile.TemporaryDirectory(prefix="chromium-profile-") as profile:
        cmd = [exe, *FLAGS, f"--user-data-dir={profile}", *args]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                              check=False, env={**os.environ, "HOME": profile})
    if proc.returncode != 0:
        raise RuntimeError(f"chromium exited {proc.returncode}: {' '.join(cmd)}\n"
                           f"{proc.stderr[-2000:]}")
    return proc


def screenshot(html: Path, png: Path, width: int = 1280, height: int = 900) -> None:
    """Load ``html`` from disk and save a ``width`` × ``height`` PNG of the viewport."""
    png.parent.mkdir(parents=True, exist_ok=True)
    png.unlink(missing_ok=True)
    _run([f"--screenshot={png.resolve()}", f"--window-size={width},{height}",
          html.resolve().as_uri()])
    if not png.is_file():
        raise RuntimeError(f"chromium wrote no screenshot at {png}")


def dump_dom(html: Path, width: int = 1280, height: int = 900) -> str:
    """Load ``html`` from disk and return the DOM as serialised after load (``--dump-dom``)."""
    return _run([f"--window-size={width},{height}", "--dump-dom",
                 html.resolve().as_uri()]).stdout
