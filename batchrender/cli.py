"""Command line: ``batchrender [render] SCENE...``, ``check OUT``, ``validate``, ``schema``.

Exit codes: 0 every scene rendered (and every resolution check passed), 1 any scene,
frame or check failed, 2 usage error or no OpenGL context. Heavy modules (moderngl,
trimesh) are imported only by the commands that need them, so ``--help``, ``schema``
and ``validate`` start fast.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from . import __version__

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2

#: Commands that live in their own modules: name → (module, one-line help). The module
#: defines ``configure(parser)`` (arguments only: light imports) and ``run(args) -> int``;
#: it is imported only when its command runs (or for the parser, when it is named).
MODULE_COMMANDS: dict[str, tuple[str, str]] = {
    "check": ("batchrender.check", "gather OUT's frames and run the cross-size checks"),
    "grade": ("batchrender.grade.cli", "grade students' submissions against a rubric"),
}

COMMANDS = ("render", "validate", "schema", *MODULE_COMMANDS)


def _parser(command: str | None = None) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="batchrender",
        description="Render JSON scenes headlessly (moderngl on EGL) at several resolutions.",
        epilog=f"Commands: render (the default), {', '.join(COMMANDS[1:])}. "
               "Exit codes: 0 all rendered and checked, 1 some scene, frame or check failed, "
               "2 usage error or no OpenGL context.",
    )
    p.add_argument("--version", action="version", version=f"batchrender {__version__}")
    sub = p.add_subparsers(dest="command")

    r = sub.add_parser("render", help="render scenes (the default command)")
    r.add_argument("scenes", nargs="+", type=Path, metavar="SCENE", help="scene JSON files")
    r.add_argument("--out", type=Path, default=Path("out"), help="output folder (default: out)")
    r.add_argument("--size", action="append", metavar="WxH", dest="sizes",
                   help="render at this size instead of the scene's sizes (repeatable)")
    r.add_argument("--png-level", type=int, default=None, choices=range(10), metavar="0-9",
                   help="PNG zlib compression level (default: 1, see the README)")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    r.add_argument("--shard", metavar="K/N",
                   help="render only shard K of N of the (scene, size) pairs (stable per pair)")
    r.add_argument("--junit", type=Path, metavar="FILE",
                   help="also write JUnit XML: one test case per scene × size × check")
    r.add_argument("--no-check", action="store_true",
                   help="skip the id pass, the measures and the resolution check")

    v = sub.add_parser("validate", help="validate scenes without rendering")
    v.add_argument("scenes", nargs="+", type=Path, metavar="SCENE")

    sub.add_parser("schema", help="print the scene format's JSON Schema")
    for name, (module, help_text) in MODULE_COMMANDS.items():
        sp = sub.add_parser(name, help=help_text)
        if command == name:
            importlib.import_module(module).configure(sp)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args_in = list(sys.argv[1:] if argv is None else argv)
    if args_in and args_in[0] not in COMMANDS and not args_in[0].startswith("-"):
        args_in.insert(0, "render")  # `batchrender scenes/*.json` means render
    elif args_in and args_in[0].startswith("-") and args_in[0] not in ("-h", "--help",
                                                                        "--version"):
        args_in.insert(0, "render")  # `batchrender --size 64x64 x.json`
    parser = _parser(args_in[0] if args_in else None)
    try:
        args = parser.parse_args(args_in)
    except SystemExit as e:
        return EXIT_USAGE if e.code not in (0, None) else EXIT_OK
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    if args.command == "schema":
        from .scene import json_schema

        print(json.dumps(json_schema(), indent=2))
        return EXIT_OK
    if args.command == "validate":
        return _validate(args.scenes)
    if args.command in MODULE_COMMANDS:
        run: int = importlib.import_module(MODULE_COMMANDS[args.command][0]).run(args)
        return run
    return _render(args)


def _validate(files: Sequence[Path]) -> int:
    from .errors import SceneError
    from .scene import load_scene

    bad = 0
    for f in files:
        try:
            load_scene(f)
            print(f"✓ {f}")
        except SceneError as e:
            bad += 1
            print(f"✗ {e}")
    return EXIT_FAILED if bad else EXIT_OK


def _render(args: argparse.Namespace) -> int:
    from .batch import parse_shard, run_batch
    from .check import summary_lines
    from .errors import ContextUnavailable
    from .output import DEFAULT_PNG_LEVEL
    from .scene import parse_size

    try:
        for s in args.sizes or ():
            parse_size(s)
    except ValueError as e:
        print(f"batchrender: --size: {e}", file=sys.stderr)
        return EXIT_USAGE
    try:
        shard = parse_shard(args.shard) if args.shard is not None else None
    except ValueError as e:
        print(f"batchrender: --shard: {e}", file=sys.stderr)
        return EXIT_USAGE
    missing = [str(f) for f in args.scenes if not f.is_file()]
    if missing and len(missing) == len(args.scenes):
        print(f"batchrender: no such scene file: {', '.join(missing)}", file=sys.stderr)
        return EXIT_USAGE
    say = (lambda _m: None) if args.quiet else (lambda m: print(m, flush=True))
    try:
        result = run_batch(args.scenes, args.out, sizes=args.sizes,
                           png_level=DEFAULT_PNG_LEVEL if args.png_level is None
                           else args.png_level, progress=say, shard=shard,
                           check=not args.no_check)
    except ContextUnavailable as e:
        print(f"batchrender: {e}", file=sys.stderr)
        return EXIT_USAGE
    if args.junit:
        from .junit import write_junit

        write_junit(args.junit, result.scenes)
    s = result.summary()
    print(f"{s['frames_ok']}/{s['frames']} frames rendered, {s['scenes_failed']} of "
          f"{s['scenes']} scenes failed; report: {args.out / 'report.json'}, "
          f"page: {args.out / 'index.html'}")
    for rec in result.scenes:
        if rec.status != "ok" and rec.error:
            print(f"failed: {rec.error}")
    print("\n".join(summary_lines(result.scenes)))
    return EXIT_OK if result.ok else EXIT_FAILED
