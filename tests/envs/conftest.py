"""Shared pieces of the env tests: a small pool of instances and one DM reference solved once."""

from __future__ import annotations

import os

os.environ.setdefault("MPLBACKEND", "Agg")  # before anything imports pyplot: no windows in tests

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest

from armtable.envs.generator import RandomInstanceGenerator
from armtable.planners.methods.paper import Solver, SolverOptions
from armtable.planners.problem.generator import random_instance
from armtable.planners.problem.instance import Instance
from armtable.planners.search import SearchGraph, SearchResult


@dataclass
class DMCase:
    """An instance, the paper's first order of it and DM's answer for that order."""

    instance: Instance
    order: list[int]
    result: SearchResult
    graph: SearchGraph


@pytest.fixture(scope="session")
def pool() -> RandomInstanceGenerator:
    """Three instances of 4..6 goals (5, 6 and 6 with this seed), built when first drawn."""
    return RandomInstanceGenerator((4, 6), pool_size=3, pool_seed=0)


@pytest.fixture(scope="session")
def dm_case() -> DMCase:
    instance = random_instance(4, np.random.default_rng(1), name="dm-case")
    # The solver's own first order: with max_orders=1 solve() evaluates only the initial cluster order.
    solver = Solver(instance, SolverOptions(method="dm", max_orders=1))
    first = solver.solve()
    assert first.feasible
    result = solver.solve_order(first.order)  # what Solver(inst, SolverOptions(method="dm")).solve_order gives
    assert result.path is not None
    assert result.working_time == pytest.approx(first.working_time, rel=1e-12)
    return DMCase(instance, [int(g) for g in first.order], result, solver.graph)


def _masked_choice(rng: np.random.Generator, mask: np.ndarray) -> int:
    allowed = np.flatnonzero(mask)
    assert len(allowed), "no allowed action in a non-terminal state"
    return int(rng.choice(allowed))


@pytest.fixture(scope="session")
def masked_choice() -> Callable[[np.random.Generator, np.ndarray], int]:
    """``masked_choice(rng, mask)``: a uniformly random allowed action."""
    return _masked_choice
