# mypy: disable-error-code="func-returns-value, misc"
"""The hostile corpus, round two (issue 21): bytes inflated on paths that were not counted
(sparse tar members, nested compression, a glTF's buffers, a scene's meshes together, a
frame's buffers, the rubric), odd names (undecodable bytes, any length), what is in the way
of a write (devices, links, the driver's cache), and records at scale (forged sizes, more
sizes than are checked). Each case beside a good scene, judged by the runner as the others."""

from __future__ import annotations

import bz2
import gzip
import io
import json
import lzma
import os
import random
import shutil
import stat
import tarfile
import zipfile
from collections.abc import Callable
from pathlib import Path

from bench.support.hostile_cases import (
    ONE,
    RENDER,
    SUBMISSION,
    USAGE,
    ZERO_ONE,
    Case,
    Corpus,
    Plan,
    minimal_scene,
    render_plan,
    sparse,
    write,
)
from bench.support.hostile_files import cube_obj, mesh_plan
from bench.support.hostile_runs import RECORDS, usage

GiB = 1 << 30
MiB = 1 << 20


def sparse_tar(path: Path, name: str, data: bytes, real_size: int) -> Path:
    """A tar of one old-GNU sparse member claiming ``real_size`` bytes (tarfile reads the
    format but does not write it: the header is patched, GNU tar's layout)."""
    info = tarfile.TarInfo(name)
    info.size = len(data)
    head = bytearray(info.tobuf(format=tarfile.GNU_FORMAT))
    head[156:157] = tarfile.GNUTYPE_SPARSE
    head[386:398] = b"%011o\0" % 0
    head[398:410] = b"%011o\0" % len(data)
    head[482] = 0
    head[483:495] = b"%011o\0" % real_size
    head[148:156] = b" " * 8
    head[148:156] = b"%06o\0 " % sum(head[:512])
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(bytes(head[:512]) + data + b"\0" * (-len(data) % 512) + b"\0" * 1024)
    return path


def _zip_of(name: str, data: str) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr(name, data)
    return buf.getvalue()


def gltf_triangle(uri: str, length: int = 36) -> str:
    """A glTF of one non-indexed triangle whose positions are buffer 0, ``uri``, of ``length``
    bytes (36: three float32 vec3s)."""
    return json.dumps({
        "asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                       "min": [0, 0, 0], "max": [1, 1, 0]}],
        "bufferViews": [{"buffer": 0, "byteLength": length}],
        "buffers": [{"uri": uri, "byteLength": length}]})


def _grade_usage(d: Path, rubric: str) -> Plan:
    shutil.copytree(SUBMISSION, d / "subs" / "correct")
    return usage(["grade", "subs", "--rubric", rubric, "--out", "out", "-q"], (rubric,))


