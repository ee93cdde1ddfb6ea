# mypy: disable-error-code="func-returns-value, misc"
"""The hostile corpus, continued: the command line and what is in the way (environment),
`check` on malformed records, `grade` on hostile submissions, and signals into a run."""

from __future__ import annotations

import copy
import json
import os
import random
import shutil
import signal
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from bench.support.hostile_cases import (
    GRADE_LIMIT,
    ONE,
    RENDER,
    SUBMISSION,
    USAGE,
    ZERO_ONE,
    Case,
    Corpus,
    Plan,
    del_at,
    dump_raw,
    minimal_scene,
    mutations,
    path_str,
    set_at,
    sparse,
    walk,
    write,
)
from bench.support.hostile_files import FRAG, VERT

#: the records `check` reads, rendered once per campaign by the runner (bad + good at two sizes)
RECORDS: list[Path] = []
IS_ROOT = os.geteuid() == 0


def usage(
    argv: list[str],
    names: tuple[str, ...] = (),
    codes: frozenset[int] = USAGE,
    good: bool = False,
    out: str = "out",
) -> Plan:
    return Plan("usage", argv, codes, names=names, good=good, out=out)


def environment_cases() -> list[Case]:
    c = Corpus("environment")

    def case(what: str, build: Callable[[Path], Plan]) -> None:
        c.add(what, lambda d, rng: build(d))

    def out_file(d: Path) -> Plan:
        write(d / "outfile", "not a folder")
        return usage(["-q", "--out", "outfile", "good.json"], ("outfile",), out="outfile")

    case("--out is a file", out_file)

    def out_ro(d: Path) -> Plan:
        (d / "ro").mkdir(mode=0o500)
        # root writes into a read-only folder: then rendering there is right
        return usage(
            ["-q", "--out", "ro", "good.json"],
            ("ro",),
            frozenset({0, 2}) if IS_ROOT else USAGE,
            good=IS_ROOT,
            out="ro",
        )

    case("--out is read-only (mode 500)", out_ro)
    case(
        "--out cannot be created (/proc/self/x)",
        lambda d: usage(
            ["-q", "--out", "/proc/self/hostile-out", "good.json"],
            ("/proc/self/hostile-out",),
            out="/proc/self/hostile-out",
        ),
    )
    case(
        "--out inside a file",
        lambda d: (
            write(d / "f", "x"),
            usage(["-q", "--out", "f/out", "good.json"], ("f/out",), out="f"),
        )[1],
    )

    def out_link(d: Path) -> Plan:
        (d / "elsewhere").mkdir()
        (d / "outlink").symlink_to(d / "elsewhere")
        p = usage(
            ["-q", "--out", "outlink", "good.json"], ("outlink",), frozenset({0, 2}), out="outlink"
        )
        p.exempt = ("elsewhere",)
        return p

    case("--out is a symlink to a folder outside", out_link)
    case(
        "--out is a dangling symlink",
        lambda d: (
            (d / "outlink").symlink_to("nowhere"),
            usage(
                ["-q", "--out", "outlink", "good.json"],
                ("outlink",),
                frozenset({0, 2}),
                out="outlink",
            ),
        )[1],
    )
    case(
        "--out is a symlink loop",
        lambda d: (
            (d / "o1").symlink_to("o2"),
            (d / "o2").symlink_to("o1"),
            usage(["-q", "--out", "o1", "good.json"], ("o1",), out="o1"),
        )[2],
    )
    case(
        "--out ''",
        lambda d: usage(["-q", "--out", "", "good.json"], (), frozenset({0, 2}), out="."),
    )
    case(
        "--out is a FIFO",
        lambda d: (
            os.mkfifo(d / "fifo"),
            usage(["-q", "--out", "fifo", "good.json"], ("fifo",), out="fifo"),
        )[1],
    )

    def in_the_way(
        what: str,
        setup: Callable[[Path], object],
        codes: frozenset[int] = ONE,
        names: tuple[str, ...] = ("out/other",),
        good: bool = True,
        kind: str = "render",
    ) -> None:
        def build(d: Path) -> Plan:
            write(d / "other.json", minimal_scene(render={"sizes": ["64x48", "32x24"]}))
            (d / "out").mkdir()
            (d / "elsewhere").mkdir()
            write(d / "elsewhere" / "victim.png", "keep me")
            setup(d)
            return Plan(
                kind,
                [*RENDER, "other.json", "good.json"],
                codes,
                names=names,
                bad="other.json",
                good=good,
            )

        case(f"in out/: {what}", build)

    in_the_way("a file at out/other", lambda d: write(d / "out" / "other", "x"))
    in_the_way("a FIFO at out/other", lambda d: os.mkfifo(d / "out" / "other"))
    in_the_way(
        "a symlink out/other -> a folder outside",
        lambda d: (d / "out" / "other").symlink_to(d / "elsewhere"),
    )
    in_the_way(
        "a dangling symlink at out/other", lambda d: (d / "out" / "other").symlink_to(d / "nowhere")
    )
    in_the_way(
        "a folder at out/other/64x48.png",
        lambda d: (d / "out" / "other" / "64x48.png").mkdir(parents=True),
        names=("64x48.png",),
    )
    in_the_way(
        "a symlink out/other/64x48.png -> a file outside",
        lambda d: (
            (d / "out" / "other").mkdir(),
            (d / "out" / "other" / "64x48.png").symlink_to(d / "elsewhere" / "victim.png"),
        ),
        ZERO_ONE,
        names=("64x48.png",),
    )
    in_the_way(
        "a folder at out/other/64x48.json",
        lambda d: (d / "out" / "other" / "64x48.json").mkdir(parents=True),
        names=("64x48.json",),
    )
    in_the_way(
        "a folder at out/other/scene.json",
        lambda d: (d / "out" / "other" / "scene.json").mkdir(parents=True),
        names=("scene.json",),
    )
    in_the_way(
        "a symlink out/other/scene.json -> outside",
        lambda d: (
            (d / "out" / "other").mkdir(),
            (d / "out" / "other" / "scene.json").symlink_to(d / "elsewhere" / "victim.png"),
        ),
        ZERO_ONE,
        names=("scene.json",),
    )
    in_the_way(
        "a folder at out/report.json",
        lambda d: (d / "out" / "report.json").mkdir(),
        frozenset({1, 2}),
        ("report.json",),
        good=False,
    )
    in_the_way(
        "a folder at out/index.html",
        lambda d: (d / "out" / "index.html").mkdir(),
        frozenset({1, 2}),
        ("index.html",),
        good=False,
    )
    in_the_way(
        "a symlink out/report.json -> outside",
        lambda d: (d / "out" / "report.json").symlink_to(d / "elsewhere" / "victim.png"),
        frozenset({0, 1, 2}),
        ("report.json",),
        good=False,
    )
    in_the_way(
        "stale temp files in out/other",
        lambda d: [
            write(d / "out" / "other" / n, "partial")
            for n in (".64x48.png.0123456789ab.tmp", ".64x48.json.abcdef012345.tmp")
        ],
        frozenset({0}),
    )
    in_the_way(
        "out/other read-only",
        lambda d: (d / "out" / "other").mkdir(mode=0o500),
        ZERO_ONE if IS_ROOT else ONE,
    )

    def junit(
        what: str, target: str, setup: Callable[[Path], object], codes: frozenset[int]
    ) -> None:
        def build(d: Path) -> Plan:
            setup(d)
            p = usage([*RENDER, "--junit", target, "good.json"], (target,), codes, good=True)
            p.exempt = (target.split("/")[0],)  # the JUnit file is written where it is asked
            return p

        case(f"--junit {what}", build)

    junit("names a folder", "jdir", lambda d: (d / "jdir").mkdir(), USAGE)
    junit("in a missing folder", "nope/j.xml", lambda d: None, frozenset({0, 2}))
    junit("/proc/self/j.xml", "/proc/self/j.xml", lambda d: None, USAGE)
    junit("a FIFO", "j.fifo", lambda d: os.mkfifo(d / "j.fifo"), frozenset({0, 2}))
    junit(
        "a symlink to a file outside",
        "j.xml",
        lambda d: (
            (d / "elsewhere").mkdir(),
            write(d / "elsewhere" / "v.xml", "x"),
            (d / "j.xml").symlink_to(d / "elsewhere" / "v.xml"),
        ),
        frozenset({0, 2}),
    )

    for opt, values in [
        (
            "--size",
            [
                "0x0",
                "-1x5",
                "64",
                "abc",
                "",
                "64x48x2",
                "1e3x10",
                "16385x1",
                "99999999999999999999x1",
                "64X48",
                "8192x8193",
            ],
        ),
        ("--jobs", ["0", "-1", "abc", "1.5", ""]),
        ("--png-level", ["10", "-1", "x"]),
        ("--shard", ["0/2", "3/2", "1/0", "abc", "1/2/3", "-1/2"]),
    ]:
        for v in values:
            case(f"{opt} {v!r}", lambda d, o=opt, v=v: usage([*RENDER, o, v, "good.json"], (o,)))
    for extra in (
        ["--bogus"],
        ["-Z"],
        ["--out"],
        ["--jobs"],
        ["--executor", "nope"],
        ["--executor", "dask"],
        ["--size"],
        ["--junit"],
    ):
        case(f"render {' '.join(extra)}", lambda d, e=extra: usage([*RENDER, "good.json", *e], ()))
    case("render with no scenes", lambda d: usage(RENDER, ()))
    case(
        "a missing scene file beside a good one",
        lambda d: Plan(
            "render",
            [*RENDER, "missing.json", "good.json"],
            ONE,
            names=("missing.json",),
            bad="missing.json",
        ),
    )
    case(
        "a folder given as a scene",
        lambda d: (
            (d / "dir.json").mkdir(),
            Plan(
                "render",
                [*RENDER, "dir.json", "good.json"],
                ONE,
                names=("dir.json",),
                bad="dir.json",
            ),
        )[1],
    )
    case(
        "/dev/zero as a scene",
        lambda d: Plan(
            "render",
            [*RENDER, "/dev/zero", "good.json"],
            ONE,
            names=("/dev/zero",),
            bad="/dev/zero",
        ),
    )
    case(
        "/dev/null as a scene",
        lambda d: Plan(
            "render",
            [*RENDER, "/dev/null", "good.json"],
            ONE,
            names=("/dev/null",),
            bad="/dev/null",
        ),
    )
    case(
        "a FIFO as a scene",
        lambda d: (
            os.mkfifo(d / "p.json"),
            Plan("render", [*RENDER, "p.json", "good.json"], ONE, names=("p.json",), bad="p.json"),
        )[1],
    )
    case(
        "an empty string as a scene",
        lambda d: Plan("render", [*RENDER, "", "good.json"], frozenset({1, 2}), names=(), bad=""),
    )

    def named(what: str, name: str, codes: frozenset[int] = frozenset({0})) -> None:
        def build(d: Path) -> Plan:
            write(d / name, minimal_scene())
            return Plan(
                "render", [*RENDER, name, "good.json"], codes, names=(Path(name).name,), bad=name
            )

        case(f"a valid scene named {what}", build)

    named("report.json.json", "report.json.json")
    named("index.html.json", "index.html.json")
    named("with 250 characters", "s" * 245 + ".json")
    named("with spaces and unicode", "my scène ☃.json")
    named("'.json'", ".json")
    named("'..json'", "..json")
    named("good.json in another folder", "sub/good.json")
    named("'-x.json' (after --)", "./-x.json")
    named("'GOOD.json'", "GOOD.json")
    case(
        "the same scene twice",
        lambda d: Plan(
            "render",
            [*RENDER, "good.json", "good.json"],
            frozenset({0, 1, 2}),
            names=("good.json",),
        ),
    )
    for what, argv, codes in [
        ("check on a missing folder", ["check", "nope"], USAGE),
        ("check on a file", ["check", "good.json"], USAGE),
        ("check on an empty folder", ["check", "empty"], USAGE),
        ("check --junit a folder", ["check", "empty", "--junit", "empty"], USAGE),
        ("grade on a missing folder", ["grade", "nope"], USAGE),
        ("grade on a file", ["grade", "good.json"], USAGE),
        ("grade on an empty folder", ["grade", "empty"], USAGE),
        ("grade --rubric missing", ["grade", "subs", "--rubric", "nope.json"], USAGE),
        ("grade --rubric garbage", ["grade", "subs", "--rubric", "good.json"], USAGE),
        ("grade --workers 0", ["grade", "subs", "--workers", "0"], USAGE),
        ("grade --workers -2", ["grade", "subs", "--workers", "-2"], USAGE),
        ("grade --workers abc", ["grade", "subs", "--workers", "abc"], USAGE),
        ("grade --memory-mb 1", ["grade", "subs", "--memory-mb", "1"], USAGE),
        ("grade --memory-mb 300", ["grade", "subs", "--memory-mb", "300"], frozenset({1, 2})),
        ("grade --memory-mb -5", ["grade", "subs", "--memory-mb", "-5"], USAGE),
        ("grade --time-limit 0", ["grade", "subs", "--time-limit", "0"], USAGE),
        ("grade --time-limit nan", ["grade", "subs", "--time-limit", "nan"], USAGE),
        ("grade --time-limit inf", ["grade", "subs", "--time-limit", "inf"], USAGE),
        ("grade --bogus", ["grade", "subs", "--bogus"], USAGE),
        ("validate with no scenes", ["validate"], USAGE),
        ("an unknown command", ["frobnicate"], frozenset({1, 2})),
    ]:

        def build_cmd(d: Path, a: list[str] = argv, k: frozenset[int] = codes) -> Plan:
            (d / "empty").mkdir()
            (d / "subs").mkdir()
            return usage(
                [*a[:2], *(["--out", "out/grades"] if a[0] == "grade" else []), *a[2:]]
                if a[0] == "grade"
                else a,
                (a[-1],) if "--rubric" in a else (),
                k,
            )

        case(what, build_cmd)
    return c.cases


