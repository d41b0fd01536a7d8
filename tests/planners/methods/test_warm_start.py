"""Warm starts of ``joint`` (``JointOptions.start_order``, ``read_order``): the result is never
above the given order's DM value, a list of goal ids and a solution file give the same start,
and bad orders are one-line errors naming the file and the field."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from armtable.planners.fileio import InputError
from armtable.planners.methods.joint import JointOptimizer, JointOptions
from armtable.planners.problem.generator import random_instance
from armtable.planners.search import build_graph
from armtable.planners.solution import read_order
from armtable.planners.verify import verify_solution

N = 8


@pytest.fixture(scope="module")
def inst():
    return random_instance(N, np.random.default_rng(9), name="eight")


@pytest.fixture(scope="module")
def graph(inst):
    """One graph for every run of the module (its collision verdicts are cached and shared)."""
    return build_graph(inst)


@pytest.fixture(scope="module")
def cold(inst, graph):
    """A short cold joint run: the gm pipeline (2 orders), the matrix start, 2 kicks."""
    return JointOptimizer(inst, JointOptions(start_method="gm", start_max_orders=2, max_kicks=2), graph).solve()


def _warm(inst, graph, order, **kw):
    options = JointOptions(start_order=tuple(order), **{"start_method": "none", "matrix_start": False, **kw})
    return JointOptimizer(inst, options, graph).solve()


@settings(max_examples=20)
@given(perm=st.permutations(list(range(N))), kicks=st.integers(0, 2), tiny_limit=st.booleans())
def test_the_warm_result_is_never_above_the_given_orders_dm_value(inst, graph, perm, kicks, tiny_limit):
    """Property: whatever order is given, and even when the time limit stops the run at once."""
    opt = JointOptimizer(inst, JointOptions(start_method="none"), graph)
    given_t = opt.exact(perm)
    sol = _warm(inst, graph, perm, max_kicks=kicks, time_limit=1e-3 if tiny_limit else 60.0)
    if np.isfinite(given_t):
        assert sol.feasible
        assert sol.working_time <= given_t + 1e-12
        assert sol.stats["start_working_times_s"]["start_order"] == pytest.approx(given_t, rel=1e-12)
        assert sorted(sol.order) == list(range(N))
    else:
        assert sol.working_time <= given_t
    assert sol.stats["start_method"] == "none" and sol.stats["orders_tried"] == 1
    assert sol.settings["start_order"] == tuple(perm)
    if tiny_limit:
        assert sol.stats["time_limit_reached"] and sol.stats["kicks"] == 0


def test_a_start_that_is_already_the_best_order_found_is_kept_or_improved(inst, graph, cold):
    assert cold.feasible
    for kw in ({}, {"start_method": "gm", "start_max_orders": 2, "matrix_start": True}):
        sol = _warm(inst, graph, cold.order, max_kicks=2, **kw)
        assert sol.working_time <= cold.working_time + 1e-12
        assert sol.stats["start_working_times_s"]["start_order"] == pytest.approx(cold.working_time, rel=1e-12)
        assert sol.stats["improvements"][0][1] == pytest.approx(cold.working_time, rel=1e-12)
    assert set(sol.stats["start_working_times_s"]) == {"start_order", "gm", "matrix_lkh"}
    verdict = verify_solution(inst, sol.to_dict())
    assert verdict.valid, verdict.errors


def test_a_list_of_goal_ids_and_a_solution_file_give_the_same_start(inst, graph, cold, tmp_path):
    solution = tmp_path / "cold.json"
    solution.write_text(json.dumps(cold.to_dict()))
    ids = inst.goal_ids()
    listing = tmp_path / "ids.json"
    listing.write_text(json.dumps([ids[i] for i in cold.order]))
    assert read_order(solution, inst) == read_order(listing, inst) == cold.order
    a, b = (_warm(inst, graph, read_order(p, inst), max_kicks=1, seed=2) for p in (solution, listing))
    assert a.order == b.order and a.working_time == b.working_time


def _ids(inst) -> list[str]:
    return inst.goal_ids()


@pytest.mark.parametrize(
    ("content", "field", "reason"),
    [
        (lambda ids: 3, "", "expected a solution"),
        (lambda ids: {"format": "other/1", "order": ids}, "format", "expected 'armtable-solution/1'"),
        (lambda ids: {"format": "armtable-solution/1", "order": ids}, "instance", "missing"),
        (lambda ids: {"format": "armtable-solution/1", "instance": "obj2", "order": ids}, "instance", "for 'obj2'"),
        (lambda ids: {"format": "armtable-solution/1", "instance": "eight"}, "order", "missing"),
        (lambda ids: {"format": "armtable-solution/1", "instance": "eight", "order": "g0"}, "order", "expected a list"),
        (lambda ids: {"format": "armtable-solution/1", "instance": "eight", "order": [*ids, "g0"]}, "order",
         "9 goal ids, but instance 'eight' has 8 goals"),
        (lambda ids: ids[:-1], "order", "7 goal ids"),
        (lambda ids: [*ids[:-1], ids[0]], "order[7]", "repeated (also order[0])"),
        (lambda ids: [*ids[:-1], "nope"], "order[7]", "unknown goal id 'nope'"),
        (lambda ids: [*ids[:-1], 7], "order[7]", "expected a goal id (a string), got 7"),
        (lambda ids: [*ids[:-1], None], "order[7]", "got None"),
    ],
)  # fmt: skip
def test_a_bad_order_file_is_one_line_naming_the_file_and_field(inst, tmp_path, content, field, reason):
    path = tmp_path / "start.json"
    path.write_text(json.dumps(content(_ids(inst))))
    with pytest.raises(InputError) as err:
        read_order(path, inst)
    message = str(err.value)
    assert "\n" not in message and message.startswith(f"{path}: {field + ': ' if field else ''}"), message
    assert reason in message and err.value.field == field


def test_joint_options_check_the_start_order(inst, graph):
    with pytest.raises(ValueError, match="permutation"):
        JointOptions(start_order=(0, 0, 1))
    with pytest.raises(ValueError, match="integers"):
        JointOptions(start_order=(0, 1.0))
    with pytest.raises(ValueError, match="needs a start_order"):
        JointOptions(start_method="none", matrix_start=False)
    with pytest.raises(ValueError, match="start_method"):
        JointOptions(start_method="nope")
    assert JointOptions(start_order=[1, 0]).start_order == (1, 0)  # a list is taken as a tuple
    with pytest.raises(ValueError, match="3 goals"):
        JointOptimizer(inst, JointOptions(start_order=(0, 1, 2)), graph)


def test_none_with_the_matrix_start_only(inst, graph):
    sol = JointOptimizer(inst, JointOptions(start_method="none", max_kicks=0), graph).solve()
    assert sol.feasible and sol.stats["start_used"] == "matrix_lkh"
    assert set(sol.stats["start_working_times_s"]) == {"matrix_lkh"}
    assert sol.working_time <= sol.stats["start_working_time_s"] + 1e-12


def test_a_time_out_inside_a_local_search_keeps_what_it_reached(inst, graph, monkeypatch):
    """The limit strikes at the second check: after one configuration tour improved a poor order."""
    import armtable.planners.methods.joint as joint

    calls = []

    def check_time(self):
        calls.append(1)
        if len(calls) == 2:
            raise joint._TimeUpError

    monkeypatch.setattr(joint.JointOptimizer, "_check_time", check_time)
    poor = list(range(N))[::-1]
    sol = _warm(inst, graph, poor, max_kicks=5)
    given = sol.stats["start_working_times_s"]["start_order"]
    assert sol.stats["time_limit_reached"] and len(calls) == 2
    assert sol.stats["configuration_tours"] == 1 and sol.working_time < given - 1e-9
    assert sol.stats["improvements"][-1][1] == sol.working_time
    assert verify_solution(inst, sol.to_dict()).valid
