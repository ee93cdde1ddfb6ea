"""A linked program's active inputs as the driver reports them: attributes, uniforms, struct
and array members, uniform-block members with their offsets and strides (through
``glGetActiveUniformsiv``, which moderngl does not wrap), and the GL types they have."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import moderngl

from .entry_points import gl_function

# ---- types --------------------------------------------------------------------------------
#: GL type → (GLSL name, scalar kind, columns, rows); kind f float, i int, u uint, b bool
_TYPES: dict[int, tuple[str, str, int, int]] = {
    0x1406: ("float", "f", 1, 1), 0x8B50: ("vec2", "f", 1, 2), 0x8B51: ("vec3", "f", 1, 3),
    0x8B52: ("vec4", "f", 1, 4),
    0x1404: ("int", "i", 1, 1), 0x8B53: ("ivec2", "i", 1, 2), 0x8B54: ("ivec3", "i", 1, 3),
    0x8B55: ("ivec4", "i", 1, 4),
    0x1405: ("uint", "u", 1, 1), 0x8DC6: ("uvec2", "u", 1, 2), 0x8DC7: ("uvec3", "u", 1, 3),
    0x8DC8: ("uvec4", "u", 1, 4),
    0x8B56: ("bool", "b", 1, 1), 0x8B57: ("bvec2", "b", 1, 2), 0x8B58: ("bvec3", "b", 1, 3),
    0x8B59: ("bvec4", "b", 1, 4),
    0x8B5A: ("mat2", "f", 2, 2), 0x8B5B: ("mat3", "f", 3, 3), 0x8B5C: ("mat4", "f", 4, 4),
    0x8B65: ("mat2x3", "f", 2, 3), 0x8B66: ("mat2x4", "f", 2, 4),
    0x8B67: ("mat3x2", "f", 3, 2), 0x8B68: ("mat3x4", "f", 3, 4),
    0x8B69: ("mat4x2", "f", 4, 2), 0x8B6A: ("mat4x3", "f", 4, 3),
}
#: types nothing here can feed, by name (for the table and the messages)
_OTHER_TYPES = {
    0x140A: "double", 0x8FFC: "dvec2", 0x8FFD: "dvec3", 0x8FFE: "dvec4", 0x8F46: "dmat2",
    0x8F47: "dmat3", 0x8F48: "dmat4", 0x8B5D: "sampler1D", 0x8B5E: "sampler2D",
    0x8B5F: "sampler3D", 0x8B60: "samplerCube", 0x8B62: "sampler2DShadow",
    0x8DC1: "sampler2DArray", 0x8DCA: "isampler2D", 0x8DD2: "usampler2D",
    0x9108: "sampler2DMS",
}


def _type_name(gl_type: int) -> str:
    t = _TYPES.get(gl_type)
    return t[0] if t else _OTHER_TYPES.get(gl_type, f"GL type 0x{gl_type:04X}")


def _shape_name(shape: tuple[str, int, int]) -> str:
    kind, cols, rows = shape
    if cols > 1:
        return f"mat{cols}" if cols == rows else f"mat{cols}x{rows}"
    prefix = {"f": "", "i": "i", "u": "u", "b": "b"}[kind]
    return ("float" if kind == "f" else {"i": "int", "u": "uint", "b": "bool"}[kind]
            ) if rows == 1 else f"{prefix}vec{rows}"


def compatible(src: tuple[str, int, int], dst: tuple[str, int, int]) -> bool:
    """Whether a value of shape ``src`` can be written into an input of shape ``dst``: the
    same shape in any scalar kind, a float scalar broadcast into a float vector, a vec3 into
    a vec4, a matrix into a float matrix (GLSL's matrix constructors)."""
    skind, scols, srows = src
    dkind, dcols, drows = dst
    if scols > 1 or dcols > 1:
        return scols > 1 and dcols > 1 and dkind == "f"
    if srows == drows:
        return True
    if srows == 1:  # a strength into a vector; a count into an int vector's x
        return (skind == "f" and dkind == "f") or (skind == "i" and dkind in "iu")
    return srows == 3 and drows == 4



# ---- the active inputs ----------------------------------------------------------------------
@dataclass(frozen=True)
class ActiveInput:
    """One active input as the driver reports it. ``name`` as GL names it, an array without
    its ``[0]`` (``lightsArray``, ``u_Lights[1].Pos``, ``Matrices.view``); ``array`` its
    elements (1: not an array); for a uniform-block member its ``block``, ``offset`` and
    strides (bytes), for an attribute its ``location``."""

    name: str
    kind: str  #: "attribute" | "uniform" | "block member"
    gl_type: int
    array: int = 1
    block: str | None = None
    location: int | None = None
    offset: int = 0
    array_stride: int = 0
    matrix_stride: int = 0
    row_major: bool = False

    @property
    def type(self) -> str:
        return _type_name(self.gl_type)

    @property
    def shape(self) -> tuple[str, int, int] | None:
        t = _TYPES.get(self.gl_type)
        return (t[1], t[2], t[3]) if t else None

    @property
    def label(self) -> str:
        """``u_Foo (vec3)``, ``lights (vec3[4])``, ``view (mat4, in uniform block Matrices)``."""
        t = self.type + (f"[{self.array}]" if self.array > 1 else "")
        where = f", in uniform block {self.block}" if self.block else ""
        return f"{self.name} ({t}{where})"


@dataclass(frozen=True)
class BlockInfo:
    name: str
    index: int
    size: int
    members: tuple[ActiveInput, ...]
    known: bool = True  #: False: the driver's member query was not available


def introspect(glo: moderngl.Program) -> tuple[list[ActiveInput], list[BlockInfo]]:
    """The active attributes and uniforms of ``glo`` (moderngl's members) and its uniform
    blocks with their members (the driver's ``glGetActiveUniformsiv``). The context that
    owns ``glo`` must be current."""
    inputs: list[ActiveInput] = []
    blocks: list[tuple[str, int, int]] = []
    for name in glo:
        m = glo[name]
        if isinstance(m, moderngl.Attribute):
            inputs.append(ActiveInput(name, "attribute", _gl_type(m),
                                      max(int(m.array_length), 1), location=int(m.location)))
        elif isinstance(m, moderngl.Uniform):
            inputs.append(ActiveInput(name.removesuffix("[0]"), "uniform", _gl_type(m),
                                      max(int(m.array_length), 1)))
        elif isinstance(m, moderngl.UniformBlock):
            blocks.append((name, int(m.index), int(m.size)))
    infos = []
    if blocks:
        members = _block_members(int(glo.glo))
        for name, index, size in blocks:
            mine = members.get(index) if members is not None else None
            infos.append(BlockInfo(name, index, size,
                                   tuple(ActiveInput(m.name, m.kind, m.gl_type, m.array, name,
                                                     None, m.offset, m.array_stride,
                                                     m.matrix_stride, m.row_major)
                                         for m in mine or ()), mine is not None))
    return inputs, infos


def _gl_type(member: Any) -> int:
    return int(member.gl_type)  # moderngl's members have it; its stubs do not say so


_GL_ACTIVE_UNIFORMS = 0x8B86
_GL_UNIFORM_TYPE, _GL_UNIFORM_SIZE, _GL_UNIFORM_BLOCK_INDEX = 0x8A37, 0x8A38, 0x8A3A
_GL_UNIFORM_OFFSET, _GL_UNIFORM_ARRAY_STRIDE = 0x8A3B, 0x8A3C
_GL_UNIFORM_MATRIX_STRIDE, _GL_UNIFORM_IS_ROW_MAJOR = 0x8A3D, 0x8A3E
def _gl(name: str, *argtypes: Any) -> Any:
    """A GL 3.1 entry point moderngl does not wrap (:func:`.entry_points.gl_function`)."""
    return gl_function(name, *argtypes)


def _block_members(program: int) -> dict[int, list[ActiveInput]] | None:
    """Block index → its members (offsets and strides as the driver laid them out: std140
    or not); None where the entry points are missing."""
    import ctypes

    u, i = ctypes.c_uint, ctypes.c_int
    try:
        get_program = _gl("glGetProgramiv", u, u, ctypes.POINTER(i))
        get_name = _gl("glGetActiveUniformName", u, u, i, ctypes.POINTER(i), ctypes.c_char_p)
        get_iv = _gl("glGetActiveUniformsiv", u, i, ctypes.POINTER(u), u, ctypes.POINTER(i))
    except OSError:
        return None
    count = i(0)
    get_program(program, _GL_ACTIVE_UNIFORMS, ctypes.byref(count))
    n = count.value
    indices = (u * n)(*range(n))

    def query(pname: int) -> list[int]:
        out = (i * n)()
        get_iv(program, n, indices, pname, out)
        return list(out)

    types, sizes, block = query(_GL_UNIFORM_TYPE), query(_GL_UNIFORM_SIZE), query(
        _GL_UNIFORM_BLOCK_INDEX)
    offsets, astrides = query(_GL_UNIFORM_OFFSET), query(_GL_UNIFORM_ARRAY_STRIDE)
    mstrides, row_major = query(_GL_UNIFORM_MATRIX_STRIDE), query(_GL_UNIFORM_IS_ROW_MAJOR)
    buf = ctypes.create_string_buffer(512)
    length = i(0)
    out: dict[int, list[ActiveInput]] = {}
    for k in range(n):
        if block[k] < 0:
            continue
        get_name(program, k, 512, ctypes.byref(length), buf)
        name = buf.value.decode("utf-8", "replace").removesuffix("[0]")
        out.setdefault(block[k], []).append(ActiveInput(
            name, "block member", types[k], max(sizes[k], 1), None, None, offsets[k],
            astrides[k], mstrides[k], bool(row_major[k])))
    return out
