"""Meshes: the built-in UV sphere against the course's sphere.h, the C-header parser, normal
repair, trimesh's formats and the once-per-batch MeshLibrary."""

from __future__ import annotations

import os
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from batchrender.meshes import (
    MeshData,
    MeshError,
    MeshLibrary,
    builtin,
    cube,
    load_file,
    parse_c_header,
    plane,
    repair_normals,
    uv_sphere,
)
from batchrender.scene import BuiltinMesh, FileMesh


# ---- helpers --------------------------------------------------------------------------------
def tris(v: np.ndarray) -> np.ndarray:
    """``(3·T, 6)`` → positions ``(T, 3, 3)`` in float64."""
    return v[:, :3].astype(np.float64).reshape(-1, 3, 3)


def face_normals(v: np.ndarray) -> np.ndarray:
    p = tris(v)
    return np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])


def outward(v: np.ndarray) -> np.ndarray:
    """Per triangle: the counter-clockwise normal · the centroid (> 0: CCW seen from outside
    for a convex mesh around the origin)."""
    return np.einsum("ij,ij->i", face_normals(v), tris(v).mean(axis=1))


def snap(v: np.ndarray, points: np.ndarray, tol: float) -> np.ndarray:
    """Each vertex position → the index of the point within ``tol`` (asserted to exist)."""
    d = np.abs(v[:, None, :3].astype(np.float64) - points[None]).max(axis=-1)
    assert d.min(axis=1).max() < tol
    return d.argmin(axis=1)


def header(values: str, decl: str = "const float a[] = ", around: str = "") -> str:
    return f"{around}\n{decl}{{\n{values}\n}};\n{around}"


ONE_TRIANGLE = np.array([[0, 0, 0, 0, 0, 1], [1, 0, 0, 0, 0, 1], [0, 1, 0, 0, 0, 1]],
                        dtype=np.float32)


def floats(a: np.ndarray, suffix: str = "f") -> str:
    return ", ".join(f"{x:.6f}{suffix}" for x in np.ravel(a))


# ---- the built-in sphere --------------------------------------------------------------------
def test_builtin_sphere_has_the_course_array_size() -> None:
    v = uv_sphere()
    assert v.dtype == np.float32 and v.shape == (2880, 6)
    assert v.size == 17280 and v.strides == (24, 4) and len(v.tobytes()) == 17280 * 4
    mesh = builtin(BuiltinMesh(builtin="sphere"))
    assert mesh.triangles == 960 and mesh.key == "builtin:sphere:16x32"
    np.testing.assert_array_equal(mesh.bounds, [[-1, -1, -1], [1, 1, 1]])


def test_builtin_sphere_geometry() -> None:
    v = uv_sphere()
    p, n = v[:, :3], v[:, 3:]
    np.testing.assert_array_equal(n, p)  # exact normals: the position on the unit sphere
    np.testing.assert_allclose(np.linalg.norm(n.astype(np.float64), axis=1), 1.0, atol=1e-6)
    assert (outward(v) > 0).all()  # every triangle counter-clockwise seen from outside
    ys = np.unique(p[:, 1])
    assert len(ys) == 17  # 16 latitude bands
    assert ys[0] == -1.0 and ys[-1] == 1.0
    for y in ys[1:-1]:  # every ring: 32 segments
        assert len(np.unique(p[p[:, 1] == y], axis=0)) == 32
    for y in ys[[0, -1]]:  # the poles: one point each
        assert len(np.unique(p[p[:, 1] == y], axis=0)) == 1
    assert len(np.unique(p, axis=0)) == 15 * 32 + 2


def test_builtin_sphere_is_closed_and_consistently_wound() -> None:
    """Every directed edge occurs once and its reverse once: a closed, oriented surface
    (no cracks at the seam or the poles)."""
    v = uv_sphere()
    idx = snap(v, np.unique(v[:, :3], axis=0).astype(np.float64), 1e-12).reshape(-1, 3)
    directed = Counter((int(t[i]), int(t[(i + 1) % 3])) for t in idx for i in range(3))
    assert max(directed.values()) == 1
    assert all((b, a) in directed for a, b in directed)


