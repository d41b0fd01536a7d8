"""``--method gtsp_lkh``: never below the proven optimum, never above its warm start, valid, reproducible."""

from __future__ import annotations

import json

import numpy as np
import pytest

from armtable.cli import main
from armtable.planners.methods import make_options, solve
from armtable.planners.problem.generator import random_instance
from armtable.planners.problem.instance import save_instance
from armtable.planners.search import build_graph
from armtable.planners.verify import path_working_time, verify_solution

pytest.importorskip("elkai")

#: Reproducible runs: the warm start converges within its limit and LKH's time limit is never reached.
SHORT = {"max_lkh_calls": 3, "time_limit": 120.0, "start_time_limit": 60.0}


@pytest.fixture(scope="module", params=[(5, 3), (6, 4), (6, 21)], ids=lambda p: f"n{p[0]}s{p[1]}")
def case(request):
    n, seed = request.param
    instance = random_instance(n, np.random.default_rng(seed), name=f"n{n}s{seed}")
    graph = build_graph(instance)
    optimum = solve(instance, "exact", graph=graph)
    assert optimum.stats["proven"]
    return instance, optimum.working_time


def test_at_least_the_optimum_at_most_the_warm_start_and_valid(case):
    instance, optimum = case
    sol = solve(instance, "gtsp_lkh", make_options("gtsp_lkh", **SHORT))  # a graph of its own
    assert sol.feasible and sorted(sol.order) == list(range(instance.n_goals))
    assert sol.working_time >= optimum - 1e-9
    assert sol.working_time <= sol.stats["start_working_time_s"] + 1e-12
    assert sol.working_time == pytest.approx(path_working_time(instance, sol.path, "velocity"), rel=1e-12)
    assert verify_solution(instance, sol.to_dict()).valid
    assert sol.stats["lkh_calls"] == 3 and sol.stats["gtsp_lkh_nodes"][0] >= instance.n_goals + 1


def test_the_matrix_start_and_a_tiny_pruned_set_still_verify(case):
    instance, optimum = case
    options = make_options("gtsp_lkh", start_method="none", node_budget=1, min_per_goal=2, **SHORT)
    sol = solve(instance, "gtsp_lkh", options)
    assert sol.stats["start_used"] == "matrix_lkh" and sol.stats["gtsp_lkh_nodes"][0] <= 1 + 3 * instance.n_goals
    assert optimum - 1e-9 <= sol.working_time <= sol.stats["start_working_time_s"] + 1e-12
    assert verify_solution(instance, sol.to_dict()).valid


def test_same_seed_same_result():
    instance = random_instance(7, np.random.default_rng(8), name="seven")
    runs = [solve(instance, "gtsp_lkh", make_options("gtsp_lkh", seed=5, **SHORT)) for _ in range(2)]
    assert runs[0].order == runs[1].order and runs[0].working_time == runs[1].working_time
    np.testing.assert_array_equal(runs[0].path, runs[1].path)
    assert runs[0].stats["improvements"][-1][1] == runs[1].stats["improvements"][-1][1]


def test_tsp_ortools_and_bad_options_are_clear_exit_2_errors(tmp_path, capsys):
    with pytest.raises(ValueError, match="no LKH-free mode"):
        make_options("gtsp_lkh", tsp="ortools")
    with pytest.raises(ValueError, match="node_budget"):
        make_options("gtsp_lkh", node_budget=0)
    path = save_instance(random_instance(5, np.random.default_rng(3), name="five"), tmp_path / "five.json")
    out = tmp_path / "sol.json"
    capsys.readouterr()
    assert main(["solve", str(path), "--method", "gtsp_lkh", "--tsp", "ortools", "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "Traceback" not in "\n".join(err) and "tsp must be 'lkh'" in err[-1] and "gtsp" in err[-1]
    assert not out.exists()


def test_the_command_line_solves_and_records_its_stats(tmp_path):
    path = save_instance(random_instance(5, np.random.default_rng(3), name="five"), tmp_path / "five.json")
    out = tmp_path / "sol.json"
    assert main(["solve", str(path), "--method", "gtsp_lkh", "--time-limit", "8", "--quiet", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["method"] == "gtsp_lkh" and data["settings"]["tsp"] == "lkh"
    assert data["stats"]["lkh_calls"] >= 1 and data["working_time_s"] <= data["stats"]["start_working_time_s"]
    assert main(["verify", str(path), str(out)]) == 0


def test_ctrl_c_keeps_the_best_plan_so_far(monkeypatch):
    import armtable.planners.methods.gtsp_lkh as module

    real, calls = module.solve_lkh_problem, []

    def interrupted_second_call(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(module, "solve_lkh_problem", interrupted_second_call)
    instance = random_instance(6, np.random.default_rng(4), name="six")
    sol = solve(instance, "gtsp_lkh", make_options("gtsp_lkh", **SHORT))
    assert sol.stats["interrupted"] and sol.stats["lkh_calls"] == 1 and sol.feasible
    assert sol.working_time <= sol.stats["start_working_time_s"] + 1e-12
    assert verify_solution(instance, sol.to_dict()).valid
