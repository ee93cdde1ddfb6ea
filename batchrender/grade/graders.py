"""The graders: one submission on one :class:`~batchrender.gl.resources.Gpu` (in its worker
process).

:func:`preflight` turns the folder into a :class:`Submission` — the scene validated and
resolved under the sandbox and the rubric's limits, every body's role, every program
compiled — or into submission-level findings. Then one function per check kind grades one
rubric item: :func:`grade_match`, :func:`grade_leak`, :func:`grade_scene_shaders`,
:func:`grade_deform`. Every message names files relative to the submission's folder.

Roles: a material's role is its built-in shader's name, or for the student's own GLSL the
role the fragment file's name gives, else the vertex file's, else the material's name
(:func:`batchrender.grade.files.role_of`: the rubric's words and the spellings students
use, then the words that describe a role). A folder without the rubric's scene file is
graded in the rubric's own scene, its files paired by role (:mod:`batchrender.grade.files`).
"""

from __future__ import annotations

import contextlib
import json
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import BatchrenderError, SceneError, ShaderError
from ..frame_check import BodyMeasure, FrameChecker
from ..gl.binding import binding_rows
from ..gl.programs import Program
from ..gl.resources import Gpu
from ..glsl import CompileError, ProgramSpec
from ..meshes import MeshLibrary
from ..records import Failure
from ..render import SceneRenderer
from ..resolution_check import evaluate
from ..resolve import ResolvedScene, resolve
from ..sandbox import UnsafePath, resolve_inside
from ..scene import (
    MAX_FILE_BYTES,
    BuiltinMesh,
    CustomShader,
    FileMesh,
    Material,
    Scene,
    parse_scene,
    validate_scene,
)
from ..sizes import parse_size, size_key
from . import experiment, files, fit, probes
from .results import Finding, ItemResult, one_line
from .rubric import (
    ATTRIBUTE_INPUTS,
    DeformItem,
    LeakItem,
    MatchItem,
    MaterialVariant,
    Rubric,
    SceneShadersItem,
)

#: what :class:`~batchrender.sandbox.UnsafePath` says when a path would leave the folder
_ESCAPES = ("must stay inside", "leads outside", "not absolute")
THUMBNAIL_SIDE = 240
MAX_LISTED = 5  #: findings said for one list of a scene's problems
MAX_EVIDENCE = 100  #: of the rest, kept in the last one's evidence
EVIDENCE_HEIGHT = 240  #: frames of every size at one height: a body keeps its size
PRESENT = 0.02  #: a fitted coefficient above this: the term is there
STRAY_PIXELS = 50  #: pixels of a highlight the model cannot place, beyond which it is one
#: a shader that reads the colour: its fitted diffuse differs between channels by at most
#: this fraction of its largest (a strength times the colour)
DIFFUSE_SPREAD = 0.1
RIM_COVERAGE = 0.02  #: the rim render is judged where the body covers what the reference's does
SCALE_CHANGE = 2.0  #: a fitted highlight's strength or shininess changing by this factor


def is_escape(message: str) -> bool:
    return any(e in message for e in _ESCAPES)


@dataclass
class Body:
    """One drawn object of the student's scene and the shader it uses."""

    index: int
    name: str
    material: str
    role: str | None
    own: bool  #: the student's own GLSL files (not a built-in shader name)
    spec: ProgramSpec
    vertex: str | None = None  #: relative to the scene's folder
    fragment: str | None = None

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "material": self.material, "role": self.role,
                "own_shader": self.own, "vertex": self.vertex, "fragment": self.fragment}


@dataclass
class Submission:
    root: Path  #: the submission folder, resolved
    scene_file: str  #: relative to root
    resolved: ResolvedScene
    bodies: list[Body]
    programs: dict[ProgramSpec, Program] = field(default_factory=dict)
    broken: dict[ProgramSpec, str] = field(default_factory=dict)  #: spec → compile error
    #: spec → what failed to compile, e.g. "the vertex shader lit.vert" (see compile_failure)
    failed: dict[ProgramSpec, str] = field(default_factory=dict)

    @property
    def base(self) -> Path:
        return self.resolved.base_dir.resolve()

    def compile_failure(self, spec: ProgramSpec) -> str:
        """Which stage and file of ``spec`` did not compile, as a sentence:
        "the vertex shader lit.vert does not compile"."""
        return self.failed.get(spec, "the program does not compile")


class Context:
    """What the graders share in one worker: the rubric, the Gpu, meshes, cached references."""

    def __init__(self, rubric: Rubric, gpu: Gpu, meshes: MeshLibrary, root: Path) -> None:
        self.rubric, self.gpu, self.meshes, self.root = rubric, gpu, meshes, root
        self._references: dict[str, probes.Shot] = {}
        self._bases: dict[str, probes.Bases] = {}
        #: program → what the experiment decided for its open inputs (None: none open)
        self.settled: dict[ProgramSpec, experiment.Outcome | None] = {}

    def text(self, message: str) -> str:
        """A message with the submission's folder removed (files relative to it), whether
        the folder was given relative or absolute: its resolved, absolute and given forms,
        longest first, each only where a whole path starts (not inside a longer one), so the
        same message comes out of every run from every working directory."""
        forms = {str(p) for p in (self.root.resolve(), self.root.absolute(), self.root)}
        for prefix in sorted(forms - {".", ""}, key=lambda f: (-len(f), f)):
            message = re.sub(r"(?<![\w./-])" + re.escape(prefix) + r"(?:/|(?![\w.-]))",
                             lambda m: "" if m.group(0).endswith("/") else ".", message)
        return message

    def bases(self, probe: str, shader: str, size: str, uniform: bool = False) -> probes.Bases:
        """The reference's per-term float images of a probe (:mod:`.fit`; ``uniform``: of
        its uniform-scale variant), made once."""
        key = json.dumps(["bases", probe, shader, size, uniform])
        hit = self._bases.get(key)
        if hit is None:
            hit = self._bases[key] = probes.bases(self.gpu, self.meshes, self.rubric, probe,
                                                  shader, self.root, size, uniform)
        return hit

    def reference(self, probe: str, shader: str, variant: MaterialVariant, size: str,
                  uniform: bool = False, behind: bool = False) -> probes.Shot:
        """The reference shader's render of a probe (``uniform``: its
        :func:`~batchrender.grade.probes.uniform_scales` variant; ``behind``: with the
        light behind the body, :func:`~batchrender.grade.probes.light_behind`), once."""
        key = json.dumps([probe, shader, variant.overrides(), size, uniform, behind],
                         sort_keys=True)
        hit = self._references.get(key)
        if hit is None:
            data = probes.probe_dict(self.rubric, probe, shader, variant)
            data = (probes.uniform_scales(data) or data) if uniform else data
            data = probes.light_behind(data) if behind else data
            hit = self._references[key] = probes.render_probe(self.gpu, self.meshes, data,
                                                              self.root, size)
        return hit


# ---- the submission ---------------------------------------------------------------------------
def material_role(name: str, material: Material, rubric: Rubric) -> tuple[str | None, bool]:
    """``(role, own)`` of a material (see the module docstring)."""
    sh = material.shader
    if not isinstance(sh, CustomShader):
        return str(sh), False
    return files.role_of([Path(sh.fragment).stem, Path(sh.vertex).stem, name], rubric), True