@pytest.mark.parametrize(("bands", "segments"), [(2, 3), (4, 6), (16, 32), (40, 80)])
def test_builtin_sphere_refinements(bands: int, segments: int) -> None:
    v = uv_sphere(bands, segments)
    assert len(v) == 3 * 2 * segments * (bands - 1)
    assert len(np.unique(v[:, 1])) == bands + 1
    assert (outward(v) > 0).all()


def test_builtin_sphere_decimals_round_like_a_printed_header() -> None:
    exact = builtin(BuiltinMesh(builtin="sphere")).vertices.astype(np.float64)
    mesh = builtin(BuiltinMesh(builtin="sphere", decimals=3))
    v = mesh.vertices.astype(np.float64)
    assert mesh.key == "builtin:sphere:16x32:round3"
    np.testing.assert_allclose(v * 1000, np.round(v * 1000), atol=1e-3)
    assert 4e-4 < np.abs(v - exact).max() <= 5e-4 + 1e-7
    assert mesh.vertices.dtype == np.float32


def test_builtin_plane_equals_the_course_plain_h(shared_models: Path) -> None:
    v, _ = parse_c_header((shared_models / "plain.h").read_text(), "plain.h")
    np.testing.assert_array_equal(plane(), v)


def test_builtin_cube() -> None:
    v = cube()
    assert v.shape == (36, 6) and v.dtype == np.float32
    assert (outward(v) > 0).all()
    fn = face_normals(v)
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    np.testing.assert_allclose(np.repeat(fn, 3, axis=0), v[:, 3:], atol=1e-7)  # flat, outward
    np.testing.assert_array_equal(np.abs(v[:, :3]).max(axis=1), 1.0)


def test_mesh_data_is_validated_and_read_only() -> None:
    m = MeshData("k", ONE_TRIANGLE.copy())
    with pytest.raises(ValueError, match="read-only"):
        m.vertices[0, 0] = 5.0
    with pytest.raises(MeshError, match="float32"):
        MeshData("k", ONE_TRIANGLE.astype(np.float64))
    with pytest.raises(MeshError, match=r"\(3·T, 6\)"):
        MeshData("k", ONE_TRIANGLE[:2].copy())
    bad = ONE_TRIANGLE.copy()
    bad[1, 1] = np.inf
    with pytest.raises(MeshError, match="non-finite"):
        MeshData("k", bad)


# ---- the course's headers -------------------------------------------------------------------
@pytest.mark.parametrize(("name", "count"), [
    ("sphere.h", 2880), ("suzi_smooth.h", 2904), ("suzi_flat.h", 2904), ("plain.h", 6),
])
def test_course_headers_parse(shared_models: Path, name: str, count: int) -> None:
    mesh = load_file(shared_models / name, FileMesh(file=name))
    assert len(mesh.vertices) == count and mesh.triangles == count // 3
    assert mesh.notes[0].startswith("array ")
    lengths = np.linalg.norm(mesh.vertices[:, 3:].astype(np.float64), axis=1)
    np.testing.assert_allclose(lengths, 1.0, atol=1e-4)  # 6 floats a vertex, read as such


def test_suzi_flat_has_one_normal_per_triangle(shared_models: Path) -> None:
    flat, _ = parse_c_header((shared_models / "suzi_flat.h").read_text())
    smooth, _ = parse_c_header((shared_models / "suzi_smooth.h").read_text())
    n = flat[:, 3:].reshape(-1, 3, 3)
    np.testing.assert_array_equal(n, np.repeat(n[:, :1], 3, axis=1))
    np.testing.assert_array_equal(flat[:, :3], smooth[:, :3])  # same Suzanne, other normals
    assert not np.array_equal(flat[:, 3:], smooth[:, 3:])


