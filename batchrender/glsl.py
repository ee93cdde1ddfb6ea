"""GLSL programs as descriptions and sources: what a program is built from
(:class:`ProgramSpec`), the uniform names a shader may use for each input (the alias
table), and its sources — found, with defines injected, includes resolved and compile
errors mapped back to their files.

The built-in shaders live in the repository's ``shaders/`` (shipped inside the wheel as
``batchrender/shaders``). A program is named by a :class:`ProgramSpec` — two files and the
``#define``s of the effects its scene uses — and compiled once per context
(:mod:`batchrender.gl.resources`).

Line numbers survive: the defines go after ``#version`` followed by ``#line 2 0``, and an
``#include "x.glsl"`` becomes ``#line k·LINE_BASE+1 k`` + the file + ``#line n 0``, so the
driver's ``k:line`` in an error message maps back to one file and its own line. The file is
encoded in the line number too, because Mesa reports some errors (an undeclared identifier)
with source string 0 but the right line.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from .errors import ShaderError
from .sandbox import UnsafePath, resolve_inside

_INCLUDE = re.compile(r'^[ \t]*#[ \t]*include[ \t]+"([^"]+)"[ \t]*$')
_VERSION = re.compile(r"^[ \t]*#[ \t]*version\b")
MAX_SOURCE_BYTES = 1024 * 1024
MAX_INCLUDES = 16
#: included file k starts at line k·LINE_BASE + 1 (more lines than a MAX_SOURCE_BYTES file has)
LINE_BASE = 10_000_000

#: Canonical uniform → the names a course shader may use for it (first found wins).
DEFAULT_ALIASES: dict[str, tuple[str, ...]] = {
    "modelMatrix": ("modelMatrix", "model", "uModel"),
    "viewMatrix": ("viewMatrix", "view", "uView"),
    "projectionMatrix": ("projectionMatrix", "projectMatrix", "projection", "uProjection"),
    "normalMatrix": ("normalMatrix", "uNormalMatrix"),
    "cameraPosition": ("cameraPosition", "viewPosition", "eyePosition", "cameraPos", "viewPos",
                       "eyePos"),
    "lightPosition": ("lightPosition", "lightPos"),
    "lightColor": ("lightColor", "lightColour"),
    "lightAttenuation": ("lightAttenuation",),
    "materialColor": ("materialColor", "objectColor", "color"),
    "materialAmbient": ("materialAmbient", "ambientStrength", "ambient"),
    "materialDiffuse": ("materialDiffuse", "diffuseStrength", "diffuse"),
    "materialSpecular": ("materialSpecular", "specularStrength", "specular"),
    "materialShininess": ("materialShininess", "shininess"),
    "objectId": ("objectId",),
    "lightCount": ("lightCount",),  # int: lights in use (the all-effects program's loop bound)
    "specularModel": ("specularModel",),  # int: 0 none, 1 phong, 2 blinn (SPECULAR == 3)
    "unlitMaterial": ("unlitMaterial",),  # int: 1 for a constant material (all-effects)
}


@cache
def shader_dir() -> Path:
    """The built-in shaders: inside the installed package, else the source tree's top level."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "shaders", here.parent / "shaders"):
        if (candidate / "lit.frag").is_file():
            return candidate
    raise FileNotFoundError(f"built-in shaders not found next to {here}")


@dataclass(frozen=True)
class ProgramSpec:
    """What a program is built from; hashable, the key of the per-context program cache.

    ``root`` is the folder includes may come from (the shader dir, or a submission's folder).
    """

    vertex: Path
    fragment: Path
    defines: tuple[tuple[str, int], ...] = ()
    root: Path | None = None

    @property
    def label(self) -> str:
        d = " ".join(f"{k}={v}" for k, v in self.defines)
        return f"{self.vertex.name}+{self.fragment.name}" + (f" [{d}]" if d else "")


@dataclass(frozen=True)
class Source:
    """Expanded GLSL text and the file behind each source-string number."""

    text: str
    files: tuple[Path, ...]


def _read(path: Path) -> str:
    try:
        if path.stat().st_size > MAX_SOURCE_BYTES:
            raise ShaderError(f"{path}: larger than {MAX_SOURCE_BYTES} bytes")
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ShaderError(f"{path}: not UTF-8 text") from None
    except OSError as e:
        raise ShaderError(f"{path}: cannot read: {e.strerror or e}") from None


def expand(path: Path, defines: tuple[tuple[str, int], ...], root: Path) -> Source:
    """Read ``path``, insert ``defines`` after ``#version``, resolve includes inside ``root``."""
    files: list[Path] = [path]
    lines = _read(path).splitlines()
    vi = next((i for i, line in enumerate(lines) if _VERSION.match(line)), None)
    if vi is None:
        raise ShaderError(f"{path}:1: no #version line (the course uses '#version 330 core')")
    out = lines[: vi + 1]
    out += [f"#define {k} {int(v)}" for k, v in defines]
    out.append(f"#line {vi + 2} 0")
    out += _expand_lines(lines[vi + 1 :], vi + 2, 0, path, root, files, depth=0)
    return Source("\n".join(out) + "\n", tuple(files))


def _expand_lines(
    lines: list[str], first: int, string: int, path: Path, root: Path, files: list[Path],
    depth: int,
) -> list[str]:
    out: list[str] = []
    for n, line in enumerate(lines, start=first):
        m = _INCLUDE.match(line)
        if not m:
            out.append(line)
            continue
        if depth >= 4 or len(files) >= MAX_INCLUDES:
            raise ShaderError(f"{path}:{n}: includes nest too deep or too many")
        try:
            inc = resolve_inside(root, m.group(1))
        except UnsafePath as e:
            raise ShaderError(f"{path}:{n}: #include \"{m.group(1)}\": {e}") from None
        files.append(inc)
        k = len(files) - 1
        out.append(f"#line {k * LINE_BASE + 1} {k}")
        out += _expand_lines(_read(inc).splitlines(), 1, k, inc, root, files, depth + 1)
        out.append(f"#line {string * LINE_BASE + n + 1} {string}")
    return out


# Mesa: "0:12(5): error: ...", others: "0(12) : error ..."
_DIAG = re.compile(r"^\s*(\d+)[:(](\d+)\)?(?:\((\d+)\))?\s*:\s*(error|warning)\s*:?\s*(.*)$",
                   re.I)


def map_log(log: str, files: tuple[Path, ...]) -> list[str]:
    """Driver log lines → ``file:line: error: message`` for the lines that carry a location."""
    out = []
    for raw in log.splitlines():
        m = _DIAG.match(raw)
        if not m:
            continue
        s, line, kind, msg = int(m.group(1)), int(m.group(2)), m.group(4).lower(), m.group(5)
        if line > LINE_BASE:  # an included file's line: trust the file it encodes
            s, line = divmod(line, LINE_BASE)
        where = files[s] if 0 <= s < len(files) else Path(f"<source {s}>")
        out.append(f"{where}:{line}: {kind}: {msg.strip()}")
    return out


def compile_error(stage: str, log: str, source: Source | None, spec: ProgramSpec) -> ShaderError:
    """A moderngl compile/link failure → :class:`ShaderError` naming files and their lines."""
    mapped = map_log(log, source.files) if source else []
    if mapped:
        return ShaderError("\n".join(mapped))
    detail = " ".join(line.strip() for line in log.splitlines()
                      if line.strip() and not set(line.strip()) <= {"="})
    return ShaderError(f"{spec.vertex} + {spec.fragment}: {stage} failed: {detail[:2000]}")