def _unsafe_paths(raw: Any, base: Path, scene_rel: str) -> list[Finding]:
    """Every path in the raw scene JSON that would leave the folder, before anything loads."""
    out: list[Finding] = []
    if not isinstance(raw, dict):
        return out
    places: list[tuple[str, Any]] = []
    for key, spec in (raw.get("meshes") or {}).items() if isinstance(raw.get("meshes"),
                                                                      dict) else ():
        if isinstance(spec, dict) and "file" in spec:
            places.append((f"meshes.{key}.file", spec["file"]))
    for key, mat in (raw.get("materials") or {}).items() if isinstance(raw.get("materials"),
                                                                        dict) else ():
        sh = mat.get("shader") if isinstance(mat, dict) else None
        if isinstance(sh, dict):
            places += [(f"materials.{key}.shader.{k}", sh[k]) for k in ("vertex", "fragment")
                       if k in sh]
    for where, value in places:
        if not isinstance(value, str):
            continue
        try:
            resolve_inside(base, value)
        except UnsafePath as e:
            if is_escape(str(e)):
                out.append(Finding("unsafe_path", None,
                                   f"{scene_rel}: {where}: {value!r} {e}; the submission may "
                                   "read only inside its own folder",
                                   {"file": scene_rel, "path": where, "value": value}))
    return out


def _builtin_triangles(spec: BuiltinMesh) -> int:
    if spec.builtin == "sphere":
        return 2 * spec.segments * (spec.bands - 1)
    return 2 if spec.builtin == "plane" else 12


def preflight(ctx: Context, folder: Path) -> tuple[Submission | None, list[Finding]]:
    """Load the student's scene inside the sandbox and the limits; compile its programs.
    A folder without the rubric's scene file: its shaders paired by role and graded in the
    rubric's own scene (:func:`_without_scene`)."""
    rubric = ctx.rubric
    rel = rubric.submission.scene
    if folder.is_symlink():
        return None, [Finding("unsafe_path", None, "the submission folder is a link; "
                              "grade the folder it points to instead")]
    root = folder.resolve()
    try:
        scene_path = resolve_inside(root, rel)
    except UnsafePath as e:
        if is_escape(str(e)):
            return None, [Finding("unsafe_path", None, f"{rel}: {e}", {"file": rel})]
        if str(e) != "no such file":  # something is there (a FIFO, a folder): not graded
            return None, [Finding("scene_error", None, f"{rel}: {e}" + (
                " (a FIFO, device or folder cannot be a scene)" if str(e) ==
                "not a regular file" else ""), {"file": rel})]
        return _without_scene(ctx, root, f"{rel}: {e}")
    try:
        if scene_path.stat().st_size > MAX_FILE_BYTES:
            return None, [Finding("scene_error", None, f"{rel}: larger than {MAX_FILE_BYTES} "
                                  "bytes")]
        text = scene_path.read_bytes()
    except OSError as e:
        return None, [Finding("scene_error", None, f"{rel}: cannot read: {e.strerror}")]
    try:
        raw = json.loads(text)
    except (ValueError, RecursionError):
        raw = None  # parse_scene below says what is wrong, with line and column
    base = scene_path.parent
    scene_rel = ctx.text(str(scene_path))
    unsafe = _unsafe_paths(raw, base, scene_rel)
    if unsafe:
        return None, unsafe
    try:
        scene = parse_scene(text, scene_rel)
    except SceneError as e:
        return None, scene_findings(ctx, e, scene_rel)
    return _load(ctx, root, scene, scene_path, scene_rel)


def one_per_line(code: str, lines: Sequence[str], file: str, evidence: dict[str, Any]
                 ) -> list[Finding]:
    """One finding per line of a list of independent problems (each a whole message naming
    ``file``), the first :data:`MAX_LISTED`; past them one more finding says how many more,
    with the first :data:`MAX_EVIDENCE` of the rest in its evidence (the page shows one line
    each)."""
    if len(lines) <= MAX_LISTED:
        return [Finding(code, None, line, dict(evidence)) for line in lines]
    shown, rest = lines[:MAX_LISTED - 1], lines[MAX_LISTED - 1:]
    return [*(Finding(code, None, line, dict(evidence)) for line in shown),
            Finding(code, None, f"{file}: {len(rest)} more problems (the first "
                    f"{min(len(rest), MAX_EVIDENCE)} listed in this finding's evidence)",
                    {**evidence, "more": len(rest), "problems": list(rest[:MAX_EVIDENCE])})]


def scene_findings(ctx: Context, e: SceneError, scene_rel: str, drop: Sequence[str] = ()
                   ) -> list[Finding]:
    """A scene's problems as ``scene_error`` findings, one line each (:func:`one_per_line`);
    ``drop``: JSON paths already said in a finding of their own."""
    lines = [ctx.text(" ".join(f"{e.file}: {i}".split("\n"))) for i in e.issues
             if i.path not in drop]
    return one_per_line("scene_error", lines, scene_rel, {"file": scene_rel})


def _shader_files(scene: Scene, base: Path, scene_rel: str) -> tuple[list[Finding], list[str]]:
    """The custom shaders' files that cannot be read (none there, a FIFO, a folder): one
    ``scene_error`` per file naming it and every JSON path that uses it; and the materials'
    shader paths said (``resolve`` would say them again without the file's name)."""
    where: dict[tuple[str, str], list[str]] = {}
    for key, mat in scene.materials.items():
        sh = mat.shader
        if not isinstance(sh, CustomShader):
            continue
        for stage in ("vertex", "fragment"):
            value = getattr(sh, stage)
            try:
                resolve_inside(base, value)
            except UnsafePath as e:
                where.setdefault((value, str(e)), []).append(f"materials.{key}.shader.{stage}")
    out = []
    for (value, why), paths in where.items():
        if why == "not a regular file":
            why += " (a FIFO, device or folder cannot be a shader)"
        code = "unsafe_path" if is_escape(why) else "scene_error"
        also = f" (also {', '.join(paths[1:])})" if len(paths) > 1 else ""
        out.append(Finding(code, None, f"{scene_rel}: {paths[0]}: {value}: {why}{also}",
                           {"file": scene_rel, "shader": value, "paths": paths}))
    said = sorted({p for paths in where.values() for p in paths})  # as resolve names them
    return out, said


