# mypy: disable-error-code="misc"
"""The hostile corpus of bench.hostile (issue 13): cases by category, each a function that
lays out its bad input in a fresh folder beside a good scene (or submission) and says which
command to run and what the README promises for it (the exit codes, what the one-line
message must name).

A case's id is ``<category>-<NNNN>``, its place in its category's generation order, which
does not depend on the seed; the seed only picks the random bytes, delays and samples
(case I of seed S draws from ``random.Random(f"{S}:{id}")``)."""

from __future__ import annotations

import copy
import gzip
import json
import random
import shutil
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bench.support.workload import ROOT

__all__ = ["ROOT"]  # re-exported for the runner and the entry point

SCENES = ROOT / "scenes"
SUBMISSION = ROOT / "tests" / "submissions" / "correct"
CATEGORIES = ("json", "schema", "meshes", "shaders", "environment", "records", "grading", "signals",
              # round two (issue 21): bench/support/hostile_round2.py
              "inflation", "names", "devices", "scale")

#: the command line of every run, a good scene beside the bad input
RENDER = ["-q", "--out", "out"]
GRADE_LIMIT = "20"  # seconds a submission may take (the rubric's 60 s would make a loop slow)


@dataclass
class Plan:
    """What to run in a case's folder and what the README promises for it."""

    kind: str  #: render | usage | check | grade
    argv: list[str]  #: after the CLI (``batchrender``)
    codes: frozenset[int]  #: the documented exit codes for this input
    names: tuple[str, ...] = ()  #: the message must name one of these (files)
    paths: tuple[str, ...] = ()  #: ... and one of these (JSON paths), when given
    bad: str | None = None  #: render: the bad scene as given; grade: the student
    good: bool = True  #: the good scene (or submission) must come out and pass
    out: str = "out"  #: the --out folder, relative to the case folder
    exempt: tuple[str, ...] = ()  #: folders outside --out the run may write (the user's pick)
    signal: tuple[int, float, bool] | None = None  #: (signum, delay s, to the whole group)
    rerun: bool = False  #: run again without the signal; judge that run's output
    findings: frozenset[str] = frozenset()  #: grade: codes one of which the bad report holds
    lines: int = 1  #: message lines allowed (one per bad input)


@dataclass(frozen=True)
class Case:
    id: str
    category: str
    what: str
    build: Callable[[Path, random.Random], Plan] = field(compare=False, repr=False)
    cost: float = 1.0  #: rough seconds of work (the sampled test leaves out the long ones)


# ---- helpers -------------------------------------------------------------------------------
def minimal_scene(**overrides: Any) -> dict[str, Any]:
    """A valid one-sphere scene at one small size (tests/conftest.py's, restated)."""
    d: dict[str, Any] = {
        "version": 1,
        "camera": {
            "eye": [0, 0, 5],
            "target": [0, 0, 0],
            "up": [0, 1, 0],
            "fov_y": 60,
            "near": 0.1,
            "far": 100,
        },
        "lights": [{"type": "point", "position": [2, 2, 5]}],
        "meshes": {"ball": {"builtin": "sphere"}},
        "materials": {"m": {"shader": "phong", "color": [0.2, 0.6, 1.0], "shininess": 40}},
        "objects": [{"name": "ball", "mesh": "ball", "material": "m"}],
        "render": {"sizes": ["64x48"]},
    }
    d.update(overrides)
    return d


