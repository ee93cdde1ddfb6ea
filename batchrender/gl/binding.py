"""Binding by introspection: every active input of a linked program — attributes, uniforms,
struct and array members, uniform-block members — and what feeds it.

A program's inputs are read from the driver (moderngl's members; the members of uniform
blocks, with their offsets and strides, through ``glGetActiveUniformsiv``) and each is bound
to a canonical input (the keys of :data:`batchrender.glsl.DEFAULT_ALIASES`), to a product
of them (:data:`VP`, :data:`MVP`, :data:`MV`, computed per camera or per draw by the
renderer) or to :data:`ONE`, by the first rule that gives an input its type can hold:

1. **alias**: the name is one the alias table lists (the rubric's, then the built-in one:
   :class:`~batchrender.gl.resources.Gpu` merges them), exactly as written;
2. **name**: the name normalised — case, underscores, the prefixes ``u_ m_ a_ in_`` and a
   camel-case ``u``/``m``/``a`` (``uModel``), a trailing ``Matrix``/``Mat`` — is a known
   word for an input (``model_matrix``, ``transform``, ``u_ViewProj``, ``MVP``, ``viewPos``);
3. **role**: what the name and type say together — a member of a struct or block that is a
   light (``u_Lights[1].Pos`` is light 1's position, ``.Color`` its colour,
   ``.constant``/``.linear``/``.quadratic`` its attenuation), a light count
   (``u_LightCount``, ``numLights``), an intensity scalar (``lightIntensity`` = 1), a
   camera position (``u_CameraPos``, ``eye``).

Attributes: alias, then name (``a_Pos``, ``in_position``, ``a_Normal``), then location 0
(position) and 1 (normal).

Every write is converted to the input's own type: ``int``/``bool``/``uint`` as 32-bit
integers (``int shininess`` = 40, not a float's bits), floats as float32; a scalar into a
vector is broadcast (``vec4`` → ``(x, x, x, 1)``), a ``vec3`` into a ``vec4`` gets
``w = 1`` (a colour's alpha, a point's w), a ``mat4`` into a ``mat3`` is its upper-left
block, a ``mat3`` into a ``mat4`` is embedded (GLSL's constructors). An input of the
canonical input's own type gets the bytes unchanged (the built-in shaders' case). The
binding table (:class:`Row`, :func:`binding_rows`) says for every active input what feeds
it; :func:`unfed` names those nothing feeds (they stay 0).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import moderngl
import numpy as np
from numpy.typing import NDArray

from .entry_points import gl_function

#: the products of canonical matrices a shader may take as one uniform (float64 on the CPU)
VP = "projectionMatrix·viewMatrix"
MVP = "projectionMatrix·viewMatrix·modelMatrix"
MV = "viewMatrix·modelMatrix"
PRODUCTS: dict[str, tuple[str, ...]] = {
    VP: ("projectionMatrix", "viewMatrix"),
    MVP: ("projectionMatrix", "viewMatrix", "modelMatrix"),
    MV: ("viewMatrix", "modelMatrix"),
}
#: written once when the program is built: an intensity scalar, a light's ambient factor
ONE = "constant 1"
ATTRIBUTES = ("position", "normal")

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

#: (scalar kind, columns, rows) of each canonical input, as the renderer packs it; the light
#: inputs are arrays (one element per light), every other one a single value
SOURCES: dict[str, tuple[str, int, int]] = {
    "modelMatrix": ("f", 4, 4), "viewMatrix": ("f", 4, 4), "projectionMatrix": ("f", 4, 4),
    VP: ("f", 4, 4), MVP: ("f", 4, 4), MV: ("f", 4, 4),
    "normalMatrix": ("f", 3, 3),
    "cameraPosition": ("f", 1, 3), "materialColor": ("f", 1, 3),
    "lightPosition": ("f", 1, 3), "lightColor": ("f", 1, 3), "lightAttenuation": ("f", 1, 3),
    "materialAmbient": ("f", 1, 1), "materialDiffuse": ("f", 1, 1),
    "materialSpecular": ("f", 1, 1), "materialShininess": ("f", 1, 1),
    "objectId": ("i", 1, 1), "lightCount": ("i", 1, 1), "specularModel": ("i", 1, 1),
    "unlitMaterial": ("i", 1, 1), "batchrenderBody": ("i", 1, 1),
    ONE: ("f", 1, 1),
}
LIGHT_INPUTS = ("lightPosition", "lightColor", "lightAttenuation")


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
    if srows == 1:
        return skind == "f" and dkind == "f"  # a strength into a vector; not a count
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


# ---- names ----------------------------------------------------------------------------------
_M, _V, _P, _N = "modelMatrix", "viewMatrix", "projectionMatrix", "normalMatrix"
_CAM, _LP, _LC, _LA = "cameraPosition", "lightPosition", "lightColor", "lightAttenuation"
_COL, _KA, _KD, _KS, _H = ("materialColor", "materialAmbient", "materialDiffuse",
                           "materialSpecular", "materialShininess")
_COUNT = "lightCount"


def _words(table: Mapping[tuple[str, ...], tuple[str, ...]]) -> dict[str, tuple[str, ...]]:
    return {w: inputs for words, inputs in table.items() for w in words}


#: normalised name → the inputs it may mean, the first its type can hold wins
NAMES: dict[str, tuple[str, ...]] = _words({
    ("model", "m", "world", "object", "obj", "transform", "xform", "modeltoworld",
     "objecttoworld", "modelworld", "objectworld"): (_M,),
    ("view", "v"): (_V, _CAM),
    ("worldtoview", "worldtocamera", "lookat", "camview"): (_V,),
    ("projection", "proj", "p", "project", "perspective", "persp", "viewtoclip",
     "cameratoclip", "projected"): (_P,),
    ("normal", "norm", "normals", "normalmodel", "normalworld", "nmatrix", "nmat"): (_N,),
    ("viewprojection", "viewproj", "vp", "projview", "projectionview", "pv", "viewperspective",
     "worldtoclip", "camera", "cam"): (VP, _CAM),
    ("mvp", "modelviewprojection", "modelviewproj", "pvm", "wvp", "worldviewprojection",
     "worldviewproj", "projviewmodel", "projectionviewmodel", "modeltoclip", "objecttoclip",
     "clip"): (MVP,),
    ("modelview", "mv", "worldview", "modeltoview", "modeltocamera"): (MV,),
    ("camerapos", "cameraposition", "campos", "camposition", "viewpos", "viewposition",
     "eye", "eyepos", "eyeposition", "viewer", "viewerpos", "viewerposition", "cameraeye",
     "cameraorigin", "camorigin", "cameraworld", "eyeworld", "vieweye"): (_CAM,),
    ("light", "lights", "lightpos", "lightposition", "lightpositions", "lightspos",
     "lightsposition", "lightspositions", "lightsarray", "lightarray", "lightposarray",
     "lightpositionarray", "pointlight", "pointlights", "lightsource", "lightsources",
     "lamp", "lamppos", "lampposition", "lightloc", "lightlocation", "lightworld"): (_LP,),
    ("lightcolor", "lightcolour", "lightcol", "lightcolors", "lightcolours", "lightscolor",
     "lightscolors", "lightrgb", "lampcolor", "lampcolour", "lightradiance"): (_LC,),
    ("lightattenuation", "attenuation", "lightatt", "att", "lightattenuations",
     "attenuations"): (_LA,),
    ("color", "colour", "col", "objectcolor", "objectcolour", "objcolor", "materialcolor",
     "materialcolour", "matcolor", "basecolor", "basecolour", "albedo", "surfacecolor",
     "surfacecolour", "modelcolor", "meshcolor", "objectalbedo"): (_COL,),
    ("ambient", "ambientstrength", "ka", "materialambient", "ambientcoefficient",
     "ambientcoeff", "ambientfactor", "ambientintensity", "ambientcolor", "ambientcolour",
     "ambientlight", "kambient", "ambientk", "matambient"): (_KA,),
    ("diffuse", "diffusestrength", "kd", "materialdiffuse", "diffusecoefficient",
     "diffusecoeff", "diffusefactor", "diffuseintensity", "kdiffuse", "matdiffuse"): (_KD,),
    ("specular", "specularstrength", "ks", "materialspecular", "specularcoefficient",
     "specularcoeff", "specularfactor", "specularintensity", "specstrength", "spec",
     "specularcolor", "specularcolour", "kspecular", "matspecular"): (_KS,),
    ("shininess", "shine", "shininessfactor", "materialshininess", "specularexponent",
     "specexponent", "exponent", "specularpower", "specpower", "ns", "gloss", "glossiness",
     "phongexponent", "shininessexponent", "specularshininess", "matshininess"): (_H,),
    ("objectid",): ("objectId",),
    ("lightcount", "lightscount", "numlights", "numlight", "nlights", "numberoflights",
     "lightnum", "lightsnum", "lightnumber", "nooflights", "numoflights", "countlights",
     "activelights", "lightsused", "numpointlights", "pointlightcount", "nrlights",
     "nroflights", "nrpointlights", "lightsnumber"): (_COUNT,),
    ("specularmodel",): ("specularModel",),
    ("unlitmaterial",): ("unlitMaterial",),
    ("batchrenderbody",): ("batchrenderBody",),
    ("lightintensity", "intensity", "lightstrength", "lightpower", "lightsintensity"): (_LC, ONE),
})
#: a member of a light (``u_Lights[1].Pos``, ``light.color``): normalised member name →
#: the inputs (and the component of that light's value) it may mean
LIGHT_MEMBERS: dict[str, tuple[tuple[str, int | None], ...]] = {
    w: options for words, options in (
        (("pos", "position", "location", "loc", "p", "worldpos", "positionworld",
          "worldposition", "lightpos", "lightposition", "origin", "center", "centre", "point"),
         ((_LP, None),)),
        (("color", "colour", "col", "c", "rgb", "lightcolor", "lightcolour", "radiance"),
         ((_LC, None),)),
        (("diffuse", "specular", "intensity", "power", "strength", "energy", "brightness"),
         ((_LC, None), (ONE, None))),
        (("ambient",), ((ONE, None),)),
        (("attenuation", "att", "atten", "falloff"), ((_LA, None),)),
        (("constant", "kc", "constantattenuation", "attconstant", "attenuationconstant",
          "const"), ((_LA, 0),)),
        (("linear", "kl", "linearattenuation", "attlinear", "attenuationlinear"),
         ((_LA, 1),)),
        (("quadratic", "kq", "quadraticattenuation", "attquadratic", "attenuationquadratic",
          "quad"), ((_LA, 2),)),
    ) for w in words
}
_SUFFIXES = ("matrix", "mat", "mtx", "transform", "xform")
_COUNT_ROLE = re.compile(
    r"^(?:(?:num|n|nr|no|nb|number|count|total|active|max)(?:of)?(?:point)?lights?"
    r"|(?:point)?lights?(?:count|num|number|n|nr|nb|amount|total|size|len|length|used"
    r"|active))$")
_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?")


def normalise(word: str, attribute: bool = False) -> str:
    """``u_ModelMatrix`` → ``modelmatrix``: the prefixes ``u_ m_ a_ in_ g_``, a camel-case
    ``u``/``m``/``a`` (also ``v`` and ``in`` for an attribute), case and underscores gone."""
    w, low = word, word.lower()
    for p in ("u_", "m_", "a_", "in_", "g_"):
        if low.startswith(p) and len(w) > len(p):
            w = w[len(p):]
            break
    else:
        if len(w) > 1 and w[0] in ("uvma" if attribute else "uma") and w[1].isupper():
            w = w[1:]
        elif attribute and len(w) > 2 and w.startswith("in") and w[2].isupper():
            w = w[2:]
    return w.replace("_", "").lower()


def _name_inputs(word: str) -> tuple[str, ...]:
    n = normalise(word)
    hit = NAMES.get(n)
    if hit is None:
        for s in _SUFFIXES:
            if n.endswith(s) and n[:-len(s)] in NAMES:
                return NAMES[n[:-len(s)]]
    return hit or ()


def _role_inputs(word: str) -> tuple[str, ...]:
    """What a name not in :data:`NAMES` may still mean, by the words in it."""
    n = normalise(word)
    if _COUNT_ROLE.match(n):
        return (_COUNT,)
    if "light" in n or "lamp" in n:
        if re.search(r"pos|loc|coord|world|place", n):
            return (_LP,)
        if re.search(r"col|rgb", n):
            return (_LC,)
        if "att" in n:
            return (_LA,)
        if re.search(r"intens|power|strength|energy|bright", n):
            return (_LC, ONE)
    if re.search(r"intens|brightness", n) and not re.search(r"amb|diff|spec", n):
        return (ONE,)
    if re.search(r"cam|eye|viewer", n) and not re.search(r"mat|proj|dir", n):
        return (_CAM,)
    return ()


# ---- binding ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Feed:
    """What feeds an input: ``source`` (a canonical input, a product, or :data:`ONE`),
    ``element`` of it (a light's index) and ``component`` of that (attenuation's c, l, q),
    by ``rule`` (``alias``, ``name``, ``role``, ``location``)."""

    source: str
    rule: str
    element: int | None = None
    component: int | None = None

    @property
    def label(self) -> str:
        s = self.source
        if self.element is not None:
            s += f"[{self.element}]"
        if self.component is not None:
            s += "." + "xyz"[self.component]
        return s

    @property
    def shape(self) -> tuple[str, int, int]:
        kind, cols, rows = SOURCES[self.source]
        return (kind, 1, 1) if self.component is not None else (kind, cols, rows)


@dataclass(frozen=True)
class Row:
    """One row of the binding table: an active input and what feeds it (``fed_by`` None:
    nothing, it stays 0; ``note`` says why, or how the value is converted)."""

    input: str
    kind: str
    type: str
    array: int
    block: str | None
    fed_by: str | None
    rule: str | None
    note: str = ""
    label: str = field(default="", compare=False)

    def as_dict(self) -> dict[str, Any]:
        return {"input": self.input, "kind": self.kind, "type": self.type, "array": self.array,
                "block": self.block, "fed_by": self.fed_by, "rule": self.rule,
                "note": self.note}

    @property
    def message(self) -> str:
        """For an unfed input: ``u_Foo (vec3) was left at 0: no input matches``."""
        return f"{self.label or self.input} was left at 0: {self.note or 'no input matches'}"


def _split(inp: ActiveInput) -> list[tuple[str, int | None]]:
    """``u_Lights[1].Pos`` → ``[("u_Lights", 1), ("Pos", None)]``."""
    return [(m.group(1), int(m.group(2)) if m.group(2) else None)
            for m in _PART.finditer(inp.name)]


def _a(noun: str) -> str:
    return ("an " if noun[:1] in "aeiou" else "a ") + noun


def _is_light(word: str) -> bool:
    n = normalise(word)
    return "light" in n or "lamp" in n


def _choose(inp: ActiveInput, rule: str, inputs: Iterable[str], element: int | None = None,
            component: int | None = None) -> tuple[Feed | None, str | None]:
    """The first of ``inputs`` the input's type can hold; else (None, why not)."""
    shape = inp.shape
    refused = None
    for source in inputs:
        feed = Feed(source, rule, element, component)
        if shape is not None and compatible(feed.shape, shape):
            return feed, None
        refused = refused or feed
    if refused is None:
        return None, None
    return None, (f"its name says {refused.label} ({_a(_shape_name(refused.shape))}), which "
                  f"{_a(inp.type)} cannot hold")


