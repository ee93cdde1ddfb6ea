"""The hostile campaign of issue 13 (bench/hostile.py) in its sampled form: 40 cases of the
corpus, five per category, drawn with a fixed seed, each run as a subprocess of the CLI beside
a good scene (or submission) and judged on the README's promises: exit code, no traceback, one
line naming the file (and JSON path), the good output, nothing outside --out, no leftovers,
no hang, peak memory. The whole corpus: ``python -m bench.hostile``."""

from __future__ import annotations

from pathlib import Path

import pytest

from bench.support.hostile_cases import CATEGORIES
from bench.support.hostile_runner import all_cases, prepare, run_case, sample

SEED = 20240613
N = 40


@pytest.fixture(scope="module")
def cases(tmp_path_factory: pytest.TempPathFactory) -> list[object]:
    prepare(tmp_path_factory.mktemp("hostile-shared"))
    # the long cases (endless loops, bombs graded, huge arrays) are in the full campaign only
    return list(sample(all_cases(), N, SEED, max_cost=8.0))


def test_the_corpus_has_every_category_and_a_thousand_cases(tmp_path: Path) -> None:
    prepare(tmp_path)
    every = all_cases()
    assert len(every) >= 1000
    assert {c.category for c in every} == set(CATEGORIES)
    assert len({c.id for c in every}) == len(every)


def test_the_sample_is_spread_and_reproducible(cases: list[object]) -> None:
    from bench.support.hostile_cases import Case

    picked = [c for c in cases if isinstance(c, Case)]
    assert len(picked) == N
    assert {c.category for c in picked} == set(CATEGORIES)
    again = sample(all_cases(), N, SEED, max_cost=8.0)
    assert [c.id for c in again] == [c.id for c in picked]


@pytest.mark.gl
def test_a_sample_of_the_corpus_breaks_no_promise(cases: list[object]) -> None:
    from concurrent.futures import ThreadPoolExecutor

    from bench.support.hostile_cases import Case

    picked = [c for c in cases if isinstance(c, Case)]
    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(lambda c: run_case(c, SEED), picked))
    broken = [f"{r.id} ({r.what}): {'; '.join(r.why)}" for r in results if r.broken]
    assert broken == [], "\n".join(broken)
