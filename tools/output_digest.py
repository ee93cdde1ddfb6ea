"""Digest of everything batchrender writes for the shipped scenes and the synthetic class.

    python tools/output_digest.py DIGEST.json          # write the digest of this checkout
    python tools/output_digest.py DIGEST.json --against OLD.json   # and compare with OLD

Renders ``scenes/*.json`` (``batchrender --out``), runs ``batchrender check`` over that
folder and grades ``tests/submissions`` with the shipped rubric, each into
``out/digest/`` (emptied first: paths appear in messages), then hashes every file
written. Measured durations are the only parts that differ between two runs of the same
code, so they are left out: the frame records' timing fields (``*_ms``), the grader's
``timing.json``, and the figures in progress lines. What the
commands print (minus those) is hashed too. Used to show that a refactoring changed no
output byte; exits 1 when ``--against`` finds a difference.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
_MS = re.compile(r"\d+(?:\.\d+)? ms")
_SECONDS = re.compile(r"\d+(?:\.\d+)? s\b")


def _strip(obj: Any) -> Any:
    """A JSON value without its measured durations (keys ending in ``_ms``, ``seconds``)."""
    if isinstance(obj, dict):
        return {k: _strip(v) for k, v in obj.items()
                if not (k.endswith("_ms") or k in ("seconds", "wall_s", "cpu_s"))}
    if isinstance(obj, list):
        return [_strip(v) for v in obj]
    return obj


def _digest_file(path: Path) -> str:
    data = path.read_bytes()
    if path.suffix == ".json":
        data = json.dumps(_strip(json.loads(data)), sort_keys=False).encode()
    return hashlib.sha256(data).hexdigest()


def _run(args: list[str], cwd: Path) -> str:
    p = subprocess.run([sys.executable, "-m", "batchrender", *args], cwd=cwd,
                       capture_output=True, text=True, check=False)
    text = f"exit {p.returncode}\n{p.stdout}{p.stderr}"
    return _SECONDS.sub("S s", _MS.sub("T ms", text))


def digest(tmp: Path) -> dict[str, str]:
    out: dict[str, str] = {}
    render, grades = tmp / "render", tmp / "grades"
    scenes = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "scenes").glob("*.json"))
    logs = {
        "render": _run(["--quiet", "--out", str(render), *scenes], ROOT),
        "check": _run(["check", str(render)], ROOT),
        "grade": _run(["grade", str(ROOT / "tests" / "submissions"), "--out", str(grades),
                       "--workers", "2", "--quiet"], ROOT),
    }
    for name, text in logs.items():
        out[f"<stdout of {name}>"] = hashlib.sha256(text.encode()).hexdigest()
    for path in sorted(p for p in tmp.rglob("*") if p.is_file()):
        rel = str(path.relative_to(tmp))
        if path.name == "timing.json" or ".cache" in path.relative_to(tmp).parts:
            continue  # measured durations; the GL driver's shader cache (not an output)
        out[rel] = _digest_file(path)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("digest", type=Path)
    ap.add_argument("--against", type=Path)
    args = ap.parse_args()
    # one fixed folder: absolute paths end up in messages, and must be the same every run
    work = ROOT / "out" / "digest"
    shutil.rmtree(work, ignore_errors=True)
    d = digest(work)
    args.digest.write_text(json.dumps(d, indent=1) + "\n")
    print(f"{len(d)} outputs hashed → {args.digest}")
    if args.against is None:
        return 0
    old = json.loads(args.against.read_text())
    changed = sorted(k for k in old.keys() & d.keys() if old[k] != d[k])
    gone, new = sorted(old.keys() - d.keys()), sorted(d.keys() - old.keys())
    for k in changed:
        print(f"changed: {k}")
    for k in gone:
        print(f"missing: {k}")
    for k in new:
        print(f"new:     {k}")
    same = len(old.keys() & d.keys()) - len(changed)
    print(f"{same} of {len(old)} outputs identical, {len(changed)} changed, {len(gone)} missing, "
          f"{len(new)} new")
    return 1 if changed or gone or new else 0


if __name__ == "__main__":
    raise SystemExit(main())
