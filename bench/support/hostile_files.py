# mypy: disable-error-code="func-returns-value, misc"
"""The hostile corpus, continued: the files a scene names (meshes, shaders)."""

from __future__ import annotations

import bz2
import gzip
import io
import json
import os
import random
import shutil
import struct
import tarfile
import threading
import zipfile
from collections.abc import Callable
from pathlib import Path

from bench.support.hostile_cases import (
    ONE,
    SUBMISSION,
    ZERO_ONE,
    Case,
    Corpus,
    Plan,
    minimal_scene,
    render_plan,
    sparse,
    write,
)

#: shared, made once per campaign: the compressed bombs (slow to make, small on disk)
BOMB_DIR: list[Path] = []

TRI_OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\n"


def cube_obj() -> str:
    v = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    faces = [
        (1, 2, 4),
        (1, 4, 3),
        (5, 7, 8),
        (5, 8, 6),
        (1, 5, 6),
        (1, 6, 2),
        (3, 4, 8),
        (3, 8, 7),
        (1, 3, 7),
        (1, 7, 5),
        (2, 6, 8),
        (2, 8, 4),
    ]
    return "".join(f"v {x} {y} {z}\n" for x, y, z in v) + "".join(
        f"f {a} {b} {c}\n" for a, b, c in faces
    )


def mesh_scene(file: str) -> dict[str, object]:
    return minimal_scene(
        meshes={"thing": {"file": file}},
        objects=[{"name": "thing", "mesh": "thing", "material": "m"}],
    )


def mesh_plan(d: Path, file: str, codes: frozenset[int] = ONE) -> Plan:
    """The bad scene in d/bad/, naming ``file``; what lies outside the folder is in d."""
    write(d / "bad" / "bad.json", mesh_scene(file))
    write(d / "outside.obj", TRI_OBJ)
    name = Path(file).name or file
    return render_plan("bad/bad.json", codes, (name, "meshes.thing"))


PLY_HEAD = (
    "ply\nformat ascii 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\n"
    "property float z\nelement face {nf}\nproperty list uchar int vertex_indices\n"
    "end_header\n"
)


def ply(nv: int = 3, nf: int = 1, body: str = "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n") -> str:
    return PLY_HEAD.format(nv=nv, nf=nf) + body


def stl_binary(n_claimed: int, tris: list[tuple[float, ...]]) -> bytes:
    out = b"\0" * 80 + struct.pack("<I", n_claimed)
    for t in tris:
        out += struct.pack("<12fH", *t, 0)
    return out


def glb(json_doc: object, length: int | None = None, bin_chunk: bytes = b"") -> bytes:
    j = json.dumps(json_doc).encode()
    j += b" " * (-len(j) % 4)
    body = struct.pack("<I4s", len(j), b"JSON") + j
    if bin_chunk:
        body += struct.pack("<I4s", len(bin_chunk), b"BIN\0") + bin_chunk
    total = 12 + len(body)
    return struct.pack("<4sII", b"glTF", 2, length if length is not None else total) + body


def gltf(uri: str, count: int = 3, byte_length: int = 36) -> dict[str, object]:
    return {
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": [
            {
                "bufferView": 0,
                "componentType": 5126,
                "count": count,
                "type": "VEC3",
                "min": [0, 0, 0],
                "max": [1, 1, 0],
            }
        ],
        "bufferViews": [{"buffer": 0, "byteLength": byte_length}],
        "buffers": [{"uri": uri, "byteLength": byte_length}],
    }


def header(values: str, n: int | str, comment: str = "") -> str:
    return f"{comment}\nconst float model[{n}] = {{{values}}};\n"


TRI_H = ", ".join(["0,0,0, 0,0,1", "1,0,0, 0,0,1", "0,1,0, 0,0,1"])


BOMB_LOCK = threading.Lock()


def make_bombs(folder: Path) -> None:
    """Where the compressed bombs are made, on first use (the bz2 one takes minutes)."""
    BOMB_DIR[:] = [folder]


