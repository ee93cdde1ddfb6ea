"""The hostile-input campaign of issue 13: every case of the corpus (bad JSON, schema
mutations of the shipped scenes, meshes, shaders, the command line and what is in the way,
malformed records for `check`, hostile submissions for `grade`, signals into a run) run as a
subprocess of the installed CLI beside a good scene, and judged on the README's promises:

    python -m bench.hostile                      # the whole corpus
    python -m bench.hostile --sample 40 --seed 1 # 40 cases spread over the categories
    python -m bench.hostile --category shaders --jobs 2 --json out/hostile.json

The promises: the exit code is one documented for that input; no traceback; one line per bad
input naming the file (and for a scene the JSON path); the good scene (or submission) still
comes out and passes; nothing written outside --out (the case folder is compared before and
after; HOME, XDG_CACHE_HOME and TMPDIR are inside it); no temp or partial files left in --out;
under 240 s (killed then: a hang); peak RSS at most 2 GiB (wait4). Prints a Markdown table per
category and every failing case with its id, what it was and the first lines of its output.
A case is reproducible from its id and the seed (``--only ID``; ``--keep DIR`` keeps its
folder). Exit code 0 when no promise broke, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from itertools import zip_longest
from pathlib import Path

from bench.support.hostile_cases import CATEGORIES, ROOT
from bench.support.hostile_runner import PROMISES, Result, all_cases, prepare, run_case, sample
from bench.support.report import machine_line, table


def repo_state() -> dict[str, tuple[int, int]]:
    """The checkout's files but .git, .venv and out/ (size, mtime): compared before and after."""
    state = {}
    for root, dirs, files in os.walk(ROOT):
        rel = os.path.relpath(root, ROOT)
        if rel == ".":
            dirs[:] = [x for x in dirs if x not in (".git", ".venv", "out")]
        dirs[:] = [x for x in dirs if not x.startswith(".venv")]
        for f in files:
            p = str(Path(root) / f)
            try:
                st = os.lstat(p)
            except OSError:
                continue
            state[os.path.relpath(p, ROOT)] = (st.st_size, st.st_mtime_ns)
    return state


def summary_table(results: list[Result]) -> str:
    rows = []
    for cat in [*CATEGORIES, "all"]:
        rs = [r for r in results if cat in ("all", r.category)]
        if not rs:
            continue
        rows.append(
            [
                f"**{cat}**" if cat == "all" else cat,
                len(rs),
                sum(not r.broken for r in rs),
                *[sum(p in r.broken for r in rs) for p in PROMISES],
            ]
        )
    return table(["category", "cases", "passed", *PROMISES], rows)