def test_builtin_sphere_matches_the_course_sphere_h(shared_models: Path) -> None:
    course, _ = parse_c_header((shared_models / "sphere.h").read_text(), "sphere.h")
    ours = uv_sphere()
    assert course.shape == ours.shape
    # the same vertex positions, to the header's 6 decimals
    points = np.unique(ours[:, :3], axis=0).astype(np.float64)
    assert len(np.unique(course[:, :3], axis=0)) == len(points)
    ci = snap(course, points, 1e-5).reshape(-1, 3)
    oi = snap(ours, points, 1e-12).reshape(-1, 3)
    assert len(set(ci.ravel().tolist())) == len(points)  # every point used
    # the same orientation: counter-clockwise seen from outside
    assert (outward(course) > 0).all()
    # the same triangles, except a few quads Blender split along the other diagonal
    ours_sets = {frozenset(t) for t in oi.tolist()}
    course_sets = [frozenset(t) for t in ci.tolist()]
    matched = sum(t in ours_sets for t in course_sets)
    assert matched >= 0.9 * len(course_sets), f"{matched} of {len(course_sets)}"
    quads = _quads(oi)
    unmatched = [t for t in course_sets if t not in ours_sets]
    for t in unmatched:  # each pairs with another into one of our quads
        partners = [u for u in unmatched if len(t & u) == 2 and (t | u) in quads]
        assert len(partners) == 1, sorted(t)


def _quads(idx: np.ndarray) -> set[frozenset[int]]:
    """The quads of the sphere: our two triangles of a (band, segment) cell, as vertex sets."""
    sets = [frozenset(t) for t in idx.tolist()]
    by_edge: dict[frozenset[int], list[int]] = {}
    for k, t in enumerate(sets):
        for e in ({a, b} for a in t for b in t if a < b):
            by_edge.setdefault(frozenset(e), []).append(k)
    out = set()
    for ks in by_edge.values():
        if len(ks) == 2:
            q = sets[ks[0]] | sets[ks[1]]
            if len(q) == 4:
                out.add(q)
    return out


# ---- the header parser on small inputs ------------------------------------------------------
@pytest.mark.parametrize("text", [
    "static const float a[18] = {VALUES};",
    "const float a[18] = {VALUES};",
    "float a[] = {VALUES};",
    "float  a [ 18 ]={VALUES} ;",
    "/* model */ static const float tri[] =\n{\n  VALUES,\n};  // trailing comma",
], ids=["static-const-N", "const-N", "no-N", "spaces", "comments-trailing-comma"])
def test_header_declarations(text: str) -> None:
    v, notes = parse_c_header(text.replace("VALUES", floats(ONE_TRIANGLE)))
    np.testing.assert_array_equal(v, ONE_TRIANGLE)
    assert v.dtype == np.float32
    assert len(notes) == 1 and notes[0].startswith("array ")


def test_header_number_spellings() -> None:
    text = ("float a[] = { 0, 0.0f, -0.f, 1e-3f, .5f, -.5F, +2., 3.25e+1, 1E2f,"
            " 0, 0, 1.0, 1, 0, 0, 0, 0, 1 };")
    v, _ = parse_c_header(text)
    np.testing.assert_allclose(v.ravel(), [0, 0, 0, 1e-3, 0.5, -0.5, 2, 32.5, 100,
                                           0, 0, 1, 1, 0, 0, 0, 0, 1], rtol=1e-7)


def test_header_comments_inside_and_around() -> None:
    text = """// float decoy[3] = {9, 9, 9};
/* float decoy2[] = { 7, 7 }; */
const float a[] = {
    0, 0, 0, /* a }, inside */ 0, 0, 1,  // x, y, z, nx, ny, nz
    1, 0, 0, 0, 0, 1, /* block
    over two lines */ 0, 1, 0, 0, 0, 1
};
// after, with a brace }
"""
    v, notes = parse_c_header(text)
    np.testing.assert_array_equal(v, ONE_TRIANGLE)
    assert notes == ["array 'a'"]


