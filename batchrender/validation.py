"""Validation shared by scenes and rubrics: the strict JSON reader, and pydantic's errors
worded as ``json.path: what was expected``.

:func:`strict_json` refuses what Python's json module would accept and a scene must not
hold: duplicate keys, ``NaN``, ``Infinity``, numbers that overflow a double and huge
integers — each named by its JSON path — and arrays and objects nested more than
:data:`MAX_JSON_DEPTH` deep (:class:`JSONTooDeep`, before Python's json recurses).
:class:`Model` is the base of every validated document (unknown keys refused with a
suggestion, models frozen); :func:`unknown_key` and :func:`explained` word its
``extra_forbidden`` errors.
"""

from __future__ import annotations

import difflib
import json
import math
import re
from functools import cache
from itertools import accumulate
from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationInfo, model_validator

from .errors import Issue, json_path

MISSING = "missing (required)"


class Model(BaseModel):
    """Base: unknown keys are refused with a suggestion, models are immutable.

    An unknown key is pydantic's own ``extra_forbidden`` error, so it is reported together
    with every other problem of the document; :func:`unknown_key` words it. For that, each
    JSON object notes, in the validation context, which keys it could have had."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=False)

    @model_validator(mode="before")
    @classmethod
    def _note_keys(cls, data: Any, info: ValidationInfo) -> Any:
        if isinstance(data, dict) and isinstance(info.context, dict):
            info.context.setdefault(KNOWN_KEYS, {})[id(data)] = _keys_of(cls)
        return data


@cache
def _keys_of(model: type[BaseModel]) -> tuple[str, ...]:
    """The JSON keys ``model`` accepts, sorted (worked out once per model class)."""
    return tuple(sorted(f.alias or n for n, f in model.model_fields.items()))


#: the validation context's entry: id(JSON object) → the keys its model accepts
KNOWN_KEYS = "known_keys"


def unknown_key(loc: tuple[int | str, ...], data: Any,
                context: dict[str, Any]) -> tuple[Issue, str | None]:
    """The issue for an ``extra_forbidden`` error at ``loc`` (cleaned to JSON keys and
    indices): on the object that holds the key, with the closest known key and the list;
    and the JSON path of that closest key, whose "missing" the typo already explains."""
    *parent, key = loc
    node = data
    for part in parent:
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            node = None
            break
    at = json_path(tuple(parent))
    known: tuple[str, ...] | None = context.get(KNOWN_KEYS, {}).get(id(node))
    if known is None:
        return Issue(at, f"unknown key {str(key)!r}"), None
    close = difflib.get_close_matches(str(key), known, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    meant = json_path((*parent, close[0])) if close else None
    return Issue(at, f"unknown key {str(key)!r}{hint}; expected keys: {', '.join(known)}"), meant


def explained(issues: list[Issue], meant: set[str | None]) -> list[Issue]:
    """``issues`` without the "missing" of a key that an unknown key's typo stands for."""
    return [i for i in issues if not (i.path in meant and i.message == MISSING)]


class _NonFinite:
    """Stands in for ``NaN``, ``Infinity`` or an overflowing literal while parsing, so that
    the error can name its JSON path (found by :func:`_non_finite` afterwards)."""

    def __init__(self, message: str) -> None:
        self.message = message


def _reject_constant(name: str) -> _NonFinite:
    return _NonFinite(f"{name} is not valid JSON (numbers must be finite)")


def _finite_float(text: str) -> float | _NonFinite:
    v = float(text)
    if not math.isfinite(v):
        return _NonFinite(f"number {text} is out of range (not a finite double)")
    return v


#: digits an integer literal may have before it is refused unparsed (a double's range is
#: 309 digits; Python refuses to convert beyond 4300, with a message that names no path)
MAX_INT_DIGITS = 400


def _bounded_int(text: str) -> int | _NonFinite:
    digits = len(text.lstrip("-"))
    if digits > MAX_INT_DIGITS:
        return _NonFinite(f"an integer of {digits} digits is out of range (not a finite double)")
    return int(text)  # beyond a double's range, the model's own bounds say what was expected


class _Duplicates(dict):  # type: ignore[type-arg]
    """A JSON object that had a key twice: the keys, for :func:`_non_finite` to name with
    the object's JSON path (the last value wins, as in Python's json module)."""

    duplicates: tuple[str, ...] = ()


def _non_finite(data: Any) -> list[Issue]:
    """Every :class:`_NonFinite` and duplicate key in parsed JSON, with its JSON path
    (iterative: any depth)."""
    found: list[Issue] = []
    stack: list[tuple[tuple[int | str, ...], Any]] = [((), data)]
    while stack:
        loc, v = stack.pop()
        if isinstance(v, _NonFinite):
            found.append(Issue(json_path(loc), v.message))
        elif isinstance(v, dict):
            for k in getattr(v, "duplicates", ()):
                where = "" if loc else " in the top-level object"
                found.append(Issue(json_path(loc), f"duplicate key {k!r}{where} (each key "
                                   "may appear once in an object)"))
            stack.extend(((*loc, k), x) for k, x in reversed(v.items()))
        elif isinstance(v, list):
            stack.extend(((*loc, i), x) for i, x in reversed(list(enumerate(v))))
    return found


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = dict(pairs)
    if len(out) == len(pairs):
        return out
    counts: dict[str, int] = {}
    for k, _ in pairs:
        counts[k] = counts.get(k, 0) + 1
    dup = _Duplicates(out)
    dup.duplicates = tuple(k for k, n in counts.items() if n > 1)
    return dup