def rich_scene() -> dict[str, Any]:
    """A valid scene with every optional key of the format set once."""
    return {
        "version": 1,
        "camera": {
            "eye": [0, 1, 6],
            "target": [0, 0, 0],
            "up": [0, 1, 0],
            "fov_y": 50,
            "near": 0.1,
            "far": 50,
        },
        "lights": [
            {"type": "point", "position": [3, 4, 5], "color": [1, 1, 1], "attenuation": [1, 0, 0]}
        ],
        "meshes": {
            "ball": {"builtin": "sphere", "bands": 8, "segments": 12, "decimals": 4},
            "exact": {"builtin": "sphere", "exact": True},
            "torus": {"file": "models/torus.obj", "decimals": 5},
        },
        "materials": {
            "m": {
                "shader": "blinn",
                "color": [0.8, 0.3, 0.2],
                "ambient": 0.1,
                "diffuse": 1,
                "specular": 0.5,
                "shininess": 20,
                "shading": "fragment",
            }
        },
        "objects": [
            {
                "name": "group",
                "transform": [{"rotate": {"angle": 20, "axis": [0, 1, 0]}}],
                "children": [
                    {
                        "name": "a",
                        "mesh": "ball",
                        "material": "m",
                        "transform": [
                            {"matrix": [[1, 0, 0, -1.5], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}
                        ],
                    },
                    {
                        "name": "b",
                        "mesh": "exact",
                        "material": "m",
                        "transform": [{"translate": [1.5, 0, 0]}, {"scale": [1, 0.5, 1]}],
                    },
                    {
                        "name": "c",
                        "mesh": "torus",
                        "material": "m",
                        "transform": [{"translate": [0, -1.5, 0]}, {"scale": 0.5}],
                    },
                ],
            }
        ],
        "render": {
            "sizes": ["64x48", "48x64"],
            "background": [0, 0, 0],
            "msaa": 4,
            "supersample": 2,
            "precision": "float32",
        },
    }


def dump(data: Any) -> str:
    return json.dumps(data, indent=1)


def write(path: Path, data: Any) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(data, bytes):
        path.write_bytes(data)
    elif isinstance(data, str):
        path.write_text(data)
    else:
        path.write_text(dump(data))
    return path


def sparse(path: Path, size: int, head: bytes = b"") -> Path:
    """A file of ``size`` bytes that takes no disk (zeros after ``head``)."""
    with path.open("wb") as f:
        f.write(head)
        f.truncate(size)
    return path


def render_plan(
    bad: str,
    codes: frozenset[int] = frozenset({1}),
    names: tuple[str, ...] = (),
    paths: tuple[str, ...] = (),
    extra: tuple[str, ...] = (),
) -> Plan:
    return Plan(
        "render",
        [*RENDER, *extra, bad, "good.json"],
        codes,
        names=names or (Path(bad).name,),
        paths=paths,
        bad=bad,
    )


ONE = frozenset({1})
ZERO_ONE = frozenset({0, 1})
USAGE = frozenset({2})


class Corpus:
    """Collects the cases of one category in order."""

    def __init__(self, category: str) -> None:
        self.category = category
        self.cases: list[Case] = []

    def add(
        self, what: str, build: Callable[[Path, random.Random], Plan], cost: float = 1.0
    ) -> None:
        self.cases.append(
            Case(f"{self.category}-{len(self.cases):04d}", self.category, what, build, cost)
        )


# ---- json: the syntax of a scene file ------------------------------------------------------
def json_cases() -> list[Case]:
    c = Corpus("json")
    text = dump(minimal_scene())
    raw = text.encode()

    def bad_bytes(
        what: str,
        make: Callable[[random.Random], bytes],
        cost: float = 1.0,
        codes: frozenset[int] = ONE,
    ) -> None:
        def build(d: Path, rng: random.Random) -> Plan:
            write(d / "bad.json", make(rng))
            return render_plan("bad.json", codes)

        c.add(what, build, cost)

    for frac in (0.0, 0.01, 0.1, 0.25, 0.5, 0.75, 0.9, 0.99):
        k = int(len(raw) * frac)
        bad_bytes(f"truncated after {k} of {len(raw)} bytes", lambda r, k=k: raw[:k])
    bad_bytes("truncated inside a string", lambda r: raw[: raw.index(b'"phong') + 3])
    bad_bytes("truncated after a backslash", lambda r: raw[: raw.index(b'"phong') + 1] + b"\\")
    for esc in (
        "\\x41",
        "\\u12",
        "\\uZZZZ",
        "\\q",
        "\\ud800",
        "\\udc00\\ud800",
        "\\u0000",
        "\\",
        "\t",
        "\x01",
    ):
        bad_bytes(
            f"the escape {esc!r} in a material name",
            lambda r, e=esc: text.replace('"m":', f'"m{e}":', 1).encode(),
        )
    # JSON's own encodings (RFC 8259 allows a reader to take them): read or refused
    bad_bytes("a UTF-8 byte-order mark", lambda r: b"\xef\xbb\xbf" + raw, codes=ZERO_ONE)
    bad_bytes("UTF-16 with its mark", lambda r: text.encode("utf-16"), codes=ZERO_ONE)
    bad_bytes("UTF-16-LE without a mark", lambda r: text.encode("utf-16-le"), codes=ZERO_ONE)
    bad_bytes("UTF-32 with its mark", lambda r: text.encode("utf-32"), codes=ZERO_ONE)
    for lit in (
        "NaN",
        "Infinity",
        "-Infinity",
        "nan",
        "inf",
        "1e400",
        "-1e400",
        "1e-400",
        "0x10",
        "+5",
        ".5",
        "5.",
        "1_000",
        "01",
    ):
        bad_bytes(
            f"fov_y {lit}", lambda r, v=lit: text.replace('"fov_y": 60', f'"fov_y": {v}').encode()
        )
    for digits in (400, 4301, 5000, 100_000):
        bad_bytes(
            f"an integer of {digits} digits as fov_y",
            lambda r, n=digits: text.replace('"fov_y": 60', '"fov_y": ' + "9" * n).encode(),
        )
    bad_bytes(
        "a 10^5-digit integer in a position",
        lambda r: text.replace('"eye": [\n   0', '"eye": [\n   ' + "1" * 100_000).encode(),
    )
    for depth in (1000, 100_000, 1_000_000):
        bad_bytes(f"the whole file {depth} nested arrays", lambda r, n=depth: b"[" * n + b"]" * n)
        bad_bytes(
            f"an extra key holding {depth} nested objects",
            lambda r, n=depth: text.replace(
                '"version": 1', '"version": 1, "x": ' + '{"a":' * n + "1" + "}" * n
            ).encode(),
        )
    bad_bytes(
        "camera's values nested 10^5 deep",
        lambda r: text.replace('"fov_y": 60', '"fov_y": ' + "[" * 100_000 + "]" * 100_000).encode(),
    )
    for where, old, new in [
        ("top level", '"version": 1', '"version": 1, "version": 1'),
        ("camera", '"fov_y": 60', '"fov_y": 60, "fov_y": 50'),
        ("a material", '"shininess": 40', '"shininess": 40, "shininess": 4'),
        ("meshes", '"ball": {"builtin"', '"ball": {}, "ball": {"builtin"'),
        ("the first object", '"name": "ball"', '"name": "ball", "name": "b"'),
    ]:
        bad_bytes(
            f"a duplicate key in {where}",
            lambda r, o=old, n=new: (
                json.dumps(minimal_scene())
                .replace(" ", "")
                .replace(o.replace(" ", ""), n.replace(" ", ""), 1)
                .encode()
            ),
        )
    bad_bytes(
        "latin-1 é in a name", lambda r: text.replace('"ball"', '"b\u00e9ll"').encode("latin-1")
    )
    bad_bytes("a 0xff byte first", lambda r: b"\xff" + raw)
    bad_bytes("an overlong UTF-8 '/'", lambda r: raw.replace(b'"m"', b'"m\xc0\xaf"', 1))
    bad_bytes("a CESU-8 surrogate pair", lambda r: raw.replace(b'"m"', b'"m\xed\xa0\x80"', 1))
    bad_bytes("a NUL byte mid-file", lambda r: raw[:40] + b"\x00" + raw[40:])
    for doc in ("", " \n\t ", "null", "[]", "1", '"scene"', "{}", "true", "[{}]", '{"version": 1}'):
        bad_bytes(f"the document {doc!r}", lambda r, t=doc: t.encode())
    for n in (16, 3000, 1 << 20):
        bad_bytes(f"{n} random bytes", lambda r, k=n: r.randbytes(k))
    bad_bytes("a PNG signature and junk", lambda r: b"\x89PNG\r\n\x1a\n" + r.randbytes(500))
    bad_bytes("gzip of the scene", lambda r: gzip.compress(raw))
    for what, mangled in [
        ("trailing garbage", text + " x"),
        ("two documents", text + text),
        ("a // comment", "// scene\n" + text),
        ("a /* comment */", "/* c */" + text),
        ("single quotes", text.replace('"', "'")),
        ("a trailing comma", text.replace('"render"', ',"render"', 1)),
        ("unquoted keys", text.replace('"version"', "version")),
        ("a missing colon", text.replace('"version":', '"version"')),
    ]:
        bad_bytes(what, lambda r, t=mangled: t.encode())

    def huge(d: Path, rng: random.Random) -> Plan:
        sparse(d / "bad.json", 3 << 30, b'{"version": 1, "pad": "')
        return render_plan("bad.json")

    c.add("a 3 GiB (sparse) scene file", huge)

    def padded(d: Path, rng: random.Random) -> Plan:
        s = minimal_scene()
        s["pad"] = "x" * (40 << 20)
        write(d / "bad.json", s)
        return render_plan("bad.json")

    c.add("a 40 MB valid-looking scene", padded, 2.0)
    return c.cases


# ---- schema: mutations of valid scenes, walked ---------------------------------------------
def path_str(tokens: tuple[str | int, ...]) -> str:
    s = ""
    for t in tokens:
        s += f"[{t}]" if isinstance(t, int) else (f".{t}" if s else t)
    return s


def walk(
    node: Any, tokens: tuple[str | int, ...] = ()
) -> Iterator[tuple[tuple[str | int, ...], Any]]:
    """Every node with its path; only the first two items of a list (the rest repeat)."""
    yield tokens, node
    if isinstance(node, dict):
        for k, v in node.items():
            if k != "$schema":
                yield from walk(v, (*tokens, k))
    elif isinstance(node, list):
        for i, v in enumerate(node[:2]):
            yield from walk(v, (*tokens, i))


def set_at(doc: Any, tokens: tuple[str | int, ...], value: Any) -> None:
    node = doc
    for t in tokens[:-1]:
        node = node[t]
    node[tokens[-1]] = value


def del_at(doc: Any, tokens: tuple[str | int, ...]) -> None:
    node = doc
    for t in tokens[:-1]:
        node = node[t]
    del node[tokens[-1]]


class Raw:
    """A value written into the JSON text as it is (NaN, a 400-digit number)."""

    def __init__(self, text: str) -> None:
        self.text = text


def dump_raw(doc: Any) -> str:
    marks: dict[str, str] = {}

    def sub(x: Any) -> Any:
        if isinstance(x, Raw):
            key = f"@@raw{len(marks)}@@"
            marks[key] = x.text
            return key
        if isinstance(x, dict):
            return {k: sub(v) for k, v in x.items()}
        if isinstance(x, list):
            return [sub(v) for v in x]
        return x

    text = dump(sub(doc))
    for key, t in marks.items():
        text = text.replace(f'"{key}"', t)
    return text


def mutations(value: Any) -> list[tuple[str, Any]]:
    """The replacements tried for one value: every other type, odd numbers and strings."""
    swaps: list[tuple[str, Any]] = [
        ("null", None),
        ("true", True),
        ("a string", "x"),
        ("the number 7", 7),
        ("an empty list", []),
        ("an empty object", {}),
    ]
    out = [
        (w, v)
        for w, v in swaps
        if type(v) is not type(value)
        and not (isinstance(value, float) and isinstance(v, int) and v is not True)
    ]
    if isinstance(value, bool):
        out += [("0", 0), ('"true"', "true")]
    elif isinstance(value, (int, float)):
        out += [
            ("NaN", Raw("NaN")),
            ("Infinity", Raw("Infinity")),
            ("-Infinity", Raw("-Infinity")),
            ("1e308", 1e308),
            ("-1e308", -1e308),
            ("1e-300", 1e-300),
            ("0", 0),
            ("-1", -1),
            ("a 400-digit integer", Raw("9" * 400)),
            ("2**64", 2**64),
            ("0.5", 0.5),
        ]
        out = [
            (w, v)
            for w, v in out
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and v == value)
        ]
    elif isinstance(value, str):
        out += [
            ("an empty string", ""),
            ("300 characters", "y" * 300),
            ("a NUL", "a\u0000b"),
            ("a snowman", "\u2603"),
            ("a lone surrogate", "\ud800"),
        ]
    elif isinstance(value, list):
        out += [
            ("one item more", [*value, copy.deepcopy(value[-1])] if value else [0]),
            ("one item fewer", value[1:]),
            ("10000 copies", [copy.deepcopy(value[0])] * 10000 if value else [0] * 10000),
        ]
    elif isinstance(value, dict):
        out += [("a list of it", [value])]
    return out


