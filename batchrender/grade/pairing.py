"""Which vertex shader a student's C++ pairs with which fragment shader.

Read from the C++ text alone (nothing is compiled or run), statement by statement (the text
between two ``;``, comments removed):

- **A reference** to a shader file is a string literal naming it — its path as the C++
  writes it (``"../src/shaders/phong.frag"``, ``"..\\\\Cv\\\\shaders\\\\phong.frag"``, the end
  of ``shader_path + "phong.frag"``), matched case-insensitively against the tree's shader
  files: first from the C++ file's folder, else the one file whose path ends so, else the
  nearest of those to the C++ file (a ``GL_VERTEX_SHADER``/``GL_FRAGMENT_SHADER`` in the
  statement picks among files of both stages) — or a name bound to one (next point).
- **A name bound to a file**: a statement with one reference and an ``=`` before it binds
  the name before the ``=`` (``const char* phong = "shaders/phong.frag"``,
  ``Shader vs = Shader::fromFile(GL_VERTEX_SHADER, "common.vert")``); bound to two files, a
  name is forgotten. Names are looked up in the C++ file first, then in every file (a
  header's constants).
- **A pair**: a statement referring to exactly one vertex and one fragment shader
  (``new Shader("lambert.vert", "phong.frag")``, ``make_shared<ShaderProgram>(…)``,
  ``loadShader(…)``, a ``{ "a.vert", "b.frag" }`` initialiser, a builder's
  ``->setVertexShader("a.vert")->setFragmentShader("b.frag")``); a statement with more
  (a table of pairs) pairs within each innermost bracket group; or a statement referring
  to one vertex shader alone followed (statements without a reference skipped, at most four
  statements on) by one referring to one fragment shader alone, unless the next
  referring one also names a fragment shader alone or both are ``const`` declarations
  (whose names pair where they are used) — stage by stage:
  ``s->createShaderFromFile(GL_VERTEX_SHADER, …); s->…(GL_FRAGMENT_SHADER, …);``.
  A one-file program (``#type`` sections) referred to alone is a pair with itself.
  Each pair is kept with where it was first made (``Scene.cpp:42``) and the statement's own
  words (``phongShader``, ``m_Shaders["phong"]``: what gives a role when the files' names do
  not).
- **Shader source in the C++**: a string literal holding ``#version`` or ``gl_Position`` /
  ``gl_FragColor`` (a shader written into the program), by where it is.
"""

from __future__ import annotations

import bisect
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import PurePosixPath

CPP_EXTENSIONS = (".cpp", ".cc", ".cxx", ".c", ".h", ".hpp", ".hh", ".hxx", ".inl", ".ipp")
MAX_CPP_CHARS = 512 * 1024  #: of one C++ file read

# strings (raw ones too), character literals and comments, in one pass
_TOKEN = re.compile(
    r'(?P<raw>R"(?P<d>[^()\\\s"]{0,16})\((?P<rawbody>.*?)\)(?P=d)")'
    r'|(?P<str>"(?P<body>(?:[^"\\\n]|\\.)*)")'
    r"|(?P<chr>'(?:[^'\\\n]|\\.)*')"
    r"|(?P<line>//[^\n]*)"
    r"|(?P<block>/\*.*?\*/)", re.S)
_WORD = re.compile(r"[A-Za-z_]\w*")
_BIND = re.compile(r"([A-Za-z_]\w*)\s*(?:\[[^\]\n]{0,80}\])?\s*=(?!=)")
_STAGE_HINT = {"vertex": re.compile(r"\bGL_VERTEX_SHADER\b"),
               "fragment": re.compile(r"\bGL_FRAGMENT_SHADER\b")}
_SOURCE = re.compile(r"#\s*version\b|\bgl_Position\b|\bgl_FragColor\b")


@dataclass(frozen=True)
class Pair:
    vertex: str  #: the tree's paths
    fragment: str
    where: str  #: ``Scene.cpp:42``
    words: str  #: the statement's identifiers and other strings (for a role)

    def describe(self) -> str:
        files = (PurePosixPath(self.vertex).name if self.vertex == self.fragment else
                 f"{PurePosixPath(self.vertex).name} + {PurePosixPath(self.fragment).name}")
        return f"{self.where}: {files}"


@dataclass
class CppPairing:
    pairs: list[Pair] = field(default_factory=list)
    named: set[str] = field(default_factory=set)  #: shader files the C++ refers to
    inline: list[str] = field(default_factory=list)  #: file:line of shader source literals
    cpp_files: int = 0