def feed_for(inp: ActiveInput, aliases: Mapping[str, Sequence[str]]) -> tuple[Feed | None, str]:
    """The feed of one uniform (or block member) by the rules of the module docstring, or
    (None, why not)."""
    parts = _split(inp)
    if inp.block is not None and len(parts) > 1 and parts[0][0] == inp.block:
        parts = parts[1:]  # "Block.member": GL's name for a member of an instance-named block
    if not parts:
        return None, "no input matches"
    leaf = parts[-1][0]
    why: str | None = None
    if len(parts) > 1 or (inp.block is not None and _is_light(inp.block)):
        base, index = parts[-2] if len(parts) > 1 else (inp.block or "", None)
        if _is_light(base):  # a member of a light: which property, of which light
            options = LIGHT_MEMBERS.get(normalise(leaf), ())
            shape = inp.shape
            for source, comp in options:
                element = (index or 0) if source in LIGHT_INPUTS else None
                member = Feed(source, "role", element, comp)
                if shape is not None and compatible(member.shape, shape):
                    return member, ""
            if options:
                return None, f"a light's {leaf}, which {_a(inp.type)} cannot hold"
            # not a property of a light: by its own name below (a "Lighting" block's view)
        if (re.search(r"cam|eye|viewer", normalise(base))
                and normalise(leaf) in ("pos", "position", "location", "eye", "origin")):
            camera, _ = _choose(inp, "role", (_CAM,))  # a camera struct's position
            if camera is not None:
                return camera, ""
    # a plain uniform, or a member of a struct or block that is not a light: by its own name
    alias = [c for c, names in aliases.items()
             if c not in ATTRIBUTES and c in SOURCES and leaf in names]
    for rule, inputs in (("alias", alias), ("name", _name_inputs(leaf)),
                         ("role", _role_inputs(leaf))):
        feed, no = _choose(inp, rule, inputs)
        if feed is not None:
            return feed, ""
        why = why or no
    return None, why or "no input matches"


