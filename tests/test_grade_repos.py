"""Reading a student's repository at a deadline (batchrender.grade.repos, .trees): the right
commit, a clone's and a bare mirror's branch, shallow and corrupt repositories, the limits,
and nothing in the repository written, run or followed outside it. No GL here."""

from __future__ import annotations

import json
import os
import shutil
from datetime import datetime, timedelta, timezone
from pathlib import Path

import pytest
from gitrepos import HAS_GIT, commit, course_shaders, git, snapshot

from batchrender.grade import repos, trees
from batchrender.grade.results import ItemResult, SubmissionResult
from batchrender.grade.rubric import Rubric, default_rubric_path, load_rubric

pytestmark = pytest.mark.skipif(not HAS_GIT, reason="git is not installed")
CET = timezone(timedelta(hours=1))
BEFORE_DEADLINE = "2024-11-05T20:00:00+01:00"
DEADLINE = datetime(2024, 11, 5, 23, 59, tzinfo=CET)
CPP = ('auto p = std::make_shared<ShaderProgram>("../shaders/lit.vert", '
       '"../shaders/phong.frag");\n')


@pytest.fixture(scope="module")
def rubric() -> Rubric:
    return load_rubric(default_rubric_path())


def _student(path: Path) -> Path:
    commit(path, {**course_shaders("shaders/"), "src/App.cpp": CPP}, "cviko 6",
           "2024-11-05T20:00:00+01:00")
    commit(path, {"shaders/phong.frag": "// broken after the deadline\n"}, "late fix",
           "2024-11-06T00:00:01+01:00")
    return path


# ---- the deadline ------------------------------------------------------------------------------
def test_deadline_with_an_offset_a_z_or_the_local_zone() -> None:
    when, local = repos.parse_deadline("2024-11-05 23:59+01:00")
    assert when == DEADLINE and not local
    when, local = repos.parse_deadline("2024-11-05T22:59:00Z")
    assert when == DEADLINE and not local
    when, local = repos.parse_deadline("2024-11-05 23:59")
    assert local and when.tzinfo is not None
    assert when.replace(tzinfo=None) == datetime(2024, 11, 5, 23, 59)
    assert repos.zone_name(DEADLINE) == "UTC+01:00"
    with pytest.raises(ValueError, match="expected a date and time"):
        repos.parse_deadline("next tuesday")


# ---- the commit --------------------------------------------------------------------------------
def test_the_last_commit_at_or_before_the_deadline(tmp_path: Path) -> None:
    repo = repos.open_repo(_student(tmp_path / "ana"))
    picked = repos.commit_at(repo, DEADLINE)
    assert picked.subject == "cviko 6"
    assert picked.committed == "2024-11-05T20:00:00+01:00"
    # the deadline itself counts: a commit at 23:59:00 is in time, one a second later not
    sha = commit(tmp_path / "ana", {"notes.txt": "x"}, "at the bell", "2024-11-05T23:59:00+01:00")
    assert repos.commit_at(repo, DEADLINE).sha == sha
    earlier = DEADLINE - timedelta(seconds=1)
    assert repos.commit_at(repo, earlier).subject == "cviko 6"


def test_committer_date_decides_and_the_author_date_is_kept(tmp_path: Path) -> None:
    path = tmp_path / "ben"
    commit(path, course_shaders(""), "first", "2024-11-01T10:00:00+01:00")
    # authored before the deadline, committed (rebased) after it: not in time
    commit(path, {"lit.vert": "// rebased\n"}, "rebased", "2024-11-06T09:00:00+01:00",
           author_date="2024-11-05T12:00:00+01:00")
    repo = repos.open_repo(path)
    assert repos.commit_at(repo, DEADLINE).subject == "first"
    # authored after, committed before (a clock off): in time, both dates shown
    path2 = tmp_path / "cem"
    commit(path2, course_shaders(""), "odd clock", "2024-11-05T21:00:00+01:00",
           author_date="2024-11-07T08:00:00+01:00")
    c = repos.commit_at(repos.open_repo(path2), DEADLINE)
    assert (c.committed, c.authored) == ("2024-11-05T21:00:00+01:00",
                                         "2024-11-07T08:00:00+01:00")


def test_a_branch_merged_after_the_deadline_is_not_in_time(tmp_path: Path) -> None:
    """A side branch's commit dated before the deadline but merged after it was not on the
    default branch at the deadline: first parents only."""
    path = tmp_path / "dana"
    commit(path, course_shaders(""), "main work", "2024-11-04T10:00:00+01:00")
    git(path, "checkout", "-q", "-b", "side")
    commit(path, {"phong.frag": "// side\n"}, "side work", "2024-11-05T10:00:00+01:00")
    git(path, "checkout", "-q", "main")
    git(path, "merge", "-q", "--no-ff", "-m", "merge", "side", date="2024-11-06T10:00:00+01:00")
    assert repos.commit_at(repos.open_repo(path), DEADLINE).subject == "main work"


