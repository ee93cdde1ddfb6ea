"""Hostile input, round two (issue 21): bytes counted on every read path — a sparse tar
member, nested compression, a glTF's buffers, a scene's meshes together, a frame's memory —
each refused in one line naming the file, before the bytes are read or made."""

from __future__ import annotations

import bz2
import gzip
import io
import json
import lzma
import os
import struct
import subprocess
import sys
import tarfile
import threading
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import minimal_scene
from test_hostile_input import CUBE_OBJ, cube_positions, mesh_scene, run_beside_good, write

from batchrender import meshes
from batchrender.errors import SceneError
from batchrender.meshes import MeshError, MeshLibrary, load_file
from batchrender.resolve import resolve
from batchrender.scene import FileMesh, load_scene, parse_scene
from bench.support.hostile_round2 import gltf_triangle

GiB = 1 << 30
MiB = 1 << 20


def sparse_tar(path: Path, name: str, data: bytes, real_size: int) -> Path:
    """A tar of one old-GNU sparse member (type ``S``): ``data`` stored at offset 0, the rest
    a hole up to ``real_size`` — the header is written here (tarfile reads the format but
    does not write it): the sparse map at 386, the real size at 483 (GNU tar's layout)."""
    info = tarfile.TarInfo(name)
    info.size = len(data)
    head = bytearray(info.tobuf(format=tarfile.GNU_FORMAT))
    head[156:157] = tarfile.GNUTYPE_SPARSE
    head[386:398] = b"%011o\0" % 0  # the one stored region: offset 0 ...
    head[398:410] = b"%011o\0" % len(data)  # ... of len(data) bytes
    head[482] = 0  # no extension headers
    head[483:495] = b"%011o\0" % real_size
    head[148:156] = b" " * 8
    head[148:156] = b"%06o\0 " % sum(head[:512])
    pad = b"\0" * (-len(data) % 512)
    path.write_bytes(bytes(head[:512]) + data + pad + b"\0" * 1024)
    return path


def within(seconds: float, fn: Any) -> Any:
    """``fn()`` in a thread: its result or exception; a hang fails the test, not the suite."""
    out: list[Any] = []

    def run() -> None:
        try:
            out.append(fn())
        except BaseException as e:  # handed to the test
            out.append(e)

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(seconds)
    assert not t.is_alive(), f"still running after {seconds} s"
    return out[0]


# ---- tar members, sparse included --------------------------------------------------------
def test_the_sparse_tar_helper_makes_what_tarfile_reads_as_sparse(tmp_path: Path) -> None:
    sparse_tar(tmp_path / "m.tar", "m.obj", b"v 0 0 0\n", 4096)
    with tarfile.open(tmp_path / "m.tar") as tf:
        m = tf.getmember("m.obj")
        assert m.issparse() and m.size == 4096
        f = tf.extractfile(m)
        assert f is not None
        assert f.read() == b"v 0 0 0\n" + b"\0" * (4096 - 8)