def attribute_roles(attrs: Sequence[ActiveInput], aliases: Mapping[str, Sequence[str]]
                    ) -> tuple[str | None, str | None, dict[str, str]]:
    """``(position, normal, rule by attribute name)``: by the alias table's ``position`` and
    ``normal`` lists, then normalised names, then locations 0 and 1."""
    names = [a.name for a in attrs]
    rules: dict[str, str] = {}
    words = {"position": {"position", "pos", "vertex", "vertexposition", "vertexpos", "vert",
                          "vertpos", "p", "positions", "vertices", "point", "coord",
                          "coords", "xyz", "objectposition", "modelposition", "localposition"},
             "normal": {"normal", "norm", "nrm", "n", "normals", "vertexnormal", "vertnormal",
                        "objectnormal", "modelnormal", "localnormal", "nor"}}
    found: dict[str, str | None] = {}
    for role in ATTRIBUTES:
        taken = set(found.values())
        hit = next((n for n in aliases.get(role, ()) if n in names and n not in taken), None)
        rule = "alias"
        if hit is None:
            hit = next((n for n in names if n not in taken
                        and normalise(n, attribute=True) in words[role]), None)
            rule = "name"
        if hit is not None:
            rules[hit] = rule
        found[role] = hit
    by_loc = {a.location: a.name for a in attrs}
    pos, nrm = found["position"], found["normal"]
    if pos is None and by_loc.get(0) is not None and by_loc[0] != nrm:
        pos = by_loc[0]
        rules[pos] = "location"
    if nrm is None and by_loc.get(1) is not None and by_loc[1] != pos:
        nrm = by_loc[1]
        rules[nrm] = "location"
    return pos, nrm, rules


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
        if f.element is not None:
            elems = (elems[f.element: f.element + 1] if f.element < n_src
                     else np.zeros((1, self.src_size)))
        if f.component is not None:
            elems = elems[:, f.component: f.component + 1]
        _, scols, srows = self.src_shape
        count = min(len(elems), self.input.array)
        out = np.zeros((self.input.array, self.size))
        if count:
            out[:count] = _reshape(elems[:count], scols, srows, self.cols, self.rows)
        typed: NDArray[Any]
        if self.kind == "f":
            typed = out.astype(np.float32)
        elif self.kind == "b":
            typed = (out != 0).astype(np.int32)
        else:
            ints = np.rint(np.clip(out, -2.0**31, 2.0**31 - 1))
            typed = (np.maximum(ints, 0).astype(np.uint32) if self.kind == "u"
                     else ints.astype(np.int32))
        return typed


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


