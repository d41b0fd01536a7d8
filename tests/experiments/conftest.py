"""A tiny suite (gm and rs_gm1 on two random objects of 6 and 8 goals) and one local run of it."""

from __future__ import annotations

from pathlib import Path

import pytest

from armtable.experiments.runner import run_suite

TINY_SUITE = """\
name: tiny
time_limit: 120
instances:
  - random: {goals: [6, 8], seeds: [4]}
methods:
  - {method: gm, max_orders: 2}
  - {method: rs_gm1, max_orders: 2}
"""


@pytest.fixture(scope="session")
def tiny_suite(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("suite") / "tiny.yaml"
    path.write_text(TINY_SUITE)
    return path


@pytest.fixture(scope="session")
def local_run(tiny_suite: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tiny suite run once with two local worker processes; tests must not modify it."""
    out = tmp_path_factory.mktemp("local") / "out"
    run_suite(str(tiny_suite), out, workers=2, progress=False)
    return out
