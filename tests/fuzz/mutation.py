"""Hypothesis strategies that damage JSON documents and files the way real inputs get damaged.

:func:`mutated` takes a valid document (an instance, a solution, a suite) and applies 1..k
edits at random places of its tree: a value replaced by a hostile one (huge or tiny numbers,
NaN, infinity, integers beyond 64 bits, wrong types), a numeric value scaled or nudged (the
plausible-but-wrong kind: a joint a little past its limit), a key deleted or added, a list
truncated, emptied or given a duplicate. :func:`damaged_text` then optionally damages the
serialised file itself (truncated, emptied, made non-UTF-8 or random bytes).
"""

from __future__ import annotations

import copy
import json
import math
from typing import Any

from hypothesis import strategies as st

__all__ = ["HOSTILE_VALUES", "damaged_text", "hostile_value", "mutated"]

#: Values that broke or could break parsers: magnitudes, non-finite floats, big ints, wrong types.
HOSTILE_VALUES: tuple[Any, ...] = (
    1e308, -1e308, 1e20, -1e20, 1e6, -1e6, 2**63, -(2**63) - 1, 2**64, 10**400, -(10**400),
    math.nan, math.inf, -math.inf, 1e-320, 0, -1, 0.5, 1.5, True, False, None, "", "x", "1.0",
    [], {}, [[]], [1e308] * 7, [None] * 7, {"a": 1},
)


def hostile_value() -> st.SearchStrategy[Any]:
    """A value meant to break a reader: one of :data:`HOSTILE_VALUES`, or any float, int or short text."""
    return st.one_of(
        st.sampled_from(HOSTILE_VALUES),
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(min_value=-(2**70), max_value=2**70),
        st.text(max_size=8),
    )


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every place in a JSON tree: a tuple of keys/indices from the root (the root is ``()``)."""
    out = [prefix]
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, (*prefix, i))
    return out


def _get(node: Any, path: tuple[Any, ...]) -> Any:
    for key in path:
        node = node[key]
    return node


@st.composite
def mutated(draw: st.DrawFn, document: Any, max_edits: int = 3) -> Any:
    """A copy of ``document`` with 1..``max_edits`` random edits (see the module docstring)."""
    doc = copy.deepcopy(document)
    for _ in range(draw(st.integers(1, max_edits))):
        path = draw(st.sampled_from(_paths(doc)))
        value = _get(doc, path)
        ops = ["replace"]
        if isinstance(value, int | float) and not isinstance(value, bool):
            ops += ["scale", "nudge"]
        if isinstance(value, list):
            ops += ["truncate", "duplicate", "empty"] if value else []
        if isinstance(value, dict):
            ops += ["delete_key", "add_key"] if value else ["add_key"]
        op = draw(st.sampled_from(ops))
        if op == "replace":
            new: Any = copy.deepcopy(draw(hostile_value()))  # HOSTILE_VALUES holds lists: never share them
        elif op == "scale":
            factor = draw(st.sampled_from([-1.0, 0.0, 1.001, 1.1, 2.0, 10.0, 1e3, 1e9]))
            try:
                new = value * factor
            except OverflowError:  # an integer beyond float range
                new = math.copysign(math.inf, factor) if value > 0 else -math.copysign(math.inf, factor)
        elif op == "nudge":
            try:
                new = value + draw(st.floats(-0.5, 0.5, allow_nan=False))
            except OverflowError:
                new = math.inf
        elif op == "truncate":
            new = value[: draw(st.integers(0, len(value) - 1))]
        elif op == "duplicate":
            new = [*value, copy.deepcopy(value[draw(st.integers(0, len(value) - 1))])]
        elif op == "empty":
            new = []
        elif op == "delete_key":
            key = draw(st.sampled_from(sorted(value)))
            new = {k: v for k, v in value.items() if k != key}
        else:
            new = {**value, draw(st.text(max_size=6)): copy.deepcopy(draw(hostile_value()))}
        if not path:
            doc = new
        else:
            _get(doc, path[:-1])[path[-1]] = new
    return doc


@st.composite
def damaged_text(draw: st.DrawFn, document: Any) -> bytes:
    """``document`` as JSON bytes, then maybe damaged as a file: truncated, empty, non-UTF-8 or noise."""
    data = json.dumps(document).encode()
    kind = draw(st.sampled_from(["intact"] * 6 + ["truncated", "empty", "non_utf8", "noise"]))
    if kind == "truncated":
        return data[: draw(st.integers(0, max(0, len(data) - 1)))]
    if kind == "empty":
        return b""
    if kind == "non_utf8":
        at = draw(st.integers(0, len(data)))
        return data[:at] + b"\xff\xfe" + data[at:]
    if kind == "noise":
        return draw(st.binary(max_size=64))
    return data
