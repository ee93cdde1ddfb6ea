"""Command line: ``batchrender [render] SCENE...``, ``check OUT``, ``validate``, ``schema``.

Exit codes: 0 every scene rendered (and every resolution check passed), 1 any scene,
frame or check failed, 2 usage error or no OpenGL context. Heavy modules (moderngl,
trimesh) are imported only by the commands that need them, so ``--help``, ``schema``
and ``validate`` start fast.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import importlib
import json
import os
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import __version__, stop
from .errors import EXIT_FAILED, EXIT_OK, EXIT_USAGE, exit_for_signal
from .sandbox import output_path

#: Commands that live in their own modules: name → (module, one-line help). The module
#: defines ``configure(parser)`` (arguments only: light imports) and ``run(args) -> int``;
#: it is imported only when its command runs (or for the parser, when it is named).
MODULE_COMMANDS: dict[str, tuple[str, str]] = {
    "check": ("batchrender.check_command", "gather OUT's frames and run the cross-size checks"),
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
    r.add_argument("--out", type=output_path, default=Path("out"),
                   help="output folder (default: out)")
    r.add_argument("--size", action="append", metavar="WxH", dest="sizes",
                   help="render at this size instead of the scene's sizes (repeatable)")
    r.add_argument("--png-level", type=int, default=None, choices=range(10), metavar="0-9",
                   help="PNG zlib compression level (default: 2; docs/performance.md)")
    r.add_argument("--jobs", "-j", type=int, default=1, metavar="N",
                   help="render in N processes: this one and N - 1 spawned workers "
                        "(default: 1)")
    r.add_argument("--executor", choices=("local", "dask"), default="local",
                   help="where to render: local (default) or a Dask cluster (needs "
                        "--scheduler and pip install 'batchrender[dask]')")
    r.add_argument("--scheduler", metavar="ADDRESS",
                   help="the Dask scheduler's address, e.g. tcp://10.0.0.1:8786")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    r.add_argument("--shard", metavar="K/N",
                   help="render only shard K of N of the (scene, size) pairs (stable per pair)")
    r.add_argument("--junit", type=output_path, metavar="FILE",
                   help="also write JUnit XML: one test case per scene × size × check")
    r.add_argument("--no-check", action="store_true",
                   help="skip the capture of the vertex positions, the measures and the "
                        "resolution check")

    v = sub.add_parser("validate", help="validate scenes without rendering")
    v.add_argument("scenes", nargs="+", type=Path, metavar="SCENE")

    sub.add_parser("schema", help="print the scene format's JSON Schema")
    for name, (module, help_text) in MODULE_COMMANDS.items():
        sp = sub.add_parser(name, help=help_text)
        if command == name:
            importlib.import_module(module).configure(sp)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command. Its own output can neither stop it nor end in a traceback: names of
    any bytes and an ASCII terminal are shown escaped; stdout that cannot be written (a
    full disk, ``/dev/full``) is one line on stderr at the end, and exit code 2."""
    from .printable import guarded_stdout, printable_streams

    printable_streams()
    with guarded_stdout() as out:
        code = _command(argv)
    if out.error is not None:
        print(f"batchrender: cannot write to stdout: {out.error.strerror or out.error}",
              file=sys.stderr)
        return max(code, EXIT_USAGE)
    return code


def _command(argv: Sequence[str] | None) -> int:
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
    return _render(args, as_program=argv is None)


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


def _is_file(path: Path) -> bool:
    """Whether ``path`` names a file; False for a name the system refuses (too long)."""
    try:
        return path.is_file()
    except OSError:
        return False


def _executor_error(args: argparse.Namespace) -> str | None:
    """What is wrong with ``--jobs`` / ``--executor`` / ``--scheduler``, if anything."""
    if args.jobs < 1:
        return f"--jobs: expected N ≥ 1, got {args.jobs}"
    if args.executor == "dask" and args.jobs != 1:
        return "--jobs is for the local executor; a Dask cluster has its own workers"
    if args.scheduler is not None and args.executor != "dask":
        return "--scheduler needs --executor dask"
    if args.executor == "dask":
        from .executors import dask_problem

        return dask_problem(args.scheduler)
    return None


def _out_error(out: Path) -> str | None:
    """What stops the run writing into ``--out``, if anything (before anything renders)."""
    from .output import probe_writable

    if out.exists() and not out.is_dir():
        return f"--out {out}: expected a folder, found a file"
    try:
        probe_writable(out)
    except OSError as e:
        return f"--out {out}: expected a folder it can write into: {e.strerror or e}"
    return None


def _render(args: argparse.Namespace, as_program: bool = False) -> int:
    """``as_program``: this process is the command (``main()`` with the process's own
    arguments), not a caller rendering in its own process (tests). Then the cyclic garbage
    collector stays off while the long-lived objects of the imports (pydantic's
    validators, numpy, the GL bindings) are made, and they are frozen out of every later
    collection — including the one at exit (docs/performance.md, cold start)."""
    problem = _executor_error(args) or _out_error(args.out)
    if problem:
        print(f"batchrender: {problem}", file=sys.stderr)
        return EXIT_USAGE
    from .sandbox import CACHE_OFF, driver_cache_env, release_driver_cache, reserve_driver_cache

    cache = driver_cache_env(args.out, os.environ)  # before any context or worker is made
    made: list[Path] = []
    chosen = cache.get("MESA_SHADER_CACHE_DIR")
    for folder in [Path(chosen)] if chosen else []:
        made = [p for p in (folder, *folder.parents) if not p.exists() and not p.is_symlink()]
        try:  # Mesa makes only the last folder (and says so); its index: see sandbox
            folder.mkdir(parents=True, exist_ok=True)
            if not reserve_driver_cache(folder):
                raise OSError("no room for the cache's index")
        except OSError:
            cache = dict(CACHE_OFF)
    before = {k: os.environ.get(k) for k in cache}
    os.environ.update(cache)
    try:
        return _render_in(args, as_program)
    finally:  # a caller in its own process (tests) gets its environment back
        for k, v in before.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        if made:  # an index no entry joined (no context made): ours, it goes
            release_driver_cache(made[0])
        for p in made:  # nothing rendered (no context): the folders made for the cache go
            with contextlib.suppress(OSError):
                p.rmdir()  # only when empty, deepest first