#: arrays and objects inside one another (the top level counts 1); a valid scene needs at
#: most 69 (32 nested objects, then a matrix step's rows), a rubric or record fewer
MAX_JSON_DEPTH = 100


class JSONTooDeep(json.JSONDecodeError):
    """JSON nested more than ``limit`` deep: ``pos`` (``lineno``, ``colno``) is the bracket
    that opens level ``limit + 1``, ``loc`` the JSON location of what it opens."""

    def __init__(self, doc: str, pos: int, limit: int, loc: tuple[int | str, ...]) -> None:
        self.limit, self.loc = limit, loc
        self.path = short_path(loc)
        where = f"{self.path}: " if self.path else ""
        super().__init__(f"{where}nested more than {limit} deep; at most {limit}", doc, pos)

    def __reduce__(self) -> tuple[Any, ...]:
        return self.__class__, (self.doc, self.pos, self.limit, self.loc)


def short_path(loc: tuple[int | str, ...], width: int = 100) -> str:
    """:func:`json_path` of ``loc``, its middle cut to ``…`` when longer than ``width``."""
    full = json_path(loc)
    if len(full) <= width:
        return full
    head = max(full.rfind(".", 0, width // 2), full.rfind("[", 0, width // 2))
    tail = min((i for i in (full.find(".", len(full) - width // 2),
                            full.find("[", len(full) - width // 2)) if i > 0), default=-1)
    if head <= 0 or tail <= head:
        return full
    return f"{full[:head]}…{full[tail:].lstrip('.')}"


_STRING = r'"(?:[^"\\]+|\\.)*"?'  # a string, escapes and all (unterminated: to the end)
_STRINGS = re.compile(_STRING, re.DOTALL)
_NOT_BRACKETS = re.compile(r"[^\[\]{}]+")
_TOKENS = re.compile(_STRING + r"|[\[\]{}:,]", re.DOTALL)
_STEP = {"[": 1, "{": 1, "]": -1, "}": -1}


def check_depth(text: str, limit: int = MAX_JSON_DEPTH) -> None:
    """Raise :class:`JSONTooDeep` where ``text`` nests arrays and objects more than ``limit``
    deep (brackets inside strings do not count). Linear, no recursion: a quick count first,
    the JSON location only for the text that does nest too deep."""
    if text.count("[") + text.count("{") <= limit:
        return
    brackets = _NOT_BRACKETS.sub("", _STRINGS.sub("", text))
    if max(accumulate(map(_STEP.__getitem__, brackets)), default=0) <= limit:
        return
    # each open container: [is an object, its current key or index, a key comes next]
    stack: list[list[Any]] = []
    for m in _TOKENS.finditer(text):
        t = m.group()
        top = stack[-1] if stack else None
        if t in "[{":
            if len(stack) >= limit:
                loc = tuple(f[1] for f in stack if f[1] is not None)
                raise JSONTooDeep(text, m.start(), limit, loc)
            stack.append([t == "{", None if t == "{" else 0, True])
        elif t in "]}":
            if stack:
                stack.pop()
        elif top is None:
            continue
        elif t == ",":
            if top[0]:
                top[2] = True
            else:
                top[1] += 1
        elif t == ":":
            top[2] = False
        elif top[0] and top[2]:  # an object's key
            try:
                top[1] = json.loads(t)
            except ValueError:
                top[1] = t.strip('"')


def strict_json(text: str | bytes, max_depth: int = MAX_JSON_DEPTH) -> tuple[Any, list[Issue]]:
    """JSON as scenes and rubrics are read (bad syntax raises ``json.JSONDecodeError``):
    each duplicate key, ``NaN``, ``Infinity``, overflowing number or integer of more than
    :data:`MAX_INT_DIGITS` digits comes back as an :class:`Issue` with its JSON path, which
    Python's json module would accept (or refuse without a path). Nesting deeper than
    ``max_depth`` raises :class:`JSONTooDeep` (a ``JSONDecodeError``) before parsing."""
    if isinstance(text, bytes | bytearray):  # as json.loads decodes bytes
        text = text.decode(json.detect_encoding(text), "surrogatepass")
    check_depth(text, max_depth)
    data = json.loads(text, parse_constant=_reject_constant, parse_float=_finite_float,
                      parse_int=_bounded_int, object_pairs_hook=_no_duplicates)
    return data, _non_finite(data)


def dedupe(issues: list[Issue]) -> list[Issue]:
    seen: set[tuple[str, str]] = set()
    out = []
    for i in issues:
        if (i.path, i.message) not in seen:
            seen.add((i.path, i.message))
            out.append(i)
    return out


def jsonable(v: Any) -> bool:
    return isinstance(v, int | float | str | bool) and not isinstance(v, dict)
