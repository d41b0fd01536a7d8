"""``--method exact``: the optimum equals brute force (every order x DM), beats every method, verifies."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from armtable.cli import main
from armtable.planners.fileio import InputError
from armtable.planners.methods import make_options, solve
from armtable.planners.methods.exact import MAX_GOALS, ExactOptions, ExactSolver
from armtable.planners.problem.generator import random_instance
from armtable.planners.problem.instance import Instance, save_instance
from armtable.planners.search import SearchGraph, build_graph, dijkstra_search
from armtable.planners.verify import verify_solution


def brute_force(graph: SearchGraph) -> float:
    """The least T over every order (one of each reversed pair: moves are symmetric), each placed by DM.

    DM gets the graph exact searched: its collision verdicts are a cache (each the kernel's verdict), not an answer.
    """
    instance_goals = len(graph.q)
    best = np.inf
    for order in itertools.permutations(range(instance_goals)):
        if order[0] > order[-1]:
            continue
        result = dijkstra_search(graph, order, [graph.select(g) for g in order], cutoff=best)
        if result.path is not None and result.working_time < best:
            best = result.working_time
    return best


def _check_exact(instance: Instance) -> None:
    graph = build_graph(instance)
    sol = solve(instance, "exact", graph=graph)
    assert sol.feasible and sol.stats["optimal"] and sol.stats["proven"]
    assert sol.working_time == pytest.approx(brute_force(graph), rel=1e-9)
    assert sol.stats["lower_bound_s"] == sol.working_time and sol.stats["gap_to_lower_bound"] == 0.0
    assert sorted(sol.order) == list(range(instance.n_goals)) and len(sol.path) == instance.n_goals + 2
    assert verify_solution(instance, sol.to_dict()).valid


@pytest.mark.parametrize(("n", "seed"), [(3, 1), (4, 2), (5, 3), (6, 4)])
def test_exact_equals_brute_force(n, seed):
    _check_exact(random_instance(n, np.random.default_rng(seed), name=f"n{n}"))


@pytest.mark.slow
def test_exact_equals_brute_force_on_seven_goals():
    _check_exact(random_instance(7, np.random.default_rng(7), name="n7"))


def test_exact_is_at_most_every_other_method():
    instance = random_instance(6, np.random.default_rng(21), name="six")
    graph = build_graph(instance)
    exact = solve(instance, "exact", graph=graph)
    others = {
        "gm": make_options("gm"), "dm": make_options("dm"), "rs_dm1": make_options("rs_dm1"),
        "joint": make_options("joint", max_kicks=3, time_limit=20.0),
    }  # fmt: skip
    for name, options in others.items():
        sol = solve(instance, name, options, graph=graph)
        assert sol.feasible
        if sol.stats.get("via_points", 0) == 0:  # exact's optimum is over straight moves
            assert exact.working_time <= sol.working_time + 1e-9, name


def test_the_time_limit_keeps_the_upper_start_unproven():
    instance = random_instance(4, np.random.default_rng(2), name="four")
    graph = build_graph(instance)
    optimum = solve(instance, "exact", graph=graph).working_time
    sol = ExactSolver(instance, ExactOptions(time_limit=1e-3), build_graph(instance)).solve()
    assert sol.stats["time_limit_reached"] and not sol.stats["proven"] and not sol.stats["optimal"]
    assert sol.feasible and sol.working_time >= optimum - 1e-9
    assert sol.working_time == sol.stats["upper_start_s"]


def test_too_many_goals_is_a_one_line_error_exit_2(tmp_path, capsys):
    big = random_instance(MAX_GOALS + 1, np.random.default_rng(0), name="big")
    with pytest.raises(InputError, match=f"N <= {MAX_GOALS}"):
        solve(big, "exact")
    path = save_instance(big, tmp_path / "big.json")
    out = tmp_path / "sol.json"
    capsys.readouterr()
    assert main(["solve", str(path), "--method", "exact", "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"N <= {MAX_GOALS}" in err[0] and "big" in err[0]
    assert not out.exists()


def test_cli_exact_writes_a_verified_optimum_with_its_own_bound(tmp_path, capsys):
    instance = random_instance(5, np.random.default_rng(3), name="five")
    path = save_instance(instance, tmp_path / "five.json")
    out = tmp_path / "sol.json"
    assert main(["solve", str(path), "--method", "exact", "--quiet", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["stats"]["optimal"] and data["stats"]["bound_method"] == "exact_held_karp"
    assert data["stats"]["lower_bound_s"] == data["working_time_s"]
    assert main(["verify", str(path), str(out)]) == 0


def test_ctrl_c_keeps_the_best_plan_known_unproven(monkeypatch):
    import armtable.planners.methods.exact as exact_module

    instance = random_instance(4, np.random.default_rng(2), name="four")
    real, calls = exact_module.held_karp_layer, []

    def interrupted(*args):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(exact_module, "held_karp_layer", interrupted)
    sol = ExactSolver(instance, ExactOptions()).solve()
    assert sol.stats["interrupted"] and not sol.stats["proven"] and not sol.stats["optimal"]
    assert sol.feasible and sol.working_time == sol.stats["upper_start_s"]
    assert verify_solution(instance, sol.to_dict()).valid
    assert "lower_bound_s" not in sol.stats  # no round finished: no bound of its own