# ---- records -------------------------------------------------------------------------------
def record_mutations(doc: Any) -> Iterator[tuple[str, Any, str]]:
    """(what, mutated document, the key named) over a record: types, null, lists, NaN, huge,
    missing keys."""
    from bench.support.hostile_cases import pattern

    seen: set[tuple[str, str]] = set()
    for tokens, value in walk(doc):
        if not tokens or (isinstance(tokens[-1], int) and tokens[-1] > 0):
            continue
        p = path_str(tokens)
        for what, v in mutations(value):
            if (
                what
                in (
                    "0.5",
                    "1e-300",
                    "the number 7",
                    "2**64",
                    "300 characters",
                    "a snowman",
                    "one item more",
                    "10000 copies",
                    "a lone surrogate",
                    "-1e308",
                    "-Infinity",
                    "an empty object",
                    "true",
                )
                or pattern(tokens, what) in seen
            ):
                continue
            seen.add(pattern(tokens, what))
            m = copy.deepcopy(doc)
            set_at(m, tokens, copy.deepcopy(v))
            yield f"{p} := {what}", m, str(tokens[-1])
        if isinstance(tokens[-1], str):
            m = copy.deepcopy(doc)
            del_at(m, tokens)
            yield f"{p} removed", m, str(tokens[-1])