def _load(ctx: Context, root: Path, scene: Scene, scene_path: Path, scene_rel: str,
          roles: dict[str, str] | None = None, findings: Sequence[Finding] = ()
          ) -> tuple[Submission | None, list[Finding]]:
    """A validated scene → its :class:`Submission` (limits, resolve, roles, programs).
    ``roles``: material → role, where the grader paired the files (no role from names)."""
    rubric, out = ctx.rubric, list(findings)
    limit = _limits(ctx, scene, scene_path.parent, scene_rel)
    if limit:
        return None, out + limit
    # the rubric decides sizes; quality knobs off (they change no silhouette and cost memory)
    scene = scene.model_copy(update={"render": scene.render.model_copy(
        update={"msaa": 0, "supersample": 1})})
    unreadable, said = _shader_files(scene, scene_path.parent, scene_rel)
    try:  # refuses the unreadable shader files too: said above, with their names
        resolved = resolve(scene, scene_path, ctx.meshes, "scene")
    except SceneError as e:
        return None, out + unreadable + scene_findings(ctx, e, scene_rel, said)
    if unreadable:
        return None, out + unreadable
    triangles = sum(it.mesh.triangles for it in resolved.items)
    if triangles > rubric.limits.triangles:
        out.append(Finding("limit_triangles", None,
                           f"{scene_rel}: {triangles} triangles; the rubric allows "
                           f"{rubric.limits.triangles}",
                           {"triangles": triangles, "limit": rubric.limits.triangles}))
        return None, out
    bodies = []
    for it in resolved.items:
        role, own = material_role(it.material_name, it.material, rubric)
        if roles and it.material_name in roles:
            role = roles[it.material_name]
        sh = it.material.shader
        bodies.append(Body(it.index, it.name, it.material_name, role, own, it.program,
                           sh.vertex if isinstance(sh, CustomShader) else None,
                           sh.fragment if isinstance(sh, CustomShader) else None))
    nameless = [b for b in bodies if b.own and b.role is None]
    if nameless:
        which = list(dict.fromkeys(f"'{b.material}' ({b.vertex} + {b.fragment})"
                                   for b in nameless))
        out.append(Finding("no_role", None,
                           f"{scene_rel}: no role found for the material"
                           f"{'s' if len(which) > 1 else ''} {', '.join(which)}, so no check "
                           f"grades {'them' if len(which) > 1 else 'it'}: "
                           f"{files.naming_hint(rubric)}; or put the word in the material's "
                           "name", {"materials": sorted({b.material for b in nameless})}))
    sub = Submission(root, scene_rel, resolved, bodies)
    logs: set[str] = set()  #: compile logs said
    for spec in resolved.programs:
        try:
            sub.programs[spec] = ctx.gpu.program(spec)
        except ShaderError as e:
            msg = ctx.text(str(e))
            sub.broken[spec] = msg
            sub.failed[spec] = _what_failed(ctx, spec, e, msg)
            if msg in logs:
                continue  # one vertex shader shared by several programs: said once
            logs.add(msg)
            code = "unsafe_path" if "#include" in msg and is_escape(msg) else "compile_error"
            # the first error is the one to fix (the rest often follow from it): the message;
            # the log's lines in the evidence
            lines = [ln for ln in msg.splitlines() if ln.strip()] or [msg.strip()]
            more = (f" (and {len(lines) - 1} more line{'s' if len(lines) > 2 else ''} of the "
                    "compiler's log in this finding's evidence" + (
                        f"; the first {MAX_EVIDENCE} lines" if len(lines) > MAX_EVIDENCE
                        else "") + ")" if len(lines) > 1 else "")
            out.append(Finding(code, None, lines[0] + more, {"program": ctx.text(spec.label),
                                                             "lines": lines[:MAX_EVIDENCE]}))
    return sub, out


def _what_failed(ctx: Context, spec: ProgramSpec, e: ShaderError, msg: str) -> str:
    """"the vertex shader lit.vert does not compile", "the fragment section of x.shader
    does not compile", "lit.vert + phong.frag do not link" (for the not_run reasons)."""
    v, f = ctx.text(str(spec.vertex)), ctx.text(str(spec.fragment))
    stage = e.stage if isinstance(e, CompileError) else None
    if stage == "link":
        return f"{v} does not link" if v == f else f"{v} + {f} do not link"
    if stage not in ("vertex", "fragment"):  # not the driver's: say what the message names
        stage = ("vertex" if msg.startswith(v) and v != f else
                 "fragment" if msg.startswith(f) and v != f else None)
    if stage is None:
        return f"{v} does not compile" if v == f else f"{v} + {f} do not compile"
    main = v if stage == "vertex" else f
    what = f"the {stage} section of {main}" if v == f else f"the {stage} shader {main}"
    where = ctx.text(str(e.file)) if isinstance(e, CompileError) and e.file else main
    return what + (f" (in {where}, which it includes)" if where != main else "") + \
        " does not compile"


def _without_scene(ctx: Context, root: Path, why: str) -> tuple[Submission | None,
                                                                  list[Finding]]:
    """No scene file: the folder's shader files paired by role (a lone vertex shader serves
    every role) in the rubric's own scene, one body per role; said in a ``missing_scene``
    finding (and a ``no_role`` one for files whose role cannot be told)."""
    rubric = ctx.rubric
    rel = rubric.submission.scene
    found = files.shader_files(root, rubric)
    pairing = files.pair(found, rubric)
    out: list[Finding] = []
    if pairing.unnamed:
        out.append(Finding("no_role", None,
                           f"no role found for {', '.join(pairing.unnamed)}, so no check "
                           f"grades {'them' if len(pairing.unnamed) > 1 else 'it'}: "
                           f"{files.naming_hint(rubric)}", {"files": pairing.unnamed}))
    also = ""
    if pairing.unpaired:
        also += (f"; no vertex shader to pair with {', '.join(pairing.unpaired)} (with "
                 "several, name each like its fragment shader: phong.vert for phong.frag)")
    for role, more in pairing.extra.items():
        also += (f"; also {role}: {', '.join(more)}, not graded (one program per role, the "
                 "first by name)")
    evidence = {"file": rel, **pairing.as_dict()}
    if not pairing.programs:
        listed = ", ".join(f.rel for f in found)
        return None, [Finding("missing_scene", None, why + (
            f"; and none of its shader files ({listed}) could be paired by role to grade "
            "without it" if found else "; and no shader files (.vert, .frag, .vs, .fs, "
            ".glsl, …) to grade without it") + also, evidence), *out]
    described = "; ".join(f"{role}: {v}" + (f" + {f}" if f != v else "")
                          for role, (v, f) in pairing.programs.items())
    note = Finding("missing_scene", None,
                   f"{why}: graded in the rubric's own scene instead, one body per role, "
                   f"with your shaders paired by role ({described}){also}", evidence)
    label = f"the rubric's scene (no {rel})"
    try:
        scene = validate_scene(files.rubric_scene(rubric, pairing.programs), label)
    except SceneError as e:
        return None, [note, *out, *scene_findings(ctx, e, label)]
    return _load(ctx, root, scene, root / rel, label, {r: r for r in pairing.programs},
                 [note, *out])


def _limits(ctx: Context, scene: Scene, base: Path, scene_rel: str) -> list[Finding]:
    """The rubric's limits, checked before anything big is built or read."""
    lim = ctx.rubric.limits
    uses: dict[str, int] = {}
    for _, node, _ in scene.walk():
        if node.mesh is not None:
            uses[node.mesh] = uses.get(node.mesh, 0) + 1
    triangles = 0
    out = []
    for key, spec in scene.meshes.items():
        if isinstance(spec, BuiltinMesh):
            triangles += _builtin_triangles(spec) * uses.get(key, 0)
        elif isinstance(spec, FileMesh):
            try:
                size = resolve_inside(base, spec.file).stat().st_size
            except (UnsafePath, OSError):
                continue  # resolve() reports it, with the JSON path
            if size > lim.mesh_mb * 1024 * 1024:
                out.append(Finding("limit_mesh_size", None,
                                   f"{scene_rel}: meshes.{key}.file: {spec.file} is "
                                   f"{size / 2**20:.1f} MiB; the rubric allows "
                                   f"{lim.mesh_mb:g} MiB", {"bytes": size}))
    if triangles > lim.triangles:
        out.append(Finding("limit_triangles", None,
                           f"{scene_rel}: its built-in meshes alone draw {triangles} "
                           f"triangles; the rubric allows {lim.triangles}",
                           {"triangles": triangles, "limit": lim.triangles}))
    return out


