"""A class of git repositories at a deadline → submission folders the workers grade.

Per student (:func:`prepare`): the repository's commit at the deadline
(:mod:`batchrender.grade.repos`), its shader, C++ and scene files read from git and written
into a fresh folder under the output (``out/.trees/<student>/``; the student's folder is
only read), and — when the tree has no scene file of the rubric's — the programs the C++
pairs (:mod:`batchrender.grade.pairing`; one per role: :func:`choose_programs`) in the
rubric's own scene, written there as the scene file, one body per role. What was done goes
into the submission's :class:`Origin`: the commit, the programs and where each pairing came
from, every pair the C++ makes, the files the C++ never names.

``--history`` (:func:`history_of`, :func:`timeline`): the same for every first-parent commit
up to the deadline that changed a shader file (the newest :data:`MAX_HISTORY`), each its own
submission — graded once per distinct content: a commit that changed only files the C++
never names, or put earlier files back, gets that earlier commit's grade.
"""

from __future__ import annotations

import hashlib
import os
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path, PurePosixPath
from typing import Any

from ..glsl import decode
from ..output import write_json
from . import files, pairing, repos
from .results import Finding, Origin, SubmissionResult
from .rubric import Rubric

MAX_HISTORY = 20  #: commits graded per student with --history (the newest)
MAX_SHADERS = 400  #: shader files materialised from one tree
#: besides shaders and C++: what a repository's own scene may name
SCENE_EXTENSIONS = (".json", ".obj", ".toml")
HISTORY_DIR = "history"  #: under the output folder: each graded commit
TREES_DIR = ".trees"  #: under the output folder: the trees being graded (removed after)


def _wanted(path: str) -> bool:
    low = path.lower()
    return low.endswith(files.SHADER_EXTENSIONS + pairing.CPP_EXTENSIONS + SCENE_EXTENSIONS)


def _write(dest: Path, blobs: dict[str, bytes]) -> None:
    """The files into a fresh ``dest`` (ours: under the output); never through a link."""
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    for rel, data in sorted(blobs.items()):
        target = dest.joinpath(*PurePosixPath(rel).parts)
        target.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(target, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o644)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)


@dataclass
class _Choice:
    role: str
    vertex: str
    fragment: str
    source: str  #: "Scene.cpp:42" or "file names"


def choose_programs(shaders: dict[str, files.ShaderFile], found: pairing.CppPairing,
                    rubric: Rubric) -> tuple[list[_Choice], list[str]]:
    """Per role the program graded, and every C++ pair described with its role. Per role
    the C++'s pair whose role is surest (the fragment file's name, then the vertex file's,
    then the C++'s name for it), from the C++ folder whose pairs give the most roles (a
    repository of several projects: the one with the lighting exercise), then the first
    by file and line. A role no pair gives: the name rules over the files the C++ names,
    without the vertex shaders it pairs only with fragment shaders of no role (a skybox's)."""
    roles = list(rubric.submission.roles)
    ranked = []
    described = []
    for p in sorted(found.pairs, key=lambda p: _where_key(p.where)):
        rels = [p.fragment, p.vertex] if p.fragment != p.vertex else [p.fragment]
        role, sure = files.names_role(rels, p.words, rubric)
        described.append(f"{p.describe()} ({role or 'no role'})")
        # the C++ file's own name agreeing (PhongShader.cpp) breaks a tie
        own, _ = files.names_role([], PurePosixPath(p.where.rpartition(":")[0]).stem, rubric)
        ranked.append((p, role, 2 * sure + (own != role)))
    per_folder: dict[str, set[str]] = {}
    for p, role, _ in ranked:
        if role in roles:
            per_folder.setdefault(_folder(p.where), set()).add(role)
    chosen: dict[str, _Choice] = {}
    for p, role, _ in sorted(ranked, key=lambda r: (-len(per_folder.get(_folder(r[0].where),
                                                                          ())), r[2],
                                                     _where_key(r[0].where))):
        if role in roles and role not in chosen:
            chosen[role] = _Choice(role, p.vertex, p.fragment, p.where)
    if len(chosen) < len(roles):
        dedicated = {p.vertex for p, role, _ in ranked if role is None} - {
            p.vertex for p, role, _ in ranked if role is not None}
        pool = [f for rel, f in sorted(shaders.items())
                if (not found.named or rel in found.named) and rel not in dedicated]
        by_name = files.pair(pool, rubric)
        if not by_name.programs and not chosen:  # what the C++ names is not there: all
            by_name = files.pair([f for rel, f in sorted(shaders.items())
                                  if rel not in dedicated], rubric)
        for role, (v, f) in by_name.programs.items():
            if role not in chosen:
                chosen[role] = _Choice(role, v, f, "file names")
    return [chosen[r] for r in roles if r in chosen], described


def _folder(where: str) -> str:
    return str(PurePosixPath(where.rpartition(":")[0]).parent)


def _where_key(where: str) -> tuple[str, int]:
    file, _, line = where.rpartition(":")
    return file, int(line) if line.isdigit() else 0