def _render_in(args: argparse.Namespace, as_program: bool) -> int:
    if as_program:
        gc.disable()
    pool = None
    if args.jobs > 1:  # spawn the workers first: their start overlaps our imports and plan
        from .errors import ContextUnavailable
        from .executors import WorkerConfig
        from .executors.pool import ProcessPool
        from .output import DEFAULT_PNG_LEVEL

        level = DEFAULT_PNG_LEVEL if args.png_level is None else args.png_level
        try:
            pool = ProcessPool(args.jobs, WorkerConfig(str(args.out.resolve()), level,
                                                       not args.no_check))
        except ContextUnavailable as e:
            print(f"batchrender: {e}", file=sys.stderr)
            return EXIT_USAGE
    try:
        return _render_with(args, pool, as_program)
    finally:
        if pool is not None:
            pool.close()
        if as_program:
            gc.freeze()  # all that is left lives until exit: its final collection skips it


def _render_with(args: argparse.Namespace, pool: Any, as_program: bool) -> int:
    from .batch import BatchInterrupted, run_batch
    from .errors import ContextUnavailable
    from .executors import ExecutorUnavailable
    from .gl.resources import Gpu  # noqa: F401  (imported now, frozen below with the rest)
    from .output import DEFAULT_PNG_LEVEL, write_error
    from .plan import parse_shard
    from .render import SceneRenderer  # noqa: F401
    from .sizes import parse_size

    if as_program:
        gc.freeze()  # the imports' objects: no collection walks them again
        gc.enable()  # a long batch's renderers form cycles: the collector must run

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
    missing = [str(f) for f in args.scenes if not _is_file(f)]
    if missing and len(missing) == len(args.scenes):
        folders = [f for f in args.scenes if f.is_dir()]
        hint = (f" ({folders[0]} is a folder: name its scenes, e.g. {folders[0] / '*.json'})"
                if folders else "")
        print(f"batchrender: no such scene file: {', '.join(missing)}{hint}", file=sys.stderr)
        return EXIT_USAGE
    say = (lambda _m: None) if args.quiet else (lambda m: print(m, flush=True))
    try:
        with stop.holding():  # a signal stops the run between frames (batchrender.stop)
            result = run_batch(args.scenes, args.out, sizes=args.sizes,
                               png_level=DEFAULT_PNG_LEVEL if args.png_level is None
                               else args.png_level, progress=say, shard=shard,
                               check=not args.no_check, jobs=args.jobs,
                               executor=pool or args.executor, scheduler=args.scheduler,
                               junit=args.junit)
            late = stop.held()  # after the last frame: the report is whole
    except (ContextUnavailable, ExecutorUnavailable) as e:
        print(f"batchrender: {e}", file=sys.stderr)
        return EXIT_USAGE
    except BatchInterrupted as e:
        s = e.result.summary()
        print(f"batchrender: interrupted by {signal.Signals(e.signum).name}: "
              f"{s['frames_ok']}/{s['frames']} frames rendered, reported in "
              f"{args.out / 'report.json'}", file=sys.stderr)
        return exit_for_signal(e.signum)
    except KeyboardInterrupt as e:  # before any frame: the report says nothing was rendered
        signum = getattr(e, "signum", signal.SIGINT)
        print(f"batchrender: interrupted by {signal.Signals(signum).name} before rendering: "
              f"{_report_nothing(args, signum)}", file=sys.stderr)
        return exit_for_signal(signum)
    except OSError as e:
        print(f"batchrender: {write_error(e)}", file=sys.stderr)
        return EXIT_USAGE
    from .terminal import summary_lines

    s = result.summary()
    print(f"{s['frames_ok']}/{s['frames']} frames rendered, {s['scenes_failed']} of "
          f"{s['scenes']} scenes failed; report: {args.out / 'report.json'}, "
          f"page: {args.out / 'index.html'}")
    for rec in result.scenes:
        if rec.status != "ok" and rec.error:
            print(f"failed: {rec.error}")
    print("\n".join(summary_lines(result.scenes, checked=not args.no_check)))
    if late is not None:
        print(f"batchrender: interrupted by {signal.Signals(late).name} after the last frame: "
              f"{s['frames_ok']}/{s['frames']} frames rendered, reported in "
              f"{args.out / 'report.json'}", file=sys.stderr)
        return exit_for_signal(late)
    return EXIT_OK if result.ok else EXIT_FAILED


def _report_nothing(args: argparse.Namespace, signum: int) -> str:
    """An empty report (and page, and JUnit file) for a run stopped before its first frame,
    so that ``report.json`` is this run's; what it says, for the one line."""
    from .output import write_error
    from .publish import publish
    from .records import BatchResult

    run = {"executor": args.executor, "jobs": args.jobs, "check": not args.no_check,
           "interrupted": signal.Signals(signum).name}
    try:
        publish(BatchResult([], {}, args.out, run), args.junit)
    except OSError as e:
        return f"no report: {write_error(e)}"
    return f"nothing rendered, reported in {args.out / 'report.json'}"
