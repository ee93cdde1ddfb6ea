"""Writing a source's bytes into an active input, converted to its type: a uniform through
moderngl, a uniform-block member into its block's bytes (:class:`BlockData`); a constant
written once (:class:`ConstantWriter`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import moderngl
import numpy as np
from numpy.typing import NDArray

from .introspection import _TYPES, ActiveInput, BlockInfo, _shape_name
from .names import PADDING, SOURCES, Feed


# ---- writing ------------------------------------------------------------------------------
def _conversion_note(src: tuple[str, int, int], dst: tuple[str, int, int]) -> str:
    if src == dst:
        return ""
    notes = []
    kinds = {"f": "float", "i": "int", "u": "uint", "b": "bool"}
    if src[0] != dst[0] and not (src[0] == "i" and dst[0] in "ub"):
        notes.append(f"written as {kinds[dst[0]]}"
                     + (" (rounded)" if src[0] == "f" and dst[0] in "iu" else ""))
    if src[1:] != dst[1:]:
        s, d = _shape_name(("f", *src[1:])), _shape_name(("f", *dst[1:]))
        if src[1] == 1 and src[2] == 1:
            notes.append(f"{s} broadcast" + (", w = 1" if dst[2] == 4 else ""))
        elif src[2] == 3 and dst[2] == 4 and src[1] == 1:
            notes.append("w = 1")
        else:
            notes.append(f"{s} → {d}")
    return "; ".join(notes)


class Writer:
    """Writes one source's bytes (float32 or int32, as :data:`SOURCES` packs them) into one
    active input, converted to its type; a uniform through moderngl, a block member into
    its block's bytes."""

    def __init__(self, inp: ActiveInput, feed: Feed, uniform: moderngl.Uniform | None,
                 block: BlockData | None) -> None:
        self.input, self.feed, self.uniform, self.block = inp, feed, uniform, block
        shape = inp.shape
        assert shape is not None
        self.kind, self.cols, self.rows = shape
        self.size = self.cols * self.rows  # components per element
        self.nbytes = 4 * self.size * inp.array
        skind, scols, srows = SOURCES[feed.source]
        self.src_kind, self.src_size = skind, scols * srows
        self.src_shape = feed.shape
        self.passthrough = (block is None and feed.element is None and feed.component is None
                            and self.src_shape[1:] == shape[1:]
                            and (skind == self.kind or (skind == "i" and self.kind in "ub")))

    def write(self, data: bytes) -> None:
        if self.passthrough:
            assert self.uniform is not None
            n = self.nbytes
            self.uniform.write(data[:n] if len(data) > n else data.ljust(n, b"\0"))
        elif self.block is not None:
            self.block.put(self.input, self.values(data))
        else:
            assert self.uniform is not None
            self.uniform.write(self.values(data).tobytes())

    def values(self, data: bytes) -> NDArray[Any]:
        """``(array, components)`` in the input's scalar type, column-major matrices."""
        raw = np.frombuffer(data, np.int32 if self.src_kind == "i" else np.float32)
        n_src = raw.size // self.src_size
        elems = raw[: n_src * self.src_size].astype(np.float64).reshape(n_src, self.src_size)
        f = self.feed
        pad = np.asarray(PADDING.get(f.source, np.zeros(self.src_size)), np.float64)
        if f.element is not None:
            elems = (elems[f.element: f.element + 1] if f.element < n_src
                     else pad.reshape(1, -1))
        elif f.source in PADDING and self.input.array > n_src:  # an array past the lights
            elems = np.vstack([elems, np.tile(pad, (self.input.array - n_src, 1))])
        if f.component is not None:
            elems = elems[:, f.component: f.component + 1]
        _, scols, srows = self.src_shape
        count = min(len(elems), self.input.array)
        out = np.zeros((self.input.array, self.size))
        if count:
            out[:count] = _reshape(elems[:count], scols, srows, self.cols, self.rows)
        return self.typed(out)

    def typed(self, out: NDArray[np.float64]) -> NDArray[Any]:
        return _typed(out, self.kind)


def _typed(out: NDArray[np.float64], kind: str) -> NDArray[Any]:
    """``(array, components)`` float64 values in a scalar ``kind`` (f, i, u, b)."""
    typed: NDArray[Any]
    if kind == "f":
        typed = out.astype(np.float32)
    elif kind == "b":
        typed = (out != 0).astype(np.int32)
    else:
        ints = np.rint(np.clip(out, -2.0**31, 2.0**31 - 1))
        typed = (np.maximum(ints, 0).astype(np.uint32) if kind == "u"
                 else ints.astype(np.int32))
    return typed