def test_header_uses_the_first_of_several_arrays() -> None:
    text = f"float a[] = {{{floats(ONE_TRIANGLE)}}};\nfloat b[] = {{{floats(ONE_TRIANGLE * 2)}}};"
    v, notes = parse_c_header(text)
    np.testing.assert_array_equal(v, ONE_TRIANGLE)
    assert notes == ["array 'a'", "2 arrays: used the first"]


def test_header_declared_count_must_match() -> None:
    with pytest.raises(MeshError) as e:
        parse_c_header(f"float a[12] = {{{floats(ONE_TRIANGLE)}}};", "m.h")
    assert str(e.value) == "m.h: a[12] declares 12 floats but lists 18"


@pytest.mark.parametrize(("token", "index"), [
    ("abc", 4), ("NAN", 0), ("INFINITY", 17), ("0x10", 9), ("1.0.0", 5), ("1 2", 3), ("", 7),
], ids=["word", "nan", "infinity", "hex", "two-dots", "missing-comma", "empty"])
def test_header_refuses_a_non_number_naming_its_index(token: str, index: int) -> None:
    values = [f"{x:g}f" for x in ONE_TRIANGLE.ravel()]
    values[index] = token
    with pytest.raises(MeshError) as e:
        parse_c_header("float verts[] = {" + ", ".join(values) + "};", "m.h")
    assert str(e.value) == f"m.h: verts[{index}] is {token!r}, not a float literal"


@pytest.mark.parametrize("value", ["1e39f", "-1e400", "1e999"])  # 1e39: inf in f32
def test_header_refuses_overflow(value: str) -> None:
    values = [f"{x:g}" for x in ONE_TRIANGLE.ravel()]
    values[2] = value
    with pytest.raises(MeshError, match="non-finite"):
        parse_c_header("float a[] = {" + ", ".join(values) + "};", "m.h")


def test_header_without_an_array() -> None:
    with pytest.raises(MeshError, match=r"^m\.h: no 'float name\[N\] = \{ \.\.\. \};' array"):
        parse_c_header("int a[] = {1, 2, 3};", "m.h")


@pytest.mark.parametrize("n", [0, 12, 30], ids=str)
def test_header_refuses_partial_triangles(n: int) -> None:
    with pytest.raises(MeshError, match=f"{n} floats is not whole triangles"):
        parse_c_header("float a[] = {" + ", ".join(["1"] * n) + "};", "m.h")


