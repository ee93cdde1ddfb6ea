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

Files as students have them:

- **One file, two stages**: a file with ``#type vertex`` / ``#type fragment`` sections (an
  engine convention; also ``#shader vertex``, and ``vert``/``vs``, ``frag``/``fs``/``pixel``)
  is split by :func:`expand`'s ``stage``. The other section's lines, and the lines before the
  first marker, become empty lines, so every line keeps its own number and an error on the
  file's line N is reported as ``file:N`` (empty lines may precede ``#version``).
- **Bytes as they are**: a file that is not UTF-8 (cp1252 in a comment) is decoded as
  latin-1, which maps every byte to one character, so the driver gets every comment byte
  (moderngl passes UTF-8 on; bytes in a comment are harmless) and messages stay readable. A
  UTF-8 byte-order mark is dropped (Mesa refuses it), a UTF-16 file (with its mark) decoded.
  Lines end at ``\n``, ``\r\n`` or ``\r`` only, as the GLSL preprocessor counts them (not at
  the other characters :meth:`str.splitlines` breaks at, such as latin-1's ``\x85``).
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
#: a section marker of a one-file program: ``#type vertex``, ``#shader fragment``
_SECTION = re.compile(r"^[ \t]*#[ \t]*(?:type|shader)[ \t]+([A-Za-z]+)[ \t]*(?://.*)?$")
_NEWLINE = re.compile(r"\r\n|\r|\n")
#: a ``#line`` directive of the file itself: it would break the mapping of logs to file:line
_LINE = re.compile(r"^[ \t]*#[ \t]*line\b")
_STATEMENT_END = re.compile(r"[;{}]")
#: the words a section marker may use for each stage
STAGE_WORDS: dict[str, tuple[str, ...]] = {
    "vertex": ("vertex", "vert", "vs"),
    "fragment": ("fragment", "frag", "fs", "pixel", "ps"),
}
MAX_SOURCE_BYTES = 1024 * 1024
MAX_INCLUDES = 16
#: the longest line, and the longest statement (characters between ``;``, ``{`` and ``}``),
#: a file may have: Mesa's compiler recurses per operand and overflows its stack (a
#: segfault, the whole batch) on a statement of some 24,000 operands
MAX_LINE_CHARS = 64 * 1024
MAX_STATEMENT_CHARS = 16 * 1024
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
    # int: the node index the built-in fragment shaders write beside the colour (the
    # check's pixel spots; BODY_WRITERS)
    "batchrenderBody": ("batchrenderBody",),
}


@cache
def shader_dir() -> Path:
    """The built-in shaders: inside the installed package, else the source tree's top level
    (looked up once: every program spec and compile-check asks)."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "shaders", here.parent / "shaders"):
        if (candidate / "lit.frag").is_file():
            return candidate
    raise FileNotFoundError(f"built-in shaders not found next to {here}")


#: the analytic sphere's shaders, in shader_dir()
EXACT_SPHERE = ("sphere_exact.vert", "sphere_exact.frag")
#: the built-in fragment shaders that write ``fragBody`` at location 1 (from the uniform
#: ``batchrenderBody``) beside the colour
BODY_WRITERS = ("constant.frag", "lit.frag", "sphere_exact.frag")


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
    def exact_sphere(self) -> bool:
        """Whether this is the analytic sphere's program (its fragment shader finds the
        surface; its bound is drawn with clip distances and, beyond the near plane, culled)."""
        return self.fragment == shader_dir() / EXACT_SPHERE[1]

    @property
    def writes_body(self) -> bool:
        """Whether the fragment shader is one of batchrender's own, which write each
        fragment's body beside its colour (the check's pixel spots); a scene's own does not."""
        return self.fragment.parent == shader_dir() and self.fragment.name in BODY_WRITERS

    @property
    def label(self) -> str:
        d = " ".join(f"{k}={v}" for k, v in self.defines)
        return f"{self.vertex.name}+{self.fragment.name}" + (f" [{d}]" if d else "")


@dataclass(frozen=True)
class Source:
    """Expanded GLSL text and the file behind each source-string number; ``stage`` is the
    stage it was expanded for (``"vertex"``, ``"fragment"``; None: not said)."""

    text: str
    files: tuple[Path, ...]
    stage: str | None = None


class CompileError(ShaderError):
    """A compile or link failure: ``stage`` is the stage that failed (``"vertex"``,
    ``"fragment"``, or ``"link"``; None when the driver did not say), ``file`` the file its
    first located message names (an ``#include``d file, or a one-file program's own file)."""

    def __init__(self, message: str, stage: str | None = None,
                 file: Path | None = None) -> None:
        super().__init__(message)
        self.stage, self.file = stage, file


