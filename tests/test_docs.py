"""The documentation holds together: every relative link in README.md, docs/ and bench/
reaches a file (and, for ``#anchor``, a heading of it), every path, module, function and
make target they name exists, every Sphinx role in the package's docstrings resolves, and
every finding code the grader can give is explained in docs/grading.md."""

from __future__ import annotations

import ast
import builtins
import fnmatch
import importlib
import importlib.util
import inspect
import json
import re
from functools import cache
from pathlib import Path
from typing import Any

from batchrender.grade.results import CODES

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")),
         *sorted((ROOT / "bench").glob("*.md"))]
_FENCE = re.compile(r"```.*?```", re.S)
_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


def anchors(page: Path) -> set[str]:
    """GitHub's heading anchors: lower case, punctuation dropped, spaces → '-', repeats -1…"""
    out: set[str] = set()
    seen: dict[str, int] = {}
    for line in _FENCE.sub("", page.read_text()).splitlines():
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", m.group(1)).replace("`", "")
        slug = re.sub(r"[^\w\- ]", "", text.replace("*", "").strip().lower()).replace(" ", "-")
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def test_every_relative_link_resolves() -> None:
    broken = []
    for page in PAGES:
        for m in _LINK.finditer(_FENCE.sub("", page.read_text())):
            target = m.group(1)
            if re.match(r"^[a-z]+:", target):
                continue
            path, _, anchor = target.partition("#")
            dest = (page.parent / path).resolve() if path else page
            where = f"{page.relative_to(ROOT)}: {target}"
            if not dest.exists():
                broken.append(f"{where} (no such file)")
            elif anchor and (dest.suffix != ".md" or anchor not in anchors(dest)):
                broken.append(f"{where} (no such heading)")
    assert not broken, broken


def test_every_finding_code_is_documented() -> None:
    text = (ROOT / "docs" / "grading.md").read_text()
    assert [c for c in CODES if f"`{c}`" not in text] == []


def test_the_readme_is_a_front_door() -> None:
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 250
    assert "make render" in text and "make test" in text


# ---- every path, module and function the pages name exists ---------------------------------
# What a page names in `code`: a path in the repository (or a glob of one), a module
# (`python -m bench.x`, `batchrender.gl.calls`), a module's or class's name
# (`runner.grade_class`, `Gpu.trim`), a function called (`shader_dir()`), a make target.
# Paths that .gitignore lists are made by a run (out/, .venv, bench/.venv-pyrender) and
# are not looked for; nor are placeholders (`out/<scene>/`), absolute paths or ../shared.
_SPAN = re.compile(r"`([^`\n]+)`")
_DOTTED = re.compile(r"([A-Za-z_]\w*(?:\.[A-Za-z_]\w*)+)(\(.*\))?")
_CALL = re.compile(r"([A-Za-z_]\w*)\((.*)\)")
PACKAGES = ("batchrender", "bench", "tools")
SOURCES = [p for top in (*PACKAGES, "tests") for p in sorted((ROOT / top).rglob("*.py"))]
SHADERS = [p for p in sorted((ROOT / "shaders").iterdir()) if p.is_file()]


def spans(page: Path) -> list[str]:
    return _SPAN.findall(_FENCE.sub("", page.read_text()))


def ignored(rel: str) -> bool:
    """Whether .gitignore ignores ``rel`` (or a folder it is in): what a run makes."""
    patterns = [line.strip() for line in (ROOT / ".gitignore").read_text().splitlines()
                if line.strip() and not line.startswith("#")]
    parts = rel.strip("/").split("/")
    for i in range(1, len(parts) + 1):
        for pat in patterns:
            p = pat.strip("/")
            if pat.startswith("/") or "/" in p:
                if fnmatch.fnmatch("/".join(parts[:i]), p):
                    return True
            elif fnmatch.fnmatch(parts[i - 1], p):
                return True
    return False


def _top_level() -> set[str]:
    return {p.name for p in ROOT.iterdir() if not ignored(p.name) and p.name != ".git"}


def path_problem(span: str) -> str | None:
    """Why ``span``, read as a path, names nothing in the repository (None: it does, or it
    is not a repository path)."""
    if (any(c in span for c in " <>{}$=:,;()") or "//" in span
            or span.startswith(("/", "~", ".."))):
        return None
    bare = "/" not in span.rstrip("/")
    if bare:  # a bare file name: only module files are checked (others are outputs' names)
        if span.endswith(".py") and not any(p.name == span for p in SOURCES):
            return "no such .py file"
        return None
    first = span.split("/")[0]
    if first in _top_level():
        bases = [ROOT]
    elif (ROOT / "batchrender" / first).is_dir() or (ROOT / "bench" / first).is_dir():
        bases = [ROOT / "batchrender", ROOT / "bench"]  # a package's own folder: gl/calls.py
    else:
        return None  # out/, OUT/, DIR/, ../shared: made by a run, or not the repository's
    if ignored(span):
        return None
    if any(ch in span for ch in "*?["):
        hits = [f for b in bases for f in b.glob(span.rstrip("/"))]
        return None if hits else "matches no file"
    return None if any((b / span).exists() for b in bases) else "no such file or folder"


def _schema_path(parts: list[str]) -> bool:
    """Whether ``a.b.c`` is a key path of the scene format (docs/scene.schema.json)."""
    schema = json.loads((ROOT / "docs" / "scene.schema.json").read_text())
    defs = schema.get("$defs", {})

    def nodes(n: Any) -> list[Any]:
        if not isinstance(n, dict):
            return []
        if "$ref" in n:
            return nodes(defs[n["$ref"].rsplit("/", 1)[1]])
        out = [n]
        for k in ("anyOf", "oneOf", "allOf"):
            for sub in n.get(k, []):
                out += nodes(sub)
        if isinstance(n.get("items"), dict):
            out += nodes(n["items"])
        return out

    level = nodes(schema)
    for part in parts:
        nxt = []
        for n in level:
            if part in n.get("properties", {}):
                nxt += nodes(n["properties"][part])
            elif part.isupper() and isinstance(n.get("additionalProperties"), dict):
                nxt += nodes(n["additionalProperties"])
        if not nxt:
            return False
        level = nxt
    return True


@cache
def _classes() -> dict[str, list[str]]:
    """Each class defined in the package → the modules defining it."""
    out: dict[str, list[str]] = {}
    for p in (ROOT / "batchrender").rglob("*.py"):
        mod = ".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.ClassDef):
                out.setdefault(node.name, []).append(mod)
    return out


def _has(obj: Any, name: str) -> bool:
    if hasattr(obj, name):
        return True
    if inspect.isclass(obj):  # a field without a default, an attribute set in __init__
        fields = {*getattr(obj, "__annotations__", {}), *getattr(obj, "model_fields", {})}
        return name in fields or re.search(rf"self\.{name}\b", inspect.getsource(obj)) is not None
    return False


def resolve(dotted: str) -> bool:
    """Whether ``a.b.c`` is a module, or a module's name (then attributes of it)."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        name = ".".join(parts[:i])
        try:
            found = importlib.util.find_spec(name) is not None
        except ModuleNotFoundError:
            found = False
        if found:
            obj: Any = importlib.import_module(name)
            for attr in parts[i:]:
                if not _has(obj, attr):
                    return False
                obj = getattr(obj, attr, None)
            return True
    return False


def _modules() -> dict[str, str]:
    """A module's short name (``runner``, ``transforms``, ``support``) → its full name."""
    out = {}
    for top in ("batchrender", "bench"):
        for p in sorted((ROOT / top).rglob("*.py")):
            full = ".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
            out.setdefault(full.rsplit(".", 1)[-1], full)
    return out


def dotted_problem(span: str) -> str | None:
    """Why a dotted ``span`` names no module, function or attribute (None: it does, or it
    is not Python's: a scene key such as ``render.msaa``, a report key, a file name)."""
    m = _DOTTED.fullmatch(span)
    if not m:
        return None
    name, called = m.group(1), m.group(2) is not None
    parts = name.split(".")
    modules = _modules()
    if parts[0] in PACKAGES:
        full = [name]
    elif parts[0] in _classes():  # Gpu.trim, Frame.rgba
        full = [f"{mod}.{name}" for mod in _classes()[parts[0]]]
    elif parts[0] in modules and not _schema_path(parts) and (called or "_" in parts[-1]):
        full = [f"{modules[parts[0]].rsplit('.', 1)[0]}.{name}"]  # runner.grade_class
    else:
        return None
    return None if any(resolve(f) for f in full) else "no such module or name"


@cache
def _code_text() -> str:
    return "\n".join(p.read_text() for p in (*SOURCES, *SHADERS))


def call_problem(span: str) -> str | None:
    """Why ``name(…)`` names no function: neither defined nor called by any of the code
    (Python, the shaders) nor a Python builtin."""
    m = _CALL.fullmatch(span)
    if not m or "." in m.group(1):
        return None
    name = m.group(1)
    if hasattr(builtins, name) or re.search(rf"\b{name}\(", _code_text()):
        return None
    return "no such function"


def make_targets() -> set[str]:
    text = (ROOT / "Makefile").read_text()
    return {t for line in re.findall(r"^([\w .-]+):(?!=)", text, re.M) for t in line.split()}


def test_every_named_path_module_and_function_exists() -> None:
    missing = []
    for page in PAGES:
        where = page.relative_to(ROOT)
        for span in spans(page):
            for check in (path_problem, dotted_problem, call_problem):
                why = check(span)
                if why:
                    missing.append(f"{where}: `{span}`: {why}")
        # commands, in `code` or in a code block: `python -m bench.x`, `make lock`
        code = "\n".join([*spans(page), *_FENCE.findall(page.read_text())])
        for mod in re.findall(r"python -m ([\w.]*\w)(?![\w<])", code):
            if mod not in ("pip", "venv") and not resolve(mod):
                missing.append(f"{where}: python -m {mod}: no such module")
        for target in re.findall(r"^\s*make ([a-z][\w-]*)", code, re.M):
            if target not in make_targets():
                missing.append(f"{where}: make {target}: no such target in the Makefile")
    assert not missing, "\n".join(missing)


@cache
def _defined() -> set[str]:
    """Every name the package defines: functions, classes, assigned names, submodules."""
    out = set()
    for p in (ROOT / "batchrender").rglob("*.py"):
        out.add(p.stem)
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                out.add(node.name)
            elif isinstance(node, ast.Name | ast.Attribute) and isinstance(node.ctx, ast.Store):
                out.add(node.id if isinstance(node, ast.Name) else node.attr)
            elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                out.add(node.target.id)
    return out


def test_every_sphinx_role_in_the_package_resolves() -> None:
    # :func:`x`, :class:`x`, :meth:`x`, :mod:`x`, :attr:`x`, :data:`x` in batchrender's
    # docstrings: an importable name, or one the package defines (a method named from its
    # class's docstring, `str.splitlines` from Python's builtins)
    missing = []
    for p in sorted((ROOT / "batchrender").rglob("*.py")):
        for target in re.findall(r":(?:func|class|meth|mod|attr|data):`~?\.*([\w.]+)`",
                                 p.read_text()):
            last, first = target.rsplit(".", 1)[-1], target.split(".")[0]
            if not (resolve(target) or last in _defined() or hasattr(builtins, first)):
                missing.append(f"{p.relative_to(ROOT)}: {target}")
    assert not missing, "\n".join(missing)