def _layout8(vertices: int, rng: np.random.Generator) -> np.ndarray:
    """``vertices`` × (position, unit normal, uv) with positions well away from unit length."""
    p = rng.uniform(2, 5, (vertices, 3))
    n = rng.normal(size=(vertices, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    uv = rng.uniform(0, 1, (vertices, 2))
    return np.concatenate([p, n, uv], axis=1)


def test_header_8_floats_a_vertex_drops_uv() -> None:
    data = _layout8(3, np.random.default_rng(1))  # 24 floats: only 8 a vertex fits
    v, _ = parse_c_header(f"float a[24] = {{{floats(data)}}};")
    np.testing.assert_allclose(v, data[:, :6], atol=1e-6)


def test_header_6_or_8_decided_by_unit_normals() -> None:
    """72 floats is 12 vertices of 6 or 9 of 8: the layout whose normals are unit wins."""
    rng = np.random.default_rng(2)
    eight = _layout8(9, rng)
    v, _ = parse_c_header(f"float a[] = {{{floats(eight)}}};")
    assert len(v) == 9
    np.testing.assert_allclose(v, eight[:, :6], atol=1e-6)
    six = eight[:, :6].copy()
    six = np.concatenate([six, _layout8(3, rng)[:, :6]])  # 12 vertices of 6
    v, _ = parse_c_header(f"float a[] = {{{floats(six)}}};")
    assert len(v) == 12
    np.testing.assert_allclose(v, six, atol=1e-6)


@pytest.mark.parametrize(("draw", "vertices"), [(None, 12), (12, 12), (9, 9), (5, 12)],
                         ids=["no-comment", "draw-12", "draw-9", "draw-5-ignored"])
def test_header_6_or_8_decided_by_the_draw_comment(draw: int | None, vertices: int) -> None:
    """All 72 values 1/√3: every normal is unit either way, so only the comment decides."""
    comment = f"/* glDrawArrays(GL_TRIANGLES, 0, {draw}); */" if draw else "/* no hint */"
    text = header(", ".join(["0.57735027f"] * 72), around=comment)
    v, _ = parse_c_header(text)
    assert len(v) == vertices


def test_header_draw_comment_beats_unit_normals() -> None:
    six = _layout8(12, np.random.default_rng(3))[:, :6]  # unit normals in the 6-view
    text = header(floats(six), around=" * glDrawArrays(GL_TRIANGLES, 0, 9);")
    v, _ = parse_c_header(text)
    assert len(v) == 9  # the header's own comment says 9 vertices of 8 floats


# ---- normal repair --------------------------------------------------------------------------
def test_repair_normals_replaces_zero_and_nan_normals() -> None:
    # (0,0,0), (0,0,1), (1,0,0): counter-clockwise seen from +y, face normal +y
    v = np.array([[0, 0, 0, 0, 0, 0], [0, 0, 1, 0, 0, 1], [1, 0, 0, np.nan, 0, 0]],
                 dtype=np.float32)
    out, notes = repair_normals(v)
    np.testing.assert_array_equal(out[:, 3:], [[0, 1, 0], [0, 0, 1], [0, 1, 0]])
    assert notes == ["2 zero-length normals replaced by face normals"]
    assert np.isnan(v[2, 3])  # the input is not modified


def test_repair_normals_degenerate_triangles_get_finite_normals() -> None:
    v = np.array([[0, 0, 0, 0, 0, 0], [1, 1, 1, 0, 0, 0], [2, 2, 2, 0, 0, 0],  # collinear
                  [5, 5, 5, 0, 0, 0], [5, 5, 5, 0, 0, 0], [5, 5, 5, 0, 0, 0]],  # a point
                 dtype=np.float32)
    out, notes = repair_normals(v)
    assert np.isfinite(out).all()
    np.testing.assert_allclose(np.linalg.norm(out[:, 3:], axis=1), 1.0)
    assert notes == ["6 zero-length normals replaced by face normals"]
    MeshData("k", out)  # usable


def test_repair_normals_leaves_good_meshes_alone() -> None:
    v = uv_sphere(4, 6)
    out, notes = repair_normals(v)
    assert out is v and notes == []


def test_load_file_records_the_repair(tmp_path: Path) -> None:
    data = ONE_TRIANGLE.copy()
    data[0, 3:] = 0
    f = tmp_path / "zero.h"
    f.write_text(header(floats(data), decl="const float zero[18] = "))
    mesh = load_file(f, FileMesh(file="zero.h"))
    np.testing.assert_array_equal(mesh.vertices[0, 3:], (0, 0, 1))
    assert mesh.notes == ("array 'zero'", "1 zero-length normals replaced by face normals")


# ---- trimesh formats ------------------------------------------------------------------------
@pytest.mark.parametrize("ext", ["obj", "stl", "ply", "off"])
@pytest.mark.parametrize(("shape", "triangles"), [("box", 12), ("icosphere", 80)])
def test_trimesh_formats(tmp_path: Path, ext: str, shape: str, triangles: int) -> None:
    tm = trimesh.creation.box() if shape == "box" else trimesh.creation.icosphere(subdivisions=1)
    f = tmp_path / f"{shape}.{ext}"
    tm.export(f)
    mesh = load_file(f, FileMesh(file=f.name))
    assert mesh.triangles == triangles
    assert mesh.vertices.dtype == np.float32 and mesh.vertices.shape == (3 * triangles, 6)
    extent = 0.5 if shape == "box" else 1.0
    np.testing.assert_allclose(mesh.bounds, [[-extent] * 3, [extent] * 3], atol=1e-6)
    assert (outward(mesh.vertices) > 0).all()  # the files' winding survives
    n = mesh.vertices[:, 3:].astype(np.float64)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-5)
    assert (np.einsum("ij,ij->i", n, mesh.vertices[:, :3]) > 0).all()  # normals point out


def test_trimesh_decimals(tmp_path: Path) -> None:
    f = tmp_path / "ico.obj"
    trimesh.creation.icosphere(subdivisions=1).export(f)
    exact = load_file(f, FileMesh(file=f.name)).vertices.astype(np.float64)
    rounded = load_file(f, FileMesh(file=f.name, decimals=2)).vertices.astype(np.float64)
    np.testing.assert_allclose(rounded * 100, np.round(rounded * 100), atol=1e-4)
    assert 1e-3 < np.abs(rounded - exact).max() <= 5e-3 + 1e-6


def test_unreadable_mesh_files(tmp_path: Path) -> None:
    f = tmp_path / "junk.obj"
    f.write_text("this is not a mesh\n")
    with pytest.raises(MeshError):
        load_file(f, FileMesh(file=f.name))
    h = tmp_path / "junk.h"
    h.write_text("int nothing;\n")
    with pytest.raises(MeshError, match=r"^junk\.h: no 'float"):
        load_file(h, FileMesh(file=h.name))


# ---- the library: once per batch ------------------------------------------------------------
def test_library_builds_each_builtin_once() -> None:
    lib = MeshLibrary()
    a = lib.get(BuiltinMesh(builtin="sphere"))
    b = lib.get(BuiltinMesh(builtin="sphere"))  # an equal spec, another object
    assert a is b and lib.loads == 1
    c = lib.get(BuiltinMesh(builtin="sphere", bands=8))
    d = lib.get(BuiltinMesh(builtin="sphere", decimals=3))
    assert lib.loads == 3 and len({id(a), id(c), id(d)}) == 3
    assert c.triangles == 2 * 32 * 7


def test_library_reads_a_file_once_and_again_after_it_changes(tmp_path: Path) -> None:
    f = tmp_path / "tri.h"
    f.write_text(header(floats(ONE_TRIANGLE)))
    spec = FileMesh(file="tri.h")
    lib = MeshLibrary()
    first = lib.get(spec, f)
    assert lib.get(spec, f) is first and lib.get(FileMesh(file="tri.h"), f) is first
    assert lib.loads == 1 and first.triangles == 1
    two = np.concatenate([ONE_TRIANGLE, ONE_TRIANGLE + np.float32(1)])
    st = f.stat()
    f.write_text(header(floats(two)))
    os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))  # even on coarse clocks
    second = lib.get(spec, f)
    assert lib.loads == 2 and second.triangles == 2 and second is not first
    assert lib.get(spec, f) is second and lib.loads == 2
    lib.get(FileMesh(file="tri.h", decimals=2), f)  # another rounding: another mesh
    assert lib.loads == 3