# ---- inflation -----------------------------------------------------------------------------
def inflation_cases() -> list[Case]:
    c = Corpus("inflation")

    def mesh(what: str, file: str, setup: Callable[[Path], object], cost: float = 1.0) -> None:
        def build(d: Path, rng: random.Random) -> Plan:
            (d / "bad").mkdir(parents=True, exist_ok=True)
            write(d / "outside.obj", cube_obj())
            setup(d / "bad")
            return mesh_plan(d, file)

        c.add(what, build, cost)

    for claimed in (8 * GiB, 3 * GiB // 2, 300 * MiB):
        mesh(f"a sparse tar member claiming {claimed} bytes", "m.tar",
             lambda b, n=claimed: sparse_tar(b / "m.tar", "m.obj", cube_obj().encode(), n))
    for name, data in [
        ("m.zip.gz", lambda: gzip.compress(_zip_of("m.obj", cube_obj()))),
        ("m.bz2.xz", lambda: lzma.compress(bz2.compress(cube_obj().encode()))),
        ("m.gz.gz", lambda: gzip.compress(gzip.compress(cube_obj().encode()))),
        ("m.tar.gz.gz", lambda: gzip.compress(b"x" * 1000)),
        ("m.gltf.xz", lambda: lzma.compress(gltf_triangle("b.bin").encode())),
    ]:
        mesh(f"nested compression {name}", name,
             lambda b, n=name, f=data: write(b / n, f()))

    def buffer(what: str, uri: str, setup: Callable[[Path], object]) -> None:
        mesh(f"a glTF buffer {what}", "g.gltf",
             lambda b: (setup(b), write(b / "g.gltf", gltf_triangle(uri, 36))))

    buffer("of 3 GiB (sparse)", "big.bin", lambda b: sparse(b / "big.bin", 3 * GiB))
    buffer("a FIFO", "pipe.bin", lambda b: os.mkfifo(b / "pipe.bin"))
    buffer("a link to /dev/zero", "z.bin", lambda b: (b / "z.bin").symlink_to("/dev/zero"))
    buffer("a link outside", "o.bin",
           lambda b: (b / "o.bin").symlink_to(b.parent / "outside.obj"))
    buffer("a folder", "dir.bin", lambda b: (b / "dir.bin").mkdir())
    buffer("percent-encoded ..", "%2e%2e/outside.obj", lambda b: None)

    def scene(what: str, doc: Callable[[], dict[str, object]], path: str,
              cost: float = 1.0, codes: frozenset[int] = ONE) -> None:
        c.add(what, lambda d, rng: (write(d / "bad.json", doc()),
                                    render_plan("bad.json", codes, paths=(path,)))[1], cost)

    scene("200 distinct million-triangle spheres in one scene", lambda: minimal_scene(
        meshes={f"s{i}": {"builtin": "sphere", "bands": 512, "segments": 1024 + i}
                for i in range(200)},
        objects=[{"name": f"o{i}", "mesh": f"s{i}", "material": "m"} for i in range(200)]),
        "meshes.s7", cost=9.0)  # 14 s, 0.9 GB (the seven that fit are made): not in CI's sample
    scene("10,000 objects drawing one million-triangle sphere", lambda: minimal_scene(
        meshes={"s": {"builtin": "sphere", "bands": 512, "segments": 1024}},
        objects=[{"name": f"o{i}", "mesh": "s", "material": "m"} for i in range(10_000)]),
        "objects[31]", cost=2.0)
    scene("2048x2048 x supersample 4 x MSAA 64", lambda: minimal_scene(
        render={"sizes": ["2048x2048"], "supersample": 4, "msaa": 64}), "render.sizes[0]")
    scene("4096x4096 with MSAA 8 (4 samples here: inside the frame bound, renders)",
          lambda: minimal_scene(render={"sizes": ["4096x4096"], "msaa": 8}),
          "render.sizes[0]", cost=9.0, codes=ZERO_ONE)  # 0.8 GB: not in CI's sample

    def ply_texture(d: Path, rng: random.Random) -> Plan:
        write(d / "x.png", b"\x89PNG junk")
        write(d / "bad" / "t.ply", "ply\nformat ascii 1.0\ncomment TextureFile ../x.png\n"
              "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
              "property float u\nproperty float v\nelement face 1\n"
              "property list uchar int vertex_indices\nend_header\n"
              "0 0 0 0 0\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n")
        p = mesh_plan(d, "t.ply", ZERO_ONE)
        p.lines = 0  # nothing on stderr: trimesh's logged traceback is not ours to print
        return p

    c.add("a PLY naming a texture outside its folder", ply_texture)
    c.add("--rubric a FIFO", lambda d, rng: (os.mkfifo(d / "r.json"),
                                             _grade_usage(d, "r.json"))[1])
    c.add("--rubric /dev/zero", lambda d, rng: _grade_usage(d, "/dev/zero"))
    c.add("--rubric TOML nested 10^4 deep", lambda d, rng: (
        write(d / "r.toml", "a = " + "[" * 10_000 + "]" * 10_000 + "\n"),
        _grade_usage(d, "r.toml"))[1])
    c.add("--rubric TOML inline tables 10^4 deep", lambda d, rng: (
        write(d / "r.toml", "a = " + "{b = " * 10_000 + "1" + "}" * 10_000 + "\n"),
        _grade_usage(d, "r.toml"))[1])
    c.add("--rubric of 2 MiB (sparse)", lambda d, rng: (
        sparse(d / "r.json", 2 * MiB, b"{"), _grade_usage(d, "r.json"))[1])
    return c.cases


# ---- names ---------------------------------------------------------------------------------
def names_cases() -> list[Case]:
    c = Corpus("names")

    def odd(what: str, raw: bytes, content: str, shown: str) -> None:
        def build(d: Path, rng: random.Random) -> Plan:
            name = os.fsdecode(raw)
            write(d / name, content)
            p = render_plan(name, ONE if content == "{" else ZERO_ONE, (shown,))
            return p

        c.add(what, build)

    for raw, shown in [(b"\xe9t\xe9.json", "\\xe9t\\xe9.json"),
                       (b"\xff\xfe.json", "\\xff\\xfe.json"), (b"a\x80b.json", "a\\x80b.json")]:
        odd(f"a broken scene named {raw!r}", raw, "{", shown)
        odd(f"a good scene named {raw!r}", raw, json.dumps(minimal_scene()), shown)

    def folder(d: Path, rng: random.Random) -> Plan:
        sub = os.fsdecode(b"\xff\xfe")
        write(d / sub / "bad.json", "{")
        return render_plan(f"{sub}/bad.json", ONE, ("\\xff\\xfe/bad.json", "bad.json"))

    c.add("a broken scene in a folder named b'\\xff\\xfe'", folder)
    for what, name in [("a file name of 100,000 characters", "a" * 100_000 + ".json"),
                       ("a path of 100,000 characters", "a/" * 50_000 + "x.json"),
                       ("a file name of 256 characters", "b" * 251 + ".json")]:
        c.add(what, lambda d, rng, n=name: render_plan(n, ONE, ("File name too long",)))

    def longest(d: Path, rng: random.Random) -> Plan:  # 255: the longest a name may be
        name = "c" * 250 + ".json"
        write(d / name, json.dumps(minimal_scene()))
        return render_plan(name, ZERO_ONE, (name,))

    c.add("a good scene of a 255-character name", longest)

    return c.cases


# ---- devices: what is in the way of a write ------------------------------------------------
def devices_cases() -> list[Case]:
    c = Corpus("devices")

    def junit(what: str, target: str, setup: Callable[[Path], object]) -> None:
        def build(d: Path, rng: random.Random) -> Plan:
            setup(d)
            return usage([*RENDER, "--junit", target, "good.json"], (target,), USAGE, good=True)

        c.add(f"--junit {what}", build)

    def char_device(p: Path) -> None:  # /dev/full's numbers, made here (never /dev itself)
        try:
            os.mknod(p, stat.S_IFCHR | 0o666, os.makedev(1, 7))
        except OSError:
            os.mkfifo(p)  # not allowed to make a device: a FIFO is in the way as well

    junit("a character device", "full", lambda d: char_device(d / "full"))
    junit("a link to /proc/self/fd/1 (as /dev/stdout)", "stdout",
          lambda d: (d / "stdout").symlink_to("/proc/self/fd/1"))
    junit("a link to /dev/null", "null", lambda d: (d / "null").symlink_to("/dev/null"))
    junit("a link to a file of ours", "j.xml",
          lambda d: (write(d / "mine.xml", "mine"), (d / "j.xml").symlink_to("mine.xml")))

    def cache(what: str, setup: Callable[[Path], object]) -> None:
        def build(d: Path, rng: random.Random) -> Plan:
            (d / "out").mkdir()
            setup(d)
            return usage([*RENDER, "good.json"], (), frozenset({0}), good=True)

        c.add(f"out/.cache {what}", build)

    cache("a link to a folder outside", lambda d: (
        (d / "elsewhere").mkdir(), (d / "out" / ".cache").symlink_to(d / "elsewhere")))
    cache("a dangling link", lambda d: (d / "out" / ".cache").symlink_to(d / "nowhere"))
    cache("a file", lambda d: write(d / "out" / ".cache", "x"))
    cache("holding a link as Mesa's folder", lambda d: (
        (d / "elsewhere").mkdir(), (d / "out" / ".cache").mkdir(),
        (d / "out" / ".cache" / "mesa_shader_cache").symlink_to(d / "elsewhere")))
    c.add("grade --out a file", lambda d, rng: (
        write(d / "F", "mine"), shutil.copytree(SUBMISSION, d / "subs" / "correct"),
        usage(["grade", "subs", "--out", "F", "-q"], ("F",), out="F"))[2])
    c.add("grade --out ''", lambda d, rng: (
        shutil.copytree(SUBMISSION, d / "subs" / "correct"),
        usage(["grade", "subs", "--out", "", "-q"], ("--out",), out="."))[1])
    c.add("check ''", lambda d, rng: usage(["check", ""], ("OUT",), out="."))
    c.add("--junit ''", lambda d, rng: usage([*RENDER, "--junit", "", "good.json"], ("--junit",)))
    return c.cases


# ---- records at scale ----------------------------------------------------------------------
def scale_cases() -> list[Case]:
    c = Corpus("scale")

    def records(d: Path) -> Path:
        shutil.copytree(RECORDS[0], d / "out", symlinks=True)
        return d / "out" / "bad"

    def forged(size: str) -> Callable[[Path, random.Random], Plan]:
        def build(d: Path, rng: random.Random) -> Plan:
            bad = records(d)
            rec = json.loads((bad / "64x48.json").read_text())
            rec["size"] = size
            write(bad / "64x48.json", rec)
            return Plan("check", ["check", "out", "-q"], ONE, names=("out/bad/64x48.json",),
                        bad="bad")

        return build

    for size in ("32x24", "48x64", "99999x99999", "64x480"):
        c.add(f"a record at 64x48.json saying {size}", forged(size))

    def many(n: int) -> Callable[[Path, random.Random], Plan]:
        def build(d: Path, rng: random.Random) -> Plan:
            bad = records(d)
            rec = json.loads((bad / "64x48.json").read_text())
            text = json.dumps(rec)
            for i in range(n):
                size = f"{100 + i % 9000}x{48 + i // 9000}"
                (bad / f"{size}.json").write_text(text.replace('"64x48"', f'"{size}"'))
            return Plan("check", ["check", "out", "-q"], ONE, names=("out/bad",), bad="bad")

        return build

    c.add("257 frame records of one scene", many(257), cost=2.0)
    c.add("20,000 frame records of one scene", many(20_000), cost=6.0)
    return c.cases


def round2_cases() -> list[Case]:
    return [*inflation_cases(), *names_cases(), *devices_cases(), *scale_cases()]