@dataclass
class Binding:
    """A program's binding: the table, the writers per source, the blocks' buffers, and the
    canonical inputs the program reads (directly, inside a product, or as a member)."""

    rows: tuple[Row, ...]
    writers: dict[str, tuple[Writer, ...]]
    blocks: tuple[BlockData, ...]
    reads: frozenset[str]
    attributes: tuple[str | None, str | None]
    #: canonical input → the whole uniform it feeds by name (the first; for checks)
    uniforms: dict[str, moderngl.Uniform]


def bind(ctx: moderngl.Context, glo: moderngl.Program,
         aliases: Mapping[str, Sequence[str]]) -> Binding:
    """Introspect ``glo`` and bind every active input (the context current)."""
    inputs, block_infos = introspect(glo)
    attrs = [a for a in inputs if a.kind == "attribute"]
    pos, nrm, attr_rules = attribute_roles(attrs, aliases)
    rows: list[Row] = []
    for a in attrs:
        role = "position" if a.name == pos else "normal" if a.name == nrm else None
        rows.append(Row(a.name, a.kind, a.type, a.array, None, role, attr_rules.get(a.name),
                        "" if role else "no vertex data matches", a.label))
    writers: dict[str, list[Writer]] = {}
    uniforms: dict[tuple[int, str], moderngl.Uniform] = {}
    blocks: list[BlockData] = []
    rule_rank = {"alias": 0, "name": 1, "role": 2}

    def add(inp: ActiveInput, uniform: moderngl.Uniform | None,
            block: BlockData | None) -> None:
        feed, why = feed_for(inp, aliases)
        if feed is None:
            rows.append(Row(inp.name, inp.kind, inp.type, inp.array, inp.block, None, None,
                            why, inp.label))
            return
        shape = inp.shape
        assert shape is not None
        w = Writer(inp, feed, uniform, block)
        writers.setdefault(feed.source, []).append(w)
        rows.append(Row(inp.name, inp.kind, inp.type, inp.array, inp.block, feed.label,
                        feed.rule, _conversion_note(feed.shape, shape), inp.label))
        if (uniform is not None and feed.element is None and feed.component is None
                and feed.source in SOURCES and feed.source not in PRODUCTS
                and feed.source != ONE):
            key = (rule_rank[feed.rule], feed.source)
            uniforms.setdefault(key, uniform)

    for inp in inputs:
        if inp.kind == "uniform":
            u = glo[inp.name] if inp.name in glo else glo[inp.name + "[0]"]
            assert isinstance(u, moderngl.Uniform)
            add(inp, u, None)
    for k, info in enumerate(block_infos):
        if not info.known:
            rows.append(Row(info.name, "uniform block", "block", 1, info.name, None, None,
                            "its members could not be read from the driver",
                            f"uniform block {info.name}"))
            continue
        data = BlockData(ctx, glo, info, k)
        blocks.append(data)
        for member in info.members:
            add(member, None, data)
    for w in writers.pop(ONE, []):
        w.write(np.float32(1.0).tobytes())
    reads = {s for s in writers for s in (PRODUCTS.get(s) or (s,))}
    reads |= {r for r in ("position", "normal") if (pos, nrm)[ATTRIBUTES.index(r)]}
    by_source: dict[str, moderngl.Uniform] = {}
    for (_, source), u in sorted(uniforms.items(), key=lambda kv: kv[0][0]):
        by_source.setdefault(source, u)
    return Binding(tuple(rows), {k: tuple(v) for k, v in writers.items()}, tuple(blocks),
                   frozenset(reads), (pos, nrm), by_source)


# ---- for the grader -----------------------------------------------------------------------
class HasBinding(Protocol):
    @property
    def binding(self) -> Sequence[Row]: ...


def binding_rows(program: HasBinding) -> list[dict[str, Any]]:
    """The binding table as JSON-ready rows: ``input``, ``kind`` (attribute, uniform, block
    member), GLSL ``type``, ``array`` size, ``block``, ``fed_by`` (a canonical input, a
    product such as ``projectionMatrix·viewMatrix``, ``constant 1``, or None), ``rule``
    (alias, name, role, location) and ``note`` (a conversion, or why it is unfed)."""
    return [r.as_dict() for r in program.binding]


def unfed(program: HasBinding) -> list[str]:
    """One message per active input nothing feeds:
    ``u_Foo (vec3) was left at 0: no input matches``."""
    return [r.message for r in program.binding if r.fed_by is None]


__all__ = ["MV", "MVP", "ONE", "VP", "ActiveInput", "Binding", "Feed", "Row",
           "bind", "binding_rows", "compatible", "feed_for", "introspect", "normalise",
           "unfed"]