def test_library_caches_failures(tmp_path: Path) -> None:
    f = tmp_path / "bad.h"
    f.write_text("float a[] = {1, 2, nope};")
    lib = MeshLibrary()
    with pytest.raises(MeshError) as first:
        lib.get(FileMesh(file="bad.h"), f)
    with pytest.raises(MeshError) as again:
        lib.get(FileMesh(file="bad.h"), f)
    assert again.value is first.value and lib.loads == 1
    assert str(first.value) == "bad.h: a[2] is 'nope', not a float literal"


# ---- OBJ files as people have them: 1-based indices, huge or non-finite coordinates --------

TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"


@pytest.mark.parametrize(("faces", "line"), [
    ("f 0 1 2\n", 4), ("f 1 2 3\nf 1/0/1 2/1/1 3/1/1\n", 5), ("f 1//0 2//1 3//1\n", 4),
    ("\n\n  f 3 2 0\n", 6)])
def test_an_obj_face_index_0_is_refused_with_its_line(tmp_path: Path, faces: str,
                                                      line: int) -> None:
    (tmp_path / "t.obj").write_text(TRI + faces)
    with pytest.raises(MeshError) as e:
        load_file(tmp_path / "t.obj", FileMesh(file="t.obj"))
    assert str(e.value) == (f"t.obj: line {line}: face index 0: OBJ indices count from 1 (or "
                            "back from -1)")


