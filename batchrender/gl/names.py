"""The canonical inputs a program may be fed (:data:`SOURCES`, with the renderer's packing),
what feeds one (:class:`Feed`), and the words students use for each (:data:`NAMES`,
:data:`LIGHT_MEMBERS`, :func:`normalise`): the name rules of :mod:`.binding`."""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass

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
#: ``fed_by`` of an attribute beyond position and normal, and of a uniform left as linked
EXTRA_ATTRIBUTE = "constant (0, 0, 0, 1)"
INITIALIZER = "its GLSL initializer"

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
#: a light the scene does not have, as an app switches it off: no colour, attenuation
#: (1, 0, 0) — not (0, 0, 0), whose 1/0 would make the black light's term NaN
PADDING: dict[str, tuple[float, ...]] = {"lightAttenuation": (1.0, 0.0, 0.0)}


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
     "objecttoworld", "modelworld", "objectworld", "transformation", "modeltransformation",
     "objecttransformation", "worldtransformation"): (_M,),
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
     "ambientlight", "kambient", "ambientk", "matambient", "ra", "rambient",
     "ambientreflectance", "ambientreflection"): (_KA,),
    ("diffuse", "diffusestrength", "kd", "materialdiffuse", "diffusecoefficient",
     "diffusecoeff", "diffusefactor", "diffuseintensity", "kdiffuse", "matdiffuse", "rd",
     "rdiffuse", "diffusereflectance", "diffusereflection"): (_KD,),
    ("specular", "specularstrength", "ks", "materialspecular", "specularcoefficient",
     "specularcoeff", "specularfactor", "specularintensity", "specstrength", "spec",
     "specularcolor", "specularcolour", "kspecular", "matspecular", "rs", "rspecular",
     "specularreflectance", "specularreflection"): (_KS,),
    ("shininess", "shine", "shininessfactor", "materialshininess", "specularexponent",
     "specexponent", "exponent", "specularpower", "specpower", "ns", "gloss", "glossiness",
     "phongexponent", "shininessexponent", "specularshininess", "matshininess", "h",
     "specularsize"): (_H,),
    ("objectid",): ("objectId",),
    ("lightcount", "lightscount", "numlights", "numlight", "nlights", "numberoflights",
     "lightnum", "lightsnum", "lightnumber", "nooflights", "numoflights", "countlights",
     "activelights", "lightsused", "numpointlights", "pointlightcount", "nrlights",
     "nroflights", "nrpointlights", "lightsnumber", "nol", "lightsarraysize",
     "lightarraysize", "lightssize", "numberlights"): (_COUNT,),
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
          "worldposition", "lightpos", "lightposition", "origin", "center", "centre", "point",
          "worldspacepos", "worldspaceposition", "poswor", "posworld", "wspos", "wsposition"),
         ((_LP, None),)),
        (("color", "colour", "col", "c", "rgb", "lightcolor", "lightcolour", "radiance"),
         ((_LC, None),)),
        (("diffuse", "specular", "intensity", "power", "strength", "energy", "brightness"),
         ((_LC, None), (ONE, None))),
        # a light's own ambient (lights[0].ambient · objectColor): the material's ambient
        (("ambient", "ambientstrength", "ambientintensity", "ambientcolor", "ambientcolour"),
         ((_KA, None), (ONE, None))),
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


def _light_member(word: str) -> tuple[tuple[str, int | None], ...]:
    """A light's member whose name is not in :data:`LIGHT_MEMBERS`, by the words in it
    (``worldSpacePos``, ``posWorld``, ``diffuseColour``)."""
    n = normalise(word)
    if re.search(r"pos|loc|coord|place", n):
        return ((_LP, None),)
    if re.search(r"col|rgb", n):
        return ((_LC, None),)
    if "att" in n:
        return ((_LA, None),)
    return ()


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