SIZE_STRINGS = [
    "0x0",
    "0x48",
    "-64x48",
    "64",
    "64x",
    "x48",
    "64X48",
    "64 x 48",
    " 64x48",
    "64x48x2",
    "1e3x10",
    "64.0x48",
    "0x40x0x30",
    "\u0666\u0664x48",
    "16385x16",
    "16384x16384",
    "100000x1",
    "99999999999999999999x1",
    "9" * 400 + "x1",
    "",
    "64x48\n",
]


def base_scenes() -> list[tuple[str, dict[str, Any]]]:
    """The shipped scenes (at two small sizes, so a case is quick), the minimal one and one
    with every optional key."""
    bases = [("minimal", minimal_scene()), ("rich", rich_scene())]
    for p in sorted(SCENES.glob("*.json")):
        d = json.loads(p.read_text())
        d["render"]["sizes"] = ["64x48", "48x64"]
        bases.append((p.stem, d))
    return bases


def schema_plan(
    d: Path, doc: Any, paths: tuple[str, ...], codes: frozenset[int] = ZERO_ONE
) -> Plan:
    (d / "scenes").mkdir(exist_ok=True)
    models = d / "scenes" / "models"
    if not models.exists():
        shutil.copytree(SCENES / "models", models)
    write(d / "scenes" / "bad.json", doc if isinstance(doc, str) else dump_raw(doc))
    return render_plan("scenes/bad.json", codes, ("bad.json",), paths)


