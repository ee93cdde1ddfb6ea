"""Validated scene → resolved scene: meshes loaded, world matrices composed, programs named.

The object tree is a composite: :func:`_walk` passes a node's parent's world matrix
down once (``world = parent @ own``), so every :class:`DrawItem` carries its final float64
world and normal matrices. A resolved scene is immutable and holds no GL handles; the
renderer maps its :class:`~batchrender.meshes.MeshData` and
:class:`~batchrender.glsl.ProgramSpec` keys to per-context resources.
"""

from __future__ import annotations

import hashlib
import weakref
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from . import transforms as tf
from .errors import Issue, SceneError
from .glsl import EXACT_SPHERE, ProgramSpec, shader_dir
from .meshes import (
    MAX_DRAWN_TRIANGLES,
    MAX_SCENE_VERTEX_BYTES,
    VERTEX_BYTES,
    MeshData,
    MeshError,
    MeshLibrary,
    builtin_triangles,
)
from .sandbox import UnsafePath, resolve_inside
from .scene import (
    MAX_LIGHTS,
    BuiltinMesh,
    CustomShader,
    Material,
    MatrixStep,
    Node,
    Rotate,
    Scale,
    Scene,
    Step,
    Translate,
)

SPECULAR = {"lambert": 0, "phong": 1, "blinn": 2}
#: the all-effects program: every effect chosen at run time (see material_program)
ALL_EFFECTS = (("ALL_EFFECTS", 1), ("LIGHTS", MAX_LIGHTS), ("ATTENUATION", 1), ("SPECULAR", 3))


@dataclass(frozen=True, eq=False)
class DrawItem:
    """One object with geometry, ready to draw. ``index`` is its pre-order node index."""

    index: int
    name: str
    path: str  #: JSON path of the node, for messages
    mesh: MeshData
    material_name: str
    material: Material
    program: ProgramSpec
    world: tf.Mat4  #: (4, 4) float64 object → world
    normal: tf.Mat3  #: (3, 3) float64 transpose(inverse(mat3(world)))

    @property
    def mirrored(self) -> bool:
        return bool(np.linalg.det(self.world[:3, :3]) < 0.0)


@dataclass(frozen=True)
class Effects:
    """The effects a scene calls for; they select the program variants (docs/lighting.md)."""

    lights: int
    attenuation: bool
    specular: tuple[str, ...]  #: specular models in use, e.g. ("phong",)
    per_vertex: bool
    custom_shaders: bool
    shaders: tuple[str, ...] = ()  #: built-in shading models drawn, e.g. ("constant", "phong")
    all_effects: bool = False  #: every built-in material uses the all-effects program

    def as_dict(self) -> dict[str, object]:
        return {"lights": self.lights, "attenuation": self.attenuation,
                "specular": list(self.specular), "per_vertex": self.per_vertex,
                "custom_shaders": self.custom_shaders, "shaders": list(self.shaders),
                "all_effects": self.all_effects}


@dataclass(frozen=True, eq=False)
class ResolvedScene:
    name: str  #: output folder name (file stem)
    file: str
    base_dir: Path
    scene: Scene
    items: tuple[DrawItem, ...]
    node_names: tuple[str, ...]  #: every node, pre-order (groups too)
    view: tf.Mat4  #: (4, 4) float64 world → view
    effects: Effects
    notes: tuple[str, ...]  #: warnings and repairs worth reporting

    @property
    def programs(self) -> tuple[ProgramSpec, ...]:
        return tuple(dict.fromkeys(i.program for i in self.items))

    @cached_property
    def digest(self) -> str:
        """The version of what the resolution check measures — the camera, the precision
        mode, every drawn node's name, world matrix and mesh positions — as 16 hex digits:
        frames of one scene are compared only when their versions agree."""
        h = hashlib.blake2b(digest_size=8)
        h.update(self.scene.camera.model_dump_json().encode())
        h.update(self.scene.render.precision.encode())
        for it in self.items:
            h.update(f"\0{it.index}\0{it.name}\0".encode())
            h.update(np.ascontiguousarray(it.world, np.float64).tobytes())
            h.update(_positions_digest(it.mesh))
        return h.hexdigest()


_MESH_DIGESTS: weakref.WeakKeyDictionary[MeshData, bytes] = weakref.WeakKeyDictionary()


def _positions_digest(mesh: MeshData) -> bytes:
    """A mesh's vertex positions hashed once per mesh (meshes are shared across scenes)."""
    hit = _MESH_DIGESTS.get(mesh)
    if hit is None:
        hit = _MESH_DIGESTS[mesh] = hashlib.blake2b(
            np.ascontiguousarray(mesh.vertices[:, :3]).tobytes(), digest_size=16).digest()
    return hit


class ShaderFileError(UnsafePath):
    """A custom shader's file that cannot be used: which stage (its key in the material's
    ``shader``) and why, the file named."""

    def __init__(self, stage: str, message: str) -> None:
        super().__init__(message)
        self.stage = stage


