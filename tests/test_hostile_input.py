"""Hostile and odd scene and mesh input (issue 13): each refused with one message naming the
file and the JSON path (or the mesh file) and what was expected, in bounded time and memory,
while the good scene beside it still renders and the batch exits 1."""

from __future__ import annotations

import bz2
import gzip
import json
import os
import re
import threading
import time
import tracemalloc
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import HANG_S, minimal_scene

from batchrender import cli, meshes
from batchrender.errors import SceneError
from batchrender.meshes import MeshError, MeshLibrary, load_file, parse_c_header, strip_comments
from batchrender.resolve import resolve
from batchrender.sandbox import read_limited
from batchrender.scene import FileMesh, load_scene, parse_scene


def write(path: Path, data: Any) -> Path:
    path.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return path


def mesh_scene(file: str) -> dict[str, Any]:
    return minimal_scene(meshes={"thing": {"file": file}},
                         objects=[{"name": "thing", "mesh": "thing", "material": "m"}])


def run_beside_good(tmp_path: Path, bad: Path | str, timeout: float = HANG_S) -> dict[str, Any]:
    """``batchrender --out OUT bad good`` in a thread (a hang fails the test rather than the
    suite); exit 1, the good scene rendered; the bad scene's report entry."""
    good = write(tmp_path / "good.json", minimal_scene())
    out = tmp_path / "out"
    result: list[int] = []
    t = threading.Thread(target=lambda: result.append(
        cli.main(["-q", "--out", str(out), str(bad), str(good)])), daemon=True)
    t.start()
    t.join(timeout)
    assert not t.is_alive(), f"the batch did not finish in {timeout} s"
    assert result == [1]
    assert (out / "good" / "64x48.png").is_file()
    report = json.loads((out / "report.json").read_text())
    by = {s["scene"]: s for s in report["scenes"]}
    assert by["good"]["status"] == "ok"
    entry: dict[str, Any] = by[Path(str(bad)).stem]
    assert entry["status"] == "failed"
    assert "Traceback" not in entry["error"]
    return entry


