"""Damaged checkpoints: an agent, or a ``ValueError`` naming the file on one line.

The shipped checkpoints (``agents/checkpoints``: the pointer model's ``.pt``, the MaskablePPO
``.zip`` files and their weights-only ``.policy.pt`` files) are truncated at a random byte, have
random bytes overwritten or get random bytes in front, and are given to
:func:`armtable.agents.policies.load_agent`, the reader behind ``armtable evaluate`` and suite
agents (the zips with ``trust_checkpoint``: alone, without their policy files, they are refused
unread). (``tests/agents/test_bad_checkpoints.py``
checks the named kinds of damage through the command line.)
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

pytestmark = pytest.mark.fuzz
pytest.importorskip("torch")
pytest.importorskip("sb3_contrib")

from armtable.agents.planner import Planner  # noqa: E402
from armtable.agents.policies import REPOSITORY_ROOT, load_agent  # noqa: E402

_SHIPPED = sorted((REPOSITORY_ROOT / "agents" / "checkpoints").glob("*.[pz][ti]*"))


@st.composite
def _damaged(draw: st.DrawFn, data: bytes) -> bytes:
    kind = draw(st.sampled_from(["truncate", "overwrite", "prefix"]))
    if kind == "truncate":
        return data[: draw(st.integers(0, len(data) - 1))]
    if kind == "prefix":
        return draw(st.binary(min_size=1, max_size=64)) + data
    out = bytearray(data)
    for _ in range(draw(st.integers(1, 8))):
        at = draw(st.integers(0, len(out) - 1))
        chunk = draw(st.binary(min_size=1, max_size=16))
        out[at : at + len(chunk)] = chunk
    return bytes(out[: len(data)])


@pytest.mark.parametrize("shipped", _SHIPPED, ids=lambda p: p.name)
@given(data=st.data())
def test_a_damaged_checkpoint_loads_or_is_one_value_error(shipped, data):
    raw = data.draw(_damaged(shipped.read_bytes()))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / shipped.name
        path.write_bytes(raw)
        try:
            agent = load_agent(path, trust_checkpoint=path.suffix == ".zip")
        except ValueError as e:  # InputError is one
            assert str(e).startswith(str(path)) and "\n" not in str(e), repr(e)
            return
        assert isinstance(agent, Planner)