def prepare(name: str, folder: Path, deadline: datetime, rubric: Rubric, work: Path,
            commit: repos.Commit | None = None) -> tuple[Path, Origin]:
    """``work/<name>/``: the tree of the student's commit at the deadline (or ``commit``)
    made a submission folder, and its :class:`Origin`; an ungradable origin (with one
    finding) when the repository cannot be read at the deadline."""
    dest = work / name
    info: dict[str, Any] = {"folder": folder.name, "deadline": deadline.isoformat()}
    try:
        repo = repos.open_repo(folder)
        info["branch"] = repo.describe_ref()
        picked = commit or repos.commit_at(repo, deadline)
        info["commit"] = picked.as_dict()
        tree = repos.read_tree(repo, picked.sha, _wanted)
    except repos.RepoError as e:
        return dest, Origin(info, [Finding(e.kind, None, f"{folder.name}: {e}")], False)
    notes = []
    if repo.shallow:
        notes.append("a shallow clone: its history stops where it was cut (commits before "
                     "that are not in it)")
    if tree.submodules:
        notes.append(f"submodules not read: {', '.join(tree.submodules[:10])}")
    if tree.links:
        notes.append(f"links not followed: {', '.join(tree.links[:10])}")
    if tree.skipped_large:
        notes.append(f"files over {repos.MAX_FILE_BYTES // 1024} KiB not read: "
                     f"{', '.join(tree.skipped_large[:10])}")
    findings: list[Finding] = []
    lost = [p for p in tree.missing if p.lower().endswith(files.SHADER_EXTENSIONS)]
    if lost:
        findings.append(Finding("repo_error", None, f"{folder.name}: the objects of "
                                f"{', '.join(lost[:5])}{' …' if len(lost) > 5 else ''} are "
                                "missing from the repository (corrupt, or a partial clone): "
                                "graded without them", {"missing": lost[:100]}))
    if len(tree.missing) > len(lost):
        notes.append(f"objects missing (not read): "
                     f"{', '.join(p for p in tree.missing if p not in lost)[:400]}")
    shaders: dict[str, files.ShaderFile] = {}
    keep: dict[str, bytes] = {}
    cpp: dict[str, str] = {}
    for rel, data in tree.files.items():
        low = rel.lower()
        if pairing.is_cpp(rel):
            cpp[rel] = decode(data)
        elif low.endswith(files.SHADER_EXTENSIONS):
            if len(keep) >= MAX_SHADERS:
                return dest, Origin(info, [Finding("repo_limit", None, f"{folder.name}: more "
                                                   f"than {MAX_SHADERS} shader files")], False)
            keep[rel] = data
            found = files.shader_file(rel, decode(data), rubric)
            if found is not None:
                shaders[rel] = found
    scene = rubric.submission.scene
    if scene in tree.files:  # the repository has a scene of the rubric's: graded as it is
        keep.update({r: d for r, d in tree.files.items() if not pairing.is_cpp(r)})
        notes.append(f"graded with the repository's own {scene}")
        _write(dest, keep)
        return dest, Origin({**info, "notes": notes}, findings)
    found_pairs = pairing.find_pairs(cpp, {r: f.stage for r, f in shaders.items()})
    chosen, described = choose_programs(shaders, found_pairs, rubric)
    if found_pairs.inline and not shaders:
        where = ", ".join(found_pairs.inline[:5]) + (
            f" and {len(found_pairs.inline) - 5} more" if len(found_pairs.inline) > 5 else "")
        findings.append(Finding(
            "cpp_shader", None,
            f"the shaders exist only as string literals in the C++ ({where}); there is no "
            "shader file to grade: put each in its own file (.vert, .frag) and load it",
            {"literals": found_pairs.inline[:100]}))
        return dest, Origin({**info, "notes": notes}, findings, False)
    if found_pairs.inline:
        notes.append(f"shader source also in C++ string literals: "
                     f"{', '.join(found_pairs.inline[:5])} (not graded)")
    unused = sorted(set(shaders) - found_pairs.named) if found_pairs.named else []
    info.update({"notes": notes,
                 "programs": [{"role": c.role, "vertex": c.vertex, "fragment": c.fragment,
                               "from": c.source} for c in chosen],
                 "cpp_pairs": described, "unused": unused})
    if not chosen and shaders:  # shaders, but none whose role can be told: say so here
        listed = ", ".join(sorted(shaders)[:8]) + (" …" if len(shaders) > 8 else "")
        pairs = f" (the C++ pairs {'; '.join(described[:4])})" if described else ""
        findings.append(Finding("no_role", None, f"{folder.name}: no program whose role can "
                                f"be told among {listed}{pairs}: {files.naming_hint(rubric)}",
                                {"files": sorted(shaders)[:100], "pairs": described[:100]}))
        return dest, Origin(info, findings, False)
    _write(dest, keep)
    if chosen:
        write_json(dest / scene, files.rubric_scene(
            rubric, {c.role: (c.vertex, c.fragment) for c in chosen}))
    return dest, Origin(info, findings)