@dataclass
class _Stmt:
    file: str
    code: str  #: comments blanked, each string literal ``""``
    lits: list[tuple[str, int, int]]  #: (body, line, offset in code)
    line: int  #: of the statement's first character
    breaks: list[int]  #: offsets of its newlines
    refs: list[tuple[int, str]] = field(default_factory=list)  #: (offset, shader file)

    def line_at(self, offset: int) -> int:
        return self.line + bisect.bisect_left(self.breaks, offset)


def is_cpp(path: str) -> bool:
    return PurePosixPath(path).suffix.lower() in CPP_EXTENSIONS


def _norm(literal: str) -> str:
    """A path as the C++ writes it → a relative posix path without ``./`` or ``../``."""
    text = literal.replace("\\\\", "/").replace("\\", "/")
    parts = [p for p in text.split("/") if p not in ("", ".")]
    while parts and parts[0] == "..":
        parts.pop(0)
    return "/".join(parts)


class _Resolver:
    """String literal → the tree's shader file it names (see the module docstring)."""

    def __init__(self, stages: Mapping[str, str]) -> None:
        self.stages = stages
        self.lower = {p.lower(): p for p in stages}
        self.by_name: dict[str, list[str]] = {}
        for p in stages:
            self.by_name.setdefault(PurePosixPath(p).name.lower(), []).append(p)

    def resolve(self, literal: str, cpp: str, hint: str | None) -> str | None:
        rel = _norm(literal).lower()
        if not rel or "\n" in rel or len(rel) > 300:
            return None
        name = PurePosixPath(rel).name
        cands = self.by_name.get(name)
        if not cands:
            return None
        here = PurePosixPath(cpp).parent
        joined = _norm((here / literal.replace("\\", "/")).as_posix()).lower()
        direct = [self.lower[k] for k in (joined, rel) if k in self.lower]
        if direct:
            return direct[0]
        ends = [p for p in cands if p.lower().endswith("/" + rel) or p.lower() == rel]
        if hint:
            staged = [p for p in ends if self.stages[p] in (hint, "both")]
            ends = staged or ends
        if len(ends) == 1:
            return ends[0]
        if not ends:
            return None
        return min(ends, key=lambda p: (-_common(PurePosixPath(p).parent, here), p))


def _common(a: PurePosixPath, b: PurePosixPath) -> int:
    n = 0
    for x, y in zip(a.parts, b.parts, strict=False):
        if x.lower() != y.lower():
            break
        n += 1
    return n


def _groups(code: str) -> list[tuple[int, int]]:
    """The spans of the bracket groups ``(…)``, ``{…}``, ``[…]`` of a statement."""
    spans: list[tuple[int, int]] = []
    stack: list[int] = []
    for k, ch in enumerate(code):
        if ch in "({[":
            stack.append(k)
        elif ch in ")}]" and stack:
            spans.append((stack.pop(), k + 1))
    spans += [(k, len(code)) for k in stack]
    return spans


def _innermost(spans: list[tuple[int, int]], offset: int, end: int) -> tuple[int, int]:
    inside = [s for s in spans if s[0] < offset and s[1] > offset]
    return min(inside, key=lambda s: s[1] - s[0]) if inside else (0, end)


def _statements(path: str, text: str) -> tuple[list[_Stmt], list[int]]:
    """The file's statements (the text between two ``;``, comments blanked, string
    literals kept aside), and the lines of literals that hold shader source."""
    clean: list[str] = []
    lits: list[tuple[int, str]] = []  # (offset in clean, body)
    inline: list[int] = []
    pos = 0
    size = 0  # characters in clean so far
    for m in _TOKEN.finditer(text):
        clean.append(text[pos:m.start()])
        tok = m.group(0)
        offset = size + m.start() - pos
        if m.group("str") is not None or m.group("raw") is not None:
            body = m.group("body") if m.group("str") is not None else m.group("rawbody")
            lits.append((offset, body))
            if _SOURCE.search(body):
                inline.append(offset)
            clean.append('""' + "\n" * tok.count("\n"))
        else:  # a comment: its newlines kept, so lines still count
            clean.append(" " + "\n" * tok.count("\n"))
        size = offset + len(clean[-1])
        pos = m.end()
    clean.append(text[pos:])
    code = "".join(clean)
    breaks = [m.start() for m in re.finditer("\n", code)]

    def line_of(offset: int) -> int:
        return bisect.bisect_left(breaks, offset) + 1

    out: list[_Stmt] = []
    start = 0
    k = 0
    for end in [m.start() for m in re.finditer(";", code)] + [len(code)]:
        chunk = code[start:end]
        mine = []
        while k < len(lits) and lits[k][0] < end:
            mine.append((lits[k][1], line_of(lits[k][0]), lits[k][0] - start))
            k += 1
        if chunk.strip():
            lo = bisect.bisect_left(breaks, start)
            hi = bisect.bisect_left(breaks, end)
            out.append(_Stmt(path, chunk, mine, line_of(start),
                             [b - start for b in breaks[lo:hi]]))
        start = end + 1
    return out, [line_of(o) for o in inline]