# ---- helpers ----------------------------------------------------------------------------------
def _result(item: MatchItem | LeakItem | SceneShadersItem | DeformItem) -> ItemResult:
    return ItemResult(item.id, item.title, item.points, "fail")


def not_run(item: MatchItem | LeakItem | SceneShadersItem | DeformItem, reason: str
            ) -> ItemResult:
    r = _result(item)
    r.status, r.reason = "not_run", reason
    return r


def missing_inputs(program: Program, requires: Sequence[str]) -> list[str]:
    """The required inputs a linked program does not read (an unused uniform is optimised
    away by the compiler, so it counts as missing)."""
    out = []
    for name in requires:
        if name in ATTRIBUTE_INPUTS:
            if program.attributes[ATTRIBUTE_INPUTS.index(name)] is None:
                out.append(name)
        elif not program.has(name):
            out.append(name)
    return out


def _input_finding(ctx: Context, item_id: str, label: str, missing: list[str]) -> Finding:
    names = "; ".join(
        f"{m} (as {' or '.join(ctx.rubric.accepted_names(m)) or 'layout(location = ' + str(ATTRIBUTE_INPUTS.index(m)) + ')'})"  # noqa: E501
        for m in missing)
    return Finding("missing_input", item_id,
                   f"{label} does not read {names}: the grader cannot set it, so the item "
                   "fails (a declared but unused input is removed by the compiler and "
                   "counts as missing)", {"shader": label, "missing": missing})


def _role_body(sub: Submission, role: str) -> Body | None:
    return next((b for b in sub.bodies if b.role == role and b.own), None)


def _term(variant: MaterialVariant) -> str:
    on = [t for t in ("ambient", "diffuse", "specular") if (getattr(variant, t) or 0) > 0]
    return f"the {on[0]} term" if len(on) == 1 else "the shading"


def _student_shader(body: Body) -> dict[str, str]:
    assert body.vertex is not None and body.fragment is not None
    return {"vertex": body.vertex, "fragment": body.fragment}


def _prepare(ctx: Context, sub: Submission, item: MatchItem | LeakItem,
             r: ItemResult) -> tuple[Body, list[str]] | None:
    """The role's body and its missing inputs; None (with ``r`` filled in) when there is no
    shader to grade or it does not compile."""
    body = _role_body(sub, item.role)
    if body is None:
        builtin = [b.name for b in sub.bodies if b.role == item.role]
        extra = (f" ({', '.join(builtin)} use{'s' if len(builtin) == 1 else ''} the built-in "
                 f"'{item.role}')" if builtin else "")
        r.findings.append(Finding("no_shader", item.id,
                                  f"{sub.scene_file}: no material uses your own {item.role} "
                                  f"shader{extra}: nothing to grade", {"role": item.role}))
        return None
    if body.spec in sub.broken:
        r.status, r.reason = "not_run", f"{sub.compile_failure(body.spec)} (see compile_error)"
        return None
    outcome = _settle(ctx, sub, body)
    if outcome is not None:
        r.measures["binding_experiment"] = {
            "renders": outcome.renders, "score": outcome.score,
            "decided": {o.key: o.choice.label if o.choice else None for o in outcome.decided},
            "not_tried": outcome.skipped}
    missing = missing_inputs(sub.programs[body.spec], item.requires)
    if fitted(missing):  # coefficients written into the shader: fitted, not failed
        missing = [m for m in missing if m not in TERM_INPUTS]
    if missing:
        r.findings.append(_input_finding(ctx, item.id, f"{body.vertex} + {body.fragment}",
                                         missing))
    program = sub.programs[body.spec]
    r.bindings = binding_rows(program)
    for message, names in unfed_groups(program):
        r.findings.append(Finding("unfed_input", item.id,
                                  f"{body.vertex} + {body.fragment}: {message}",
                                  {"shader": f"{body.vertex} + {body.fragment}",
                                   "inputs": names[:MAX_EVIDENCE], "count": len(names)}))
    return body, missing


def _settle(ctx: Context, sub: Submission, body: Body) -> experiment.Outcome | None:
    """The body's program's inputs the names leave open, decided by experiment on the
    rubric's first match probe (once per program in this worker)."""
    if body.spec in ctx.settled:
        return ctx.settled[body.spec]
    item = next((i for i in ctx.rubric.items if isinstance(i, MatchItem)), None)
    out = None
    if item is not None:
        programs = [sub.programs[body.spec]]
        with contextlib.suppress(ShaderError):  # the id pass: the same vertex stage's inputs
            programs.append(ctx.gpu.program(body.spec, "id.frag"))
        size = experiment.SIZE
        data = probes.probe_dict(ctx.rubric, item.probe, _student_shader(body),
                                 MaterialVariant())
        out = experiment.settle(
            programs, lambda: probes.render_probe(ctx.gpu, ctx.meshes, data, sub.base, size),
            ctx.bases(item.probe, item.reference, size),
            ctx.reference(item.probe, item.reference, MaterialVariant(), size).covered,
            experiment.expected(ctx.rubric.probes[item.probe].get("materials", {})))
    ctx.settled[body.spec] = out
    return out


_INDEX = re.compile(r"\[\d+\]")


def unfed_groups(program: Program) -> list[tuple[str, list[str]]]:
    """The unfed inputs as findings' messages: one per input, or one for the same member of
    every element of an array (``lights[i].range``, 100 of them), with the names."""
    groups: dict[str, list[Any]] = {}
    for row in program.unfed:
        groups.setdefault(_INDEX.sub("[i]", row.input), []).append(row)
    out = []
    for key, rows in groups.items():
        if len(rows) == 1:
            out.append((rows[0].message, [rows[0].input]))
            continue
        first = rows[0]
        out.append((f"{key} ({first.type}, {len(rows)} elements: {rows[0].input} … "
                    f"{rows[-1].input}) {'were' if len(rows) > 1 else 'was'} left at 0: "
                    f"{first.note or 'no input matches'}", [r.input for r in rows]))
    return out


#: the material's coefficients; a shader that does not read one of them has it written in
#: (the course template's grey ambient, its own colour, h as a literal), so its terms cannot
#: be switched on one at a time: its image is fitted instead (batchrender.grade.fit)
TERM_INPUTS = ("materialColor", "materialAmbient", "materialDiffuse", "materialSpecular",
               "materialShininess")


def fitted(missing: Sequence[str]) -> bool:
    """Whether a shader missing these inputs is graded by fitting: it lacks a coefficient
    input the terms would need to be isolated."""
    return any(m in TERM_INPUTS for m in missing)


