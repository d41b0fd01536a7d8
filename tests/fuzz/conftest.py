"""Fuzz targets share small valid documents to damage: a 3-goal instance and its GM solution."""

from __future__ import annotations

import json

import numpy as np
import pytest

from armtable.planners.methods import make_options, solve
from armtable.planners.problem.generator import random_instance
from armtable.planners.problem.instance import Instance

pytestmark = pytest.mark.fuzz


@pytest.fixture(scope="session")
def small_instance() -> Instance:
    """Three goals on one face each (seed 1): cheap to solve and to verify."""
    return random_instance(3, np.random.default_rng(1), name="fuzz_n3")


@pytest.fixture(scope="session")
def small_solution(small_instance: Instance) -> dict:
    solution = solve(small_instance, "gm", make_options("gm", max_orders=1))
    assert solution.feasible
    return json.loads(json.dumps(solution.to_dict()))