def prepare_class(subs: list[tuple[str, Path]], deadline: datetime, rubric: Rubric,
                  out: Path) -> tuple[list[tuple[str, Path]], dict[str, Origin]]:
    """Every student's tree at the deadline under ``out/.trees/``."""
    work = out / TREES_DIR
    ready: list[tuple[str, Path]] = []
    origins: dict[str, Origin] = {}
    for name, folder in subs:
        path, origins[name] = prepare(name, folder, deadline, rubric, work)
        ready.append((name, path))
    return ready, origins


def history_of(subs: list[tuple[str, Path]], deadline: datetime, rubric: Rubric, out: Path,
            limit: int = MAX_HISTORY) -> tuple[list[tuple[str, Path]], dict[str, Origin],
                                               dict[str, dict[str, Any]]]:
    """Per student, each commit up to the deadline that changed a shader file, as a
    submission named ``<student>@<commit>`` under ``out/.trees/history/``; and per student
    what the timeline needs (its commits' names, in order; how many there were)."""
    work = out / TREES_DIR / HISTORY_DIR
    ready: list[tuple[str, Path]] = []
    origins: dict[str, Origin] = {}
    plan: dict[str, dict[str, Any]] = {}
    specs = [f"**/*{ext}" for ext in files.SHADER_EXTENSIONS]
    for name, folder in subs:
        try:
            repo = repos.open_repo(folder)
            commits, total = repos.shader_commits(repo, deadline, specs, limit)
        except repos.RepoError:
            continue  # the deadline's own grading says what is wrong
        names = []
        seen: dict[str, str] = {}
        for c in commits:
            sub = f"{name}@{c.short}"
            path, origin = prepare(sub, folder, deadline, rubric, work, commit=c)
            key = _graded_content(path, origin)
            if key in seen:  # only unused files changed: the same grade as before
                shutil.rmtree(path, ignore_errors=True)
                names.append((sub, c, seen[key]))
                continue
            seen[key] = sub
            origins[sub] = origin
            ready.append((sub, path))
            names.append((sub, c, sub))
        plan[name] = {"commits": names, "total": total}
    return ready, origins, plan


def _graded_content(folder: Path, origin: Origin) -> str:
    """A digest of what grading the folder reads: its files but the unused ones (and the
    origin's findings), so that two commits that differ only there are graded once."""
    h = hashlib.sha256(repr([(f.code, f.message.split(": ", 1)[-1])
                             for f in origin.findings]).encode())
    unused = set(origin.info.get("unused", []))
    if folder.is_dir():
        for p in sorted(folder.rglob("*")):
            rel = p.relative_to(folder).as_posix()
            if p.is_file() and rel not in unused:
                h.update(rel.encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def timeline(plan: dict[str, Any], results: dict[str, SubmissionResult],
             rubric: Rubric) -> dict[str, Any]:
    """The student page's history: per commit each item's status, and when each item first
    passed, broke and passed again."""
    ids = [i.id for i in rubric.items]
    rows = []
    events = []
    last: dict[str, str] = {}
    for sub, c, graded_as in plan["commits"]:
        res = results.get(graded_as)
        status = {i.id: i.status for i in res.items} if res else {}
        rows.append({"sha": c.sha, "committed": c.committed, "subject": c.subject,
                     "score": res.score if res else 0.0, "status": status,
                     **({"same_as": graded_as.rpartition("@")[2]} if graded_as != sub else {})})
        for item in ids:
            now, before = status.get(item), last.get(item)
            when = f"{c.short} ({c.committed}: {c.subject})"
            if now == "pass" and before != "pass":
                again = any(r["status"].get(item) == "pass" for r in rows[:-1])
                events.append(f"{item} {'passed again' if again else 'first passed'} at {when}")
            elif now != "pass" and before == "pass":
                events.append(f"{item} broke at {when}")
            if now is not None:
                last[item] = now
    note = (f"the newest {len(rows)} of {plan['total']} commits that changed a shader"
            if plan["total"] > len(rows) else "")
    return {"items": ids, "commits": rows, "events": events, "note": note}



def at_deadline(subs: list[tuple[str, Path]], deadline: datetime, rubric: Rubric, out: Path,
                *, history: int | None = None, workers: int | None = None,
                progress: Callable[[str], None] | None = None, rubric_name: str = ""
                ) -> tuple[list[tuple[str, Path]], dict[str, Origin]]:
    """The class's trees at the deadline and their origins; with ``history`` (a number of
    commits) every student's shader commits graded first (``out/history/``), their timeline
    in each student's origin."""
    from .runner import grade_class

    ready, origins = prepare_class(subs, deadline, rubric, out)
    if history:
        hist, hist_origins, plan = history_of(subs, deadline, rubric, out, history)
        results, _ = grade_class(hist, rubric, out / HISTORY_DIR, workers=workers,
                                 progress=progress, rubric_name=rubric_name,
                                 origins=hist_origins)
        by = {r.student: r for r in results}
        for name, p in plan.items():
            if name in origins:
                origins[name].info["history"] = timeline(p, by, rubric)
    return ready, origins


def remove_trees(out: Path) -> None:
    """The materialised trees are the output's only temporary files: gone once graded."""
    shutil.rmtree(out / TREES_DIR, ignore_errors=True)
