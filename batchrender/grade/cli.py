"""``batchrender grade SUBMISSIONS_DIR [--rubric RUBRIC] [--out out/grades]``.

Exit codes: 0 every submission was graded (whatever its score); 1 some submission hit a
limit (a repository's too), crashed or met a grader error (it is still reported, the rest
are graded); 2 usage error: no such folder, an invalid rubric, a deadline that cannot be
read, or no OpenGL context.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..sandbox import output_path


def _workers(text: str) -> int:
    """``--workers N``: a whole number ≥ 1."""
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number of processes ≥ 1, got {text!r}")
    return n


def configure(parser: argparse.ArgumentParser) -> None:
    parser.description = ("Grade a class: each folder in SUBMISSIONS_DIR is one student's "
                          "submission (a scene and its shaders), graded against a rubric in "
                          "its own worker process.")
    parser.add_argument("submissions", type=Path, metavar="SUBMISSIONS_DIR")
    parser.add_argument("--rubric", type=Path, default=None,
                        help="rubric file, JSON or TOML (default: the shipped lecture6.json)")
    parser.add_argument("--out", type=output_path, default=Path("out/grades"),
                        help="output folder (default: out/grades)")
    parser.add_argument("--workers", type=_workers, default=None, metavar="N",
                        help="worker processes at once (default: the number of cores + 1)")
    parser.add_argument("--time-limit", type=float, default=None, metavar="SECONDS",
                        help="wall-clock limit per submission (default: the rubric's)")
    parser.add_argument("--memory-mb", type=int, default=None, metavar="MIB",
                        help="address-space limit per worker (default: the rubric's)")
    parser.add_argument("--at", metavar="DEADLINE", default=None,
                        help="each folder is a student's git repository (a clone or a bare "
                             "mirror): grade its last commit on the default branch at or "
                             "before DEADLINE ('2024-11-05 23:59', local time unless an "
                             "offset is given: '2024-11-05 23:59+01:00')")
    parser.add_argument("--history", type=_workers, nargs="?", const=20, default=None,
                        metavar="N", help="with --at: also grade every commit up to the "
                        "deadline that changed a shader (the newest N, default 20) and show "
                        "on each student's page when each check first passed and broke")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress lines")


def run(args: argparse.Namespace) -> int:
    import importlib.util

    from .. import stop
    from ..errors import EXIT_FAILED, EXIT_OK, EXIT_USAGE, ContextUnavailable, exit_for_signal
    from .rubric import RubricError, default_rubric_path, load_rubric, with_limits
    from .runner import GradeInterrupted, discover, grade_class, skipped

    if importlib.util.find_spec("flip_evaluator") is None:
        print("batchrender grade: needs the flip-evaluator package (NVIDIA's FLIP metric): "
              "pip install 'batchrender[grade]'", file=sys.stderr)
        return EXIT_USAGE
    if not args.submissions.is_dir():
        print(f"batchrender grade: no such folder: {args.submissions}", file=sys.stderr)
        return EXIT_USAGE
    problem = _out_problem(args.out)
    if problem:
        print(f"batchrender grade: --out {args.out}: {problem}", file=sys.stderr)
        return EXIT_USAGE
    path = args.rubric or default_rubric_path()
    try:
        rubric = with_limits(load_rubric(path), seconds=args.time_limit,
                             memory_mb=args.memory_mb)
    except RubricError as e:
        print(f"batchrender grade: {e}", file=sys.stderr)
        return EXIT_USAGE
    except ValueError as e:
        print(f"batchrender grade: {e}", file=sys.stderr)
        return EXIT_USAGE
    subs = discover(args.submissions)
    hidden = skipped(args.submissions)
    unseen = (f"skipped {len(hidden)} folder{'s' if len(hidden) > 1 else ''} whose name "
              f"starts with '.': {', '.join(hidden)}" if hidden else "")
    if not subs:
        print(f"batchrender grade: no submission folders in {args.submissions}"
              + (f" ({unseen})" if unseen else ""), file=sys.stderr)
        return EXIT_USAGE
    if unseen:
        print(f"batchrender grade: {unseen} (rename one to grade it)", file=sys.stderr)
    say = (lambda _m: None) if args.quiet else (lambda m: print(m, flush=True))
    origins = None
    if args.at is not None or args.history is not None:
        from .repos import parse_deadline, zone_name
        from .trees import at_deadline

        if args.at is None:
            print("batchrender grade: --history needs --at (the deadline)", file=sys.stderr)
            return EXIT_USAGE
        try:
            deadline, local = parse_deadline(args.at)
        except ValueError as e:
            print(f"batchrender grade: {e}", file=sys.stderr)
            return EXIT_USAGE
        if args.out.resolve().is_relative_to(args.submissions.resolve()):
            print(f"batchrender grade: --out {args.out} is inside {args.submissions}: the "
                  "students' repositories are only read, so the output goes elsewhere",
                  file=sys.stderr)
            return EXIT_USAGE
        print(f"deadline: {deadline.isoformat(sep=' ')} {zone_name(deadline)}"
              + (" (the local zone: give an offset, +01:00, for another)" if local else ""),
              flush=True)
    try:
        with stop.holding():  # a signal stops the grading between messages (runner)
            if args.at is not None:
                subs, origins = at_deadline(subs, deadline, rubric, args.out,
                                            history=args.history, workers=args.workers,
                                            progress=say, rubric_name=path.name)
            results, timings = grade_class(subs, rubric, args.out, workers=args.workers,
                                           progress=say, rubric_name=path.name,
                                           origins=origins)
    except ContextUnavailable as e:
        print(f"batchrender grade: {e}", file=sys.stderr)
        return EXIT_USAGE
    except GradeInterrupted as e:
        print(f"batchrender grade: interrupted by {stop.name(e.signum)}: {e.graded} of "
              f"{e.total} submissions graded, summary: {args.out / 'summary.csv'}",
              file=sys.stderr)
        return exit_for_signal(e.signum)
    finally:
        if args.at is not None:
            from .trees import remove_trees

            remove_trees(args.out)
    bad = [t.student for t in timings if t.outcome != "graded"] + [
        r.student for r in results if any(f.code == "repo_limit" for f in r.findings)]
    # a folder none of whose items ran (no scene and nothing to pair, a path leading out)
    # (a repository with nothing to grade at the deadline is a finding of its own: exit 0)
    ungraded = [r.student for r in results
                if r.items and all(i.status == "not_run" for i in r.items)
                and (origins is None or r.student not in origins
                     or origins[r.student].gradable)]
    print(f"graded {len(results)} submissions; {len(bad)} hit a limit or failed; "
          + (f"{len(ungraded)} could not be graded at all ({', '.join(ungraded[:5])}"
             f"{' …' if len(ungraded) > 5 else ''}); " if ungraded else "")
          + (f"{unseen}; " if unseen else "")
          + f"summary: {args.out / 'summary.csv'}, page: {args.out / 'index.html'}")
    return EXIT_FAILED if bad or ungraded else EXIT_OK


def _out_problem(out: Path) -> str | None:
    """What stops the grades being written into ``out``, if anything (before grading)."""
    from ..output import probe_writable

    if out.exists() and not out.is_dir():
        return "expected a folder, found a file"
    try:
        probe_writable(out)
    except OSError as e:
        return f"expected a folder it can write into: {e.strerror or e}"
    return None
