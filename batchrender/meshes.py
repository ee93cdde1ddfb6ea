"""Meshes: the built-in ones, the course's C headers, and trimesh's formats.

Every mesh becomes a :class:`MeshData`: non-indexed triangles, ``vertices : (3·T, 6) float32``
with position then normal per vertex — exactly the course's layout (stride 24 bytes,
attribute 0 = position, 1 = normal, drawn as GL_TRIANGLES).
:class:`MeshLibrary` loads each distinct mesh once per batch.
"""

from __future__ import annotations

import bz2
import gzip
import io
import lzma
import math
import re
import tarfile
import threading
import zipfile
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from .obj_plain import read_plain_obj
from .sandbox import read_limited
from .scene import BuiltinMesh, FileMesh

MAX_TRIANGLES = 4_000_000
FLOAT32_MAX = float(np.finfo(np.float32).max)
MAX_MESH_BYTES = 256 * 1024 * 1024
#: a scene's distinct meshes together, as uploaded (72 bytes a triangle): with the driver's
#: copy of each, half of the 2 GiB a run may use (the frame has its own, sizes.MAX_FRAME_BYTES)
MAX_SCENE_VERTEX_BYTES = 512 * 1024 * 1024
#: triangles a scene draws over its sizes (objects × their meshes' triangles × sizes): what
#: bounds its drawing time before anything is drawn (docs/scene-format.md#limits)
MAX_DRAWN_TRIANGLES = 1 << 25
VERTEX_BYTES = 24  #: position and normal, float32


class MeshError(ValueError):
    """A mesh that cannot be used; the message says why."""


@dataclass(frozen=True, eq=False)
class MeshData:
    """Immutable mesh, ready to upload. ``vertices : (N, 6) float32``, N = 3 · triangles."""

    key: str
    vertices: NDArray[np.float32]
    notes: tuple[str, ...] = ()  #: repairs made while loading (computed normals, ...)
    bounds: NDArray[np.float64] = field(init=False)  #: (2, 3) min, max corner

    def __post_init__(self) -> None:
        v = self.vertices
        if v.ndim != 2 or v.shape[1] != 6 or v.dtype != np.float32 or len(v) % 3:
            raise MeshError(f"vertices must be (3·T, 6) float32, got {v.shape} {v.dtype}")
        if not np.all(np.isfinite(v)):
            raise MeshError("mesh has non-finite values")
        v.setflags(write=False)
        b = (np.stack([v[:, :3].min(0), v[:, :3].max(0)]).astype(np.float64) if len(v)
             else np.zeros((2, 3)))
        object.__setattr__(self, "bounds", b)

    @property
    def triangles(self) -> int:
        return len(self.vertices) // 3


# ---- built-in meshes --------------------------------------------------------------------------
def uv_sphere(bands: int = 16, segments: int = 32) -> NDArray[np.float32]:
    """Unit UV sphere, poles on ±y, as the course's ``sphere.h``: ``bands`` latitude bands ×
    ``segments`` longitude segments; the caps are fans of single triangles, every other band a
    ring of quads split in two. ``2·segments·(bands - 1)`` triangles, counter-clockwise seen
    from outside, with exact normals (= position on the unit sphere).

    Default 16 × 32: 960 triangles, 2880 vertices, 17280 floats — the course's array size.
    """
    lat = np.linspace(-math.pi / 2, math.pi / 2, bands + 1)  # band boundaries, south → north
    lon = np.linspace(0.0, 2 * math.pi, segments + 1)  # segment boundaries around +y
    # grid point (i, j) at latitude i, longitude j: (cos·cos, sin, cos·sin), as sphere.h
    cl, sl = np.cos(lat)[:, None], np.sin(lat)[:, None]
    grid = np.stack(
        [cl * np.cos(lon)[None, :], np.broadcast_to(sl, (bands + 1, segments + 1)),
         cl * np.sin(lon)[None, :]], axis=-1,
    )
    grid[0, :] = (0.0, -1.0, 0.0)  # exact poles
    grid[-1, :] = (0.0, 1.0, 0.0)
    grid[:, -1] = grid[:, 0]  # close the seam exactly
    tris = []
    for i in range(bands):
        a, b = grid[i, :-1], grid[i, 1:]  # lower ring: this and the next longitude
        c, d = grid[i + 1, :-1], grid[i + 1, 1:]  # upper ring
        if i > 0:  # (a, c, b), split along c–b as sphere.h; a = b at the south pole
            tris.append(np.stack([a, c, b], axis=1))
        if i < bands - 1:  # (c, d, b); c = d at the north pole
            tris.append(np.stack([c, d, b], axis=1))
    p = np.concatenate(tris).reshape(-1, 3)
    out: NDArray[np.float32] = np.concatenate([p, p], axis=1).astype(np.float32)
    return out  # normal = position