def find_pairs(cpp: Mapping[str, str], stages: Mapping[str, str]) -> CppPairing:
    """The pairs the C++ files (path → text) make of the tree's shader files (path → stage:
    ``vertex``, ``fragment`` or ``both``); see the module docstring."""
    res = _Resolver(stages)
    result = CppPairing(cpp_files=len(cpp))
    # a literal naming a shader file ends with its extension; plain substring scans first
    ends = {PurePosixPath(p).suffix.lower() + '"' for p in stages}
    parsed: dict[str, list[_Stmt]] = {}
    for path in sorted(cpp):
        text = cpp[path][:MAX_CPP_CHARS]
        low = text.lower()
        source = any(w in text for w in ("version", "gl_Position", "gl_FragColor")) \
            and _SOURCE.search(text)
        if not source and not any(e in low for e in ends):
            continue  # names no shader file and holds none: a library's header
        stmts, inline = _statements(path, text)
        parsed[path] = stmts
        result.inline += [f"{path}:{n}" for n in inline]
    # the literals' files, then the names bound to one
    local: dict[str, dict[str, str | None]] = {}
    everywhere: dict[str, str | None] = {}
    _bind_names(parsed, res, result, local, everywhere)
    used = _any_word([k for k, v in everywhere.items() if v])
    if used is not None:  # files that only use a header's names (PHONG_FRAGMENT_SHADER)
        more = {p: _statements(p, cpp[p][:MAX_CPP_CHARS])[0] for p in sorted(cpp)
                if p not in parsed and used.search(cpp[p][:MAX_CPP_CHARS])}
        _bind_names(more, res, result, local, everywhere)
        parsed.update(more)
    for path, stmts in parsed.items():
        known = {**everywhere, **local[path]}
        bound_names = {k: v for k, v in known.items() if v}
        any_bound = _any_word(sorted(bound_names))  # one scan per statement: most have none
        for st in stmts:
            if any_bound is None or not any_bound.search(st.code):
                continue
            bind = _BIND.search(st.code)
            for m in _WORD.finditer(st.code):
                w = m.group(0)
                if w in bound_names and not (bind and bind.start() == m.start()):
                    st.refs.append((m.start(), bound_names[w]))
            st.refs.sort()
        _pairs_of(stmts, stages, result)
    seen: set[tuple[str, str]] = set()
    unique = []
    for p in result.pairs:
        if (p.vertex, p.fragment) not in seen:
            seen.add((p.vertex, p.fragment))
            unique.append(p)
    result.pairs = unique
    return result


def _any_word(words: list[str]) -> re.Pattern[str] | None:
    return re.compile(r"\b(?:" + "|".join(map(re.escape, words)) + r")\b") if words else None


def _bind_names(parsed: dict[str, list[_Stmt]], res: _Resolver, result: CppPairing,
                local: dict[str, dict[str, str | None]],
                everywhere: dict[str, str | None]) -> None:
    """Each statement's references by literal; the names bound to one file (a name bound to
    two is forgotten: None), per file and in all."""
    for path, stmts in parsed.items():
        binds: dict[str, str | None] = {}
        for st in stmts:
            if not st.lits:
                continue
            spans = _groups(st.code)
            for body, _line, off in st.lits:
                group = _innermost(spans, off, len(st.code))
                hint = _hint(st.code[group[0]:group[1]]) or _hint(st.code)
                f = res.resolve(body, path, hint)
                if f:
                    st.refs.append((off, f))
            result.named.update(f for _, f in st.refs)
            bind = _BIND.search(st.code, 0, st.refs[0][0]) if len(st.refs) == 1 else None
            if bind:
                name = bind.group(1)
                for table in (binds, everywhere):
                    table[name] = st.refs[0][1] if table.get(name, st.refs[0][1]) == \
                        st.refs[0][1] else None
        local[path] = binds