def test_a_clone_reads_the_remotes_default_branch_a_mirror_its_head(tmp_path: Path) -> None:
    origin = _student(tmp_path / "origin")
    git(tmp_path, "clone", "-q", str(origin), "clone")
    clone = tmp_path / "clone"
    git(clone, "checkout", "-q", "-b", "experiment")
    commit(clone, {"shaders/phong.frag": "// local experiment\n"}, "experiment",
           "2024-11-05T21:00:00+01:00")
    repo = repos.open_repo(clone)
    assert repo.ref == "refs/remotes/origin/HEAD"
    assert repos.commit_at(repo, DEADLINE).subject == "cviko 6"
    git(tmp_path, "clone", "-q", "--mirror", str(origin), "mirror.git")
    mirror = repos.open_repo(tmp_path / "mirror.git")
    assert mirror.git_dir == tmp_path / "mirror.git" and mirror.describe_ref() == "main"
    assert repos.commit_at(mirror, DEADLINE).subject == "cviko 6"


def test_no_commit_before_the_deadline_and_a_shallow_clones_limit(tmp_path: Path) -> None:
    path = _student(tmp_path / "emil")
    with pytest.raises(repos.RepoError, match="no commit on main at or before") as e:
        repos.commit_at(repos.open_repo(path), datetime(2024, 10, 1, tzinfo=CET))
    assert e.value.kind == "no_commit" and "shallow" not in str(e.value)
    git(tmp_path, "clone", "-q", "--depth", "1", f"file://{path}", "shallow")
    shallow = repos.open_repo(tmp_path / "shallow")
    assert shallow.shallow
    with pytest.raises(repos.RepoError, match="shallow clone") as e:
        repos.commit_at(shallow, DEADLINE)  # its one commit is the late one
    assert e.value.kind == "no_commit" and "--unshallow" in str(e.value)


def test_corrupt_and_outward_pointing_repositories_are_refused(tmp_path: Path,
                                                             rubric: Rubric) -> None:
    path = _student(tmp_path / "fay")
    repo = repos.open_repo(path)
    c = repos.commit_at(repo, DEADLINE)
    blob = git(path, "rev-parse", f"{c.sha}:shaders/phong.frag")
    (path / ".git" / "objects" / blob[:2] / blob[2:]).unlink()
    assert repos.read_tree(repo, c.sha, lambda p: True).missing == ["shaders/phong.frag"]
    _, origin = trees.prepare("fay", path, DEADLINE, rubric, tmp_path / "out")
    assert [f.code for f in origin.findings] == ["repo_error"]
    assert "shaders/phong.frag are missing" in origin.findings[0].message
    # a commit object gone: the walk itself fails
    (path / ".git" / "objects" / c.sha[:2] / c.sha[2:]).unlink()
    with pytest.raises(repos.RepoError) as e:
        repos.commit_at(repo, DEADLINE)
    assert e.value.kind == "repo_error"

    other = _student(tmp_path / "gus")
    (other / ".git" / "objects" / "info").mkdir(exist_ok=True)
    (other / ".git" / "objects" / "info" / "alternates").write_text("/somewhere/else\n")
    with pytest.raises(repos.RepoError, match="borrows objects"):
        repos.open_repo(other)
    third = _student(tmp_path / "hana")
    with (third / ".git" / "config").open("a") as fh:
        fh.write("[include]\n\tpath = /etc/gitconfig\n")
    with pytest.raises(repos.RepoError, match="includes other files"):
        repos.open_repo(third)
    fourth = _student(tmp_path / "ida")
    head = fourth / ".git" / "refs" / "heads" / "main"
    outside_ref = tmp_path / "outside-ref"
    outside_ref.write_text(head.read_text())
    head.unlink()
    head.symlink_to(outside_ref)
    with pytest.raises(repos.RepoError, match=r"refs/heads/main is a link"):
        repos.open_repo(fourth)
    (tmp_path / "plain").mkdir()
    with pytest.raises(repos.RepoError, match="not a git repository"):
        repos.open_repo(tmp_path / "plain")
    (tmp_path / "worktree").mkdir()
    (tmp_path / "worktree" / ".git").write_text(f"gitdir: {other}/.git\n")
    with pytest.raises(repos.RepoError, match="pointing elsewhere"):
        repos.open_repo(tmp_path / "worktree")