@pytest.mark.parametrize("faces", ["f 1 2 3\n", "f -3 -2 -1\n", "f 1/1/1 2/2/2 3/3/3\n",
                                   "f 1//10 2//20 3//30\n"])
def test_obj_faces_by_the_book_load(tmp_path: Path, faces: str) -> None:
    (tmp_path / "t.obj").write_text(TRI + "vt 0 0\nvn 0 0 1\n" + faces)
    m = load_file(tmp_path / "t.obj", FileMesh(file="t.obj"))
    np.testing.assert_array_equal(m.vertices[:, :3], [[0, 0, 0], [1, 0, 0], [0, 1, 0]])


@pytest.mark.parametrize(("value", "shown"), [("inf", "inf"), ("nan", "nan"), ("1e39", "1e+39"),
                                              ("-1e308", "-1e+308")])
def test_an_obj_vertex_outside_float32_is_one_message_and_no_warning(
        tmp_path: Path, value: str, shown: str, recwarn: pytest.WarningsRecorder) -> None:
    (tmp_path / "t.obj").write_text(f"v 0 0 0\nv 1 0 0\nv 0 {value} 0\nf 1 2 3\n")
    with pytest.raises(MeshError) as e:
        load_file(tmp_path / "t.obj", FileMesh(file="t.obj"))
    assert str(e.value) == (f"t.obj: vertex 3 is (0, {shown}, 0): expected finite coordinates "
                            "within float32's range (±3.4e38)")
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


def test_an_obj_mtllib_is_not_read(tmp_path: Path) -> None:
    """The OBJ is parsed from its bytes: its mtllib (here outside the folder) is never
    opened."""
    (tmp_path / "sub").mkdir()
    secret = tmp_path / "secret.mtl"
    secret.write_text("newmtl x\n")
    (tmp_path / "sub" / "t.obj").write_text("mtllib ../secret.mtl\nusemtl x\n" + TRI + "f 1 2 3\n")

    def age() -> int:  # atime set before mtime: relatime updates it at the next read
        old = secret.stat().st_mtime_ns - 10**9
        os.utime(secret, ns=(old, secret.stat().st_mtime_ns))
        return old

    old = age()
    secret.read_bytes()
    if secret.stat().st_atime_ns == old:
        pytest.skip("this filesystem does not record reads (noatime)")
    old = age()
    load_file(tmp_path / "sub" / "t.obj", FileMesh(file="t.obj"))
    assert secret.stat().st_atime_ns == old


@settings(max_examples=200, deadline=None)
@given(st.lists(st.lists(st.tuples(st.integers(-3, 3), st.sampled_from(["", "/1", "//1",
                                                                       "/1/1", "/{i}/{i}"])),
                         min_size=3, max_size=5), min_size=1, max_size=4),
       st.sampled_from([" ", "  ", "\t"]), st.sampled_from(["\n", "\r\n"]))
def test_an_obj_face_is_refused_exactly_when_it_names_index_0(
        faces: list[list[tuple[int, str]]], sep: str, eol: str) -> None:
    """Generated face lines (1-based, negative and 0 indices; v, v/vt, v//vn, v/vt/vn; any
    spacing and line ends): refused iff some reference is 0, at that face's line."""
    from batchrender.meshes import _check_obj_indices

    lines = [TRI.rstrip("\n").replace("\n", eol)]
    for face in faces:
        refs = [f"{i}{tail.format(i=i)}" for i, tail in face]
        lines.append("f" + sep + sep.join(refs))
    data = (eol.join(lines) + eol).encode()
    bad = [n for n, face in enumerate(faces, start=4)
           if any(i == 0 for i, _ in face)]
    if bad:
        with pytest.raises(MeshError, match=rf"^line {bad[0]}: face index 0"):
            _check_obj_indices(data)
    else:
        _check_obj_indices(data)
