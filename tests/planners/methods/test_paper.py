"""The paper's pipeline: every Table II method verifies, RS follows Table II, the outer loop, Ctrl-C."""

from __future__ import annotations

import json

import numpy as np
import pytest

from armtable.planners.methods.paper import METHODS, Solver, SolverOptions
from armtable.planners.problem.generator import random_instance
from armtable.planners.search import greedy_search
from armtable.planners.verify import verify_solution


@pytest.fixture(scope="module")
def inst():
    return random_instance(10, np.random.default_rng(5), name="ten")


@pytest.fixture(scope="module")
def solved(inst):
    return {m: Solver(inst, SolverOptions(method=m, time_limit=60, max_orders=4)).solve() for m in METHODS}


@pytest.mark.parametrize("method", list(METHODS))
def test_every_method_gives_a_verified_solution(inst, solved, method):
    sol = solved[method]
    assert sol.feasible
    data = sol.to_dict()
    assert data["format"] == "armtable-solution/1"
    assert len(data["path"]) == inst.n_goals + 2
    assert data["at_goal"] == list(range(1, inst.n_goals + 1))
    verdict = verify_solution(inst, json.loads(json.dumps(data)))
    assert verdict.valid, verdict.errors
    assert verdict.working_time == pytest.approx(sol.working_time)


def test_dm_not_worse_than_gm_on_the_same_order(inst):
    solver_gm = Solver(inst, SolverOptions(method="gm"))
    solver_dm = Solver(inst, SolverOptions(method="dm"))
    for cluster_order in ([0, 1, 2, 3, 4], [4, 2, 0, 1, 3], [1, 0, 3, 2, 4]):
        order = [int(i) for i in solver_gm.order_for(cluster_order)]
        assert solver_dm.solve_order(order).working_time <= solver_gm.solve_order(order).working_time + 1e-12


@pytest.mark.parametrize("method", ["rs_dm1", "rs_gm2"])
def test_rough_to_smooth_follows_table_ii(inst, method):
    solver = Solver(inst, SolverOptions(method=method))
    settings = METHODS[method]
    order = [int(i) for i in solver.order_for([0, 1, 2, 3, 4])]
    g = solver.graph
    rough = greedy_search(g, order, [g.select(i, solver._rough_idx) for i in order])
    rough_deg = np.rad2deg(rough.path[1:-1, 0])
    k1 = np.rad2deg(settings.rough_step)
    assert np.allclose((rough_deg + 180) / k1, np.round((rough_deg + 180) / k1)), "rough angles on the k1 grid"
    fine = solver.solve_order(order)
    fine_deg = np.rad2deg(fine.path[1:-1, 0])
    assert np.all(np.abs(fine_deg - rough_deg) <= 90 + 1e-9), "smooth stage within +-90 deg of the rough angle"
    assert np.allclose((fine_deg + 180) / 5, np.round((fine_deg + 180) / 5)), "smooth angles on the 5 deg grid"
    if settings.search == "dm":
        assert fine.working_time <= rough.working_time + 1e-12, "the rough path is inside the smooth graph"


def test_outer_loop_improves_on_its_first_order_and_respects_limits(inst):
    one = Solver(inst, SolverOptions(method="gm", max_orders=1)).solve()
    many = Solver(inst, SolverOptions(method="gm")).solve()
    assert one.stats["orders_tried"] == 1
    assert many.stats["orders_tried"] > 1
    assert many.working_time <= one.working_time
    quick = Solver(inst, SolverOptions(method="gm", time_limit=1e-6)).solve()
    assert quick.stats["orders_tried"] == 1 and quick.stats["time_limit_reached"]


def test_same_seed_same_solution(inst):
    a = Solver(inst, SolverOptions(method="rs_gm1", seed=3, max_orders=3)).solve()
    b = Solver(inst, SolverOptions(method="rs_gm1", seed=3, max_orders=3)).solve()
    assert a.order == b.order
    np.testing.assert_array_equal(a.path, b.path)


def test_ctrl_c_keeps_the_best_so_far(inst, monkeypatch):
    solver = Solver(inst, SolverOptions(method="gm"))
    real = solver.solve_order
    calls = {"n": 0}

    def interrupted_after_two(order):
        calls["n"] += 1
        if calls["n"] > 2:
            raise KeyboardInterrupt
        return real(order)

    monkeypatch.setattr(solver, "solve_order", interrupted_after_two)
    sol = solver.solve()
    assert sol.feasible and sol.stats["interrupted"] and sol.stats["orders_tried"] == 2
    assert verify_solution(inst, sol.to_dict(), check_collisions=False).valid
