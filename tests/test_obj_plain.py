"""The plain-OBJ reader against trimesh, the second implementation: on generated plain files
both give the same mesh bit for bit (positions, shared corners, hence normals), and every file
outside the plain grammar is left to trimesh."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from batchrender import meshes
from batchrender.meshes import load_trimesh
from batchrender.obj_plain import PLAIN_MAX_BYTES, read_plain_obj


def through_trimesh(path: Path, monkeypatch: pytest.MonkeyPatch) -> np.ndarray:
    with monkeypatch.context() as m:
        m.setattr(meshes, "read_plain_obj", lambda _data: None)
        return load_trimesh(path)


numbers = st.one_of(
    st.floats(-1e6, 1e6, allow_nan=False, width=64).map(repr),
    st.integers(-1000, 1000).map(str),
    st.floats(-10, 10, allow_nan=False).map(lambda x: f"{x:.8f}"),
    st.floats(1e-30, 1e30).map(lambda x: f"{x:.6e}"),
    st.sampled_from(["0", "-0", "-0.0", "0.000000", "1.", ".5", "-.25", "1e3", "2E-3"]),
)


@st.composite
def plain_objs(draw: st.DrawFn) -> str:
    nv = draw(st.integers(3, 12))
    nn = draw(st.integers(0, 5))
    lines = [f"v {draw(numbers)} {draw(numbers)} {draw(numbers)}" for _ in range(nv)]
    lines += [f"vn {draw(numbers)} {draw(numbers)} {draw(numbers)}" for _ in range(nn)]
    paired = nn > 0 and draw(st.booleans())
    for _ in range(draw(st.integers(1, 12))):
        refs = [draw(st.integers(1, nv)) for _ in range(3)]
        if paired:
            lines.append("f " + " ".join(f"{r}//{draw(st.integers(1, nn))}" for r in refs))
        else:
            lines.append("f " + " ".join(map(str, refs)))
    if draw(st.booleans()):  # vertices after faces, comments, empty lines: still plain
        lines = draw(st.permutations(lines))
    for _ in range(draw(st.integers(0, 3))):
        lines.insert(draw(st.integers(0, len(lines))), draw(st.sampled_from(
            ["", "# a comment", "#", "# f 1 2 3", "# ünïcode"])))
    return "\n".join(lines) + draw(st.sampled_from(["", "\n", "\n\n"]))


@settings(max_examples=150, deadline=None)
@given(text=plain_objs())
def test_plain_files_equal_trimesh_bit_for_bit(text: str, tmp_path_factory: pytest.TempPathFactory,
                                               ) -> None:
    path = tmp_path_factory.mktemp("obj") / "m.obj"
    path.write_text(text, encoding="utf-8")
    assert read_plain_obj(text.encode()) is not None
    mine = load_trimesh(path)
    with pytest.MonkeyPatch.context() as mp:
        theirs = through_trimesh(path, mp)
    assert mine.shape == theirs.shape
    assert mine.tobytes() == theirs.tobytes()


def test_the_shipped_torus_equals_trimesh(monkeypatch: pytest.MonkeyPatch) -> None:
    torus = Path(__file__).parents[1] / "scenes" / "models" / "torus.obj"
    assert read_plain_obj(torus.read_bytes()) is not None
    assert load_trimesh(torus).tobytes() == through_trimesh(torus, monkeypatch).tobytes()


def test_shared_corners_follow_the_normal_index() -> None:
    # two triangles on v1 and v3: with one vn per corner they share nothing (flat); with the
    # same vn they share both corners
    v = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 1\nvn 0 0 1\nvn 0 1 0\n"
    split = read_plain_obj((v + "f 1//1 2//1 3//1\nf 2//2 4//2 3//2\n").encode())
    shared = read_plain_obj((v + "f 1//1 2//1 3//1\nf 2//1 4//1 3//1\n").encode())
    assert split is not None and shared is not None
    assert len(np.unique(split[1])) == 6
    assert len(np.unique(shared[1])) == 4


@pytest.mark.parametrize("text", [
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3 4\n",  # a quad: trimesh triangulates
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\n",  # texture coordinates
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1\n",
    "o thing\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",  # objects, groups, smoothing, materials
    "g part\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    "v 0 0 0\nv 1 0 0\nv 0 1 0\ns 1\nf 1 2 3\n",
    "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n",
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n",  # negative indices
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",  # out of range: trimesh words the error
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//2\n",
    "v 0 0 0 1\nv 1 0 0 1\nv 0 1 0 1\nf 1 2 3\n",  # w, or vertex colours
    "v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nf 1 2 3\r\n",
    "v 0  0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    " v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    "v 0 0 0 # inline\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1//1 2//1 3//1\nvn 0 0 1\n",  # mixed forms
    "v 1e39 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",  # beyond float32: trimesh's path words it
    "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    "v 0 0 0\nv 1 0 0\nv 0 1 0\n",  # no faces
    "f 1 2 3\n",
    "\ufeffv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
])
def test_anything_else_is_left_to_trimesh(text: str) -> None:
    assert read_plain_obj(text.encode()) is None


def test_non_utf8_comments_are_left_to_trimesh() -> None:
    assert read_plain_obj(b"# \xff\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n") is None


def test_big_files_are_left_to_trimesh() -> None:
    tri = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
    assert read_plain_obj(tri) is not None
    assert read_plain_obj(b"#" * (PLAIN_MAX_BYTES - len(tri) - 1) + b"\n" + tri) is not None
    assert read_plain_obj(b"#" * (PLAIN_MAX_BYTES - len(tri)) + b"\n" + tri) is None