def plane() -> NDArray[np.float32]:
    """The course's ``plain.h``: the square [-1, 1]² in the xz plane, normal +y, 2 triangles."""
    p = np.array([[1, 0, 1], [1, 0, -1], [-1, 0, -1], [-1, 0, 1], [1, 0, 1], [-1, 0, -1]],
                 dtype=np.float32)
    n = np.tile(np.array([0, 1, 0], dtype=np.float32), (6, 1))
    return np.concatenate([p, n], axis=1)


def cube() -> NDArray[np.float32]:
    """The cube [-1, 1]³ with flat normals, 12 triangles, counter-clockwise from outside."""
    out: list[NDArray[np.float64]] = []
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = np.zeros(3)
            n[axis] = sign
            u = np.zeros(3)
            u[(axis + 1) % 3] = 1.0
            v = np.cross(n, u)  # (u, v, n) right-handed, so u → v turns counter-clockwise
            c = [n + su * u + sv * v for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
            for tri in ((c[0], c[1], c[2]), (c[0], c[2], c[3])):
                out.extend(np.concatenate([p, n]) for p in tri)
    return np.array(out, dtype=np.float32)


def builtin_triangles(spec: BuiltinMesh) -> int:
    """How many triangles :func:`builtin` makes of ``spec``, known without making them."""
    if spec.builtin == "sphere" and not spec.exact:
        return 2 * spec.segments * (spec.bands - 1)
    return 2 if spec.builtin == "plane" else 12


def builtin(spec: BuiltinMesh) -> MeshData:
    if spec.builtin == "sphere" and spec.exact:
        # the analytic sphere's bound: the cube around the unit sphere (sphere_exact.frag
        # finds the surface); the resolution check measures these vertices like any body's
        v, key = cube(), "builtin:sphere:exact-bound"
    elif spec.builtin == "sphere":
        v = uv_sphere(spec.bands, spec.segments)
        key = f"builtin:sphere:{spec.bands}x{spec.segments}"
    elif spec.builtin == "plane":
        v, key = plane(), "builtin:plane"
    else:
        v, key = cube(), "builtin:cube"
    if spec.decimals is not None:
        v = np.round(v.astype(np.float64), spec.decimals).astype(np.float32)
        key += f":round{spec.decimals}"
    return MeshData(key, v)


# ---- the course's C headers -------------------------------------------------------------------
_COMMENT_START = re.compile(r"//|/\*")
_ARRAY = re.compile(
    r"(?:\bstatic\s+)?(?:\bconst\s+)?\bfloat\s+([A-Za-z_]\w*)\s*\[\s*([0-9]*)\s*\]\s*=\s*\{([^{}]*)\}\s*;",
)
_NUMBER = re.compile(r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?[fF]?")
_DRAW = re.compile(r"glDrawArrays\s*\(\s*GL_TRIANGLES\s*,\s*0\s*,\s*([0-9]+)\s*\)")


def parse_c_header(text: str, name: str = "<header>") -> tuple[NDArray[np.float32], list[str]]:
    """A course header (``[static] [const] float name[N] = { ... };``) → ``(vertices, notes)``.

    Values may carry an ``f`` suffix; comments and a trailing comma are fine. A declared N that
    disagrees with the count is an error, as is any token that is not a number. 6 floats a
    vertex (position, normal) or 8 (plus uv); when both divide the count, the layout whose
    normals are unit vectors wins, and the ``glDrawArrays(GL_TRIANGLES, 0, n)`` in the
    header's comment, if present, decides.
    """
    draw = _DRAW.search(text)
    code = strip_comments(text)
    arrays = list(_ARRAY.finditer(code))
    if not arrays:
        raise MeshError(f"{name}: no 'float name[N] = {{ ... }};' array found")
    m = arrays[0]
    tokens = [t.strip() for t in m.group(3).split(",")]
    if tokens and tokens[-1] == "":
        tokens.pop()  # trailing comma
    for i, t in enumerate(tokens):
        if not _NUMBER.fullmatch(t):
            raise MeshError(f"{name}: {m.group(1)}[{i}] is {t[:20]!r}, not a float literal")
    values = np.array([float(t.rstrip("fF")) for t in tokens], dtype=np.float64)
    declared = m.group(2)
    if declared and int(declared) != len(values):
        raise MeshError(
            f"{name}: {m.group(1)}[{declared}] declares {declared} floats but lists {len(values)}"
        )
    if not np.all(np.abs(values) <= np.finfo(np.float32).max):  # also NaN; 1e39 is inf in f32
        raise MeshError(f"{name}: non-finite value in {m.group(1)} (or beyond float32)")
    notes = [f"array {m.group(1)!r}"] + ([f"{len(arrays)} arrays: used the first"]
                                          if len(arrays) > 1 else [])
    count = int(draw.group(1)) if draw else None
    stride = _header_stride(values, count, name)
    v = values.reshape(-1, stride)[:, :6]
    if count is not None and 0 < count < len(v) and count % 3 == 0:
        notes.append(f"drew the first {count} of its {len(v)} vertices, as the header's "
                     f"glDrawArrays(GL_TRIANGLES, 0, {count}) does")
        v = v[:count]
    return v.astype(np.float32), notes


def strip_comments(text: str) -> str:
    """``text`` with each ``// ...`` and ``/* ... */`` comment replaced by a space, in one
    pass (linear in the length; an unclosed ``/*`` runs to the end of the text)."""
    out: list[str] = []
    pos = 0
    while True:
        m = _COMMENT_START.search(text, pos)
        if m is None:
            out.append(text[pos:])
            break
        out.append(text[pos:m.start()])
        out.append(" ")
        if m.group() == "//":
            end = text.find("\n", m.end())
            pos = len(text) if end < 0 else end  # the newline itself stays
        else:
            end = text.find("*/", m.end())
            pos = len(text) if end < 0 else end + 2
        if pos >= len(text):
            break
    return "".join(out)


def _header_stride(values: NDArray[np.float64], draw_count: int | None, name: str) -> int:
    n = len(values)
    if draw_count and n % draw_count == 0 and n // draw_count in (6, 8):
        return n // draw_count
    if draw_count and draw_count % 3 == 0:  # the course draws fewer than the array holds
        longer = [s for s in (6, 8) if n % s == 0 and n // s > draw_count]
        if len(longer) == 1:
            return longer[0]
    fits = [s for s in (6, 8) if n % s == 0 and (n // s) % 3 == 0 and n > 0]
    if not fits:
        raise MeshError(f"{name}: {n} floats is not whole triangles of 6 (position, normal) "
                        "or 8 (position, normal, uv) floats a vertex")
    if len(fits) == 1:
        return fits[0]

    def unit_error(s: int) -> float:
        nrm = values.reshape(-1, s)[:, 3:6]
        return float(np.median(np.abs(np.linalg.norm(nrm, axis=1) - 1.0)))

    return min(fits, key=unit_error)


# ---- trimesh formats --------------------------------------------------------------------------
#: the formats trimesh reads for us (``.gltf`` only as a file of its own: its buffers are
#: files beside it, read through :class:`_FolderFiles`)
TRIMESH_FORMATS = ("obj", "stl", "ply", "off", "glb", "gltf")


def _folder_files(base: Path, budget: list[int]) -> Any:
    """A trimesh resolver for a glTF's buffers: each inside ``base`` (no ``..``, no link
    out), a regular file (no FIFO, no device), and all of them together with the glTF
    itself at most ``budget[0]`` bytes, counted while read. No other file is given."""
    import urllib.parse

    from trimesh.resolvers import Resolver

    from .sandbox import UnsafePath, resolve_inside

    class _FolderFiles(Resolver):  # type: ignore[misc, unused-ignore]  # older trimesh: no types
        def __init__(self) -> None:
            pass

        def get(self, key: str) -> bytes:
            name = urllib.parse.unquote(key)
            try:
                full = resolve_inside(base, name)
                data = read_limited(full, budget[0])
            except (UnsafePath, ValueError, OSError) as e:
                raise MeshError(f"buffer {key[:100]!r}: {e}") from None
            budget[0] -= len(data)
            return data

        def write(self, name: str, data: object) -> None:
            raise MeshError("nothing is written")

        def namespaced(self, namespace: str) -> Resolver:
            raise MeshError("a glTF's buffers are files in its own folder")

        def keys(self) -> list[str]:
            return []

    return _FolderFiles()


def _quiet_trimesh() -> None:
    """trimesh logs what it skips (a PLY's texture file, an image it cannot open) with a
    traceback; Python prints such a record on stderr when no handler takes it. A bad
    input is one line, said by us: trimesh's records go nowhere."""
    import logging

    log = logging.getLogger("trimesh")
    if not log.handlers:
        log.addHandler(logging.NullHandler())
    log.propagate = False


def load_trimesh(path: Path, data: bytes | None = None,
                 file_type: str | None = None) -> NDArray[np.float32]:
    """OBJ, STL, PLY, OFF, GLB/glTF through trimesh, expanded to non-indexed triangles.
    trimesh reads bytes read here (within the limit), never a path of its own; only a
    glTF file (not one in an archive) has its buffers looked up, in its own folder.

    Normals are computed here, area-weighted over the vertices a file shares (smooth where
    the file shares vertices, flat where it does not), rather than taken from trimesh,
    whose normals depend on optional packages and on how each loader caches them.
    """
    own_file = data is None  # not a member of an archive nor decompressed: has a folder
    if data is None:
        data, file_type = read_limited(path, MAX_MESH_BYTES), path.suffix.lower().lstrip(".")
    if file_type not in TRIMESH_FORMATS or (file_type == "gltf" and not own_file):
        raise MeshError(f"a .{file_type} mesh is not read: expected one of "
                        + ", ".join(f".{t}" for t in TRIMESH_FORMATS)
                        + " (compressed once, or in an archive)")
    plain = None
    if file_type == "obj":
        _check_obj_indices(data)
        plain = read_plain_obj(data)  # trimesh's result for a plain OBJ, without its import
    if plain is not None:
        verts, faces = plain
    else:
        resolver = None
        if own_file and file_type in ("gltf", "glb"):  # buffers through the folder's checks
            resolver = _folder_files(path.parent, [MAX_MESH_BYTES - len(data)])
        verts, faces = _trimesh_faces(data, file_type, resolver)
    if len(faces) > MAX_TRIANGLES:
        raise MeshError(f"{len(faces)} triangles; at most {MAX_TRIANGLES}")
    out_of_range = ~(np.abs(verts) <= FLOAT32_MAX).all(axis=1)  # NaN too
    if out_of_range.any():
        i = int(np.flatnonzero(out_of_range)[0])
        raise MeshError(f"vertex {i + 1} is ({', '.join(f'{c:g}' for c in verts[i])}): "
                        "expected finite coordinates within float32's range (±3.4e38)")
    if faces.min() < 0 or faces.max() >= len(verts):
        bad = int(faces.max() if faces.max() >= len(verts) else faces.min())
        raise MeshError(f"face index {bad} is out of range: expected 0 to {len(verts) - 1} "
                        f"(the file has {len(verts)} vertices)")
    with np.errstate(over="ignore", invalid="ignore"):  # huge coordinates: refused later
        nrm = smooth_normals(verts, faces)
    out: NDArray[np.float32] = np.concatenate(
        [verts[faces].reshape(-1, 3), nrm[faces].reshape(-1, 3)], axis=1).astype(np.float32)
    return out


def _trimesh_faces(data: bytes, file_type: str,
                   resolver: Any) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The vertices and triangles trimesh reads from ``data`` (``process=False``; no
    material, so no image is read nor decoded)."""
    import trimesh  # heavy import: only when a file mesh needs it

    _quiet_trimesh()
    try:
        m = trimesh.load(io.BytesIO(data), file_type=file_type, force="mesh", process=False,
                         resolver=resolver, skip_materials=True)
    except MeshError:
        raise
    except Exception as e:  # trimesh raises many kinds; all mean "unusable file"
        why = "; ".join(line.strip() for line in str(e).splitlines() if line.strip())
        raise MeshError(f"trimesh cannot read it: {why[:300] or type(e).__name__}") from None
    if not isinstance(m, trimesh.Trimesh) or len(m.faces) == 0:
        raise MeshError("no triangles in the file")
    return np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64)


#: an OBJ face line: ``f`` and its vertex references (``v``, ``v/vt``, ``v//vn``, ``v/vt/vn``)
_OBJ_FACE = re.compile(rb"^[ \t]*f[ \t]+([^\r\n]*)", re.MULTILINE)
_OBJ_ZERO = re.compile(rb"(?:^|[\s/])[-+]?0+(?=$|[\s/])")


def _check_obj_indices(data: bytes) -> None:
    """Refuse an OBJ face that references index 0: OBJ counts from 1 (negative indices count
    back from the last vertex), so 0 names no vertex, but trimesh takes it as −1, the last
    one, and draws a wrong triangle without a word."""
    for m in _OBJ_FACE.finditer(data):
        if _OBJ_ZERO.search(m.group(1).split(b"#", 1)[0]):
            line = data.count(b"\n", 0, m.start()) + 1
            raise MeshError(f"line {line}: face index 0: OBJ indices count from 1 (or back "
                            "from -1)")


def smooth_normals(verts: NDArray[np.float64], faces: NDArray[np.int64]) -> NDArray[np.float64]:
    """Per-vertex normals ``(V, 3)``: the sum of adjacent face normals weighted by face area
    (the un-normalised cross product is 2 × area × unit normal), then normalised; a vertex
    of only degenerate faces gets 0 (repaired later to its face normal)."""
    tri = verts[faces]  # (F, 3, 3)
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])  # area-weighted face normals
    acc = np.zeros_like(verts)
    for k in range(3):
        np.add.at(acc, faces[:, k], fn)
    length = np.linalg.norm(acc, axis=1, keepdims=True)
    out: NDArray[np.float64] = np.divide(acc, length, out=np.zeros_like(acc), where=length > 0)
    return out


def repair_normals(v: NDArray[np.float32]) -> tuple[NDArray[np.float32], list[str]]:
    """Replace zero-length or non-finite normals by their triangle's face normal (or +z for a
    degenerate triangle, which covers no pixel anyway). Returns ``(vertices, notes)``."""
    n = v[:, 3:6].astype(np.float64)
    length = np.linalg.norm(n, axis=1)
    bad = ~(np.isfinite(length) & (length > 1e-12))
    if not bad.any():
        return v, []
    p = v[:, :3].astype(np.float64).reshape(-1, 3, 3)
    face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])  # (T, 3) counter-clockwise normal
    fl = np.linalg.norm(face, axis=1, keepdims=True)
    face = np.where(fl > 0, face / np.where(fl > 0, fl, 1.0), np.array([0.0, 0.0, 1.0]))
    out = v.copy()
    out[bad, 3:6] = np.repeat(face, 3, axis=0)[bad]
    return out, [f"{int(bad.sum())} zero-length normals replaced by face normals"]


_COMPRESSED: dict[str, Callable[[io.BytesIO], io.BufferedIOBase]] = {
    ".gz": lambda f: gzip.GzipFile(fileobj=f), ".bz2": bz2.BZ2File, ".xz": lzma.LZMAFile}
_TARS = {".tar": None, ".tgz": ".gz", ".tbz2": ".bz2", ".txz": ".xz", ".tar.gz": ".gz",
         ".tar.bz2": ".bz2", ".tar.xz": ".xz"}  #: tar names → their compression
_ARCHIVES = (".zip", *_TARS)
#: the formats an archive's mesh may have: self-contained ones (a glTF's buffers, an OBJ's
#: materials are separate files, and an archive member has no folder to resolve them in)
ARCHIVE_MESHES = (".obj", ".stl", ".ply", ".off", ".glb", ".h")
MAX_ARCHIVE_ENTRIES = 10_000


def decompress_limited(path: Path, limit: int, suffix: str | None = None) -> bytes:
    """A ``.gz``, ``.bz2`` or ``.xz`` file (``suffix``: its compression, if not its own
    suffix) decompressed, counting while decompressing: refused (MeshError) as soon as it
    expands past ``limit``, never decompressed whole."""
    opener = _COMPRESSED[suffix or path.suffix.lower()]
    raw = read_limited(path, limit)
    try:
        with opener(io.BytesIO(raw)) as f:
            return _read_counted(f, limit, "decompresses to")
    except (OSError, EOFError, lzma.LZMAError, zlib.error) as e:
        raise MeshError(f"cannot decompress it: {e}") from None


def _read_counted(f: IO[bytes] | io.BufferedIOBase, limit: int, what: str) -> bytes:
    """All of ``f``, refused (MeshError: ``what`` more than ``limit`` bytes) as soon as it
    goes past ``limit``, whatever sizes its headers claim."""
    chunks: list[bytes] = []
    got = 0
    while chunk := f.read(min(1 << 20, limit + 1 - got)):
        chunks.append(chunk)
        got += len(chunk)
        if got > limit:
            raise MeshError(f"{what} more than {limit} bytes; at most {limit}")
    return b"".join(chunks)


def _is_mesh_member(name: str) -> bool:
    parts = name.replace("\\", "/").split("/")
    return (name.lower().endswith(ARCHIVE_MESHES)
            and not any((p.startswith(".") and p not in (".", "..")) or p == "__MACOSX"
                        for p in parts))


def _one_mesh(names: list[str]) -> str:
    if len(names) == 1:
        return names[0]
    if not names:
        raise MeshError("the archive holds no mesh file: expected one of "
                        + ", ".join(ARCHIVE_MESHES))
    shown = ", ".join(names[:5]) + (f" and {len(names) - 5} more" if len(names) > 5 else "")
    raise MeshError(f"the archive holds {len(names)} mesh files ({shown}): expected one")


def archive_mesh(path: Path, limit: int) -> tuple[str, bytes]:
    """The one mesh file (:data:`ARCHIVE_MESHES`) in a ``.zip`` or tar archive, read in
    memory (nothing is extracted to disk; links, devices and hidden files inside are not
    meshes): its name inside and its bytes. The archive, a tar's decompressed stream and
    the member are each counted against ``limit`` while read; at most
    :data:`MAX_ARCHIVE_ENTRIES` entries."""
    lower = path.name.lower()
    if lower.endswith(".zip"):
        raw = read_limited(path, limit)
        if raw.count(b"PK\x01\x02") > MAX_ARCHIVE_ENTRIES:  # central directory entries
            raise MeshError(f"more than {MAX_ARCHIVE_ENTRIES} entries; at most "
                            f"{MAX_ARCHIVE_ENTRIES}")
        try:
            with zipfile.ZipFile(io.BytesIO(raw)) as zf:
                infos = {i.filename: i for i in zf.infolist()
                         if not i.is_dir() and _is_mesh_member(i.filename)}
                name = _one_mesh(list(infos))
                if infos[name].flag_bits & 0x1:
                    raise MeshError(f"{name} inside is encrypted")
                with zf.open(infos[name]) as f:
                    return name, _read_counted(f, limit, f"{name} inside holds")
        except (zipfile.BadZipFile, zipfile.LargeZipFile, NotImplementedError, OSError,
                EOFError, RuntimeError, ValueError, zlib.error, lzma.LZMAError) as e:
            if isinstance(e, MeshError):
                raise
            raise MeshError(f"not a readable zip archive: {e}") from None
    compression = next(c for t, c in _TARS.items() if lower.endswith(t))
    tar = (decompress_limited(path, limit, compression) if compression
           else read_limited(path, limit))
    try:
        with tarfile.open(fileobj=io.BytesIO(tar), mode="r:") as tf:
            members: dict[str, tarfile.TarInfo] = {}
            for n, m in enumerate(tf, start=1):
                if n > MAX_ARCHIVE_ENTRIES:
                    raise MeshError(f"more than {MAX_ARCHIVE_ENTRIES} entries; at most "
                                    f"{MAX_ARCHIVE_ENTRIES}")
                if m.isfile() and _is_mesh_member(m.name):  # regular files: no links
                    members[m.name] = m
            name = _one_mesh(list(members))
            info = members[name]
            if info.size > limit:  # a sparse member's size is the one it expands to
                raise MeshError(f"{name} inside is {info.size} bytes; at most {limit}")
            member = tf.extractfile(info)
            assert member is not None  # a regular member always has data
            return name, _read_counted(member, limit, f"{name} inside holds")
    except tarfile.TarError as e:
        raise MeshError(f"not a readable tar archive: {e}") from None


def load_file(path: Path, spec: FileMesh) -> MeshData:
    """A mesh file; every MeshError names the file (``name: what was expected``)."""
    try:
        return _load_file(path, spec)
    except MeshError as e:
        if str(e).startswith(f"{path.name}: "):
            raise
        raise MeshError(f"{path.name}: {e}") from None
    except ValueError as e:  # read_limited: not a regular file, too big
        raise MeshError(f"{path.name}: {e}") from None


def _load_file(path: Path, spec: FileMesh) -> MeshData:
    lower = path.name.lower()
    if lower.endswith(_ARCHIVES):
        member, data = archive_mesh(path, MAX_MESH_BYTES)
        try:
            if member.lower().endswith(".h"):
                v, notes = parse_c_header(data.decode("utf-8", errors="replace"), member)
            else:
                v, notes = load_trimesh(path, data, Path(member).suffix.lower().lstrip(".")), []
        except MeshError as e:
            raise MeshError(f"{member} inside: {e}") from None
        notes = [f"the mesh is {member} inside the archive", *notes]
    elif path.suffix.lower() == ".h":
        text = read_limited(path, MAX_MESH_BYTES).decode("utf-8", errors="replace")
        v, notes = parse_c_header(text, path.name)
    elif path.suffix.lower() in _COMPRESSED:
        data = decompress_limited(path, MAX_MESH_BYTES)
        inner = Path(path.stem).suffix.lower().lstrip(".")
        if not inner:
            raise MeshError(f"name the format inside, e.g. mesh.obj{path.suffix}")
        if inner == "gltf" or inner not in TRIMESH_FORMATS:  # m.zip.gz, m.bz2.xz: refused
            raise MeshError("a compressed mesh must hold one of "
                            + ", ".join(f".{t}" for t in TRIMESH_FORMATS if t != "gltf")
                            + f", not .{inner} (nothing is decompressed twice)")
        v, notes = load_trimesh(path, data, inner), []
    else:
        v, notes = load_trimesh(path), []
    if len(v) == 0 or len(v) % 3:
        raise MeshError(f"{len(v)} vertices is not whole triangles")
    if len(v) // 3 > MAX_TRIANGLES:
        raise MeshError(f"{len(v) // 3} triangles; at most {MAX_TRIANGLES}")
    v, fixed = repair_normals(v)
    if spec.decimals is not None:
        v = np.round(v.astype(np.float64), spec.decimals).astype(np.float32)
    key = f"file:{path}:{spec.decimals}"
    return MeshData(key, np.ascontiguousarray(v), tuple(notes + fixed))


class MeshLibrary:
    """Loads each distinct mesh once (per batch, shared by every scene and object using it).

    Keys are the resolved file (with size and mtime, so an edited file reloads) or the
    built-in's parameters. Thread-safe; the failures are cached too, so a bad mesh used by many
    objects is read and reported once.
    """

    def __init__(self) -> None:
        self._cache: dict[tuple[object, ...], MeshData | MeshError] = {}
        self._lock = threading.Lock()
        self.loads = 0  #: how many meshes were actually built or read (tests check reuse)

    def get(self, spec: BuiltinMesh | FileMesh, path: Path | None = None) -> MeshData:
        if isinstance(spec, BuiltinMesh):
            key: tuple[object, ...] = ("builtin", spec.builtin, spec.bands, spec.segments,
                                       spec.decimals, spec.exact)
            return self._get(key, lambda: builtin(spec))
        assert path is not None
        st = path.stat()
        key = ("file", str(path), st.st_size, st.st_mtime_ns, spec.decimals)
        return self._get(key, lambda: load_file(path, spec))

    def _get(self, key: tuple[object, ...], make: Callable[[], MeshData]) -> MeshData:
        with self._lock:
            hit = self._cache.get(key)
            if hit is None:
                self.loads += 1
                try:
                    hit = make()
                except MeshError as e:
                    hit = e
                self._cache[key] = hit
        if isinstance(hit, MeshError):
            raise hit
        return hit
