"""What grading produces: findings, item results, a submission's result (all picklable, so
a worker process sends them to the parent as they are made).

A :class:`Finding` is one thing wrong, in one place: a stable ``code`` (listed in
:data:`CODES`), the rubric ``item`` it belongs to (``None`` for the whole submission), one
line of text and its evidence — numbers in ``evidence`` and, for the images, labels in
``images`` whose pixels travel in the :class:`ItemResult`. Nothing here holds a timing, so
grading the same folder twice gives equal results.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

#: every finding code, with what it means (docs/grading.md explains each; a test holds it)
CODES: dict[str, str] = {
    # the submission as a whole
    "missing_scene": "the rubric's scene file is not in the submission",
    "unsafe_path": "a path leads outside the submission's folder ('..', absolute, a link out)",
    "scene_error": "the scene file does not validate or its meshes do not load",
    "compile_error": "a GLSL file does not compile or link (file:line: error)",
    "limit_triangles": "the scene has more triangles than the rubric allows",
    "limit_mesh_size": "a mesh file is larger than the rubric allows",
    "time_limit": "the worker did not finish within the wall-clock limit (an endless loop?)",
    "memory_limit": "the worker ran out of its address-space limit",
    "worker_crashed": "the worker process died (signal or exit code)",
    "internal_error": "a grader bug: reported, the other items go on",
    "no_role": "a shader's role cannot be told from its file's (or material's) name",
    "no_commit": "the repository has no commit at or before the deadline",
    "repo_error": "not a git repository, a corrupt one, or one that points outside itself",
    "repo_limit": "the repository's tree is over a limit (files, depth, bytes)",
    "cpp_shader": "the shaders exist only as string literals in the C++: none is graded",
    # one rubric item
    "no_shader": "the scene has no material with the student's own shader for this role",
    "missing_input": "a shader does not read an input the item requires",
    "geometry": "the bodies' silhouettes differ from the reference's (transforms)",
    "mismatch": "the shading differs from the reference beyond the tolerance",
    "deviation": "a coefficient written into the shader is not what the rubric asks for",
    "unfed_input": "an active input of the shader that no input of the grader feeds (left at 0)",
    "leak": "specular light on the unlit side",
    "too_few_objects": "fewer bodies in the scene than the item asks for",
    "missing_role": "no body uses a shader of this role (or only a built-in one)",
    "deform": "a body is not drawn where the projection puts it, or changes its extent "
              "between sizes",
    "render_error": "the scene could not be rendered at some size",
}

#: not_judged: the probe did not exercise what the item checks (no light reached the shader,
#: an input found no feed): neither points nor a fail; the pages say "needs a teacher"
Status = Literal["pass", "fail", "not_run", "not_judged"]
NEEDS_TEACHER = "needs a teacher"
Image = NDArray[np.uint8]  #: (H, W, 3) uint8, top row first


def rounded(obj: Any, digits: int = 6) -> Any:
    """Floats rounded to ``digits`` significant digits (the report's numbers are stable
    across runs and readable), numpy scalars made plain, non-finite floats made None."""
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, bool) or obj is None or isinstance(obj, int | str):
        return obj
    if isinstance(obj, float):
        if not math.isfinite(obj):
            return None
        return float(f"{obj:.{digits}g}")
    if isinstance(obj, dict):
        return {str(k): rounded(v, digits) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [rounded(v, digits) for v in obj]
    return str(obj)


def one_line(text: str) -> str:
    """A message of several lines as one (its lines joined by "; "): a finding is one line."""
    return "; ".join(ln.strip() for ln in text.splitlines() if ln.strip()) or text.strip()


@dataclass
class Finding:
    code: str
    item: str | None
    message: str
    evidence: dict[str, Any] = field(default_factory=dict)
    images: list[str] = field(default_factory=list)  #: labels of the item's images

    def as_dict(self) -> dict[str, Any]:
        return {"code": self.code, "item": self.item, "message": self.message,
                "evidence": rounded(self.evidence), "images": list(self.images)}


@dataclass
class ItemResult:
    id: str
    title: str
    points: float
    status: Status
    score: float = 0.0
    findings: list[Finding] = field(default_factory=list)
    measures: dict[str, Any] = field(default_factory=dict)  #: the numbers behind the verdict
    images: dict[str, Image] = field(default_factory=dict)  #: label → pixels
    reason: str | None = None  #: why an item was not run, or not judged
    #: the graded program's binding table (batchrender.gl.binding.binding_rows), if any
    bindings: list[dict[str, Any]] | None = None

    def as_dict(self, image_files: dict[str, str]) -> dict[str, Any]:
        out = {"id": self.id, "title": self.title, "status": self.status,
               "score": rounded(self.score), "points": rounded(self.points),
               "reason": self.reason, "measures": rounded(self.measures),
               "images": dict(image_files),
               "findings": [f.as_dict() for f in self.findings]}
        if self.bindings is not None:
            out["bindings"] = self.bindings
        return out


@dataclass(frozen=True)
class Origin:
    """What the parent knows of a submission before a worker grades it: where its files came
    from (``info``, for the report), its findings so far, and whether there is anything to
    grade at all (a repository without a commit before the deadline has not)."""

    info: dict[str, Any]
    findings: list[Finding] = field(default_factory=list)
    gradable: bool = True


@dataclass
class SubmissionResult:
    student: str  #: output folder name
    folder: str  #: the submission folder's own name
    findings: list[Finding] = field(default_factory=list)  #: submission-level ones
    items: list[ItemResult] = field(default_factory=list)
    objects: list[dict[str, Any]] = field(default_factory=list)  #: bodies, roles, shaders
    thumbnail: Image | None = None
    #: where the graded files came from (a repository's commit, the C++'s pairing), if not
    #: a folder as it is
    origin: dict[str, Any] | None = None

    @property
    def score(self) -> float:
        return float(sum(i.score for i in self.items))

    @property
    def max_points(self) -> float:
        return float(sum(i.points for i in self.items))

    @property
    def needs_teacher(self) -> list[str]:
        """The items the grader could not judge (ids)."""
        return [i.id for i in self.items if i.status == "not_judged"]

    def all_findings(self) -> list[Finding]:
        return self.findings + [f for i in self.items for f in i.findings]
