"""The method registry: options per method, its checks, and one graph shared without changing a plan."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from armtable.planners.methods import REGISTRY, make_options, method_fields, solve
from armtable.planners.methods.paper import Solver, SolverOptions
from armtable.planners.problem.generator import random_instance
from armtable.planners.search import build_graph


@pytest.fixture(scope="module")
def inst():
    return random_instance(8, np.random.default_rng(11), name="eight")


@pytest.mark.parametrize("method", list(REGISTRY))
def test_every_method_has_its_options_and_refuses_unknown_fields(method):
    spec = REGISTRY[method]
    options = make_options(method)
    assert isinstance(options, spec.options)
    if spec.takes_method:
        assert options.method == method
    assert set(method_fields(method)) <= {f.name for f in dataclasses.fields(spec.options)} - {"method", "seed"}
    with pytest.raises(ValueError, match="no option 'nope'"):
        make_options(method, nope=1)


def test_unknown_method_and_wrong_options_type_are_refused(inst):
    with pytest.raises(ValueError, match="unknown method 'nope'"):
        make_options("nope")
    with pytest.raises(TypeError, match="joint takes JointOptions"):
        solve(inst, "joint", make_options("dm"))


def test_command_line_rules_belong_to_the_method():
    assert make_options("gtsp", from_cli=True, time_limit=1200.0).time_limit == REGISTRY["gtsp"].options.time_limit
    assert make_options("gtsp", from_cli=True, time_limit=5.0).time_limit == 5.0
    assert make_options("dm", from_cli=True, time_limit=1200.0).time_limit == 1200.0


@pytest.mark.parametrize("method", ["gm", "rs_dm1", "robotsp"])
def test_a_prebuilt_graph_gives_the_same_plan_and_counts_the_candidates(inst, method):
    options = make_options(method, max_orders=2) if REGISTRY[method].takes_method else None
    alone = solve(inst, method, options)
    graph = build_graph(inst)
    shared = solve(inst, method, options, graph=graph)
    assert shared.order == alone.order and shared.working_time == alone.working_time
    np.testing.assert_array_equal(shared.path, alone.path)
    for sol in (alone, shared):
        assert 0.0 < sol.stats["candidates_time_s"] <= sol.calc_time
    assert shared.stats["candidates_time_s"] == graph.build_time


def test_a_graph_of_another_grid_is_refused(inst):
    coarse = build_graph(inst, step=np.deg2rad(10.0))
    with pytest.raises(ValueError, match="another table step"):
        Solver(inst, SolverOptions(method="dm"), coarse)