def failures(results: list[Result], lines: int = 6) -> str:
    """Every failing case: the ones whose only broken promise is Mesa's cache by id, the
    others each with why and the first lines of its output."""
    out = []
    mesa_only = [r.id for r in results if r.broken == ["Mesa cache"]]
    if mesa_only:
        out.append(f"- {len(mesa_only)} cases broke only \"Mesa cache\" (Mesa's shader cache "
                   "written under XDG_CACHE_HOME): " + ", ".join(mesa_only) + "\n")
    for r in results:
        if not r.broken or r.broken == ["Mesa cache"]:
            continue
        out.append(
            f"- `{r.id}` ({r.category}) {r.what} — exit {r.code}, {r.wall_s:.1f} s, "
            f"{r.peak_mb:.0f} MB"
        )
        for w in r.why:
            out.append(f"  - {w}")
        first = [ln for ln in r.output.splitlines() if ln.strip()][:lines]
        if first:
            out.append("    ```")
            out += [f"    {ln[:300]}" for ln in first]
            out.append("    ```")
    return "\n".join(out) if out else "(none)"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=__doc__.split("\n\n", 1)[1],
    )
    ap.add_argument("--sample", type=int, metavar="N", help="N cases spread over the categories")
    ap.add_argument("--seed", type=int, default=0, metavar="S")
    ap.add_argument(
        "--category", metavar="C", help=f"only these (comma-separated): {', '.join(CATEGORIES)}"
    )
    ap.add_argument("--only", metavar="ID,...", help="only these case ids")
    ap.add_argument("--jobs", type=int, default=2, metavar="J", help="cases at once (default 2)")
    ap.add_argument("--json", type=Path, metavar="FILE", help="also write every result as JSON")
    ap.add_argument(
        "--keep", type=Path, metavar="DIR", help="keep the case folders (failing ones) here"
    )
    ap.add_argument("--list", action="store_true", help="list the cases and exit")
    ap.add_argument(
        "--shared",
        type=Path,
        metavar="DIR",
        help="where the shared inputs (bombs, records) are made (default: a temp folder)",
    )
    ap.add_argument("--report", type=Path, metavar="FILE",
                    help="print the table and the failing cases of an earlier --json FILE")
    args = ap.parse_args(argv)
    if args.report:
        doc = json.loads(args.report.read_text())
        earlier = [Result(**r) for r in doc["results"]]
        print(f"{len(earlier)} cases, seed {doc['seed']}: {doc['wall_s']:.0f} s\n")
        print(summary_table(earlier))
        print("\n## Failing cases\n")
        print(failures(earlier))
        return 1 if any(r.broken for r in earlier) else 0
    t0 = time.perf_counter()
    shared = args.shared or Path(tempfile.mkdtemp(prefix="hostile-shared-"))
    prepare(shared)
    cases = all_cases()
    if args.category:
        cats = args.category.split(",")
        unknown = set(cats) - set(CATEGORIES)
        if unknown:
            ap.error(f"--category: unknown {', '.join(sorted(unknown))}")
        cases = [c for c in cases if c.category in cats]
    if args.only:
        ids = set(args.only.split(","))
        cases = [c for c in cases if c.id in ids]
    if args.sample:
        cases = sample(cases, args.sample, args.seed)
    if args.list:
        for c in cases:
            print(f"{c.id}\t{c.what}")
        return 0
    print("# python -m bench.hostile " + " ".join(argv if argv is not None else sys.argv[1:]))
    print(f"# {machine_line()}")
    before = repo_state()
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.with_suffix(".jsonl").write_text("")
    results: list[Result] = []
    done = 0
    # round-robin over the categories, so that a run cut short has seen every one
    by_cat = [[c for c in cases if c.category == k] for k in CATEGORIES]
    order = [c for group in zip_longest(*by_cat) for c in group if c is not None]
    with ThreadPoolExecutor(max(1, args.jobs)) as pool:
        for r in pool.map(lambda c: run_case(c, args.seed), order):
            results.append(r)
            done += 1
            if args.json:  # as they come, so that a run cut short still tells
                with args.json.with_suffix(".jsonl").open("a") as f:
                    f.write(json.dumps(r.as_dict()) + "\n")
            if set(r.broken) - {"Mesa cache"} or done % 25 == 0:
                print(
                    f"[{done}/{len(cases)}] {r.id} "
                    f"{'✗ ' + ', '.join(r.broken) if r.broken else '✓'}"
                    f" {r.what}",
                    file=sys.stderr,
                    flush=True,
                )
    rank = {c.id: i for i, c in enumerate(cases)}
    results.sort(key=lambda r: rank[r.id])
    if args.keep:
        for r in results:
            if r.broken:
                run_case(next(c for c in cases if c.id == r.id), args.seed, keep=args.keep)
    changed = sorted(
        k for k in set(before) | set(repo_state()) if before.get(k) != repo_state().get(k)
    )
    wall = time.perf_counter() - t0
    print(f"\n{len(results)} cases, seed {args.seed}, --jobs {args.jobs}: {wall:.0f} s\n")
    print(summary_table(results))
    print(
        f"\nThe checkout: {len(changed)} files changed during the run"
        + (
            " (others work in this tree too; not counted against a case): "
            + ", ".join(changed[:20])
            if changed
            else ""
        )
    )
    print("\n## Failing cases\n")
    print(failures(results))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(
            json.dumps(
                {"seed": args.seed, "wall_s": wall, "results": [r.as_dict() for r in results]},
                indent=1,
            )
        )
    return 1 if any(r.broken for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