def _hint(text: str) -> str | None:
    found = [s for s, rx in _STAGE_HINT.items() if rx.search(text)]
    return found[0] if len(found) == 1 else None


_KEYWORDS = {"const", "constexpr", "static", "auto", "new", "std", "string", "char", "return",
             "this", "unique", "shared", "make_shared", "make_unique"}


def _words(st: _Stmt) -> str:
    """What the statement calls its program, for a role the files' names do not give: the
    name it assigns, its identifiers naming a shader or program (``PhongShader``,
    ``lambertProgram``) and its strings that name no file (``m_Shaders["phong"]``)."""
    refs = {off for off, _ in st.refs}
    bind = _BIND.search(st.code)
    names = [bind.group(1)] if bind and bind.start() not in refs else []
    names += [m.group(0) for m in _WORD.finditer(st.code) if m.start() not in refs
              and re.search(r"shader|program", m.group(0), re.I)]
    names += [body for body, _, off in st.lits if off not in refs and _WORD.fullmatch(body)]
    return " ".join(w for w in dict.fromkeys(names) if w.lower() not in _KEYWORDS)


def _by_stage(refs: list[tuple[int, str]], stages: Mapping[str, str]
              ) -> tuple[list[tuple[int, str]], list[tuple[int, str]], list[tuple[int, str]]]:
    seen: dict[str, int] = {}
    for off, f in refs:
        seen.setdefault(f, off)
    items = [(off, f) for f, off in seen.items()]
    return ([r for r in items if stages[r[1]] == "vertex"],
            [r for r in items if stages[r[1]] == "fragment"],
            [r for r in items if stages[r[1]] == "both"])


def _pairs_of(rows: list[_Stmt], stages: Mapping[str, str], result: CppPairing) -> None:
    lone: list[tuple[int, str | None]] = []  # per statement: the stage it names alone
    for k, st in enumerate(rows):
        v, f, both = _by_stage(st.refs, stages)
        made = False
        if len(st.refs) > 2:  # several calls or initialisers in one: by bracket group
            spans = _groups(st.code)
            groups: dict[tuple[int, int], list[tuple[int, str]]] = {}
            for off, file in st.refs:
                groups.setdefault(_innermost(spans, off, len(st.code)), []).append((off, file))
            for refs in groups.values():
                gv, gf, gb = _by_stage(refs, stages)
                if len(gv) == 1 and len(gf) == 1 and not gb:
                    result.pairs.append(Pair(gv[0][1], gf[0][1],
                                             f"{st.file}:{st.line_at(gv[0][0])}", _words(st)))
                    made = True
        if made:
            pass
        elif len(v) == 1 and len(f) == 1 and not both:
            result.pairs.append(Pair(v[0][1], f[0][1], f"{st.file}:{st.line_at(v[0][0])}",
                                     _words(st)))
        elif len(both) == 1 and not v and not f:
            result.pairs.append(Pair(both[0][1], both[0][1],
                                     f"{st.file}:{st.line_at(both[0][0])}", _words(st)))
        if st.refs:
            alone = "vertex" if len(v) == 1 and not f and not both else \
                "fragment" if len(f) == 1 and not v and not both else None
            lone.append((k, alone))
    # stage by stage: a lone vertex shader, then a lone fragment shader (statements without
    # a reference between them skipped), and no third lone fragment shader right after
    for n, (k, stage) in enumerate(lone):
        if stage != "vertex" or n + 1 >= len(lone) or lone[n + 1][1] != "fragment":
            continue
        j = lone[n + 1][0]
        if n + 2 < len(lone) and lone[n + 2][1] == "fragment":
            continue
        a, b = rows[k], rows[j]
        if j - k > 4 or _bound_pair(a, b):
            continue
        result.pairs.append(Pair(a.refs[0][1], b.refs[0][1], f"{a.file}:{a.line_at(a.refs[0][0])}",
                                 f"{_words(a)} {_words(b)}"))


def _bound_pair(a: _Stmt, b: _Stmt) -> bool:
    """Two declarations binding names (``const char* v = …; const char* f = …;``): a pair
    only where the names are used together (that statement pairs them itself)."""
    return bool(_BIND.search(a.code) and _BIND.search(b.code)
                and re.search(r"\bconst\b|\bconstexpr\b|#\s*define", a.code + b.code))