# ---- check 1: the image agrees with the reference ---------------------------------------------
def grade_match(ctx: Context, sub: Submission, item: MatchItem) -> ItemResult:
    r = _result(item)
    prep = _prepare(ctx, sub, item, r)
    if prep is None:
        return r
    body, missing = prep
    if fitted(missing_inputs(sub.programs[body.spec], item.requires)):
        return _grade_fitted(ctx, sub, item, body, missing, r)
    data = probes.probe_dict(ctx.rubric, item.probe, _student_shader(body), item.material)
    student = probes.render_probe(ctx.gpu, ctx.meshes, data, sub.base, item.size)
    ref = ctx.reference(item.probe, item.reference, item.material, item.size)
    c = probes.compare(student, ref, item.tolerance)
    tol = item.tolerance
    tinted = None
    if (not c.ok and c.geometry_ok and item.fitted.highlight == "either"
            and _term(item.material) == "the specular term"):
        # a highlight times the object's colour is the student's choice here as well
        tinted = probes.compare(student, _tinted(ref, ctx, item), item.tolerance)
        if tinted.ok:
            c = tinted
    r.measures = c.measures(tol)
    if tinted is not None and tinted.ok:
        r.measures["highlight_tinted"] = True
    r.images = {"submission": student.rgb, "reference": ref.rgb,
                "difference": probes.difference_image(c)}
    labels = list(r.images)
    term = _term(item.material)
    if not c.geometry_ok:
        r.findings.append(Finding(
            "geometry", item.id,
            f"the probe's bodies are not where the reference has them: "
            f"{c.coverage_diff} pixels ({c.coverage_fraction:.1%} of the bodies) are covered "
            f"in only one image (tolerance {tol.coverage:.1%}; yellow in the difference): "
            "check how the vertex shader uses modelMatrix, viewMatrix and projectionMatrix",
            {"pixels": c.coverage_diff, "fraction": c.coverage_fraction,
             "tolerance": tol.coverage, "where": probes.region(c.only_one)}, labels))
    why_open = _open_inputs_text(sub.programs[body.spec])
    if not c.shading_ok and why_open:
        _not_judged(r, f"{term} differs from the reference, and {why_open}: the difference "
                    "may be the grader's")
        return r
    if not c.shading_ok:
        uniform = _agrees_with_uniform_scale(ctx, sub, item, data) if c.geometry_ok else None
        why = ("; it agrees once the probe's non-uniform scale is made uniform, so the "
               "normals go through mat3(modelMatrix), which skews them under a non-uniform "
               "scale: use the normal matrix, transpose(inverse(mat3(modelMatrix)))"
               if uniform else "")
        r.findings.append(Finding(
            "mismatch", item.id,
            f"{term} differs from the reference ({body.fragment}, probe '{item.probe}'): "
            f"{c.failing} of the {c.signal} pixels where it shows ({c.failing_fraction:.2%}) "
            "differ by more "
            f"than {tol.pixel} levels (budget {tol.budget:.2%}; red in the difference), "
            f"FLIP mean {c.flip_mean:.4f} (tolerance {tol.flip_mean:g}), largest "
            f"difference {c.max_difference} levels{why}",
            {"failing_pixels": c.failing, "failing_fraction": c.failing_fraction,
             "budget": tol.budget, "flip_mean": c.flip_mean, "flip_tolerance": tol.flip_mean,
             "max_difference": c.max_difference, "where": probes.region(c.fail_mask),
             "agrees_with_uniform_scale": uniform},
            labels))
    _verdict(r, c.ok and not missing)
    return r


def _tinted(ref: probes.Shot, ctx: Context, item: MatchItem) -> probes.Shot:
    """The reference's specular image times the probe material's colour, per channel."""
    mats: dict[str, Any] = ctx.rubric.probes[item.probe].get("materials", {})
    first: dict[str, Any] = next(iter(mats.values()), {})
    colour = np.asarray(first.get("color", [1, 1, 1]), np.float64)
    rgb = np.clip(np.rint(ref.rgb.astype(np.float64) * colour[None, None, :]), 0, 255)
    return probes.Shot(rgb.astype(np.uint8), ref.covered)


@dataclass
class _Judged:
    """A fitted shader's term judged on one probe render (see :func:`_judge_fit`)."""

    fit: fit.Fit
    student: probes.Shot
    bases: probes.Bases
    bad: NDArray[np.bool_]
    shows: int
    fraction: float

    def ok(self, budget: float) -> bool:
        return self.fraction <= budget


def _judge_fit(ctx: Context, sub: Submission, item: MatchItem, body: Body, term: str,
               uniform: bool) -> _Judged:
    """Render the student's shader on the probe (``uniform``: its uniform-scale variant) with
    its own coefficients, fit it, and find where the fit misses ``term``'s pixels."""
    # the item's material: the coefficients the shader does read isolate its term, the
    # fit takes the written-in rest
    data = probes.probe_dict(ctx.rubric, item.probe, _student_shader(body), item.material)
    if uniform:
        data = probes.uniform_scales(data) or data
    student = probes.render_probe(ctx.gpu, ctx.meshes, data, sub.base, item.size)
    bases = ctx.bases(item.probe, item.reference, item.size, uniform)
    f = fit.fit(student.rgb, student.covered, bases.diffuse, bases.specular)
    bad, n = _unexplained(f, student, bases, term, item.tolerance.pixel)
    return _Judged(f, student, bases, bad, n, int(bad.sum()) / n if n else 0.0)


def _unexplained(f: fit.Fit, student: probes.Shot, bases: probes.Bases, term: str,
                 pixel: int) -> tuple[NDArray[np.bool_], int]:
    """Where ``term`` shows and the fit misses it by more than ``pixel`` levels, and how
    many pixels ``term`` shows on."""
    highlight = (float(f.specular.max()) * np.clip(bases.specular, 0, 1)
                 ** max(f.shininess, 1.0) * 255.0 > pixel)
    shows = {"ambient": bases.unlit & student.covered,
             # where the diffuse shows and the highlight does not: the specular item's own
             "diffuse": student.covered & (bases.diffuse.max(axis=2) > 1.0 / 255.0)
             & ~highlight,
             "specular": student.covered
             & (np.clip(bases.specular, 0, 1) ** max(f.shininess, 1.0) > 16.0 / 255.0)}[term]
    return shows & (np.abs(f.residual).max(axis=2) > pixel), int(shows.sum())


