"""``batchrender grade SUBMISSIONS_DIR [--rubric RUBRIC] [--out out/grades]``.

Exit codes: 0 every submission was graded (whatever its score); 1 some submission hit a
limit, crashed or met a grader error (it is still reported, the rest are graded); 2 usage
error: no such folder, an invalid rubric, or no OpenGL context.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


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
    parser.add_argument("--out", type=Path, default=Path("out/grades"),
                        help="output folder (default: out/grades)")
    parser.add_argument("--workers", type=_workers, default=None, metavar="N",
                        help="worker processes at once (default: the number of cores + 1)")
    parser.add_argument("--time-limit", type=float, default=None, metavar="SECONDS",
                        help="wall-clock limit per submission (default: the rubric's)")
    parser.add_argument("--memory-mb", type=int, default=None, metavar="MIB",
                        help="address-space limit per worker (default: the rubric's)")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress lines")


def run(args: argparse.Namespace) -> int:
    import importlib.util

    from ..errors import EXIT_FAILED, EXIT_OK, EXIT_USAGE, ContextUnavailable
    from .rubric import RubricError, default_rubric_path, load_rubric, with_limits
    from .runner import discover, grade_class, skipped

    if importlib.util.find_spec("flip_evaluator") is None:
        print("batchrender grade: needs the flip-evaluator package (NVIDIA's FLIP metric): "
              "pip install 'batchrender[grade]'", file=sys.stderr)
        return EXIT_USAGE
    if not args.submissions.is_dir():
        print(f"batchrender grade: no such folder: {args.submissions}", file=sys.stderr)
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
    try:
        results, timings = grade_class(subs, rubric, args.out, workers=args.workers,
                                       progress=say, rubric_name=path.name)
    except ContextUnavailable as e:
        print(f"batchrender grade: {e}", file=sys.stderr)
        return EXIT_USAGE
    bad = [t for t in timings if t.outcome != "graded"]
    # a folder none of whose items ran (no scene and nothing to pair, a path leading out)
    ungraded = [r.student for r in results
                if r.items and all(i.status == "not_run" for i in r.items)]
    print(f"graded {len(results)} submissions; {len(bad)} hit a limit or failed; "
          + (f"{len(ungraded)} could not be graded at all ({', '.join(ungraded[:5])}"
             f"{' …' if len(ungraded) > 5 else ''}); " if ungraded else "")
          + (f"{unseen}; " if unseen else "")
          + f"summary: {args.out / 'summary.csv'}, page: {args.out / 'index.html'}")
    return EXIT_FAILED if bad or ungraded else EXIT_OK
