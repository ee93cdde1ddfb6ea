"""Plain OBJ files read without trimesh (whose import costs a run more than drawing a batch).

"Plain": only ``v x y z`` and ``vn x y z`` lines, triangle ``f`` lines whose references are
all ``i`` or all ``i//n``, whole-line ``#`` comments and empty lines, single spaces, every
index positive and in range, every coordinate finite within float32's range, at most
:data:`PLAIN_MAX_BYTES`. For such a file
:func:`read_plain_obj` gives what trimesh's loader gives with ``process=False`` for the
drawing: the same positions per triangle corner and the same corners sharing a vertex (the
same ``v``, or with ``i//n`` the same ``(v, vn)`` pair, as trimesh's ``unmerge_faces``),
faces in file order. Anything else returns None and trimesh reads the file (its wording of
errors included). tests/test_obj_plain.py holds the two readers equal on generated files.
"""

from __future__ import annotations

import re

import numpy as np
from numpy.typing import NDArray

_NUM = rb"-?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_VERTEX = re.compile(rb"vn? " + _NUM + rb" " + _NUM + rb" " + _NUM)
_FACE = re.compile(rb"f [1-9]\d* [1-9]\d* [1-9]\d*")
_FACE_N = re.compile(rb"f ([1-9]\d*)//([1-9]\d*) ([1-9]\d*)//([1-9]\d*) ([1-9]\d*)//([1-9]\d*)")
_FLOAT32_MAX = float(np.finfo(np.float32).max)
#: bigger files go to trimesh: its import is then a small part of the read, and its
#: vectorised reader outruns this one, line by line (docs/performance.md, issue 23)
PLAIN_MAX_BYTES = 8 << 20


def read_plain_obj(data: bytes) -> tuple[NDArray[np.float64], NDArray[np.int64]] | None:
    """``(vertices (V, 3) float64, faces (F, 3) int64)`` of a plain OBJ, else None."""
    if len(data) > PLAIN_MAX_BYTES or any(b in data for b in (b"\r", b"\\", b"\x00", b"mtllib")):
        return None
    try:
        data.decode("utf-8")  # comments too: trimesh guesses another charset otherwise
    except UnicodeDecodeError:
        return None
    v: list[bytes] = []
    vn = 0
    plain: list[bytes] = []
    paired: list[bytes] = []
    for line in data.split(b"\n"):
        if not line or line[0] == 0x23:  # "#": a comment
            continue
        head = line[:2]
        if head == b"v " or head == b"vn":
            if _VERTEX.fullmatch(line) is None:
                return None
            if head == b"v ":
                v.append(line[2:])
            else:
                vn += 1
        elif head == b"f ":
            if _FACE.fullmatch(line):
                plain.append(line[2:])
            elif _FACE_N.fullmatch(line):
                paired.append(line[2:])
            else:
                return None
        else:
            return None
    if not v or (plain and paired) or not (plain or paired):
        return None
    verts = np.array(b" ".join(v).split(), dtype=np.float64).reshape(-1, 3)
    if not (np.abs(verts) <= _FLOAT32_MAX).all():  # trimesh's path words this error
        return None
    if plain:
        faces = np.array(b" ".join(plain).split(), dtype=np.int64).reshape(-1, 3) - 1
        if faces.max() >= len(verts):
            return None
        return verts, faces
    refs = np.array(b" ".join(paired).replace(b"//", b" ").split(),
                    dtype=np.int64).reshape(-1, 3, 2) - 1
    if refs[..., 0].max() >= len(verts):
        return None
    if vn == 0:  # no normals to pair with: trimesh shares corners by position index
        return verts, np.ascontiguousarray(refs[..., 0])
    if refs[..., 1].max() >= vn:
        return None
    # a vertex per distinct (v, vn) pair, as trimesh's unmerge_faces makes them
    key = refs[..., 0] * vn + refs[..., 1]
    unique, inverse = np.unique(key.reshape(-1), return_inverse=True)
    return verts[unique // vn], inverse.reshape(-1, 3).astype(np.int64)