def _grade_fitted(ctx: Context, sub: Submission, item: MatchItem, body: Body,
                  missing: list[str], r: ItemResult) -> ItemResult:
    """A shader with its coefficients written in: its probe image fitted as ambient +
    diffuse + specular of the reference's own per-term images; the item's term is judged
    on what the fit cannot explain where that term shows (docs/grading.md). The ambient
    term, which no normal enters, is judged with the probe's scales made uniform (so a
    normal-matrix mistake shows in the diffuse and specular items, not in it); a diffuse or
    specular term that fails is judged again that way, to tell normals through the model
    matrix from other mistakes."""
    tol = item.tolerance
    term = next((t for t in ("ambient", "diffuse", "specular")
                 if (getattr(item.material, t) or 0) > 0), "ambient")
    if "lightPosition" in missing:  # the light written in: said once, nothing to fit
        _verdict(r, False)
        return r
    if term == "ambient" and not sub.programs[body.spec].has("lightPosition"):
        _not_judged(r, f"the light is written into {body.fragment}, so the probe's unlit "
                    "side (where the ambient is judged) is not the shader's")
        return r
    has_scales = probes.uniform_scales(probes.probe_dict(
        ctx.rubric, item.probe, item.reference, MaterialVariant())) is not None
    j = _judge_fit(ctx, sub, item, body, term, uniform=term == "ambient" and has_scales)
    uniform_ok: bool | None = None
    ju = None
    if term != "ambient" and has_scales and (not j.ok(tol.budget) or term == "specular"):
        ju = _judge_fit(ctx, sub, item, body, term, uniform=True)
        uniform_ok = ju.ok(tol.budget) if not j.ok(tol.budget) else None
    # a highlight that is off only under the non-uniform scale while the same render's
    # diffuse is explained: the normals point right, only their interpolation between
    # vertices differs (normalised in the vertex shader too, as many templates do), which
    # a sharp highlight magnifies; mat3(modelMatrix) skews the diffuse as well
    interpolation = False
    if term == "specular" and uniform_ok:
        dbad, dn = _unexplained(j.fit, j.student, j.bases, "diffuse", tol.pixel)
        interpolation = dn > 0 and int(dbad.sum()) / dn <= tol.budget
    judged_ok = j.ok(tol.budget) or interpolation
    # written-in coefficients do not change with the body's scale; a highlight whose fitted
    # strength or shininess does (a factor of SCALE_CHANGE) is not the lecture's: the
    # normal's length enters it (reflect() with the interpolated, unnormalised normal)
    unsteady = (term == "specular" and ju is not None and judged_ok
                and _changes(j.fit, ju.fit) and float(j.fit.specular.max()) > PRESENT)
    f, colour = j.fit, j.bases.colour
    coefficient = {"ambient": f.ambient, "diffuse": f.diffuse, "specular": f.specular}[term]
    model = f.as_dict(colour)
    n_bad = int(j.bad.sum())
    r.measures = {"fitted": model, "term": term, "term_pixels": j.shows,
                  "unexplained_pixels": n_bad, "unexplained_fraction": j.fraction,
                  "tolerance": tol.model_dump()}
    if interpolation:
        r.measures["normal_interpolation"] = True
    r.images = {"submission": j.student.rgb, "model": _model_image(j.student.rgb, f),
                "residual": probes.residual_image(f.residual, j.bad)}
    labels = list(r.images)
    present = float(coefficient.max()) > PRESENT
    deviations = _deviations(item, term, f, colour)
    for text in deviations:
        r.findings.append(Finding("deviation", item.id, f"{body.fragment}: {text} (fitted: "
                                  f"{model['model']})", {"fitted": model}, labels))
    program = sub.programs[body.spec]
    stray = _stray_highlight(j, tol.pixel) if term == "specular" and not present else 0
    tinted = (term == "diffuse" and present and judged_ok and program.has("materialColor")
              and float(f.diffuse.max()) > 0
              and float(f.diffuse.max() - f.diffuse.min()) > DIFFUSE_SPREAD * float(
                  f.diffuse.max()))
    if not present and not stray:
        why = _open_inputs_text(program)
        if why:  # an input nothing feeds may be the term's: nothing to conclude
            _not_judged(r, f"no {term} term reached the probe's image, and {why}: whether "
                        f"{body.fragment} has one cannot be told")
            return r
        r.findings.append(Finding(
            "mismatch", item.id,
            f"no {term} term in {body.fragment} where the lecture's model has it: the fitted "
            f"model ({model['model']}) has none (its coefficients are written into the "
            "shader, so its image was fitted)",
            {"fitted": model, "agrees_with_uniform_scale": uniform_ok}, labels))
    elif stray:
        r.findings.append(Finding(
            "mismatch", item.id,
            f"the highlight of {body.fragment} is not where the lecture's reflection puts it: "
            f"{stray} pixels are brighter than the fitted model ({model['model']}) by more "
            f"than {tol.pixel} levels, where the reference has no highlight (red in the "
            "residual): is the view vector from the camera's position to the point?",
            {"fitted": model, "stray_pixels": stray, "agrees_with_uniform_scale": uniform_ok},
            labels))
    elif tinted:
        r.findings.append(Finding(
            "mismatch", item.id,
            f"the diffuse term of {body.fragment} is not a strength times the material's "
            f"colour: its fitted colour is {fit._triple(f.diffuse * colour)} where the "
            f"material's is {fit._triple(colour)} (is the colour applied twice, or not at "
            "all?)", {"fitted": model}, labels))
    elif not judged_ok:
        where, why = body.fragment, ""
        if uniform_ok:
            where = f"{body.vertex} (or {body.fragment})"
            why = ("; it agrees once the probe's non-uniform scale is made uniform, so the "
                   "normals go through mat3(modelMatrix), which skews them under a "
                   "non-uniform scale: use the normal matrix, "
                   "transpose(inverse(mat3(modelMatrix)))")
        r.findings.append(Finding(
            "mismatch", item.id,
            f"the {term} term of {where} is not the lecture's: the best fit "
            f"({model['model']}) leaves {n_bad} of the {j.shows} pixels where it shows "
            f"({j.fraction:.2%}) off by more than {tol.pixel} levels (budget "
            f"{tol.budget:.2%}; red in the residual){why}",
            {"fitted": model, "where": probes.region(j.bad),
             "agrees_with_uniform_scale": uniform_ok}, labels))
    if unsteady and ju is not None and not r.findings:
        r.findings.append(Finding(
            "mismatch", item.id,
            f"the highlight of {body.fragment} changes with the body's scale: the fitted model "
            f"is {model['model']} under the probe's non-uniform scale and "
            f"{ju.fit.describe(colour)} with it made uniform, where written-in coefficients "
            "stay the same: is the normal normalised (per fragment) before reflect()?",
            {"fitted": model, "fitted_uniform_scale": ju.fit.as_dict(colour)}, labels))
    _verdict(r, present and not stray and not tinted and not unsteady and judged_ok
             and not missing and not deviations)
    return r


def _changes(a: fit.Fit, b: fit.Fit) -> bool:
    """Whether two fits of the same shader's highlight differ by more than SCALE_CHANGE in
    its strength or its shininess."""
    sa, sb = float(a.specular.max()), float(b.specular.max())
    if min(sa, sb) <= PRESENT:
        return max(sa, sb) > PRESENT
    ha, hb = max(a.shininess, 1.0), max(b.shininess, 1.0)
    return max(sa / sb, sb / sa) > SCALE_CHANGE or max(ha / hb, hb / ha) > SCALE_CHANGE


def _stray_highlight(j: _Judged, pixel: int) -> int:
    """Pixels lit beyond the fitted model by more than ``2 · pixel`` levels where the
    reference's specular base is 0 or small: a highlight the model cannot place."""
    over = j.student.covered & (j.fit.residual.max(axis=2) > 2 * pixel)
    elsewhere = np.clip(j.bases.specular, 0, 1) ** 40 < 16.0 / 255.0
    n = int((over & elsewhere).sum())
    return n if n > STRAY_PIXELS else 0