def pattern(tokens: tuple[str | int, ...], what: str) -> tuple[str, str]:
    """A mutation's kind: its path with list indices and user-chosen names made generic (a
    mutation seen in one scene is not tried again in the next)."""
    generic = [
        (
            "[]"
            if isinstance(t, int)
            else "*"
            if i and tokens[i - 1] in ("meshes", "materials")
            else t
        )
        for i, t in enumerate(tokens)
    ]
    return "/".join(map(str, generic)), what


def schema_cases() -> list[Case]:
    c = Corpus("schema")
    seen: set[tuple[str, str]] = set()

    def fresh(tokens: tuple[str | int, ...], what: str) -> bool:
        key = pattern(tokens, what)
        if key in seen:
            return False
        seen.add(key)
        return True

    for base_name, base in base_scenes():
        for tokens, value in walk(base):
            if any(
                isinstance(t, int) and t > 0 and isinstance(v, (int, float))
                for t, v in [(tokens[-1] if tokens else None, value)]
            ):
                continue  # one component of a vector stands for the others
            p = path_str(tokens)
            parent = path_str(tokens[:-1])
            key = tokens[-1] if tokens else ""
            where = p or "the document"
            # the path named: the value's own, or its parent's when the key itself is wrong
            named = tuple(x for x in (p, parent) if x) or ("",)
            if tokens:
                for what, v in mutations(value):
                    if not fresh(tokens, what):
                        continue

                    def build(
                        d: Path,
                        rng: random.Random,
                        t: Any = tokens,
                        v: Any = v,
                        b: Any = base,
                        n: Any = named,
                    ) -> Plan:
                        doc = copy.deepcopy(b)
                        set_at(doc, t, copy.deepcopy(v))
                        return schema_plan(d, doc, n)

                    c.add(f"{base_name}: {where} := {what}", build)
                if isinstance(key, str) and key != "version" and fresh(tokens, "removed"):

                    def build_del(
                        d: Path, rng: random.Random, t: Any = tokens, b: Any = base, n: Any = named
                    ) -> Plan:
                        doc = copy.deepcopy(b)
                        del_at(doc, t)
                        # what then fails may be what referred to it: naming the key will do
                        return schema_plan(d, doc, ())

                    c.add(f"{base_name}: {where} removed", build_del)
            if (
                isinstance(value, dict)
                and tokens[-1:] not in (("meshes",), ("materials",))
                and fresh(tokens, "extra")
            ):

                def build_extra(
                    d: Path, rng: random.Random, t: Any = tokens, b: Any = base
                ) -> Plan:
                    doc = copy.deepcopy(b)
                    set_at(doc, (*t, "bogus_key"), 1) if t else doc.update(bogus_key=1)
                    return schema_plan(
                        d, doc, (f"{path_str(t)}.bogus_key" if t else "bogus_key", "bogus_key"), ONE
                    )

                c.add(f"{base_name}: {where} + an unknown key", build_extra)
    # the semantic ones, on the minimal scene
    specials: list[tuple[str, Callable[[dict[str, Any]], None], tuple[str, ...]]] = []

    def cam(**kw: Any) -> Callable[[dict[str, Any]], None]:
        return lambda s: s["camera"].update(kw)

    for what, f in [
        ("eye = target", cam(eye=[0, 0, 0])),
        ("up along the view", cam(up=[0, 0, 1])),
        ("up zero", cam(up=[0, 0, 0])),
        ("near = far", cam(near=5, far=5)),
        ("near > far", cam(near=10, far=1)),
        ("near 0", cam(near=0)),
        ("near negative", cam(near=-1)),
        ("far 1e308", cam(far=1e308)),
        ("near 1e-300", cam(near=1e-300)),
        ("fov_y 0", cam(fov_y=0)),
        ("fov_y 180", cam(fov_y=180)),
        ("fov_y 179.9999999", cam(fov_y=179.9999999)),
        ("fov_y 1e-300", cam(fov_y=1e-300)),
        ("fov_y 0.001", cam(fov_y=0.001)),
        ("eye 1e30 away", cam(eye=[0, 0, 1e30])),
        ("eye 1e-30 from target", cam(eye=[0, 0, 1e-30])),
        ("far/near 1e30", cam(near=1e-20, far=1e10)),
    ]:
        specials.append((f"camera: {what}", f, ("camera",)))
    for what, m in [
        ("zeros", [[0] * 4] * 4),
        ("NaN", [[Raw("NaN")] * 4] * 4),
        ("singular", [[1, 0, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]),
        ("projective row", [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 0]]),
        ("3x3", [[1, 0, 0], [0, 1, 0], [0, 0, 1]]),
        ("1e300 entries", [[1e300, 0, 0, 0], [0, 1e300, 0, 0], [0, 0, 1e300, 0], [0, 0, 0, 1]]),
        ("1e-300 entries", [[1e-300, 0, 0, 0], [0, 1e-300, 0, 0], [0, 0, 1e-300, 0], [0, 0, 0, 1]]),
        ("ragged", [[1, 0, 0, 0], [0, 1, 0], [0, 0, 1, 0], [0, 0, 0, 1]]),
    ]:
        specials.append(
            (
                f"a matrix step: {what}",
                lambda s, m=m: s["objects"][0].update(transform=[{"matrix": m}]),
                ("objects[0].transform[0]",),
            )
        )
    for what, sc in [
        ("0", 0),
        ("[1, 0, 1]", [1, 0, 1]),
        ("-0.0", -0.0),
        ("1e-300", 1e-300),
        ("1e300", 1e300),
        ("[1e-200, 1e200, 1]", [1e-200, 1e200, 1]),
    ]:
        specials.append(
            (
                f"scale {what}",
                lambda s, v=sc: s["objects"][0].update(transform=[{"scale": v}]),
                ("objects[0].transform[0]",),
            )
        )
    specials.append(
        (
            "rotate about a zero axis",
            lambda s: s["objects"][0].update(
                transform=[{"rotate": {"angle": 30, "axis": [0, 0, 0]}}]
            ),
            ("objects[0].transform[0]",),
        )
    )
    specials.append(
        (
            "65 transform steps",
            lambda s: s["objects"][0].update(transform=[{"translate": [0, 0, 0]}] * 65),
            ("objects[0].transform",),
        )
    )
    for size in SIZE_STRINGS:
        specials.append(
            (f"size {size!r}", lambda s, z=size: s["render"].update(sizes=[z]), ("render.sizes",))
        )
    specials.append(
        (
            "33 sizes",
            lambda s: s["render"].update(sizes=[f"{16 + i}x16" for i in range(33)]),
            ("render.sizes",),
        )
    )
    specials.append(
        ("a size twice", lambda s: s["render"].update(sizes=["64x48", "64x48"]), ("render.sizes",))
    )
    for ss, size in [
        (4, "16384x16"),
        (2, "16384x16"),
        (4, "4096x4096"),
        (1000, "64x48"),
        (5, "64x48"),
        (2, "8192x8192"),
        (4, "8192x8192"),
    ]:
        specials.append(
            (
                f"supersample {ss} at {size}",
                lambda s, k=ss, z=size: s["render"].update(supersample=k, sizes=[z]),
                ("render",),
            )
        )
    for n in (8, 9, 1000, 100_000):
        specials.append(
            (
                f"{n} lights",
                lambda s, k=n: s.update(
                    lights=[{"type": "point", "position": [i % 7, 2, 5]} for i in range(k)]
                ),
                ("lights",),
            )
        )
    for n in (10_000, 200_000):
        specials.append(
            (
                f"{n} objects",
                lambda s, k=n: s.update(
                    objects=[
                        {
                            "mesh": "ball",
                            "material": "m",
                            "transform": [{"translate": [i % 5, 0, 0]}],
                        }
                        for i in range(k)
                    ]
                ),
                ("objects",),
            )
        )
    specials.append(
        (
            "children nested 2000 deep",
            lambda s: s.update(objects=Raw("[" + nest(2000) + "]")),
            ("objects",),
        )
    )
    for what, mesh in [
        ("bands 1e9", {"builtin": "sphere", "bands": 10**9}),
        ("segments 2048 bands 1024", {"builtin": "sphere", "bands": 1024, "segments": 2048}),
        ("decimals 0", {"builtin": "sphere", "decimals": 0}),
        ("builtin torus", {"builtin": "torus"}),
        ("both builtin and file", {"builtin": "sphere", "file": "x.obj"}),
    ]:
        specials.append(
            (f"mesh {what}", lambda s, m=mesh: s["meshes"].update(ball=m), ("meshes.ball",))
        )
    for what, name in [
        ("a mesh name '../x'", "../x"),
        ("a mesh name of 65 characters", "n" * 65),
        ("a mesh name starting with '.'", ".hidden"),
        ("an empty mesh name", ""),
    ]:

        def rename(s: dict[str, Any], n: str = name) -> None:
            s["meshes"] = {n: s["meshes"]["ball"]}
            s["objects"][0]["mesh"] = n

        specials.append((what, rename, ("meshes",)))
    specials.append(
        (
            "an object naming a missing mesh",
            lambda s: s["objects"][0].update(mesh="nope"),
            ("objects[0].mesh",),
        )
    )
    specials.append(
        (
            "two objects of one name",
            lambda s: s.update(objects=s["objects"] * 2),
            ("objects[1].name",),
        )
    )
    for what, tf in [
        ("shininess 1e6", {"shininess": 1e6}),
        ("shininess 0", {"shininess": 0}),
        ("specular 1000", {"specular": 1000}),
        ("color 1.0001", {"color": [1.0001, 0, 0]}),
    ]:
        specials.append(
            (f"material {what}", lambda s, t=tf: s["materials"]["m"].update(t), ("materials.m",))
        )
    for what, f, paths in specials:

        def build_special(d: Path, rng: random.Random, f: Any = f, paths: Any = paths) -> Plan:
            doc = minimal_scene()
            f(doc)
            return schema_plan(d, doc, paths)

        c.add(what, build_special, 2.0)
    return c.cases


def nest(depth: int) -> str:
    """An object ``depth`` groups deep, as JSON text (too deep for json.dumps)."""
    head = '{"transform": [{"translate": [0, 0, 0]}], "children": ['
    return head * depth + '{"mesh": "ball", "material": "m"}' + "]}" * depth