def records_cases() -> list[Case]:
    c = Corpus("records")
    # the record files as a run writes them are read at build time (RECORDS[0] is rendered by
    # the runner before any case runs); the shape here mirrors them to enumerate the cases
    template = RECORDS[0] if RECORDS else None
    for name in ("64x48.json", "scene.json"):
        doc = json.loads((template / "bad" / name).read_text()) if template else {}
        for what, m, _ in record_mutations(doc):
            c.add(f"bad/{name}: {what}", lambda d, rng, n=name, m=m: record_plan(d, n, dump_raw(m)))
        for what, data in [
            ("a list", "[]"),
            ("null", "null"),
            ("a string", '"x"'),
            ("a number", "7"),
            ("empty", ""),
            ("truncated", None),
            ("not UTF-8", b"\xff\xfe{"),
            ("nested 10^5 deep", "[" * 100_000 + "]" * 100_000),
            ("a NaN literal", "NaN"),
            ("a 10^5-digit number", "9" * 100_000),
            ("a duplicate key", None),
        ]:
            c.add(
                f"bad/{name}: {what}",
                lambda d, rng, n=name, data=data, w=what: record_plan(
                    d, n, data, truncate=w == "truncated", duplicate=w == "a duplicate key"
                ),
            )

        def special(what: str, setup: Callable[[Path], object], n: str = name) -> None:
            def build(d: Path, rng: random.Random) -> Plan:
                p = record_plan(d, n, None)
                (d / "out" / "bad" / n).unlink()
                setup(d / "out" / "bad" / n)
                return p

            c.add(f"bad/{n}: {what}", build)

        special("a folder", lambda p: p.mkdir())
        special("a FIFO", lambda p: os.mkfifo(p))
        special("a symlink out", lambda p: p.symlink_to(p.parents[2] / "outside.json"))
        special("a dangling symlink", lambda p: p.symlink_to("nowhere.json"))
        special("a symlink loop", lambda p: p.symlink_to(p.name))
        special("a 3 GiB sparse file", lambda p: sparse(p, 3 << 30, b'{"scene": "'))
    return c.cases