def decode(data: bytes) -> str:
    """Shader bytes → text, never failing: UTF-8 (without a byte-order mark), UTF-16 with
    its mark, else latin-1 (one character per byte: cp1252 comments pass through)."""
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        try:
            return data.decode("utf-16")
        except UnicodeDecodeError:
            pass
    data = data.removeprefix(b"\xef\xbb\xbf")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def split_lines(text: str) -> list[str]:
    """Lines as the GLSL preprocessor counts them (``\n``, ``\r\n``, ``\r``)."""
    lines = _NEWLINE.split(text)
    if lines and lines[-1] == "":
        lines.pop()
    return lines


def read_source(path: Path) -> str:
    """A shader file's text (:func:`decode`); :class:`ShaderError` if unreadable or too big."""
    try:
        if path.stat().st_size > MAX_SOURCE_BYTES:
            raise ShaderError(f"{path}: larger than {MAX_SOURCE_BYTES} bytes")
        return decode(path.read_bytes())
    except OSError as e:
        raise ShaderError(f"{path}: cannot read: {e.strerror or e}") from None


def _check_lines(lines: list[str], first: int, path: Path) -> None:
    """Refuse what the driver must not see: a NUL byte, a ``#line`` of the file's own (its
    errors could not be mapped back to file:line), a line over :data:`MAX_LINE_CHARS`, a
    statement over :data:`MAX_STATEMENT_CHARS` (``//`` comments not counted) — with the
    file and line."""
    run, start = 0, first
    for n, line in enumerate(lines, start=first):
        if "\x00" in line:  # the driver reads a source up to its first NUL: "lacks main"
            raise ShaderError(f"{path}:{n}: a NUL byte at column {line.index(chr(0)) + 1}: "
                              "expected text (the GL driver would end the source there)")
        if len(line) > MAX_LINE_CHARS:
            raise ShaderError(f"{path}:{n}: a line of {len(line)} characters; at most "
                              f"{MAX_LINE_CHARS}")
        if _LINE.match(line):
            raise ShaderError(f"{path}:{n}: '{line.strip()[:60]}': a #line directive is not "
                              "allowed (batchrender maps compile errors to each file's own "
                              "lines)")
        code = line.split("//", 1)[0]  # a // comment is no part of a statement
        if run == 0:
            if not code.strip():
                continue
            start = n
        parts = _STATEMENT_END.split(code)
        run += len(parts[0]) + 1
        longest = max([run, *(len(x) for x in parts[1:-1])])
        if longest > MAX_STATEMENT_CHARS:
            raise ShaderError(f"{path}:{start if longest == run else n}: a statement of more "
                              f"than {MAX_STATEMENT_CHARS} characters (the GLSL compiler "
                              f"cannot take one so long); at most {MAX_STATEMENT_CHARS}")
        if len(parts) > 1:
            run, start = (len(parts[-1]) + 1 if parts[-1].strip() else 0), n


def _stage_of_word(word: str) -> str | None:
    w = word.lower()
    return next((s for s, words in STAGE_WORDS.items() if w in words), None)


def sections(lines: list[str], path: Path) -> dict[str, tuple[int, int]]:
    """A one-file program's sections: stage → (first, end) line indices of its body (the
    marker line excluded). Empty for an ordinary file. Refuses a stage other than vertex
    and fragment, or one given twice."""
    marks: list[tuple[int, str]] = []
    for i, line in enumerate(lines):
        m = _SECTION.match(line)
        if not m:
            continue
        stage = _stage_of_word(m.group(1))
        if stage is None:
            raise ShaderError(f"{path}:{i + 1}: section '{line.strip()}': only vertex and "
                              "fragment sections are graded ('#type vertex', "
                              "'#type fragment')")
        if any(s == stage for _, s in marks):
            raise ShaderError(f"{path}:{i + 1}: a second {stage} section")
        marks.append((i, stage))
    return {stage: (i + 1, marks[k + 1][0] if k + 1 < len(marks) else len(lines))
            for k, (i, stage) in enumerate(marks)}


def stages_in(text: str) -> tuple[str, ...]:
    """The stages a one-file program holds (empty: an ordinary file, or unreadable marks)."""
    try:
        return tuple(sections(split_lines(text), Path("<text>")))
    except ShaderError:
        return ()


def _section(lines: list[str], stage: str | None, path: Path
             ) -> tuple[list[str], int | None]:
    """``lines`` with everything outside ``stage``'s section made empty (line numbers kept),
    and the line of its marker (None for an ordinary file)."""
    found = sections(lines, path)
    if not found:
        return lines, None
    if stage not in found:
        have = " and ".join(f"'#type {s}'" for s in found)
        want = f"a '#type {stage}' section" if stage else "its stage chosen (vertex or fragment)"
        raise ShaderError(f"{path}: a one-file program with {have}; it needs {want}")
    first, end = found[stage]
    return ["" if not first <= i < end else line for i, line in enumerate(lines)], first