def _deviations(item: MatchItem, term: str, f: fit.Fit,
                colour: NDArray[np.float64]) -> list[str]:
    """What the rubric's ``fitted`` settings refuse in the fitted coefficients of ``term``."""
    want = item.fitted
    out = []
    if term == "ambient" and want.ambient != "either":
        kind, _ = f.ambient_kind(colour)
        if kind != want.ambient:
            said = {"grey": "grey", "colour": "the colour", "none": "absent",
                    "own": "a colour of its own"}[kind]
            out.append(f"the ambient term is {said}; "
                       f"the rubric asks for {'grey' if want.ambient == 'grey' else 'the colour'}")
    if term == "specular" and want.shininess is not None:
        lo, hi = want.shininess
        if not lo <= f.shininess <= hi:
            out.append(f"the shininess is {f.shininess:.3g}; the rubric asks for {lo:g}–{hi:g}")
    if term == "specular" and want.highlight == "white":
        s = f.specular
        if float(s.max() - s.min()) > 0.02:
            out.append("the highlight is tinted (specular differs between channels); the "
                       "rubric asks for a white one")
    return out


def _model_image(student: NDArray[np.uint8], f: fit.Fit) -> NDArray[np.uint8]:
    """The fitted model as an image (the student's image minus the residual)."""
    out: NDArray[np.uint8] = np.clip(np.rint(student.astype(np.float32) - f.residual), 0,
                                     255).astype(np.uint8)
    return out


def _agrees_with_uniform_scale(ctx: Context, sub: Submission, item: MatchItem,
                               data: dict[str, Any]) -> bool | None:
    """Whether the student's shader passes the probe with its scales made uniform (None:
    the probe has no non-uniform scale, so there is nothing to tell apart)."""
    uniform = probes.uniform_scales(data)
    if uniform is None:
        return None
    student = probes.render_probe(ctx.gpu, ctx.meshes, uniform, sub.base, item.size)
    ref = ctx.reference(item.probe, item.reference, item.material, item.size, uniform=True)
    return probes.compare(student, ref, item.tolerance).ok


def _verdict(r: ItemResult, ok: bool) -> None:
    r.status = "pass" if ok else "fail"
    r.score = r.points if ok else 0.0


# ---- check 2: no specular on the unlit side ---------------------------------------------------
def grade_leak(ctx: Context, sub: Submission, item: LeakItem) -> ItemResult:
    """The unlit side of the probe's sphere, rendered twice: under the rubric's light and with
    the light behind the sphere (:func:`~batchrender.grade.probes.light_behind`, where a
    leak shows at any shininess). It passes only where a specular term is measured to reach
    the lit side of the same render: a leak check on a shader no highlight reaches proves
    nothing (not judged)."""
    r = _result(item)
    prep = _prepare(ctx, sub, item, r)
    if prep is None:
        return r
    body, missing = prep
    data = probes.probe_dict(ctx.rubric, item.probe, _student_shader(body), item.material)
    ref = ctx.reference(item.probe, item.role, item.material, item.size)
    leaks = [_leak(ctx, sub, item, data, behind) for behind in (False, True)]
    (student, inner, ambient, leak), (student_b, inner_b, ambient_b, leak_b) = leaks
    # the rubric's own light where it shows a leak; else the light behind the rim
    worst = leaks[0] if int(leaks[0][3].sum()) > item.budget_pixels else leaks[1]
    w_student, w_inner, w_ambient, w_leak = worst
    n = int(w_leak.sum())
    n_unlit = int(w_inner.sum())
    where = probes.region(w_leak)
    level = (w_student.rgb.astype(np.int16) - w_ambient[None, None, :]).max(axis=2)
    light = "the rubric's light" if worst is leaks[0] else "the light behind the sphere"
    reached = _specular_reaches(ctx, item, student)
    r.measures = {"unlit_pixels": int(inner.sum()), "leaking_pixels": int(leak.sum()),
                  "own_ambient": [int(x) for x in ambient],
                  "leaking_fraction": int(leak.sum()) / int(inner.sum()) if inner.any() else 0.0,
                  "behind": {"unlit_pixels": int(inner_b.sum()),
                             "leaking_pixels": int(leak_b.sum()),
                             "own_ambient": [int(x) for x in ambient_b]},
                  "brightest": int(level[w_leak].max()) if n else 0, "where": where,
                  "specular_on_lit_side": reached, "level": item.level, "erode": item.erode,
                  "budget_pixels": item.budget_pixels}
    r.images = {"submission": student.rgb, "reference": ref.rgb,
                "where": probes.leak_image(student.rgb, inner, leak)}
    if worst is leaks[1] and leak_b.any():  # the leak only the light behind shows
        r.images["behind_where"] = probes.leak_image(student_b.rgb, inner_b, leak_b)
    if n > item.budget_pixels:
        box = where.get("bbox")
        r.findings.append(Finding(
            "leak", item.id,
            f"specular light on the unlit side ({body.fragment}, probe '{item.probe}', "
            f"{light}): {n} pixels ({n / n_unlit:.1%} of the unlit side) are brighter than "
            f"{item.level} levels above the shader's own ambient "
            f"{tuple(int(x) for x in w_ambient)}, up to {r.measures['brightest']}, around "
            f"pixel {where.get('centroid')} (box {box}; red in "
            f"'{'where' if worst is leaks[0] else 'behind_where'}'): specular must be 0 "
            "where N·L < 0", {k: v for k, v in r.measures.items() if k != "behind"},
            list(r.images)))
        _verdict(r, False)
        return r
    if not (inner.any() or inner_b.any()) or not reached:
        why = _open_inputs_text(sub.programs[body.spec])
        _not_judged(r, ("no unlit pixels to judge" if not (inner.any() or inner_b.any()) else
                        f"no specular term reached the lit side of {body.fragment} on the "
                        "probe, so the unlit side shows nothing either way"
                        + (f"; {why}" if why else " (see phong_specular)")))
        return r
    _verdict(r, not missing)
    return r


def _leak(ctx: Context, sub: Submission, item: LeakItem, data: dict[str, Any], behind: bool
          ) -> tuple[probes.Shot, NDArray[np.bool_], NDArray[np.int16], NDArray[np.bool_]]:
    """The student's render of the leak probe (``behind``: the light behind the sphere), its
    eroded unlit region (where the reference's diffuse is exactly 0), its own ambient there
    and the pixels that leak."""
    scene = probes.light_behind(data) if behind else data
    student = probes.render_probe(ctx.gpu, ctx.meshes, scene, sub.base, item.size)
    lit = ctx.reference(item.probe, item.role,
                        MaterialVariant(ambient=0.0, diffuse=1.0, specular=0.0), item.size,
                        behind=behind)
    # unlit: a body, and the reference's diffuse term exactly 0 there (N·L ≤ 0)
    unlit = lit.covered & (lit.rgb.max(axis=2) == 0)
    inner = probes.erode(unlit, item.erode)
    if behind and int((student.covered ^ lit.covered).sum()) > RIM_COVERAGE * max(
            int(lit.covered.sum()), 1):
        inner = np.zeros_like(inner)  # the body is not where the reference has it (a
        # projection of the shader's own): its unlit side there is not the reference's
    # only the student's own ambient may show there: its level per channel is the most
    # common value on the unlit side (a constant; a leak covers only part of it)
    ambient = _own_ambient(student.rgb, inner)
    level = (student.rgb.astype(np.int16) - ambient[None, None, :]).max(axis=2)
    return student, inner, ambient, inner & (level > item.level)