def bomb_file(name: str) -> Path:
    """A compressed mesh that expands far past any limit: 800 MB of OBJ inside ~1 MB."""
    p = BOMB_DIR[0] / name
    with BOMB_LOCK:
        if not p.exists():
            p.parent.mkdir(parents=True, exist_ok=True)
            chunk = b"v 0 0 0\n" * (1 << 17)  # 1 MiB
            part = p.with_suffix(".part")
            with gzip.open(part, "wb", 9) if name.endswith(".gz") else bz2.open(part, "wb", 9) as f:
                f.write(TRI_OBJ.encode())
                for _ in range(800):
                    f.write(chunk)
            part.rename(p)
    return p


def mesh_cases() -> list[Case]:
    c = Corpus("meshes")

    def file_case(
        what: str,
        name: str,
        data: bytes | str | Callable[[random.Random], bytes],
        codes: frozenset[int] = ONE,
        cost: float = 1.0,
    ) -> None:
        def build(d: Path, rng: random.Random) -> Plan:
            content = data(rng) if callable(data) else data
            write(d / "bad" / name, content)
            return mesh_plan(d, name, codes)

        c.add(what, build, cost)

    cube = cube_obj()
    for frac in (0.0, 0.1, 0.33, 0.5, 0.77, 0.95):
        k = int(len(cube) * frac)
        file_case(f"OBJ truncated at {k} of {len(cube)} bytes", "t.obj", cube[:k], ZERO_ONE)
    for what, body in [
        ("face index 0", "f 0 1 2"),
        ("face index 4", "f 1 2 4"),
        ("face index -4", "f -4 -1 -2"),
        ("face index 2147483647", "f 1 2 2147483647"),
        ("face index 10^30", "f 1 2 " + "1" * 31),
        ("a two-vertex face", "f 1 2"),
        ("a 1000-vertex face", "f " + " ".join(["1", "2", "3"] * 333)),
        ("a face 'f a b c'", "f a b c"),
        ("a face '1/2/3/4'", "f 1/2/3/4 2 3"),
    ]:
        # a polygon is triangulated; '1/2/3/4' read leniently: either answer keeps the promise
        lenient = what in ("a 1000-vertex face", "a face '1/2/3/4'")
        file_case(
            f"OBJ {what}",
            "f.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\n" + body + "\n",
            ZERO_ONE if lenient else ONE,
        )
    for what, v in [
        ("NaN", "nan 0 0"),
        ("inf", "inf 0 0"),
        ("1e39 (float32 overflow)", "1e39 0 0"),
        ("letters", "a b c"),
        ("two coordinates", "0 0"),
        ("1e308", "1e308 1e308 0"),
    ]:
        file_case(f"OBJ a vertex of {what}", "v.obj", f"v {v}\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    file_case(
        "OBJ zero-area triangles only", "z.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", ZERO_ONE
    )
    file_case("OBJ vertices and no faces", "n.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    file_case("OBJ normals NaN", "nn.obj", TRI_OBJ.replace("vn 0 0 1", "vn nan nan nan"), ZERO_ONE)
    file_case("OBJ non-UTF-8 in a comment", "c.obj", b"# \xe9t\xe9\n" + TRI_OBJ.encode(), ZERO_ONE)
    file_case(
        "OBJ mtllib ../outside.mtl", "m.obj", "mtllib ../../outside.mtl\n" + TRI_OBJ, ZERO_ONE
    )
    file_case("OBJ mtllib /etc/passwd", "m.obj", "mtllib /etc/passwd\n" + TRI_OBJ, ZERO_ONE)
    file_case("OBJ one 10 MB line", "l.obj", lambda r: b"v " + b"1" * (10 << 20) + b" 0 0\n")
    file_case(
        "OBJ 300k triangles",
        "big.obj",
        lambda r: ("v 0 0 0\nv 1 0 0\nv 0 1 0\n" + "f 1 2 3\n" * 300_000).encode(),
        ZERO_ONE,
        3.0,
    )
    file_case("OBJ random bytes", "r.obj", lambda r: r.randbytes(4000))
    # a face row shorter than its count: trimesh takes the three indices there are (the one
    # triangle the row can mean), so drawing it or refusing it are both kept
    short_row = ply(body="0 0 0\n1 0 0\n0 1 0\n255 0 1 2\n")
    for what, text, codes in [
        ("header truncated", ply()[:40], ONE),
        ("no end_header", ply().replace("end_header\n", ""), ONE),
        ("10^9 vertices claimed, 3 given", ply(nv=10**9), ONE),
        ("face index 2147483647", ply(body="0 0 0\n1 0 0\n0 1 0\n3 0 1 2147483647\n"), ONE),
        ("face index -1", ply(body="0 0 0\n1 0 0\n0 1 0\n3 0 1 -1\n"), ONE),
        ("a 255-vertex face list, short", short_row, ZERO_ONE),
        ("a NaN vertex", ply(body="nan 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"), ONE),
        ("format unknown", ply().replace("ascii", "ebcdic"), ONE),
        ("letters as vertices", ply(body="a b c\n1 0 0\n0 1 0\n3 0 1 2\n"), ONE),
    ]:
        file_case(f"PLY {what}", "p.ply", text, codes)
    file_case(
        "PLY binary, data short",
        "b.ply",
        ply().replace("ascii", "binary_little_endian").split("0 0 0")[0].encode() + b"\0\0\0",
    )
    stl_tri = (0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0)
    file_case("STL binary claiming 4e9 triangles", "s.stl", stl_binary(4_000_000_000, [stl_tri]))
    file_case("STL binary of 0 triangles", "s.stl", stl_binary(0, []))
    file_case(
        "STL binary, a NaN triangle",
        "s.stl",
        stl_binary(1, [(0, 0, 1, float("nan"), 0, 0, 1, 0, 0, 0, 1, 0)]),
    )
    file_case(
        "STL ascii truncated", "s.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n"
    )
    file_case("STL 84 random bytes", "s.stl", lambda r: r.randbytes(84))
    file_case("GLB random bytes", "g.glb", lambda r: r.randbytes(3000))
    file_case("GLB a length of 4 GiB", "g.glb", glb(gltf("x.bin"), length=0xFFFFFFF0))
    file_case("GLB header only", "g.glb", glb({"asset": {"version": "2.0"}})[:12])
    for what, uri in [
        ("buffer ../../outside.obj", "../../outside.obj"),
        ("buffer /etc/passwd", "/etc/passwd"),
        ("buffer missing", "nope.bin"),
        ("buffer bad base64", "data:application/octet-stream;base64,@@@@"),
        ("buffer file:///etc/passwd", "file:///etc/passwd"),
        ("buffer http://", "http://127.0.0.1:9/x.bin"),
    ]:
        file_case(f"glTF {what}", "g.gltf", json.dumps(gltf(uri)))
    file_case(
        "glTF accessor count 10^9",
        "g.gltf",
        json.dumps(
            gltf(
                "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA",
                10**9,
            )
        ),
    )
    file_case("glTF nested 10^5 deep", "g.gltf", "[" * 100_000 + "]" * 100_000)
    file_case("glTF not JSON", "g.gltf", "{ this is not json")
    for what, text in [
        ("count 18, 3 values", header("1,2,3", 18)),
        ("count 3, 18 values", header(TRI_H, 3)),
        ("count -1", header(TRI_H, -1)),
        ("count 10^12", header(TRI_H, 10**12)),
        ("an unclosed /* after the array", header(TRI_H, 18) + "/* " * 200_000),
        ("an unclosed /* before the array", "/* " + header(TRI_H, 18)),
        ("garbage", "#include <zzz>\n@@@@\n"),
        ("no array", "int x = 3;\n"),
        ("values not numbers", header("a,b,c," * 6, 18)),
        ("nan values", header(TRI_H.replace("1,0,0", "nan,0,0"), 18)),
        ("draw count 99999", header(TRI_H, 18, "// glDrawArrays(GL_TRIANGLES, 0, 99999);")),
        ("draw count 0", header(TRI_H, 18, "// glDrawArrays(GL_TRIANGLES, 0, 0);")),
        ("draw count 2", header(TRI_H, 18, "// glDrawArrays(GL_TRIANGLES, 0, 2);")),
        ("two arrays", header(TRI_H, 18) + header(TRI_H, 18)),
        ("a 1e39 value", header(TRI_H.replace("1,0,0", "1e39,0,0"), 18)),
        ("empty braces", header("", 0)),
    ]:
        # parsed as the course's compiler would (unclosed comment after the array; the draw
        # count and a second array are the header's own business): read or refused
        valid = what.startswith(("draw count", "two arrays", "an unclosed /* after"))
        file_case(f"course header {what}", "h.h", text, ZERO_ONE if valid else ONE)
    file_case(
        "course header 12 MB of floats",
        "big.h",
        lambda r: header("0.5f," * (2 << 20), 2 << 20).encode(),
        ONE,
        3.0,
    )
    for name, comp in (("j.obj.gz", gzip.compress), ("j.obj.bz2", bz2.compress)):
        file_case(f"{name}: truncated", name, comp(cube.encode())[:30])
        file_case(f"{name}: of random bytes", name, lambda r, cp=comp: cp(r.randbytes(2000)))
        file_case(f"{name}: junk", name, lambda r: r.randbytes(3000))
    file_case(
        "j.obj.gz.gz: a gzip inside a gzip",
        "j.obj.gz.gz",
        gzip.compress(gzip.compress(cube.encode())),
        ZERO_ONE,
    )
    file_case("junk .tar.gz", "j.tar.gz", lambda r: r.randbytes(3000))

    def tar_gz(r: random.Random) -> bytes:
        buf = io.BytesIO()
        with tarfile.open(fileobj=buf, mode="w:gz") as t:
            info = tarfile.TarInfo("../../escape.obj")
            data = cube.encode()
            info.size = len(data)
            t.addfile(info, io.BytesIO(data))
        return buf.getvalue()

    file_case("a .tar.gz holding ../../escape.obj", "e.tar.gz", tar_gz, ZERO_ONE)

    def zip_bytes(r: random.Random) -> bytes:
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w") as z:
            z.writestr("../../escape.obj", cube)
        return buf.getvalue()

    file_case("a .zip holding ../../escape.obj", "e.zip", zip_bytes, ZERO_ONE)
    file_case("an empty .obj", "e.obj", b"")
    file_case("an empty .ply", "e.ply", b"")
    file_case("an empty .stl", "e.stl", b"")
    file_case("an empty .glb", "e.glb", b"")
    file_case("an empty .h", "e.h", b"")
    file_case("an empty .obj.gz", "e.obj.gz", b"")
    file_case("an unknown extension .xyz", "m.xyz", TRI_OBJ)
    file_case("no extension", "mesh", TRI_OBJ)
    file_case("upper-case .OBJ", "M.OBJ", TRI_OBJ, ZERO_ONE)

    for bomb in ("bomb.obj.gz", "bomb.obj.bz2"):

        def build_bomb(d: Path, rng: random.Random, b: str = bomb) -> Plan:
            (d / "bad").mkdir(parents=True, exist_ok=True)
            shutil.copy(bomb_file(b), d / "bad" / b)
            return mesh_plan(d, b)

        c.add(f"a {bomb}: 800 MB inside ~1 MB", build_bomb, 9.0)

    def sparse_mesh(d: Path, rng: random.Random) -> Plan:
        (d / "bad").mkdir(parents=True, exist_ok=True)
        sparse(d / "bad" / "huge.obj", 3 << 30, b"v 0 0 0\n")
        return mesh_plan(d, "huge.obj")

    c.add("a 3 GiB (sparse) OBJ", sparse_mesh)

    def path_case(
        what: str,
        file: str | Callable[[Path], str],
        setup: Callable[[Path], object] = lambda d: None,
        codes: frozenset[int] = ONE,
    ) -> None:
        def build(d: Path, rng: random.Random) -> Plan:
            (d / "bad").mkdir(parents=True, exist_ok=True)
            setup(d)
            return mesh_plan(d, file(d) if callable(file) else file, codes)

        c.add(what, build)

    path_case("../outside.obj", "../outside.obj")
    path_case("models/../../outside.obj", "models/../../outside.obj")
    path_case("an absolute path to a file outside", lambda d: str(d / "outside.obj"))
    path_case(
        "an absolute path to the scene's own mesh",
        lambda d: str(d / "bad" / "in.obj"),
        lambda d: write(d / "bad" / "in.obj", TRI_OBJ),
        ZERO_ONE,
    )
    path_case("/etc/passwd", "/etc/passwd")
    path_case("/dev/zero", "/dev/zero")
    path_case("~/x.obj", "~/x.obj")
    path_case("a missing file", "missing.obj")
    path_case("an empty path", "")
    path_case("'.'", ".")
    path_case("a NUL in the path", "a\u0000.obj")
    path_case(
        "a symlink to a file outside",
        "link.obj",
        lambda d: (d / "bad" / "link.obj").symlink_to(d / "outside.obj"),
    )
    path_case(
        "a relative symlink out",
        "link.obj",
        lambda d: (d / "bad" / "link.obj").symlink_to("../outside.obj"),
    )
    path_case(
        "a symlink inside the folder",
        "link.obj",
        lambda d: (
            write(d / "bad" / "real.obj", TRI_OBJ),
            (d / "bad" / "link.obj").symlink_to("real.obj"),
        ),
        ZERO_ONE,
    )
    path_case(
        "a symlink loop a -> b -> a",
        "a.obj",
        lambda d: (
            (d / "bad" / "a.obj").symlink_to("b.obj"),
            (d / "bad" / "b.obj").symlink_to("a.obj"),
        ),
    )
    path_case("a symlink to itself", "a.obj", lambda d: (d / "bad" / "a.obj").symlink_to("a.obj"))
    path_case("a dangling symlink", "a.obj", lambda d: (d / "bad" / "a.obj").symlink_to("zz.obj"))
    path_case(
        "a symlink to /dev/zero", "z.obj", lambda d: (d / "bad" / "z.obj").symlink_to("/dev/zero")
    )
    path_case("a FIFO", "p.obj", lambda d: os.mkfifo(d / "bad" / "p.obj"))
    path_case("a folder named x.obj", "x.obj", lambda d: (d / "bad" / "x.obj").mkdir())
    path_case(
        "a folder through a symlinked folder out",
        "sub/outside.obj",
        lambda d: (d / "bad" / "sub").symlink_to(d),
    )
    path_case("a name of 300 characters", "n" * 296 + ".obj")
    path_case("a path of 5000 characters", "/".join(["d" * 200] * 25) + ".obj")
    path_case(
        "a 255-character name that exists",
        "n" * 251 + ".obj",
        lambda d: write(d / "bad" / ("n" * 251 + ".obj"), TRI_OBJ),
        ZERO_ONE,
    )
    path_case(
        "an unreadable file (mode 000)",
        "u.obj",
        lambda d: (write(d / "bad" / "u.obj", TRI_OBJ), (d / "bad" / "u.obj").chmod(0)),
        ZERO_ONE,
    )
    return c.cases


# ---- shaders -------------------------------------------------------------------------------
VERT = (SUBMISSION / "lit.vert").read_text()
FRAG = (SUBMISSION / "phong.frag").read_text()


def frag(body: str, head: str = "#version 330 core\n") -> str:
    return f"{head}out vec4 fragColor;\nvoid main() {{\n{body}\n}}\n"


def shader_plan(
    d: Path,
    vert: str = "lit.vert",
    frag_name: str = "bad.frag",
    codes: frozenset[int] = ONE,
    names: tuple[str, ...] = (),
) -> Plan:
    s = minimal_scene()
    s["materials"]["m"]["shader"] = {"vertex": vert, "fragment": frag_name}
    write(d / "bad" / "bad.json", s)
    if not (d / "bad" / "lit.vert").exists():
        write(d / "bad" / "lit.vert", VERT)
    write(d / "outside.glsl", "float outside() { return 1.0; }\n")
    # an error may name an #include'd file of the folder
    return render_plan(
        "bad/bad.json",
        codes,
        names or (Path(frag_name).name, Path(vert).name, "materials.m", "/bad/"),
    )


def shader_cases() -> list[Case]:
    c = Corpus("shaders")

    def fcase(
        what: str,
        data: str | bytes | Callable[[random.Random], bytes],
        codes: frozenset[int] = ONE,
        extra: Callable[[Path], object] = lambda d: None,
        names: tuple[str, ...] = (),
        cost: float = 1.0,
        stage: str = "frag",
    ) -> None:
        def build(d: Path, rng: random.Random) -> Plan:
            content = data(rng) if callable(data) else data
            (d / "bad").mkdir(parents=True, exist_ok=True)
            extra(d)
            if stage == "frag":
                write(d / "bad" / "bad.frag", content)
                return shader_plan(d, codes=codes, names=names)
            write(d / "bad" / "bad.vert", content)
            write(d / "bad" / "ok.frag", FRAG)
            return shader_plan(d, "bad.vert", "ok.frag", codes, names or ("bad.vert",))

        c.add(what, build, cost)

    for stage in ("frag", "vert"):
        src = FRAG if stage == "frag" else VERT
        for what, broken in [
            ("a missing semicolon", src.replace(";", "", 1)),
            ("an unknown function", src.replace("normalize(", "normalise(", 1)),
            ("an undeclared variable", src.replace("void main() {", "void main() { zz = 1.0;", 1)),
            (
                "a type mismatch",
                src.replace("void main() {", "void main() { int i = vec3(1.0);", 1),
            ),
            ("no main", src.replace("void main()", "void notmain()")),
            ("a stray brace", src + "}\n"),
            ("an unclosed comment", src + "/* ...\n"),
            ("#version 330 twice", "#version 330 core\n" + src),
            ("#version 999", src.replace("#version 330 core", "#version 999")),
            ("#version on line 2", "\n" + src),
            ("no #version", src.split("\n", 1)[1]),
            ("#line 20000000", src.replace("\n", "\n#line 20000000\n", 1)),
            ("#line 5 7", src.replace("\n", "\n#line 5 7\n", 1)),
            ("#line -1", src.replace("\n", "\n#line -1\n", 1)),
            ("#error", src.replace("\n", "\n#error stop here\n", 1)),
            (
                "#extension GL_bogus : require",
                src.replace("\n", "\n#extension GL_bogus : require\n", 1),
            ),
            ("#pragma junk", src.replace("\n", "\n#pragma junk(\n", 1)),
            (
                "#define recursion",
                src.replace("\n", "\n#define A A A\n#define B A\nfloat q = B;\n", 1),
            ),
            ("binary garbage", "\x00\x01\x02" * 100),
            ("empty", ""),
            ("a NUL byte", src.replace("\n", "\n\x00", 1)),
        ]:
            fcase(
                f"{stage}: {what}",
                broken,
                # valid GLSL, or the mutation does not apply to this stage's source
                ZERO_ONE
                if what in ("#pragma junk", "#version on line 2") or broken == src
                else ONE,
                stage=stage,
            )
    fcase(
        "frag: non-UTF-8 in a comment (cp1252)",
        b"#version 330 core\n// sv\xectlo \x96 tady\n" + FRAG.split("\n", 1)[1].encode(),
        ZERO_ONE,
    )
    fcase("frag: non-UTF-8 in code", FRAG.replace("vec3 N", "vec3 N\xe9").encode("latin-1"))
    fcase("frag: UTF-16 with its mark", FRAG.encode("utf-16"), ZERO_ONE)
    fcase("frag: a UTF-8 mark", b"\xef\xbb\xbf" + FRAG.encode(), ZERO_ONE)
    fcase("frag: writes nothing", frag(""), ZERO_ONE)
    fcase("frag: discards everything", frag("discard;"), ZERO_ONE)
    fcase("frag: the vertex shader as fragment", VERT)
    fcase(
        "frag: a varying the vertex shader lacks",
        frag("fragColor = vec4(nope, 1.0);", "#version 330 core\nin vec3 nope;\n"),
        ZERO_ONE,
    )
    for decl in (
        "float a[10000000];",
        "float a[100000000];",
        "vec4 a[5000000];",
        "mat4 a[1000000];",
    ):
        fcase(
            f"frag: {decl}",
            frag(
                f"{decl}\n a[0] = 1.0;\n fragColor = vec4(1.0);".replace(
                    "a[0] = 1.0",
                    "a[0] = "
                    + ("mat4(1.0)" if "mat4" in decl else "vec4(1.0)" if "vec4" in decl else "1.0"),
                )
            ),
            ZERO_ONE,
            cost=4.0,
        )
    fcase(
        "frag: uniform float big[1000000]",
        frag("fragColor = vec4(big[0]);", "#version 330 core\nuniform float big[1000000];\n"),
        ZERO_ONE,
    )
    fcase(
        "frag: a 120 KB expression", frag("fragColor = vec4(" + "+".join(["1.0"] * 30_000) + ");")
    )
    fcase(
        "frag: a 48 KB expression",
        frag("fragColor = vec4(float(" + "+".join(["1"] * 24_000) + "));"),
    )
    fcase(
        "frag: one statement over 24k lines",
        frag("fragColor = vec4(float(" + "+\n".join(["1"] * 24_000) + "));"),
    )
    fcase(
        "frag: 5000 short statements",
        frag("float a = 0.0;\n" + "a += 1.0;\n" * 5000 + "fragColor = vec4(a);"),
        ZERO_ONE,
        cost=2.0,
    )
    fcase(
        "frag: 20 MB of comments",
        lambda r: (FRAG + ("// " + "x" * 1000 + "\n") * 20_000).encode(),
        cost=2.0,
    )
    fcase("frag: a 70 KB comment line", FRAG + "// " + "x" * 70_000 + "\n")
    fcase(
        "frag: 10000 nested parentheses",
        frag("fragColor = vec4(" + "(" * 10_000 + "1.0" + ")" * 10_000 + ");"),
    )
    fcase("frag: 10000 nested blocks", frag("{" * 10_000 + "}" * 10_000 + "fragColor = vec4(1.0);"))
    fcase(
        "frag: a 5000-character identifier",
        frag(f"float {'q' * 5000} = 1.0; fragColor = vec4({'q' * 5000});"),
        ZERO_ONE,
    )

    def include_case(
        what: str,
        line: str,
        setup: Callable[[Path], object] = lambda d: None,
        codes: frozenset[int] = ONE,
    ) -> None:
        fcase(f"frag: {what}", FRAG.replace("\n", f"\n{line}\n", 1), codes, setup)

    include_case("#include ../../outside.glsl", '#include "../../outside.glsl"')
    include_case("#include ../outside.glsl", '#include "../outside.glsl"')
    include_case("#include of an absolute path", '#include "/etc/passwd"')
    include_case("#include <stdio.h>", "#include <stdio.h>")
    include_case("#include of a missing file", '#include "nope.glsl"')
    include_case("#include of itself", '#include "bad.frag"')
    include_case(
        "#include loop a -> b -> a",
        '#include "a.glsl"',
        lambda d: (
            write(d / "bad" / "a.glsl", '#include "b.glsl"\n'),
            write(d / "bad" / "b.glsl", '#include "a.glsl"\n'),
        ),
    )
    include_case("#include of a folder", '#include "inc"', lambda d: (d / "bad" / "inc").mkdir())
    include_case(
        "#include of a FIFO", '#include "p.glsl"', lambda d: os.mkfifo(d / "bad" / "p.glsl")
    )
    include_case(
        "#include of a symlink out",
        '#include "l.glsl"',
        lambda d: (d / "bad" / "l.glsl").symlink_to(d / "outside.glsl"),
    )
    include_case(
        "#include of /dev/zero via a link",
        '#include "z.glsl"',
        lambda d: (d / "bad" / "z.glsl").symlink_to("/dev/zero"),
    )
    include_case(
        "#include nested 200 deep",
        '#include "i0.glsl"',
        lambda d: (
            [write(d / "bad" / f"i{i}.glsl", f'#include "i{i + 1}.glsl"\n') for i in range(200)]
            + [write(d / "bad" / "i200.glsl", "// end\n")]
        ),
    )
    include_case(
        "#include of a 30 MB file",
        '#include "big.glsl"',
        lambda d: sparse(d / "bad" / "big.glsl", 30 << 20),
    )
    include_case("#include without quotes", "#include outside.glsl")
    include_case("#include of an empty name", '#include ""')

    def path_case(what: str, vert: str, frag_name: str, setup: Callable[[Path], object]) -> None:
        def build(d: Path, rng: random.Random) -> Plan:
            (d / "bad").mkdir(parents=True, exist_ok=True)
            setup(d)
            return shader_plan(d, vert, frag_name)

        c.add(what, build)

    def nothing(d: Path) -> None:
        pass

    path_case("a missing fragment file", "lit.vert", "missing.frag", nothing)
    path_case(
        "a missing vertex file",
        "missing.vert",
        "ok.frag",
        lambda d: write(d / "bad" / "ok.frag", FRAG),
    )
    path_case("fragment ../outside.glsl", "lit.vert", "../outside.glsl", nothing)
    path_case("fragment /etc/passwd", "lit.vert", "/etc/passwd", nothing)
    path_case("fragment /dev/zero", "lit.vert", "/dev/zero", nothing)
    path_case("fragment a FIFO", "lit.vert", "p.frag", lambda d: os.mkfifo(d / "bad" / "p.frag"))
    path_case("fragment a folder", "lit.vert", "f.frag", lambda d: (d / "bad" / "f.frag").mkdir())
    path_case(
        "fragment a symlink out",
        "lit.vert",
        "l.frag",
        lambda d: (d / "bad" / "l.frag").symlink_to(d / "outside.glsl"),
    )
    path_case(
        "fragment a symlink loop",
        "lit.vert",
        "a.frag",
        lambda d: (
            (d / "bad" / "a.frag").symlink_to("b.frag"),
            (d / "bad" / "b.frag").symlink_to("a.frag"),
        ),
    )
    path_case("fragment a name of 300 characters", "lit.vert", "f" * 295 + ".frag", nothing)
    path_case("fragment an empty name", "lit.vert", "", nothing)
    path_case(
        "a one-file program with junk sections",
        "p.shader",
        "p.shader",
        lambda d: write(
            d / "bad" / "p.shader",
            "#type vertex\n" + VERT + "#type bogus\nxx\n#type fragment\n@@@\n",
        ),
    )
    path_case(
        "a one-file program with no markers",
        "p.shader",
        "p.shader",
        lambda d: write(d / "bad" / "p.shader", VERT),
    )
    return c.cases