@pytest.mark.parametrize("claimed", [8 * GiB, 3 * GiB // 2, 300 * MiB])
def test_a_sparse_tar_member_is_refused_by_the_size_it_expands_to(
        tmp_path: Path, claimed: int) -> None:
    sparse_tar(tmp_path / "m.tar", "m.obj", CUBE_OBJ.encode(), claimed)
    e = within(30, lambda: load_file(tmp_path / "m.tar", FileMesh(file="m.tar")))
    assert isinstance(e, MeshError), e
    assert str(e) == f"m.tar: m.obj inside is {claimed} bytes; at most {meshes.MAX_MESH_BYTES}"


def test_a_tar_member_is_read_through_the_counter(tmp_path: Path) -> None:
    """The size a member's header gives is checked, and the bytes are counted while read
    (the limit holds whatever the header says)."""
    sparse_tar(tmp_path / "m.tar", "m.obj", b"v 0 0 0\n" * 100, 20_000)
    with pytest.raises(MeshError, match=r"m\.obj inside is 20000 bytes; at most 10000"):
        meshes.archive_mesh(tmp_path / "m.tar", 10_000)
    buf = io.BytesIO(b"x" * 20_000)
    with pytest.raises(MeshError, match="more than 10000 bytes"):
        meshes._read_counted(buf, 10_000, "holds")
    assert buf.tell() == 10_001


def test_a_small_sparse_member_loads(tmp_path: Path) -> None:
    data = CUBE_OBJ.encode()
    sparse_tar(tmp_path / "m.tar", "m.obj", data, len(data) + 1000)  # a tail of NUL bytes
    m = load_file(tmp_path / "m.tar", FileMesh(file="m.tar"))
    np.testing.assert_array_equal(m.vertices[:, :3], cube_positions())


@pytest.mark.gl
def test_a_sparse_tar_bomb_beside_a_good_scene(tmp_path: Path, gpu: Any) -> None:
    sparse_tar(tmp_path / "m.tar", "m.obj", CUBE_OBJ.encode(), 8 * GiB)
    entry = run_beside_good(tmp_path, write(tmp_path / "bomb.json", mesh_scene("m.tar")))
    assert entry["error"] == (f"{tmp_path / 'bomb.json'}: meshes.thing: m.tar: m.obj inside "
                              f"is {8 * GiB} bytes; at most {meshes.MAX_MESH_BYTES}")


# ---- nested compression -----------------------------------------------------------------
def _zip_of_cube() -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("m.obj", CUBE_OBJ)
    return buf.getvalue()


@pytest.mark.parametrize(("name", "data", "inner"), [
    ("m.zip.gz", lambda: gzip.compress(_zip_of_cube()), "zip"),
    ("m.bz2.xz", lambda: lzma.compress(bz2.compress(CUBE_OBJ.encode())), "bz2"),
    ("m.gz.gz", lambda: gzip.compress(gzip.compress(CUBE_OBJ.encode())), "gz"),
    ("m.tar.gz.bz2", lambda: bz2.compress(b"x"), "gz"),
    ("m.gltf.gz", lambda: gzip.compress(b"{}"), "gltf"),
])
def test_nested_compression_is_refused(tmp_path: Path, name: str, data: Any, inner: str) -> None:
    (tmp_path / name).write_bytes(data())
    with pytest.raises(MeshError) as e:
        load_file(tmp_path / name, FileMesh(file=name))
    assert str(e.value).startswith(f"{name}: a compressed mesh must hold one of .obj, "), e.value
    assert f"not .{inner} (nothing is decompressed twice)" in str(e.value)


def test_a_compressed_mesh_still_loads(tmp_path: Path) -> None:
    (tmp_path / "m.obj.xz").write_bytes(lzma.compress(CUBE_OBJ.encode()))
    m = load_file(tmp_path / "m.obj.xz", FileMesh(file="m.obj.xz"))
    np.testing.assert_array_equal(m.vertices[:, :3], cube_positions())


def test_a_format_trimesh_would_read_other_files_for_is_refused(tmp_path: Path) -> None:
    (tmp_path / "m.dae").write_text("<COLLADA/>")
    with pytest.raises(MeshError, match=r"^m\.dae: a \.dae mesh is not read: expected one of "
                                        r"\.obj, \.stl, \.ply, \.off, \.glb, \.gltf"):
        load_file(tmp_path / "m.dae", FileMesh(file="m.dae"))


# ---- a glTF's buffers -------------------------------------------------------------------
TRIANGLE = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=np.float32)


def test_a_gltf_buffer_beside_it_loads(tmp_path: Path) -> None:
    (tmp_path / "tri.bin").write_bytes(TRIANGLE.tobytes())
    (tmp_path / "g.gltf").write_text(gltf_triangle("tri.bin"))
    m = load_file(tmp_path / "g.gltf", FileMesh(file="g.gltf"))
    np.testing.assert_array_equal(m.vertices[:, :3], TRIANGLE)


def test_a_gltf_buffer_of_3_gib_is_refused_unread(tmp_path: Path) -> None:
    with (tmp_path / "big.bin").open("wb") as f:  # sparse: no disk used
        f.truncate(3 * GiB)
    (tmp_path / "g.gltf").write_text(gltf_triangle("big.bin", 3 * GiB))
    e = within(30, lambda: load_file(tmp_path / "g.gltf", FileMesh(file="g.gltf")))
    assert isinstance(e, MeshError), e
    assert str(e).startswith(f"g.gltf: buffer 'big.bin': file is "
                             f"{3 * GiB} bytes; at most "), e


def test_gltf_buffers_together_are_counted(tmp_path: Path) -> None:
    """Each buffer may be under the limit; all of them with the glTF are counted together."""
    tree = json.loads(gltf_triangle("a.bin"))
    tree["buffers"] = [{"uri": "a.bin", "byteLength": 36}, {"uri": "b.bin", "byteLength": 36}]
    (tmp_path / "a.bin").write_bytes(TRIANGLE.tobytes())
    (tmp_path / "b.bin").write_bytes(TRIANGLE.tobytes())
    (tmp_path / "g.gltf").write_text(json.dumps(tree))
    limit = meshes.MAX_MESH_BYTES
    try:
        meshes.MAX_MESH_BYTES = len(json.dumps(tree)) + 36 + 10  # the second one passes it
        with pytest.raises(MeshError, match=r"buffer 'b\.bin': file is 36 bytes; at most 10$"):
            load_file(tmp_path / "g.gltf", FileMesh(file="g.gltf"))
    finally:
        meshes.MAX_MESH_BYTES = limit


@pytest.mark.parametrize("kind", ["fifo", "device", "outside", "link out", "folder"])
def test_a_gltf_buffer_that_is_not_a_file_inside_is_refused(tmp_path: Path, kind: str) -> None:
    folder = tmp_path / "scene"
    folder.mkdir()
    uri = "b.bin"
    if kind == "fifo":
        os.mkfifo(folder / uri)
        why = "not a regular file"
    elif kind == "device":
        (folder / uri).symlink_to("/dev/zero")
        why = "leads outside the scene's folder"
    elif kind == "outside":
        (tmp_path / "o.bin").write_bytes(TRIANGLE.tobytes())
        uri, why = "../o.bin", "must stay inside the scene's folder"
    elif kind == "link out":
        (tmp_path / "o.bin").write_bytes(TRIANGLE.tobytes())
        (folder / uri).symlink_to(tmp_path / "o.bin")
        why = "leads outside the scene's folder"
    else:
        (folder / uri).mkdir()
        why = "not a regular file"
    (folder / "g.gltf").write_text(gltf_triangle(uri))
    e = within(30, lambda: load_file(folder / "g.gltf", FileMesh(file="g.gltf")))
    assert isinstance(e, MeshError), e
    assert f"buffer {uri!r}: {why}" in str(e) and "\n" not in str(e), e


def test_a_glb_in_an_archive_looks_up_no_buffer(tmp_path: Path) -> None:
    """A GLB's external buffer is a file of its folder; an archive member has none."""
    (tmp_path / "tri.bin").write_bytes(TRIANGLE.tobytes())
    body = json.dumps(json.loads(gltf_triangle("tri.bin"))).encode()
    body += b" " * (-len(body) % 4)
    glb = struct.pack("<4sII", b"glTF", 2, 12 + 8 + len(body)) + \
        struct.pack("<I4s", len(body), b"JSON") + body
    (tmp_path / "g.glb").write_bytes(glb)
    np.testing.assert_array_equal(
        load_file(tmp_path / "g.glb", FileMesh(file="g.glb")).vertices[:, :3], TRIANGLE)
    with zipfile.ZipFile(tmp_path / "g.zip", "w") as zf:
        zf.writestr("g.glb", glb)
    with pytest.raises(MeshError, match=r"^g\.zip: g\.glb inside: trimesh cannot read it"):
        load_file(tmp_path / "g.zip", FileMesh(file="g.zip"))


def test_a_ply_naming_a_texture_outside_says_nothing_on_stderr(tmp_path: Path) -> None:
    (tmp_path / "x.png").write_bytes(b"not an image")
    folder = tmp_path / "s"
    folder.mkdir()
    (folder / "t.ply").write_text(
        "ply\nformat ascii 1.0\ncomment TextureFile ../x.png\nelement vertex 3\n"
        "property float x\nproperty float y\nproperty float z\nproperty float u\n"
        "property float v\nelement face 1\nproperty list uchar int vertex_indices\n"
        "end_header\n0 0 0 0 0\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n")
    # in a process of its own: pytest's log capture would take the record Python prints
    code = ("import sys; from pathlib import Path; from batchrender.meshes import load_file; "
            "from batchrender.scene import FileMesh; "
            "m = load_file(Path(sys.argv[1]), FileMesh(file='t.ply')); "
            "print(m.vertices[:, :3].tolist())")
    run = subprocess.run([sys.executable, "-c", code, str(folder / "t.ply")],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout) == TRIANGLE.tolist()
    assert run.stderr == ""


# ---- a scene's meshes together ----------------------------------------------------------
def many_spheres(n: int, bands: int = 512, segments: int = 1024) -> dict[str, Any]:
    return minimal_scene(
        meshes={f"s{i}": {"builtin": "sphere", "bands": bands, "segments": segments + i}
                for i in range(n)},
        objects=[{"name": f"o{i}", "mesh": f"s{i}", "material": "m"} for i in range(n)])


def test_the_builtin_triangle_count_is_known_before_building() -> None:
    from batchrender.scene import BuiltinMesh

    for bands, segments in [(2, 3), (16, 32), (7, 11)]:
        spec = BuiltinMesh(builtin="sphere", bands=bands, segments=segments)
        assert meshes.builtin_triangles(spec) == len(meshes.uv_sphere(bands, segments)) // 3
    assert meshes.builtin_triangles(BuiltinMesh(builtin="cube")) == 12
    assert meshes.builtin_triangles(BuiltinMesh(builtin="plane")) == 2
    assert meshes.builtin_triangles(BuiltinMesh(builtin="sphere", exact=True)) == 12


def test_200_distinct_million_triangle_spheres_are_one_line_before_building(
        tmp_path: Path) -> None:
    f = write(tmp_path / "many.json", many_spheres(200))
    assert f.stat().st_size < 25_000
    lib = MeshLibrary()
    e = within(60, lambda: resolve(load_scene(f), f, lib))
    assert isinstance(e, SceneError), e
    assert len(e.issues) == 1
    msg = str(e)
    assert "\n" not in msg
    # s0 … s6 fit (72 B a triangle: 2·seg·511 triangles each); the 8th is named
    tri = [2 * (1024 + i) * 511 for i in range(8)]
    assert sum(tri[:7]) * 72 <= meshes.MAX_SCENE_VERTEX_BYTES < sum(tri) * 72
    assert msg == (f"{f}: meshes.s7: the scene's meshes together hold more than "
                   f"{meshes.MAX_SCENE_VERTEX_BYTES} bytes of vertices "
                   f"({sum(tri)} triangles, 72 bytes each); at most "
                   f"{meshes.MAX_SCENE_VERTEX_BYTES}")
    assert lib.loads <= 7  # nothing past the limit was built


def test_drawn_triangles_are_limited(tmp_path: Path) -> None:
    """One big sphere drawn by many objects: nothing new is built, but every frame would
    draw them all."""
    d = minimal_scene(meshes={"s": {"builtin": "sphere", "bands": 512, "segments": 1024}},
                      objects=[{"name": f"o{i}", "mesh": "s", "material": "m"}
                               for i in range(10_000)], render={"sizes": ["64x48", "32x24"]})
    f = write(tmp_path / "drawn.json", d)
    e = within(60, lambda: resolve(load_scene(f), f, MeshLibrary()))
    assert isinstance(e, SceneError), e
    per = 2 * 1024 * 511 * 2  # two sizes
    n = meshes.MAX_DRAWN_TRIANGLES // per + 1  # the object that passes it
    assert str(e) == (f"{f}: objects[{n - 1}]: the scene draws more than "
                      f"{meshes.MAX_DRAWN_TRIANGLES} triangles over render.sizes ({n * per} "
                      f"with {n} objects at 2 sizes); at most {meshes.MAX_DRAWN_TRIANGLES}")


def test_scenes_within_the_mesh_limits_resolve(tmp_path: Path) -> None:
    f = write(tmp_path / "ok.json", many_spheres(3, 64, 64))
    r = resolve(load_scene(f), f, MeshLibrary())
    assert len(r.items) == 3


@pytest.mark.gl
def test_many_distinct_spheres_beside_a_good_scene(tmp_path: Path, gpu: Any) -> None:
    entry = run_beside_good(tmp_path, write(tmp_path / "many.json", many_spheres(200)))
    assert "the scene's meshes together hold more than" in entry["error"]


# ---- a frame's memory -------------------------------------------------------------------
def test_frame_memory_is_refused_at_validation(tmp_path: Path) -> None:
    """2048² × supersample 4 is 8192², inside the pixel limit; with MSAA its buffers pass
    the frame memory limit: refused with the size named, before a context."""
    d = minimal_scene(render={"sizes": ["64x48", "2048x2048"], "supersample": 4, "msaa": 64})
    f = write(tmp_path / "x.json", d)
    with pytest.raises(SceneError) as e:
        parse_scene(f.read_text(), str(f))
    px = 8192 * 8192
    assert str(e.value) == (
        f"{f}: render.sizes[1]: 2048x2048 × render.supersample 4 is 8192x8192 with render.msaa "
        f"64 (at least 2 samples): {px * (2 * 8 + 8 + 4)} bytes of frame buffers; at most "
        f"{meshes_frame_limit()} bytes a frame")


def meshes_frame_limit() -> int:
    from batchrender.sizes import MAX_FRAME_BYTES

    return MAX_FRAME_BYTES


def test_the_largest_frames_without_msaa_pass(tmp_path: Path) -> None:
    for render in ({"sizes": ["2048x2048"], "supersample": 4},
                   {"sizes": ["8192x8192"]},
                   {"sizes": ["4096x4096"], "msaa": 4}):
        d = minimal_scene(render=render)
        parse_scene(json.dumps(d), str(tmp_path / "x.json"))


# ---- the rubric reader ------------------------------------------------------------------
@pytest.mark.parametrize(("kind", "expected"), [
    ("fifo", "not a regular file"),
    ("/dev/zero", "not a regular file"),
    ("too big", "file is 2097152 bytes; at most 1048576"),
    ("toml 10^4 deep", "invalid TOML: nested too deep"),
    ("toml tables 10^4 deep", "invalid TOML: nested too deep"),
    ("json 10^4 deep", "nested more than 100 deep; at most 100"),
])
def test_a_hostile_rubric_is_one_line(tmp_path: Path, kind: str, expected: str) -> None:
    from batchrender.grade.rubric import RubricError, load_rubric

    path = tmp_path / ("r.toml" if kind.startswith("toml") else "r.json")
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "/dev/zero":
        path = Path("/dev/zero")
    elif kind == "too big":
        with path.open("wb") as f:
            f.truncate(2 * MiB)
    elif kind == "toml 10^4 deep":
        path.write_text("a = " + "[" * 10_000 + "]" * 10_000 + "\n")
    elif kind == "toml tables 10^4 deep":
        path.write_text("a = " + "{b = " * 10_000 + "1" + "}" * 10_000 + "\n")
    else:
        path.write_text("[" * 10_000 + "]" * 10_000)
    e = within(30, lambda: load_rubric(path))
    assert isinstance(e, RubricError), e
    assert str(e).startswith(f"{path}: ") and expected in str(e) and "\n" not in str(e), e


def test_the_shipped_rubric_still_loads() -> None:
    from batchrender.grade.rubric import default_rubric_path, load_rubric

    assert load_rubric(default_rubric_path()).max_points > 0