# ---- 1. FIFOs, devices, the size limit while reading -----------------------------------------
def test_a_fifo_is_refused_before_reading(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    with pytest.raises(SceneError, match=r"pipe\.json: not a regular file"):
        load_scene(fifo)


def test_a_device_is_refused_before_reading() -> None:
    with pytest.raises(SceneError, match=r"/dev/zero: not a regular file"):
        load_scene(Path("/dev/zero"))


def test_reading_stops_past_the_limit_even_when_the_size_lies() -> None:
    # /proc files are regular and report size 0: the limit must hold while reading
    with pytest.raises(ValueError, match="more than 10 bytes"):
        read_limited(Path("/proc/self/maps"), 10)
    assert len(read_limited(Path("/proc/self/maps"), 10_000_000)) > 10


@pytest.mark.gl
def test_a_fifo_beside_a_good_scene(tmp_path: Path, gpu: Any) -> None:
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    entry = run_beside_good(tmp_path, fifo)
    assert "pipe.json: not a regular file" in entry["error"]


# ---- 2. duplicate keys and huge integers -----------------------------------------------------
def test_a_duplicate_key_names_its_object() -> None:
    text = '{"version": 1, "camera": {"eye": [0,0,5], "target": [0,0,0], "fov_y": 40, ' \
           '"fov_y": 50}, "objects": []}'
    with pytest.raises(SceneError) as e:
        parse_scene(text, "x.json")
    assert str(e.value).startswith("x.json: camera: duplicate key 'fov_y'")


def test_a_5000_digit_integer_is_one_message_with_its_path() -> None:
    d = minimal_scene()
    text = json.dumps(d).replace('"fov_y": 60', '"fov_y": ' + "9" * 5000)
    with pytest.raises(SceneError) as e:
        parse_scene(text, "x.json")
    assert str(e.value) == ("x.json: camera.fov_y: an integer of 5000 digits is out of range "
                            "(not a finite double)")


@pytest.mark.gl
def test_a_duplicate_key_beside_a_good_scene(tmp_path: Path, gpu: Any) -> None:
    text = json.dumps(minimal_scene()).replace('"fov_y": 60', '"fov_y": 60, "fov_y": 50')
    entry = run_beside_good(tmp_path, write(tmp_path / "dup.json", text))
    assert "dup.json: camera: duplicate key 'fov_y'" in entry["error"]


# ---- 3. a field of view too narrow for float32 -----------------------------------------------
def test_a_tiny_fov_is_refused_at_validation() -> None:
    d = minimal_scene()
    d["camera"]["fov_y"] = 1e-300
    with pytest.raises(SceneError) as e:
        parse_scene(json.dumps(d), "x.json")
    assert str(e.value) == "x.json: camera.fov_y: must be ≥ 0.001, got 1e-300"


@pytest.mark.gl
def test_a_tiny_fov_beside_a_good_scene(tmp_path: Path, gpu: Any) -> None:
    d = minimal_scene()
    d["camera"]["fov_y"] = 1e-300
    entry = run_beside_good(tmp_path, write(tmp_path / "narrow.json", d))
    assert "camera.fov_y: must be ≥ 0.001" in entry["error"]


@pytest.mark.gl
def test_the_narrowest_fov_renders(tmp_path: Path, gpu: Any) -> None:
    d = minimal_scene(render={"sizes": ["64x48", "16x256"]})
    d["camera"]["fov_y"] = 0.001
    scene = write(tmp_path / "narrowest.json", d)
    assert cli.main(["-q", "--out", str(tmp_path / "out"), str(scene)]) == 0


# ---- 4. meshes -------------------------------------------------------------------------------
def test_a_mesh_symlink_loop(tmp_path: Path) -> None:
    (tmp_path / "a.obj").symlink_to("b.obj")
    (tmp_path / "b.obj").symlink_to("a.obj")
    scene = write(tmp_path / "loop.json", mesh_scene("a.obj"))
    with pytest.raises(SceneError) as e:
        resolve(load_scene(scene), scene, MeshLibrary())
    assert str(e.value).startswith(f"{scene}: meshes.thing.file: 'a.obj': ")


PLY = """ply
format ascii 1.0
element vertex 3
property float x
property float y
property float z
element face 1
property list uchar int vertex_indices
end_header
0 0 0
1 0 0
0 1 0
3 0 1 {last}
"""


def test_a_ply_face_index_out_of_range(tmp_path: Path) -> None:
    (tmp_path / "bad.ply").write_text(PLY.format(last=2147483647))
    scene = write(tmp_path / "ply.json", mesh_scene("bad.ply"))
    with pytest.raises(SceneError) as e:
        resolve(load_scene(scene), scene, MeshLibrary())
    assert str(e.value) == (f"{scene}: meshes.thing: bad.ply: face index 2147483647 is out of "
                            "range: expected 0 to 2 (the file has 3 vertices)")
    (tmp_path / "good.ply").write_text(PLY.format(last=2))
    assert load_file(tmp_path / "good.ply", FileMesh(file="good.ply")).triangles == 1


@pytest.mark.gl
def test_a_symlink_loop_and_a_bad_ply_beside_a_good_scene(tmp_path: Path, gpu: Any) -> None:
    (tmp_path / "a.obj").symlink_to("b.obj")
    (tmp_path / "b.obj").symlink_to("a.obj")
    entry = run_beside_good(tmp_path, write(tmp_path / "loop.json", mesh_scene("a.obj")))
    assert "loop.json: meshes.thing.file: 'a.obj'" in entry["error"]
    (tmp_path / "bad.ply").write_text(PLY.format(last=2147483647))
    entry = run_beside_good(tmp_path, write(tmp_path / "ply.json", mesh_scene("bad.ply")))
    assert "ply.json: meshes.thing: bad.ply: face index 2147483647" in entry["error"]


@pytest.mark.gl
def test_a_junk_archive_is_one_message_naming_it(tmp_path: Path, gpu: Any) -> None:
    (tmp_path / "junk.tar.gz").write_bytes(os.urandom(3000))
    entry = run_beside_good(tmp_path, write(tmp_path / "junk.json", mesh_scene("junk.tar.gz")))
    assert len(entry["error"].splitlines()) == 1, entry["error"]
    assert "junk.json: meshes.thing: junk.tar.gz: " in entry["error"]


def test_trimesh_errors_are_one_line(tmp_path: Path) -> None:
    (tmp_path / "junk.glb").write_bytes(os.urandom(3000))
    with pytest.raises(MeshError) as e:
        load_file(tmp_path / "junk.glb", FileMesh(file="junk.glb"))
    assert "\n" not in str(e.value) and str(e.value).startswith("junk.glb: ")


OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


@pytest.mark.parametrize("suffix, compress", [(".gz", gzip.compress), (".bz2", bz2.compress)])
def test_a_compressed_mesh_is_counted_while_decompressing(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, suffix: str, compress: Any) -> None:
    small = tmp_path / f"tri.obj{suffix}"
    small.write_bytes(compress(OBJ.encode()))
    assert load_file(small, FileMesh(file=small.name)).triangles == 1
    monkeypatch.setattr(meshes, "MAX_MESH_BYTES", 1 << 20)
    bomb = tmp_path / f"bomb.obj{suffix}"
    bomb.write_bytes(compress(OBJ.encode() + b"v 0 0 0\n" * (8 << 20)))  # 64 MiB inside
    assert bomb.stat().st_size < (1 << 20)
    tracemalloc.start()
    try:
        with pytest.raises(MeshError, match=rf"bomb\.obj\{suffix}: decompresses to more than "
                                            rf"{1 << 20} bytes"):
            load_file(bomb, FileMesh(file=bomb.name))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 16 << 20  # never the 64 MiB it holds


# ---- 5. an unclosed comment is linear --------------------------------------------------------
HEADER = "// a triangle\nconst float tri[18] = {\n" + ",\n".join(
    ["0,0,0, 0,0,1", "1,0,0, 0,0,1", "0,1,0, 0,0,1"]) + "\n};\n"


def test_an_unclosed_comment_after_the_array_is_linear() -> None:
    text = HEADER + "/* " * 200_000  # 600 KB of unclosed comments: the old regex took > 60 s
    t0 = time.process_time()  # CPU time: what a busy machine does not stretch
    v, _ = parse_c_header(text, "tri.h")
    assert time.process_time() - t0 < 5.0
    assert v.shape == (3, 6)


def test_comments_are_stripped_as_before() -> None:
    old = re.compile(r"//[^\n]*|/\*.*?\*/", re.S)
    for text in [HEADER, "a /* b // c */ d // e /* f\n g", "x//\n/**/y/* * / */z", "",
                 "/* */", "//", "a/*b*/c//d"]:
        assert strip_comments(text) == old.sub(" ", text), text


def test_the_course_headers_strip_as_before(shared_models: Path) -> None:
    old = re.compile(r"//[^\n]*|/\*.*?\*/", re.S)
    for p in sorted(shared_models.glob("*.h")):
        text = p.read_text()
        assert strip_comments(text) == old.sub(" ", text), p.name


# ---- 6. a header's draw count ----------------------------------------------------------------
def _header(vertices: int, comment: str) -> str:
    values = ", ".join(f"{i % 3}.0f, {i % 2}.0f, 0.0f, 0.0f, 0.0f, 1.0f" for i in range(vertices))
    return f"{comment}\nconst float bush[{6 * vertices}] = {{{values}}};\n"


def test_a_header_draw_count_is_honoured(tmp_path: Path) -> None:
    (tmp_path / "bush.h").write_text(_header(11, "// glDrawArrays(GL_TRIANGLES, 0, 9);"))
    scene = write(tmp_path / "bush.json", mesh_scene("bush.h"))
    r = resolve(load_scene(scene), scene, MeshLibrary())
    assert r.items[0].mesh.triangles == 3
    assert ("meshes.thing: drew the first 9 of its 11 vertices, as the header's "
            "glDrawArrays(GL_TRIANGLES, 0, 9) does") in r.notes


def test_without_a_draw_count_partial_triangles_are_refused(tmp_path: Path) -> None:
    (tmp_path / "bush.h").write_text(_header(11, "// a bush"))
    with pytest.raises(MeshError, match=r"bush\.h: 66 floats is not whole triangles"):
        load_file(tmp_path / "bush.h", FileMesh(file="bush.h"))


def test_the_course_bushes_h(shared_models: Path) -> None:
    path = shared_models / "bushes.h"
    if not path.is_file():
        pytest.skip(f"no bushes.h in {shared_models}")
    mesh = load_file(path, FileMesh(file="bushes.h"))
    text = path.read_text()
    draw = re.search(r"glDrawArrays\s*\(\s*GL_TRIANGLES\s*,\s*0\s*,\s*([0-9]+)", text)
    assert draw is not None
    n = int(draw.group(1))
    # the array read here on its own: every float literal between the braces, 6 a vertex
    body = text[text.index("{", text.index("bushes[]")):text.index("};")]
    rows = np.array([float(x) for x in re.findall(r"[-+]?\d*\.\d+", body)]).reshape(-1, 6)
    assert (n, len(rows)) == (8730, 9035)  # the course's file: it draws 8730 of its 9035
    assert mesh.vertices.shape == (n, 6)
    np.testing.assert_array_equal(mesh.vertices, rows[:n].astype(np.float32))
    assert f"drew the first {n} of its {len(rows)} vertices" in " ".join(mesh.notes)


def test_a_path_component_too_long_for_the_filesystem_is_refused_with_its_path(
        tmp_path: Path) -> None:
    from batchrender.sandbox import UnsafePath, resolve_inside

    with pytest.raises(UnsafePath, match="cannot be opened"):
        resolve_inside(tmp_path, "x" * 300 + ".frag")


# ---- archives: the one mesh inside, read in memory, counted ---------------------------------

#: a unit cube's 12 triangles by hand (OBJ, 1-based): 8 corners, 2 triangles a face
CUBE_OBJ = "\n".join(
    [f"v {x} {y} {z}" for x in (0, 1) for y in (0, 1) for z in (0, 1)]
    + ["f 1 2 4", "f 1 4 3", "f 5 7 8", "f 5 8 6", "f 1 5 6", "f 1 6 2",
       "f 3 4 8", "f 3 8 7", "f 1 3 7", "f 1 7 5", "f 2 6 8", "f 2 8 4"]) + "\n"
#: the positions those faces expand to, worked out from the corner numbering above
CUBE_CORNERS = [((i >> 2) & 1, (i >> 1) & 1, i & 1) for i in range(8)]


def cube_positions() -> np.ndarray:
    faces = [tuple(int(k) - 1 for k in line.split()[1:])
             for line in CUBE_OBJ.splitlines() if line.startswith("f ")]
    return np.array([CUBE_CORNERS[i] for f in faces for i in f], dtype=np.float64)


def make_zip(path: Path, members: dict[str, bytes | str]) -> Path:
    import zipfile

    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return path


def make_tar(path: Path, members: dict[str, bytes | str], mode: str = "w:gz",
             links: dict[str, str] | None = None) -> Path:
    import io
    import tarfile

    with tarfile.open(path, mode) as tf:
        for name, data in members.items():
            raw = data.encode() if isinstance(data, str) else data
            info = tarfile.TarInfo(name)
            info.size = len(raw)
            tf.addfile(info, io.BytesIO(raw))
        for name, target in (links or {}).items():
            info = tarfile.TarInfo(name)
            info.type, info.linkname = tarfile.SYMTYPE, target
            tf.addfile(info)
    return path


@pytest.mark.parametrize("kind", ["zip", "tar.gz", "tar.bz2", "tar.xz", "tar", "tgz"])
def test_an_archive_holding_one_mesh_loads_it(tmp_path: Path, kind: str) -> None:
    name = f"cube.{kind}"
    members: dict[str, bytes | str] = {
        "cube/cube.obj": CUBE_OBJ, "cube/readme.txt": "hi",
        "__MACOSX/cube/._cube.obj": b"\0\5\26\7junk", "cube/.hidden.obj": "junk"}
    if kind == "zip":
        make_zip(tmp_path / name, members)
    else:
        mode = {"tar.gz": "w:gz", "tgz": "w:gz", "tar.bz2": "w:bz2", "tar.xz": "w:xz",
                "tar": "w"}[kind]
        make_tar(tmp_path / name, members, mode)
    m = load_file(tmp_path / name, FileMesh(file=name))
    np.testing.assert_array_equal(m.vertices[:, :3], cube_positions())
    assert "the mesh is cube/cube.obj inside the archive" in m.notes


def test_a_course_header_inside_an_archive(tmp_path: Path) -> None:
    tri = "const float tri[18] = {0,0,0, 0,0,1,  1,0,0, 0,0,1,  0,1,0, 0,0,1};\n"
    make_zip(tmp_path / "tri.zip", {"tri.h": tri})
    m = load_file(tmp_path / "tri.zip", FileMesh(file="tri.zip"))
    np.testing.assert_array_equal(m.vertices, np.array(
        [[0, 0, 0, 0, 0, 1], [1, 0, 0, 0, 0, 1], [0, 1, 0, 0, 0, 1]], dtype=np.float32))


@pytest.mark.parametrize(("members", "links", "expected"), [
    ({"a.obj": CUBE_OBJ, "b/c.stl": b"solid x\nendsolid x\n"}, None,
     "the archive holds 2 mesh files (a.obj, b/c.stl): expected one"),
    ({"readme.txt": "no mesh"}, None, "the archive holds no mesh file: expected one of .obj"),
    ({}, {"cube.obj": "/etc/passwd"}, "the archive holds no mesh file"),  # a link: not a mesh
    ({"cube.gltf": "{}"}, None, "the archive holds no mesh file"),  # its buffers: elsewhere
])
def test_an_archive_without_exactly_one_mesh_is_one_message(
        tmp_path: Path, members: dict[str, Any], links: dict[str, str] | None,
        expected: str) -> None:
    make_tar(tmp_path / "m.tar.gz", members, links=links)
    with pytest.raises(MeshError) as e:
        load_file(tmp_path / "m.tar.gz", FileMesh(file="m.tar.gz"))
    assert str(e.value).startswith(f"m.tar.gz: {expected}"), str(e.value)
    assert "\n" not in str(e.value)


def test_an_archive_member_is_counted_while_read(tmp_path: Path) -> None:
    """A member that inflates past the limit is refused, whatever its header claims, after
    reading at most limit + 1 of its bytes."""
    make_zip(tmp_path / "bomb.zip", {"big.obj": b"v 0 0 0\n" * 100_000})
    with pytest.raises(MeshError, match=r"big\.obj inside holds more than 10000 bytes"):
        meshes.archive_mesh(tmp_path / "bomb.zip", 10_000)
    make_tar(tmp_path / "bomb.tar.gz", {"big.obj": b"v 0 0 0\n" * 100_000})
    with pytest.raises(MeshError, match="decompresses to more than 10000 bytes"):
        meshes.archive_mesh(tmp_path / "bomb.tar.gz", 10_000)


def test_an_archive_of_too_many_entries_is_refused(tmp_path: Path) -> None:
    make_zip(tmp_path / "many.zip", {f"{i}.txt": "" for i in range(meshes.MAX_ARCHIVE_ENTRIES + 1)})
    with pytest.raises(MeshError, match="more than 10000 entries"):
        load_file(tmp_path / "many.zip", FileMesh(file="many.zip"))


def test_nothing_is_extracted(tmp_path: Path) -> None:
    """A member named to escape (../) is read in memory: no file appears anywhere."""
    folder = tmp_path / "sub"
    folder.mkdir()
    make_tar(folder / "up.tar", {"../../escaped.obj": CUBE_OBJ}, mode="w")
    before = set(tmp_path.rglob("*"))
    m = load_file(folder / "up.tar", FileMesh(file="up.tar"))
    assert len(m.vertices) == 36
    assert set(tmp_path.rglob("*")) == before


@pytest.mark.gl
def test_an_archived_mesh_renders_beside_a_good_scene(tmp_path: Path, gpu: Any) -> None:
    make_zip(tmp_path / "cube.zip", {"cube.obj": CUBE_OBJ})
    make_zip(tmp_path / "two.zip", {"a.obj": CUBE_OBJ, "b.obj": CUBE_OBJ})
    ok = write(tmp_path / "zipped.json", mesh_scene("cube.zip"))
    entry = run_beside_good(tmp_path, write(tmp_path / "two.json", mesh_scene("two.zip")))
    assert entry["error"].count("\n") == 0
    assert "two.json: meshes.thing: two.zip: the archive holds 2 mesh files" in entry["error"]
    out = tmp_path / "out2"
    assert cli.main(["-q", "--out", str(out), str(ok)]) == 0
    assert (out / "zipped" / "64x48.png").is_file()


# ---- nesting beyond the JSON depth limit; the frame limits with supersampling ---------------
def _node(depth: int, step: str = '{"translate": [0, 0, 0]}') -> str:
    """An object ``depth`` groups deep, each group with one transform step (text: deeper
    than json.dumps goes)."""
    head = '{"transform": [' + step + '], "children": ['
    return head * depth + '{"mesh": "ball", "material": "m"}' + "]}" * depth


def _with_objects(objects: str) -> str:
    return json.dumps(minimal_scene(objects=["@"])).replace('["@"]', objects)


def test_nesting_past_the_json_limit_names_the_node_or_line_column_and_path() -> None:
    # children 2000 deep: json would recurse past its limit; the 33rd node is named
    with pytest.raises(SceneError) as e:
        parse_scene(_with_objects("[" + _node(2000) + "]"), "scenes/bad.json")
    assert str(e.value) == ("scenes/bad.json: objects[0]" + ".children[0]" * 32
                            + ": objects nest at most 32 deep")
    # a value nested 5000 deep: where the 101st level opens (the top object is level 1)
    text = json.dumps(minimal_scene(), indent=1).replace('"fov_y": 60', '"fov_y": ' + "[" * 5000
                                                         + "]" * 5000)
    before = text[:text.index('"fov_y": [')]
    # levels: the top 1, camera 2, the first '[' 3: level 101 is the 99th '['
    line, col = before.count("\n") + 1, len(before) - before.rindex("\n") + len('"fov_y": ') + 98
    with pytest.raises(SceneError) as e:
        parse_scene(text, "scenes/bad.json")
    assert str(e.value) == ("scenes/bad.json: camera.fov_y" + "[0]" * 12 + "…" + "[0]" * 16
                            + f": line {line}, column {col}: JSON nested more than 100 deep; "
                            "at most 100")
    # 32 nested objects, the deepest with a matrix step: 3 + 2·31 + 4 = 69 levels
    matrix = '{"matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}'
    scene = parse_scene(_with_objects("[" + _node(31, matrix) + "]"), "x.json")
    assert max(d for _, _, d in scene.walk()) == 31
    with pytest.raises(SceneError, match=r"objects nest at most 32 deep$"):  # the scene's own
        parse_scene(_with_objects("[" + _node(32) + "]"), "x.json")


def test_json_depth_counts_brackets_outside_strings_only() -> None:
    from batchrender.validation import JSONTooDeep, strict_json

    lead = '{"s": "[[{{\\"[[ \\\\", "t":\n  '  # brackets, an escaped quote and a backslash
    data, bad = strict_json(lead + "[" * 99 + "]" * 99 + "}")  # 100 levels with the top
    assert data["s"] == '[[{{"[[ \\' and bad == []
    text = lead + "[" * 150 + "]" * 150 + "}"
    with pytest.raises(JSONTooDeep) as e:
        strict_json(text.encode("utf-16"))  # bytes in any JSON encoding
    assert (e.value.lineno, e.value.colno) == (2, 3 + 99)  # the 100th '[' of line 2
    assert e.value.path == "t" + "[0]" * 16 + "…" + "[0]" * 16  # 99 of them, cut in the middle
    assert str(e.value).startswith(f"{e.value.path}: nested more than 100 deep; at most 100")


def test_a_rubric_nested_too_deep_is_one_message_with_its_line(tmp_path: Path) -> None:
    from batchrender.grade.rubric import RubricError, load_rubric

    f = tmp_path / "deep.json"
    f.write_text('{\n"checks": ' + "[" * 5000 + "]" * 5000 + "}")
    with pytest.raises(RubricError) as e:  # was a RecursionError, uncaught
        load_rubric(f)
    msg = str(e.value)
    assert msg.startswith(f"{f}: invalid JSON: checks")
    assert "nested more than 100 deep; at most 100: line 2 column 110" in msg and "\n" not in msg


def test_supersampled_pixels_beyond_the_limit_are_refused_at_validation(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d = minimal_scene()
    d["render"] = {"sizes": ["64x48", "4096x4096", "4096x2048"], "supersample": 2}
    parse_scene(json.dumps(d), "x.json")  # 8192² = 2²⁶ pixels: the limit itself
    d["render"]["supersample"] = 4  # 16384² = 2²⁸, 16384×8192 = 2²⁷
    with pytest.raises(SceneError) as e:
        parse_scene(json.dumps(d), "x.json")
    assert str(e.value).splitlines() == [
        "x.json: render.sizes[1]: 4096x4096 × render.supersample 4 is 16384x16384, 268435456 "
        "pixels; at most 67108864 pixels a frame",
        "x.json: render.sizes[2]: 4096x2048 × render.supersample 4 is 16384x8192, 134217728 "
        "pixels; at most 67108864 pixels a frame"]
    f = write(tmp_path / "big.json", d)
    assert cli.main(["validate", str(f)]) == 1
    assert f"✗ {f}: render.sizes[1]: 4096x4096 × render.supersample 4" in capsys.readouterr().out


@pytest.mark.gl
def test_a_side_beyond_the_context_names_the_file_and_the_size(tmp_path: Path, gpu: Any) -> None:
    from batchrender.plan import plan
    from batchrender.worker import Worker

    side = gpu.info.max_size
    d = minimal_scene()
    d["render"] = {"sizes": ["64x48", f"{side // 2}x16", f"{side // 4}x16"], "supersample": 4}
    f = write(tmp_path / "wide.json", d)
    p = plan([f], None, MeshLibrary())
    worker = Worker(tmp_path / "out", gpu=gpu, resolved=p.resolved)
    records = [worker.run(t) for t in p.tasks]
    assert [r.status for r in records] == ["ok", "failed", "ok"]
    assert records[1].error == (f"{f}: render.sizes[1]: {side // 2}x16 × render.supersample 4 "
                                f"is {side * 2}x64; this context's maximum frame side is {side}")
    # a size from the command line: named as --size; the pixel limit holds at render too
    p = plan([f], [f"{side // 4}x16", "4096x4096"], MeshLibrary())
    records = [worker.run(t) for t in p.tasks]
    assert [r.status for r in records] == ["ok", "failed"]
    assert records[1].error == (f"{f}: --size: 4096x4096 × render.supersample 4 is 16384x16384, "
                                "268435456 pixels; at most 67108864 pixels a frame")


# ---- a custom shader's file that cannot be used: the stage's path and the file named ------

@pytest.mark.parametrize(("make", "expected"), [
    (lambda d: None, "materials.m.shader.vertex: 'my.vert': no such file"),
    (lambda d: (d / "my.vert").write_text("x"),
     "materials.m.shader.fragment: 'my.frag': no such file"),
    (lambda d: ((d / "my.vert").write_text("x"), os.mkfifo(d / "my.frag")),
     "materials.m.shader.fragment: 'my.frag': not a regular file"),
])
def test_a_shader_file_that_cannot_be_used_is_named_with_its_stage(
        tmp_path: Path, make: Any, expected: str) -> None:
    make(tmp_path)
    scene = minimal_scene(materials={"m": {"shader": {"vertex": "my.vert",
                                                      "fragment": "my.frag"}}})
    file = write(tmp_path / "s.json", scene)
    with pytest.raises(SceneError) as e:
        resolve(load_scene(file), file, MeshLibrary(), "s")
    assert str(e.value) == f"{file}: {expected}"