def expand(path: Path, defines: tuple[tuple[str, int], ...], root: Path,
           stage: str | None = None) -> Source:
    """Read ``path``, insert ``defines`` after ``#version``, resolve includes inside ``root``.

    ``stage`` (``"vertex"`` or ``"fragment"``) picks that section of a one-file program
    (``#type vertex`` / ``#type fragment``); an ordinary file is used whole."""
    files: list[Path] = [path]
    lines, marker = _section(split_lines(read_source(path)), stage, path)
    _check_lines(lines, 1, path)
    vi = next((i for i, line in enumerate(lines) if _VERSION.match(line)), None)
    if vi is None:
        where = f" in its {stage} section" if marker else ""
        raise ShaderError(f"{path}:{marker or 1}: no #version line{where} (the course uses "
                          "'#version 330 core')")
    out = lines[: vi + 1]
    out += [f"#define {k} {int(v)}" for k, v in defines]
    out.append(f"#line {vi + 2} 0")
    out += _expand_lines(lines[vi + 1 :], vi + 2, 0, path, root, files, depth=0)
    text = "\n".join(out) + "\n"
    if (size := len(text.encode("utf-8", "surrogatepass"))) > MAX_SOURCE_BYTES:
        raise ShaderError(f"{path}: {size} bytes with its includes; at most "
                          f"{MAX_SOURCE_BYTES}")
    return Source(text, tuple(files), stage)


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
        except (UnsafePath, OSError) as e:  # OSError: a name too long, say
            why = e.strerror or e if isinstance(e, OSError) else e
            raise ShaderError(f"{path}:{n}: #include \"{m.group(1)[:300]}\": {why}") from None
        files.append(inc)
        k = len(files) - 1
        out.append(f"#line {k * LINE_BASE + 1} {k}")
        inc_lines = split_lines(read_source(inc))
        _check_lines(inc_lines, 1, inc)
        out += _expand_lines(inc_lines, 1, k, inc, root, files, depth + 1)
        out.append(f"#line {string * LINE_BASE + n + 1} {string}")
    return out


# Mesa: "0:12(5): error: ...", "0:2(1): preprocessor error: ...", others: "0(12) : error ..."
_DIAG = re.compile(r"^\s*(\d+)[:(](\d+)\)?(?:\((\d+)\))?\s*:\s*"
                   r"((?:preprocessor\s+)?(?:error|warning))\s*:?\s*(.*)$", re.I)


def _located(log: str, files: tuple[Path, ...]) -> list[tuple[Path, str]]:
    out = []
    for raw in split_lines(log):
        m = _DIAG.match(raw)
        if not m:
            continue
        s, line, msg = int(m.group(1)), int(m.group(2)), m.group(5)
        kind = " ".join(m.group(4).lower().split())
        if line > LINE_BASE:  # an included file's line: trust the file it encodes
            s, line = divmod(line, LINE_BASE)
        where = files[s] if 0 <= s < len(files) else Path(f"<source {s}>")
        out.append((where, f"{where}:{line}: {kind}: {msg.strip()}"))
    return out


def map_log(log: str, files: tuple[Path, ...]) -> list[str]:
    """Driver log lines → ``file:line: error: message`` (``preprocessor error`` for Mesa's
    preprocessor) for the lines that carry a location."""
    return [text for _, text in _located(log, files)]


def _failed_stage(stage: str, log: str, source: Source | None,
                  spec: ProgramSpec) -> str | None:
    if stage == "linking" or "Linker" in log:
        return "link"
    if source is not None and source.stage is not None:
        return source.stage
    if "vertex_shader" in log:
        return "vertex"
    if "fragment_shader" in log:
        return "fragment"
    if source is not None and source.files and spec.vertex != spec.fragment:
        return "vertex" if source.files[0] == spec.vertex else "fragment"
    return None


def compile_error(stage: str, log: str, source: Source | None, spec: ProgramSpec
                  ) -> CompileError:
    """A moderngl compile/link failure → :class:`CompileError` naming files and their lines,
    with the stage that failed."""
    failed = _failed_stage(stage, log, source, spec)
    located = _located(log, source.files) if source else []
    if located:
        return CompileError("\n".join(text for _, text in located), failed, located[0][0])
    detail = " ".join(line.strip() for line in split_lines(log)
                      if line.strip() and not set(line.strip()) <= {"="})
    files = (f"{spec.vertex}" if spec.vertex == spec.fragment
             else f"{spec.vertex} + {spec.fragment}")
    return CompileError(f"{files}: {stage} failed: {detail[:2000]}", failed,
                        source.files[0] if source and source.files else None)