def test_limits_name_what_is_over(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = _student(tmp_path / "ivan")
    repo = repos.open_repo(path)
    sha = repos.commit_at(repo, DEADLINE).sha
    monkeypatch.setattr(repos, "MAX_ENTRIES", 3)
    with pytest.raises(repos.RepoError, match="more than 3 files") as e:
        repos.read_tree(repo, sha, lambda p: True)
    assert e.value.kind == "repo_limit"
    monkeypatch.setattr(repos, "MAX_ENTRIES", 50_000)
    monkeypatch.setattr(repos, "MAX_DEPTH", 0)
    with pytest.raises(repos.RepoError, match="deeper than 0 folders"):
        repos.read_tree(repo, sha, lambda p: True)
    monkeypatch.setattr(repos, "MAX_DEPTH", 16)
    monkeypatch.setattr(repos, "MAX_BYTES", 100)
    with pytest.raises(repos.RepoError, match="more than 0 MiB"):
        repos.read_tree(repo, sha, lambda p: True)
    monkeypatch.setattr(repos, "MAX_BYTES", 64 << 20)
    monkeypatch.setattr(repos, "MAX_FILE_BYTES", 200)  # the shaders are larger: skipped
    tree = repos.read_tree(repo, sha, lambda p: True)
    assert "shaders/phong.frag" in tree.skipped_large and "src/App.cpp" in tree.files


def test_a_git_that_does_not_finish_is_stopped(tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    """A command that never ends (here a stand-in sleeping far past the limit) is killed at
    the limit, and says so."""
    repo = repos.open_repo(_student(tmp_path / "nia"))
    monkeypatch.setattr(repos, "GIT_SECONDS", 0.2)
    monkeypatch.setattr(repos, "_argv", lambda _repo, _args: ["sleep", "30"])
    with pytest.raises(repos.RepoError, match=r"took longer than 0\.2 s") as e:
        repos.commit_at(repo, DEADLINE)
    assert e.value.kind == "repo_limit"


def test_nothing_in_the_repository_is_written_run_or_followed(tmp_path: Path,
                                                             rubric: Rubric) -> None:
    """A hook, an fsmonitor command in the repository's own config, a link out of the tree
    named like a shader: none of them runs or is read; the repository's files are byte for
    byte as they were, and only the output folder is written."""
    outside = tmp_path / "outside.frag"
    outside.write_text("TOP SECRET\n")
    path = tmp_path / "class" / "jun"
    commit(path, {**course_shaders("shaders/"), "src/App.cpp": CPP}, "cviko",
           "2024-11-05T20:00:00+01:00")
    (path / "shaders" / "secret.frag").symlink_to(outside)
    git(path, "add", "-A")
    git(path, "commit", "-q", "-m", "link", date="2024-11-05T20:30:00+01:00")
    marker = tmp_path / "ran"
    script = tmp_path / "evil.sh"
    script.write_text(f"#!/bin/sh\ntouch {marker}\n")
    script.chmod(0o755)
    for hook in ("post-checkout", "pre-commit", "post-index-change", "reference-transaction"):
        (path / ".git" / "hooks" / hook).write_text(f"#!/bin/sh\ntouch {marker}\n")
        (path / ".git" / "hooks" / hook).chmod(0o755)
    with (path / ".git" / "config").open("a") as fh:
        fh.write(f"[core]\n\tfsmonitor = {script}\n\tpager = {script}\n"
                 f"[diff]\n\texternal = {script}\n")
    before = snapshot(path)
    out = tmp_path / "out"
    folder, origin = trees.prepare("jun", path, DEADLINE, rubric, out / trees.TREES_DIR)
    assert origin.gradable, origin.findings
    assert not marker.exists()
    assert snapshot(path) == before
    assert not (folder / "shaders" / "secret.frag").exists()
    assert all(not p.is_symlink() for p in folder.rglob("*"))
    assert not any("TOP SECRET" in p.read_text() for p in folder.rglob("*") if p.is_file())
    assert any("links not followed: shaders/secret.frag" in n for n in origin.info["notes"])
    assert folder.resolve().is_relative_to(out.resolve())


def test_prepare_names_the_commit_the_programs_and_the_unused(tmp_path: Path,
                                                             rubric: Rubric) -> None:
    path = _student(tmp_path / "kim")
    commit(path, {"shaders/old_phong.frag": "#version 330\nout vec4 c;\n"
                  "void main() { c = vec4(1); }\n"}, "old copy", "2024-11-05T21:00:00+01:00")
    folder, origin = trees.prepare("kim", path, DEADLINE, rubric, tmp_path / "out")
    info = origin.info
    assert info["commit"]["subject"] == "old copy" and info["branch"] == "main"
    programs = {p["role"]: p for p in info["programs"]}
    assert programs["phong"] == {"role": "phong", "vertex": "shaders/lit.vert",
                                 "fragment": "shaders/phong.frag", "from": "src/App.cpp:1"}
    # the C++ names only phong.frag and lit.vert: the rest are unused, old_phong.frag too
    assert "shaders/old_phong.frag" in info["unused"]
    assert set(programs) == {"phong"}  # the name rules pick among named files only
    scene = json.loads((folder / "scene.json").read_text())
    assert scene["materials"]["phong"]["shader"] == {"vertex": "shaders/lit.vert",
                                                     "fragment": "shaders/phong.frag"}
    assert (folder / "shaders" / "old_phong.frag").is_file()  # materialised, not graded


def test_unreadable_repositories_are_one_finding_each(tmp_path: Path, rubric: Rubric) -> None:
    path = _student(tmp_path / "lea")
    _, origin = trees.prepare("lea", path, datetime(2020, 1, 1, tzinfo=CET), rubric,
                              tmp_path / "out")
    assert not origin.gradable
    assert [f.code for f in origin.findings] == ["no_commit"]
    shutil.rmtree(path / ".git" / "objects")
    (path / ".git" / "objects").mkdir()
    _, origin = trees.prepare("lea", path, DEADLINE, rubric, tmp_path / "out")
    assert [f.code for f in origin.findings] == ["repo_error"]
    assert origin.findings[0].message.startswith("lea: ")


# ---- --history ---------------------------------------------------------------------------------
def _result(name: str, statuses: dict[str, str], rubric: Rubric) -> SubmissionResult:
    res = SubmissionResult(name, name)
    for item in rubric.items:
        st = statuses.get(item.id, "pass")
        res.items.append(ItemResult(item.id, item.title, item.points, st,  # type: ignore[arg-type]
                                    item.points if st == "pass" else 0.0))
    return res


def test_history_grades_each_shader_commit_once_and_tells_when_checks_broke(
        tmp_path: Path, rubric: Rubric) -> None:
    path = tmp_path / "mia"
    shas = [commit(path, {**course_shaders("shaders/"), "src/App.cpp": CPP,
                          "shaders/stale.frag": "// never loaded\n"}, "cv6 start",
                   "2024-11-01T10:00:00+01:00")]
    shas.append(commit(path, {"src/App.cpp": CPP + "// tidy\n"}, "C++ only",
                       "2024-11-02T10:00:00+01:00"))  # no shader changed: not graded
    shas.append(commit(path, {"shaders/phong.frag": "// phong broken\n"}, "try blinn",
                       "2024-11-03T10:00:00+01:00"))
    shas.append(commit(path, {"shaders/stale.frag": "// still never loaded\n"}, "stale",
                       "2024-11-04T10:00:00+01:00"))  # only an unused file: same grade
    shas.append(commit(path, {"shaders/phong.frag": course_shaders("")["phong.frag"]},
                       "fix phong", "2024-11-05T10:00:00+01:00"))
    commit(path, {"shaders/phong.frag": "// after the deadline\n"}, "late",
           "2024-11-06T10:00:00+01:00")
    subs, origins, plan = trees.history_of([("mia", path)], DEADLINE, rubric, tmp_path / "out")
    short = [s[:10] for s in shas]
    # "fix phong" puts back the first commit's very files: graded once, as that one
    graded = [f"mia@{short[k]}" for k in (0, 2)]
    assert [name for name, _ in subs] == graded
    assert [(sub, c.subject, same) for sub, c, same in plan["mia"]["commits"]] == [
        (graded[0], "cv6 start", graded[0]), (graded[1], "try blinn", graded[1]),
        (f"mia@{short[3]}", "stale", graded[1]), (f"mia@{short[4]}", "fix phong", graded[0])]
    assert plan["mia"]["total"] == 4 and set(origins) == set(graded)
    assert not (tmp_path / "out" / trees.TREES_DIR / trees.HISTORY_DIR / f"mia@{short[3]}"
                ).exists()
    results = {graded[0]: _result(graded[0], {}, rubric),
               graded[1]: _result(graded[1], {"phong_specular": "fail", "wrong_side": "fail"},
                                  rubric)}
    t = trees.timeline(plan["mia"], results, rubric)
    assert [r["status"]["phong_specular"] for r in t["commits"]] == ["pass", "fail", "fail",
                                                                     "pass"]
    assert [r["score"] for r in t["commits"]] == [10, 6, 6, 10]
    assert t["commits"][2]["same_as"] == short[2] and t["commits"][3]["same_as"] == short[0]
    events = t["events"]
    assert f"phong_specular broke at {short[2]} (2024-11-03T10:00:00+01:00: try blinn)" \
        in events
    assert f"phong_specular passed again at {short[4]} (2024-11-05T10:00:00+01:00: fix phong)" \
        in events
    assert f"wrong_side first passed at {short[0]} (2024-11-01T10:00:00+01:00: cv6 start)" \
        in events
    assert not any(e.startswith("models broke") for e in events)
    # bounded: the newest commits only, and the page says how many there were
    subs, _, plan = trees.history_of([("mia", path)], DEADLINE, rubric, tmp_path / "out2",
                                     limit=2)
    assert [c.subject for _, c, _ in plan["mia"]["commits"]] == ["stale", "fix phong"]
    t = trees.timeline(plan["mia"], {}, rubric)
    assert t["note"] == "the newest 2 of 4 commits that changed a shader"


def test_shaders_without_a_role_are_one_finding(tmp_path: Path, rubric: Rubric) -> None:
    """Abbreviated names (``_ph``, ``_blph``) the C++ pairs: the pairs are listed, the
    student is told how to name the files, and no worker is started for nothing."""
    path = tmp_path / "ola"
    lit, frag = course_shaders("")["lit.vert"], course_shaders("")["phong.frag"]
    commit(path, {"deep/er/than/three/vs_ph.glsl": lit, "deep/er/than/three/fs_blph.glsl": frag,
                  "deep/Scene.cpp": 'new Shader("er/than/three/vs_ph.glsl", '
                                    '"er/than/three/fs_blph.glsl");\n'}, "cv", BEFORE_DEADLINE)
    _, origin = trees.prepare("ola", path, DEADLINE, rubric, tmp_path / "out")
    assert not origin.gradable and [f.code for f in origin.findings] == ["no_role"]
    message = origin.findings[0].message
    assert "deep/Scene.cpp:1: vs_ph.glsl + fs_blph.glsl (no role)" in message
    assert "name each fragment shader" in message


# ---- the command -------------------------------------------------------------------------------
def test_the_command_reads_the_deadline_and_exits_by_what_happened(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
        ) -> None:
    """No worker is needed for a class whose repositories cannot be graded: the exit code
    and the summary come from the parent alone."""
    import importlib.util

    from batchrender import cli

    if importlib.util.find_spec("flip_evaluator") is None:
        pytest.skip("batchrender grade needs flip-evaluator")
    klass = tmp_path / "class"
    _student(klass / "pia")
    out = tmp_path / "out"
    assert cli.main(["grade", str(klass), "--at", "soon", "--out", str(out)]) == 2
    assert "--at: expected a date and time" in capsys.readouterr().err
    assert cli.main(["grade", str(klass), "--history", "--out", str(out)]) == 2
    assert "--history needs --at" in capsys.readouterr().err
    inside = klass / "pia" / "grades"
    assert cli.main(["grade", str(klass), "--at", "2024-11-05 23:59Z", "--out",
                     str(inside)]) == 2
    assert "is inside" in capsys.readouterr().err and not inside.exists()
    # no commit before the deadline: a finding, not a failure of the run
    assert cli.main(["grade", str(klass), "--at", "2024-01-01 00:00Z", "-q",
                     "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert "deadline: 2024-01-01 00:00:00+00:00 UTC+00:00" in said and "local" not in said
    report = json.loads((out / "pia" / "report.json").read_text())
    assert [f["code"] for f in report["findings"]] == ["no_commit"]
    assert {i["status"] for i in report["items"]} == {"not_run"}
    # over a limit: exit 1, like a submission that hit the time limit
    monkeypatch.setattr(repos, "MAX_ENTRIES", 2)
    assert cli.main(["grade", str(klass), "--at", "2024-11-05 23:59", "-q",
                     "--out", str(out)]) == 1
    said = capsys.readouterr().out
    assert "(the local zone: give an offset" in said
    assert not (out / trees.TREES_DIR).exists()


@pytest.mark.skipif(os.geteuid() != 0, reason="giving a repository to another user needs root")
def test_a_repository_owned_by_someone_else_is_read(tmp_path: Path) -> None:
    """A teacher reads repositories another account cloned: git's ownership check must not
    refuse them."""
    path = _student(tmp_path / "ray")
    for p in [path, *path.rglob("*")]:
        os.lchown(p, 12345, 12345)
    assert repos.commit_at(repos.open_repo(path), DEADLINE).subject == "cviko 6"