class ConstantWriter:
    """A value written once into one active input (an attribute's stand-in aside): a
    constant the experiment chose (``1``, an enum's value, attenuation ``(1, 0, 0)``), or the
    input's own bytes as the program was linked (its GLSL initializer, else 0). ``value``
    fills every component given (a scalar broadcast, ``w = 1`` as for a source); ``elements``
    (None: all) says which elements of an array get it, the others 0."""

    def __init__(self, inp: ActiveInput, uniform: moderngl.Uniform | None,
                 block: BlockData | None, value: Sequence[float] | None = None,
                 elements: int | None = None, raw: bytes | None = None) -> None:
        self.input, self.uniform, self.block = inp, uniform, block
        self.value, self.elements, self.raw = value, elements, raw

    def write(self, _data: bytes = b"") -> None:
        shape = self.input.shape
        assert shape is not None
        kind, cols, rows = shape
        if self.raw is not None and self.uniform is not None:
            self.uniform.write(self.raw)
            return
        out = np.zeros((self.input.array, cols * rows))
        if self.value is not None:
            v = np.asarray(self.value, np.float64).reshape(1, -1)
            n = self.input.array if self.elements is None else min(self.elements,
                                                                    self.input.array)
            out[:n] = (np.eye(cols, rows).reshape(1, -1) if cols > 1  # a matrix: identity
                       else _reshape(v, 1, v.shape[1], 1, rows))
        typed = _typed(out, kind)
        if self.block is not None:
            self.block.put(self.input, typed)
        elif self.uniform is not None:
            self.uniform.write(typed.tobytes())


def _reshape(elems: NDArray[np.float64], scols: int, srows: int, cols: int, rows: int
             ) -> NDArray[np.float64]:
    """Elements of shape (scols, srows) → (cols, rows), flattened column-major."""
    n = len(elems)
    if scols > 1:  # matrix → matrix: GLSL's constructor (identity where the source has none)
        src = elems.reshape(n, scols, srows)
        out = np.zeros((n, cols, rows))
        for d in range(min(cols, rows)):
            out[:, d, d] = 1.0
        c, r = min(scols, cols), min(srows, rows)
        out[:, :c, :r] = src[:, :c, :r]
        return out.reshape(n, cols * rows)
    if srows == rows:
        return elems
    out = np.zeros((n, rows))
    if srows == 1:  # a scalar broadcast: x in every component, w = 1
        out[:, : min(rows, 3)] = elems[:, :1]
    else:
        out[:, :srows] = elems[:, :rows]
    if rows == 4 and srows < 4:
        out[:, 3] = 1.0
    return out


class BlockData:
    """A uniform block's bytes, laid out as the driver reports (std140 or not), in a buffer
    bound to the block's binding point before every draw (:meth:`bind`)."""

    def __init__(self, ctx: moderngl.Context, glo: moderngl.Program, info: BlockInfo,
                 binding: int) -> None:
        self.info, self.binding = info, binding
        self.data = bytearray(info.size)
        self.buffer = ctx.buffer(reserve=max(info.size, 16))
        block = glo[info.name]
        assert isinstance(block, moderngl.UniformBlock)
        block.binding = binding
        self.dirty = True

    def put(self, member: ActiveInput, values: NDArray[Any]) -> None:
        """Place ``values`` (``(array, components)``, column-major matrices) at the member's
        offset and strides."""
        size = values.shape[1]
        cols = _TYPES[member.gl_type][2]
        rows = size // cols
        for j in range(min(member.array, len(values))):
            base = member.offset + j * member.array_stride
            if cols == 1:
                self.data[base: base + 4 * size] = values[j].tobytes()
                continue
            m = values[j].reshape(cols, rows)
            if member.row_major:
                m = m.T
            for c, line in enumerate(m):
                at = base + c * member.matrix_stride
                self.data[at: at + 4 * len(line)] = line.tobytes()
        self.dirty = True

    def bind(self) -> None:
        if self.dirty:
            self.buffer.write(bytes(self.data))
            self.dirty = False
        self.buffer.bind_to_uniform_block(self.binding)