def material_program(scene: Scene, material: Material, base_dir: Path,
                     all_effects: bool = False) -> ProgramSpec:
    """The program a material needs, with only the effects this scene uses switched on.

    ``all_effects``: instead, the one program that does everything at run time — up to
    MAX_LIGHTS lights (``lightCount``), attenuation always evaluated, the specular model
    (none, phong, blinn: ``specularModel``) and constant (``unlitMaterial``) chosen per
    draw; only the shading frequency stays compiled in. The same image, for measuring what
    the minimal variants save (bench/effects.py). Custom shaders are never replaced.
    """
    sh = material.shader
    if isinstance(sh, CustomShader):
        files = []
        for stage, rel in (("vertex", sh.vertex), ("fragment", sh.fragment)):
            try:
                files.append(resolve_inside(base_dir, rel))
            except UnsafePath as e:  # which stage and which file
                raise ShaderFileError(stage, f"{rel!r}: {e}") from None
        return ProgramSpec(files[0], files[1], (), base_dir.resolve())
    d = shader_dir()
    if all_effects:
        return ProgramSpec(d / "lit.vert", d / "lit.frag",
                           (*ALL_EFFECTS, ("PER_VERTEX", int(material.shading == "vertex"))), d)
    if sh == "constant":
        return ProgramSpec(d / "constant.vert", d / "constant.frag", (), d)
    defines = (
        ("LIGHTS", len(scene.lights)),
        ("ATTENUATION", int(any(li.attenuated for li in scene.lights))),
        ("SPECULAR", SPECULAR[sh]),
        ("PER_VERTEX", int(material.shading == "vertex")),
    )
    return ProgramSpec(d / "lit.vert", d / "lit.frag", defines, d)


def exact_sphere_program(scene: Scene, material: Material,
                         all_effects: bool = False) -> ProgramSpec:
    """The program of a built-in material drawn on an analytic sphere (``{"builtin":
    "sphere", "exact": true}``): shaders/sphere_exact.vert + sphere_exact.frag with the
    effects :func:`material_program` would switch on, always per fragment (a material with
    ``shading: "vertex"`` or a custom shader is refused on it: :func:`_exact_sphere_refusal`);
    constant: the colour only."""
    d = shader_dir()
    vert, frag = (d / f for f in EXACT_SPHERE)
    # the per-sample outline only where MSAA is asked for (it costs even when unused)
    msaa = (("MSAA", 1),) if scene.render.msaa > 1 else ()
    if all_effects:
        return ProgramSpec(vert, frag, (*ALL_EFFECTS, *msaa), d)
    if material.shader == "constant":
        return ProgramSpec(vert, frag, (("CONSTANT", 1), *msaa), d)
    defines = (
        ("LIGHTS", len(scene.lights)),
        ("ATTENUATION", int(any(li.attenuated for li in scene.lights))),
        ("SPECULAR", SPECULAR[str(material.shader)]),
        *msaa,
    )
    return ProgramSpec(vert, frag, defines, d)


def _exact_sphere_refusal(mesh: str, name: str, material: Material) -> str | None:
    """Why ``material`` cannot draw the analytic sphere ``mesh``, or None: it draws with
    batchrender's own shader (the surface is found per fragment), so a custom shader would
    only see the bound, and ``shading: "vertex"`` has no vertices on the surface to light."""
    what = f"the analytic sphere (meshes.{mesh}: exact true) draws with batchrender's own shader"
    if isinstance(material.shader, CustomShader):
        return (f"materials.{name} has a custom shader; {what}, so it takes a built-in one "
                "(constant, lambert, phong, blinn) — or use a tessellated sphere")
    if material.shading == "vertex":
        return (f"materials.{name} has shading \"vertex\"; {what}, lit per fragment (it has "
                "no vertices on the surface) — use shading \"fragment\" or a tessellated sphere")
    return None


def step_matrix(step: Step) -> tf.Mat4:
    if isinstance(step, Translate):
        return tf.translate(step.translate)
    if isinstance(step, Rotate):
        return tf.rotate(step.rotate.angle, step.rotate.axis)
    if isinstance(step, Scale):
        return tf.scale(step.scale)
    assert isinstance(step, MatrixStep)
    return np.array(step.matrix, dtype=np.float64)


def local_matrix(node: Node) -> tf.Mat4:
    """The node's own transform: ``step1 @ step2 @ ...`` (the last step acts first)."""
    return tf.compose([step_matrix(s) for s in node.transform])


