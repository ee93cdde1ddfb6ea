"""``batchrender check OUT``: gather the frames and measures under OUT (from any number of
runs, shards or CI jobs), run the resolution check, rewrite OUT/report.json and
OUT/index.html."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import EXIT_FAILED, EXIT_OK, EXIT_USAGE
from .outdir import gather
from .output import write_error
from .publish import publish
from .records import BatchResult, SceneRecord, first_line
from .resolution_check import check_scenes
from .sandbox import output_path
from .terminal import summary_lines


def configure(parser: argparse.ArgumentParser) -> None:
    parser.description = ("Gather the frames and measures under OUT (from any number of "
                          "runs or CI jobs), run the cross-size checks, rewrite OUT/report.json "
                          "and OUT/index.html.")
    parser.add_argument("out", type=output_path, metavar="OUT",
                        help="the output folder to gather")
    parser.add_argument("--junit", type=output_path, metavar="FILE",
                        help="also write JUnit XML: one test case per scene × size × check")
    parser.add_argument("-q", "--quiet", action="store_true", help="only the table")


def run(args: argparse.Namespace) -> int:
    """Exit 0 when every frame rendered and every check passed, 1 otherwise, 2 when OUT
    holds no frames."""
    out: Path = args.out
    if not out.is_dir():
        print(f"batchrender check: no such folder: {out}", file=sys.stderr)
        return EXIT_USAGE
    scenes = gather(out)
    if not scenes:
        print(f"batchrender check: no scene folders with frame records in {out}",
              file=sys.stderr)
        return EXIT_USAGE
    for line in _unreadable(scenes):
        print(f"batchrender check: {line}", file=sys.stderr)
    check_scenes(scenes)
    renderers = sorted({f.gl_renderer for s in scenes for f in s.frames if f.gl_renderer})
    result = BatchResult(scenes, {"gathered_from": str(out), "renderers": renderers}, out)
    try:
        publish(result, args.junit)
    except OSError as e:  # a report or --junit that cannot be written: one line
        print(f"batchrender check: {write_error(e)}", file=sys.stderr)
        return EXIT_USAGE
    s = result.summary()
    lines = summary_lines(scenes)
    if args.quiet:
        lines = lines[-1:]
    else:
        lines.insert(0, f"gathered {s['frames']} frames of {s['scenes']} scenes from {out}; "
                        f"report: {out / 'report.json'}, page: {out / 'index.html'}")
    print("\n".join(lines))
    return EXIT_OK if result.ok else EXIT_FAILED


def _unreadable(scenes: list[SceneRecord]) -> list[str]:
    """One line per record under OUT that could not be read (the file, what was expected)."""
    errors = [rec.error for rec in scenes if rec.error and "unreadable scene record" in rec.error]
    errors += [fr.error for rec in scenes for fr in rec.frames
               if fr.error and "unreadable frame record" in fr.error]
    return [first_line(e) for e in errors]