def _specular_reaches(ctx: Context, item: LeakItem, student: probes.Shot) -> bool:
    """Whether a specular term shows on the lit side of the student's leak-probe render:
    the lecture's model fitted to it (:mod:`.fit`, the probe's own bases) has one."""
    bases = ctx.bases(item.probe, item.role, item.size)
    f = fit.fit(student.rgb, student.covered, bases.diffuse, bases.specular)
    return float(f.specular.max()) > PRESENT


def _open_inputs_text(program: Program) -> str:
    """The inputs nothing feeds, said once for a not-judged reason ("" if none)."""
    groups = unfed_groups(program)
    if not groups:
        return ""
    names = [names[0] if len(names) == 1 else _INDEX.sub("[i]", names[0])
             for _, names in groups]
    return f"{', '.join(names[:5])}{' …' if len(names) > 5 else ''} found no feed"


def _not_judged(r: ItemResult, reason: str) -> None:
    r.status, r.score, r.reason = "not_judged", 0.0, reason


def _own_ambient(rgb: NDArray[np.uint8], unlit: NDArray[np.bool_]) -> NDArray[np.int16]:
    """Per channel, the most common level of ``rgb`` on the ``unlit`` pixels (0 if none)."""
    out = np.zeros(3, np.int16)
    if unlit.any():
        for c in range(3):
            out[c] = int(np.argmax(np.bincount(rgb[..., c][unlit], minlength=256)))
    return out


# ---- check 3: models and shaders in the student's scene ---------------------------------------
def grade_scene_shaders(ctx: Context, sub: Submission, item: SceneShadersItem) -> ItemResult:
    r = _result(item)
    roles: dict[str, list[str]] = {role: [] for role in item.roles}
    builtin: dict[str, list[str]] = {role: [] for role in item.roles}
    broken: dict[str, list[str]] = {role: [] for role in item.roles}
    for b in sub.bodies:
        if b.role in roles:
            if b.own and b.spec in sub.broken:  # a shader that does not compile draws nothing
                broken[b.role].append(b.name)
                continue
            (roles if b.own or not item.own_shaders else builtin)[b.role].append(b.name)
    r.measures = {"objects": len(sub.bodies), "min_objects": item.min_objects,
                  "roles": roles, "own_shaders_required": item.own_shaders}
    if len(sub.bodies) < item.min_objects:
        r.findings.append(Finding("too_few_objects", item.id,
                                  f"{sub.scene_file}: {len(sub.bodies)} "
                                  f"bod{'y' if len(sub.bodies) == 1 else 'ies'}; the rubric "
                                  f"asks for at least {item.min_objects}",
                                  {"objects": len(sub.bodies), "min": item.min_objects}))
    for role, names in roles.items():
        if names:
            continue
        also = (f" ({', '.join(builtin[role])} use{'s' if len(builtin[role]) == 1 else ''} "
                f"the built-in '{role}', which does not count)" if builtin[role] else
                f" ({', '.join(broken[role])}: the shader does not compile)" if broken[role]
                else "")
        r.findings.append(Finding("missing_role", item.id,
                                  f"{sub.scene_file}: no body uses your own {role} "
                                  f"shader{also}", {"role": role}))
    _verdict(r, not r.findings)
    return r


# ---- check 3: no body deforms at any size -----------------------------------------------------
def grade_deform(ctx: Context, sub: Submission, item: DeformItem) -> ItemResult:
    r = _result(item)
    broken = [ctx.text(s.label) for s in sub.resolved.programs if s in sub.broken]
    if broken:
        r.status, r.reason = "not_run", f"{', '.join(broken)} does not compile"
        return r
    by_vertex: dict[str, list[str]] = {}  # one finding per vertex shader, however many pairs
    for spec, program in sub.programs.items():
        for m in missing_inputs(program, item.requires):
            lacking = by_vertex.setdefault(ctx.text(str(spec.vertex)), [])
            if m not in lacking:
                lacking.append(m)
    for vertex, missing in by_vertex.items():
        r.findings.append(_input_finding(ctx, item.id, vertex, missing))
    missing_any = bool(by_vertex)
    renderer = SceneRenderer(ctx.gpu, sub.resolved)
    checker = FrameChecker(sub.resolved)
    by_size: dict[str, list[BodyMeasure]] = {}
    errors: list[str] = []
    for size in item.sizes:
        w, h = parse_size(size)
        try:
            frame = renderer.render(w, h, capture=True, spots=False)  # projection only
        except BatchrenderError as e:
            errors.append(f"{size}: {one_line(ctx.text(str(e)))}")
            continue
        if frame.capture is not None:
            by_size[size] = checker(frame.capture, frame.supersample)
        r.images[size] = probes.to_height(np.ascontiguousarray(frame.rgb), EVIDENCE_HEIGHT)
    r.findings += [Finding("render_error", item.id, text) for text in errors]
    result = evaluate(sub.scene_file, by_size)
    failures = result.failures
    r.measures = {"sizes": list(item.sizes), "measured": result.measured,
                  "compared": result.compared, "excluded": result.excluded,
                  "failures": [f.as_dict() for f in failures[:50]],
                  "failures_total": len(failures)}
    by_object: dict[str, list[Failure]] = {}
    for f in failures:
        by_object.setdefault(f.object, []).append(f)
    shader_of = {b.name: b.vertex for b in sub.bodies if b.vertex}
    for obj, fs in by_object.items():
        worst = max(fs, key=lambda f: f.severity)
        sizes = sorted({z for f in fs for z in (f.size_a, f.size_b)}, key=size_key)
        by = f" by {shader_of[obj]}" if obj in shader_of else ""
        r.findings.append(Finding(
            "deform", item.id,
            f"'{obj}' is not drawn{by} where the projection puts it at {', '.join(sizes)}: "
            f"{worst}; {len(fs)} failed checks",
            {"object": obj, "worst": worst.as_dict(), "failures": len(fs), "sizes": sizes},
            list(r.images)))
    if not failures and not result.measured and not errors and by_size:
        why = "; ".join(f"{k}: {v}" for k, v in result.excluded.items()) or "nothing drawn"
        r.findings.append(Finding(
            "deform", item.id,
            f"no body is in front of the camera at any size, so none could be checked: {why}",
            {"excluded": result.excluded}, list(r.images)))
    _verdict(r, not r.findings and not missing_any)
    return r


GRADERS = {"match": grade_match, "no_leak": grade_leak, "scene_shaders": grade_scene_shaders,
           "no_deform": grade_deform}


def needs_gl(item: MatchItem | LeakItem | SceneShadersItem | DeformItem) -> bool:
    return not isinstance(item, SceneShadersItem)


def thumbnail(results: Sequence[ItemResult]) -> probes.Image | None:
    """The first frame of the deformation check, small: the index page's picture."""
    for r in results:
        for label, img in r.images.items():
            if "x" in label and label[0].isdigit():
                return probes.shrink(img, THUMBNAIL_SIDE)
    return None