def resolve(scene: Scene, file: Path, meshes: MeshLibrary,
            name: str | None = None, *, all_effects: bool = False) -> ResolvedScene:
    """Load meshes (through the shared library), compose matrices, choose programs
    (``all_effects``: the all-effects program for every built-in material, see
    :func:`material_program`).

    Every failure is a :class:`SceneError` naming the file and the JSON path.
    """
    base = file.parent
    issues: list[Issue] = []
    notes: list[str] = []
    loaded: dict[str, MeshData] = {}
    held: dict[str, int] = {}  # distinct meshes' triangles, by key
    for key, spec in scene.meshes.items():
        try:
            if isinstance(spec, BuiltinMesh):  # its size is known before it is made
                over = _too_many_vertices(sum(held.values()) + builtin_triangles(spec))
                if over:
                    issues.append(Issue(f"meshes.{key}", over))
                    break
                loaded[key] = meshes.get(spec)
            else:
                loaded[key] = meshes.get(spec, resolve_inside(base, spec.file))
            held[loaded[key].key] = loaded[key].triangles
            over = _too_many_vertices(sum(held.values()))
            if over:
                issues.append(Issue(f"meshes.{key}", over))
                break
            notes += [f"meshes.{key}: {n}" for n in loaded[key].notes]
        except UnsafePath as e:
            issues.append(Issue(f"meshes.{key}.file", f"{spec.file!r}: {e}"))  # type: ignore[union-attr]
        except (MeshError, OSError) as e:
            issues.append(Issue(f"meshes.{key}", str(e)))
    programs: dict[str, ProgramSpec] = {}
    for key, mat in scene.materials.items():
        try:
            programs[key] = material_program(scene, mat, base, all_effects)
        except ShaderFileError as e:
            issues.append(Issue(f"materials.{key}.shader.{e.stage}", str(e)))
    try:
        view, fallback = tf.look_at(scene.camera.eye, scene.camera.target, scene.camera.up)
    except ValueError as e:
        raise SceneError(str(file), [Issue("camera", str(e))]) from None
    if fallback:
        notes.append("camera.up is parallel to the view direction: used the world axis least "
                     "aligned with it instead")
    if issues:
        raise SceneError(str(file), issues)

    items: list[DrawItem] = []
    names: list[str] = []
    drawn = 0
    for path, node, world in _walk(scene, issues):
        index = len(names)
        names.append(node.name or path)
        if node.mesh is None or node.mesh not in loaded:
            continue
        drawn += loaded[node.mesh].triangles * len(scene.render.sizes)
        if drawn > MAX_DRAWN_TRIANGLES:
            issues.append(Issue(path, f"the scene draws more than {MAX_DRAWN_TRIANGLES} "
                                f"triangles over render.sizes ({drawn} with {len(items) + 1} "
                                f"objects at {len(scene.render.sizes)} sizes); at most "
                                f"{MAX_DRAWN_TRIANGLES}"))
            break
        assert node.material is not None
        mat = scene.materials[node.material]
        program = programs[node.material]
        spec = scene.meshes[node.mesh]
        if isinstance(spec, BuiltinMesh) and spec.exact:
            refusal = _exact_sphere_refusal(node.mesh, node.material, mat)
            if refusal:
                issues.append(Issue(f"{path}.material", refusal))
                continue
            program = exact_sphere_program(scene, mat, all_effects)
        items.append(DrawItem(index, names[-1], path, loaded[node.mesh], node.material,
                              mat, program, world, tf.normal_matrix(world)))
    if issues:
        raise SceneError(str(file), issues)
    specular = tuple(sorted({str(i.material.shader) for i in items
                             if i.material.shader in ("phong", "blinn")}))
    effects = Effects(
        lights=len(scene.lights),
        attenuation=any(li.attenuated for li in scene.lights),
        specular=specular,
        per_vertex=any(i.material.shading == "vertex" for i in items),
        custom_shaders=any(isinstance(i.material.shader, CustomShader) for i in items),
        shaders=tuple(sorted({i.material.shader for i in items
                              if isinstance(i.material.shader, str)})),
        all_effects=all_effects,
    )
    return ResolvedScene(name or file.stem, str(file), base, scene, tuple(items), tuple(names),
                         view, effects, tuple(notes))


def _too_many_vertices(triangles: int) -> str | None:
    """Why a scene whose distinct meshes hold ``triangles`` passes the limit, or None."""
    need = triangles * 3 * VERTEX_BYTES
    if need <= MAX_SCENE_VERTEX_BYTES:
        return None
    return (f"the scene's meshes together hold more than {MAX_SCENE_VERTEX_BYTES} bytes of "
            f"vertices ({triangles} triangles, {3 * VERTEX_BYTES} bytes each); at most "
            f"{MAX_SCENE_VERTEX_BYTES}")


def _walk(scene: Scene, issues: list[Issue]) -> Iterator[tuple[str, Node, tf.Mat4]]:
    """Pre-order ``(path, node, world)``; each node composes its parent's matrix once."""
    stack = [(f"objects[{i}]", n, tf.identity())
             for i, n in reversed(list(enumerate(scene.objects)))]
    while stack:
        path, node, parent = stack.pop()
        world = parent @ local_matrix(node)
        if not tf.fits_float32(world):
            issues.append(Issue(f"{path}.transform", "the world matrix overflows (entries "
                                "beyond float32's ±3.4e38, which the GPU uses)"))
            continue
        if tf.degeneracy(world[:3, :3]) < tf.DEGENERACY_TOL:
            issues.append(Issue(f"{path}.transform",
                                "the world matrix is singular (flattens the object to nothing)"))
            continue
        yield path, node, world
        stack.extend((f"{path}.children[{i}]", c, world)
                     for i, c in reversed(list(enumerate(node.children))))