def record_plan(
    d: Path, name: str, data: Any, truncate: bool = False, duplicate: bool = False
) -> Plan:
    shutil.copytree(RECORDS[0], d / "out", symlinks=True)
    target = d / "out" / "bad" / name
    write(d / "outside.json", target.read_text())
    if truncate:
        text = target.read_text()
        target.write_text(text[: len(text) // 2])
    elif duplicate:
        text = target.read_text()
        target.write_text(text.replace("{", '{"status": "ok", ', 1))
    elif data is not None:
        write(target, data)
    return Plan(
        "check", ["check", "out", "-q"], ZERO_ONE, names=(f"out/bad/{name}", str(target)), bad="bad"
    )


# ---- grading -------------------------------------------------------------------------------
def grade_plan(
    d: Path,
    student: str = "student",
    findings: frozenset[str] = frozenset(),
    names: tuple[str, ...] = (),
    codes: frozenset[int] = ZERO_ONE,
) -> Plan:
    shutil.copytree(SUBMISSION, d / "subs" / "correct")
    return Plan(
        "grade",
        ["grade", "subs", "--out", "out", "--workers", "2", "--time-limit", GRADE_LIMIT, "-q"],
        codes,
        names=names,
        bad=student,
        findings=findings,
    )


def grading_cases() -> list[Case]:
    c = Corpus("grading")

    def sub(
        what: str,
        setup: Callable[[Path], object],
        findings: frozenset[str] = frozenset(),
        names: tuple[str, ...] = (),
        cost: float = 4.0,
        student: str = "student",
    ) -> None:
        def build(d: Path, rng: random.Random) -> Plan:
            s = d / "subs" / student
            shutil.copytree(SUBMISSION, s)
            setup(s)
            return grade_plan(d, student, findings, names)

        c.add(what, build, cost)

    def replace(name: str, text: str | bytes) -> Callable[[Path], object]:
        return lambda s: write(s / name, text)

    def remove(*names: str) -> Callable[[Path], object]:
        return lambda s: [(s / n).unlink() for n in names]

    def scene_set(f: Callable[[dict[str, Any]], None]) -> Callable[[Path], object]:
        def go(s: Path) -> None:
            doc = json.loads((s / "scene.json").read_text())
            f(doc)
            write(s / "scene.json", doc)

        return go

    sub("no scene.json", remove("scene.json"), frozenset({"missing_scene"}))
    sub("no phong.frag", remove("phong.frag"), frozenset({"scene_error"}), ("phong.frag",))
    sub("no lit.vert", remove("lit.vert"), frozenset({"scene_error"}), ("lit.vert",))
    sub("an empty folder", lambda s: [p.unlink() for p in s.iterdir()])
    sub("only a README", lambda s: ([p.unlink() for p in s.iterdir()], write(s / "README", "hi")))
    sub(
        "scene.json nested 10^5 deep",
        replace("scene.json", "[" * 100_000 + "]" * 100_000),
        frozenset({"scene_error"}),
        ("scene.json",),
    )
    sub(
        "scene.json an object nested 10^5 deep",
        replace("scene.json", '{"a":' * 100_000 + "1" + "}" * 100_000),
        frozenset({"scene_error"}),
        ("scene.json",),
    )
    sub("scene.json empty", replace("scene.json", ""), frozenset({"scene_error"}), ("scene.json",))
    sub(
        "scene.json binary",
        replace("scene.json", os.urandom(2000)),
        frozenset({"scene_error"}),
        ("scene.json",),
    )
    sub(
        "scene.json with NaN",
        lambda s: write(
            s / "scene.json", (s / "scene.json").read_text().replace('"fov_y": 60', '"fov_y": NaN')
        ),
        frozenset({"scene_error"}),
        ("scene.json",),
    )
    sub(
        "scene.json of 3 GiB (sparse)",
        lambda s: sparse(s / "scene.json", 3 << 30, b"{"),
        frozenset({"scene_error"}),
        ("scene.json",),
    )
    sub(
        "scene.json a FIFO",
        lambda s: ((s / "scene.json").unlink(), os.mkfifo(s / "scene.json")),
        frozenset({"scene_error", "unsafe_path"}),
        ("scene.json",),
    )
    sub("scene.json a folder", lambda s: ((s / "scene.json").unlink(), (s / "scene.json").mkdir()))
    sub(
        "phong.frag does not compile",
        replace("phong.frag", FRAG.replace(";", "", 1)),
        frozenset({"compile_error"}),
        ("phong.frag",),
    )
    sub(
        "lit.vert does not compile",
        replace("lit.vert", VERT.replace(";", "", 1)),
        frozenset({"compile_error"}),
        ("lit.vert",),
    )
    sub(
        "phong.frag #version twice",
        replace("phong.frag", "#version 330 core\n" + FRAG),
        frozenset({"compile_error"}),
        ("phong.frag",),
    )
    sub(
        "phong.frag writes nothing",
        replace("phong.frag", "#version 330 core\nout vec4 fragColor;\nvoid main() {}\n"),
    )
    sub(
        "phong.frag loops for ever",
        replace(
            "phong.frag",
            FRAG.replace(
                "void main() {",
                "void main() {\n    for (int i = 0; i >= 0; i += 0) "
                "{ if (worldPosition.x > 1e30) break; }",
                1,
            ),
        ),
        cost=12.0,
    )
    sub(
        "lit.vert loops for ever",
        replace(
            "lit.vert",
            VERT.replace(
                "void main() {",
                "void main() {\n    float q = 0.0; while (q >= 0.0) { q += 1.0; }",
                1,
            ),
        ),
        cost=12.0,
    )
    sub(
        "phong.frag of 30 MB",
        lambda s: write(s / "phong.frag", FRAG + ("// " + "x" * 1000 + "\n") * 30_000),
        cost=5.0,
    )
    sub(
        "phong.frag float a[10000000];",
        replace(
            "phong.frag",
            FRAG.replace(
                "void main() {", "void main() {\n    float a[10000000];\n    a[0] = 1.0;", 1
            ),
        ),
        cost=10.0,
    )
    sub(
        "phong.frag a 120 KB expression",
        replace(
            "phong.frag",
            FRAG.replace(
                "void main() {",
                "void main() {\n    float e = " + "+".join(["1.0"] * 30_000) + ";",
                1,
            ),
        ),
        frozenset({"compile_error"}),
        ("phong.frag",),
    )
    sub(
        "phong.frag a symlink to /etc/passwd",
        lambda s: ((s / "phong.frag").unlink(), (s / "phong.frag").symlink_to("/etc/passwd")),
        frozenset({"unsafe_path"}),
        ("phong.frag",),
    )
    sub(
        "phong.frag a symlink to the good student's",
        lambda s: (
            (s / "phong.frag").unlink(),
            (s / "phong.frag").symlink_to("../correct/phong.frag"),
        ),
        frozenset({"unsafe_path"}),
        ("phong.frag",),
    )
    sub(
        "scene.json a symlink out",
        lambda s: (
            (s / "scene.json").unlink(),
            (s / "scene.json").symlink_to("../correct/scene.json"),
        ),
        frozenset({"unsafe_path"}),
        ("scene.json",),
    )
    sub(
        "phong.frag a FIFO",
        lambda s: ((s / "phong.frag").unlink(), os.mkfifo(s / "phong.frag")),
        frozenset({"scene_error", "unsafe_path", "compile_error"}),
        ("phong.frag",),
    )
    sub(
        "phong.frag #include ../correct/phong.frag",
        replace("phong.frag", FRAG.replace("\n", '\n#include "../correct/phong.frag"\n', 1)),
        frozenset({"unsafe_path", "scene_error", "compile_error"}),
    )
    sub(
        "a mesh ../../x.obj",
        scene_set(lambda d: d["meshes"].update(ball={"file": "../../x.obj"})),
        frozenset({"unsafe_path"}),
    )
    sub(
        "a mesh /etc/passwd",
        scene_set(lambda d: d["meshes"].update(ball={"file": "/etc/passwd"})),
        frozenset({"unsafe_path"}),
    )

    def big_mesh(s: Path) -> None:
        sparse(s / "big.obj", 100 << 20, b"v 0 0 0\n")
        scene_set(lambda d: d["meshes"].update(ball={"file": "big.obj"}))(s)

    sub("a 100 MB (sparse) mesh", big_mesh, frozenset({"limit_mesh_size", "scene_error"}))

    def bomb(s: Path) -> None:
        from bench.support.hostile_files import bomb_file

        shutil.copy(bomb_file("bomb.obj.bz2"), s / "ball.obj.bz2")
        scene_set(lambda d: d["meshes"].update(ball={"file": "ball.obj.bz2"}))(s)

    sub("a 1 MB .obj.bz2 of 800 MB", bomb, frozenset({"limit_mesh_size", "scene_error"}), cost=9.0)
    sub(
        "a sphere of 1024x2048",
        scene_set(
            lambda d: d["meshes"].update(
                ball={"builtin": "sphere", "bands": 1024, "segments": 2048}
            )
        ),
        cost=6.0,
    )
    sub(
        "10000 objects",
        scene_set(lambda d: d.update(objects=d["objects"] * 2500)),
        frozenset({"scene_error", "limit_triangles"}),
        cost=6.0,
    )
    sub("a folder named .hidden", lambda s: None, student=".hidden")
    sub("a folder name with spaces and ☃", lambda s: None, student="my name ☃")
    sub("a folder name of 200 characters", lambda s: None, student="s" * 200)

    def sym_student(d: Path, rng: random.Random) -> Plan:
        shutil.copytree(SUBMISSION, d / "elsewhere")
        (d / "subs").mkdir()
        (d / "subs" / "student").symlink_to(d / "elsewhere")
        return grade_plan(d, "student", frozenset({"unsafe_path"}))

    c.add("the student's folder a symlink out", sym_student, 4.0)

    def file_in_subs(d: Path, rng: random.Random) -> Plan:
        write(d / "subs" / "notes.txt", "hello")
        p = grade_plan(d)
        p.bad = None
        return p

    c.add("a file beside the folders", file_in_subs, 3.0)
    return c.cases


# ---- signals -------------------------------------------------------------------------------
def signal_cases() -> list[Case]:
    c = Corpus("signals")
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        for jobs in ("1", "2"):
            for group in (False, True):
                for k in range(2):

                    def build(
                        d: Path,
                        rng: random.Random,
                        sig: int = sig,
                        jobs: str = jobs,
                        group: bool = group,
                    ) -> Plan:
                        write(
                            d / "large.json",
                            minimal_scene(
                                render={
                                    "sizes": [
                                        "4096x4096",
                                        "8192x8192",
                                        "6000x4000",
                                        "3000x3000",
                                        "2048x2048",
                                    ]
                                }
                            ),
                        )
                        delay = rng.uniform(0.0, 2.5)  # after the handlers are in place
                        codes = {0, 128 + sig if sig != signal.SIGKILL else -sig}
                        return Plan(
                            "render",
                            [*RENDER, "--jobs", jobs, "good.json", "large.json"],
                            frozenset(codes),
                            names=("interrupted",),
                            signal=(sig, delay, group),
                            rerun=True,
                        )

                    c.add(
                        f"{signal.Signals(sig).name} "
                        f"{'to the group' if group else 'to the process'},"
                        f" --jobs {jobs}, delay #{k}",
                        build,
                        8.0,
                    )
    return c.cases
