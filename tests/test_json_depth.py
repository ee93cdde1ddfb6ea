"""The strict reader's depth limit (validation.check_depth) held to generated documents: the
depth a recursive walk of the value finds, and the location of the first container past the
limit, against the linear scan's. Strings full of brackets, quotes and escapes must not
count; any formatting json.dumps produces must give the same verdict."""

from __future__ import annotations

import json
from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from batchrender.validation import JSONTooDeep, check_depth

#: strings that look like JSON structure from the inside
TRICKY = st.text(alphabet='[]{}",:\\ab \n\t\u00e9', max_size=8)
SCALARS = st.none() | st.booleans() | st.integers(-10, 10) | TRICKY
VALUES = st.recursive(SCALARS, lambda inner: st.lists(inner, max_size=3)
                      | st.dictionaries(TRICKY, inner, max_size=3), max_leaves=40)


def depth(v: Any) -> int:
    """Containers nested around the deepest value (a scalar alone: 0)."""
    if isinstance(v, list):
        return 1 + max(map(depth, v), default=0)
    if isinstance(v, dict):
        return 1 + max(map(depth, v.values()), default=0)
    return 0


def first_too_deep(v: Any, limit: int, loc: tuple[Any, ...] = (),
                   level: int = 0) -> tuple[Any, ...] | None:
    """The location of the first container (in document order) that opens level
    ``limit + 1``: the path to it, as the scan reports it."""
    if not isinstance(v, list | dict):
        return None
    if level == limit:
        return loc
    items = enumerate(v) if isinstance(v, list) else v.items()
    for k, x in items:
        hit = first_too_deep(x, limit, (*loc, k), level + 1)
        if hit is not None:
            return hit
    return None


@settings(max_examples=300, deadline=None)
@given(VALUES, st.integers(0, 6), st.sampled_from([None, 0, 2]),
       st.sampled_from([(", ", ": "), (",", ":")]))
def test_the_scan_agrees_with_a_walk_of_the_value(value: Any, limit: int, indent: int | None,
                                                  separators: tuple[str, str]) -> None:
    text = json.dumps(value, indent=indent, separators=separators, ensure_ascii=False)
    expected = first_too_deep(value, limit)
    try:
        check_depth(text, limit)
    except JSONTooDeep as e:
        assert depth(value) > limit
        assert e.loc == expected
        assert text[e.pos] in "[{"
    else:
        assert depth(value) <= limit and expected is None
