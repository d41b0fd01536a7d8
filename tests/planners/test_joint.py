"""Joint optimisation: incremental screening equals a full first DM round, and results verify."""

from __future__ import annotations

import numpy as np
import pytest

from planners.generator import random_instance
from planners.joint import JointOptimizer, JointOptions, OrderTables, _apply, _moves
from planners.peers import solve_robotsp
from planners.verify import verify_solution


@pytest.fixture(scope="module")
def inst():
    return random_instance(8, np.random.default_rng(9), name="eight")


def test_incremental_screen_equals_full_tables_and_bounds_dm(inst):
    opt = JointOptimizer(inst, JointOptions(start_method="gm"))
    g = opt.graph
    order = [int(i) for i in opt.solver.order_for([0, 1, 2, 3, 4])]
    assert OrderTables(g, order).value <= opt.exact(order) + 1e-12
    rng = np.random.default_rng(0)
    moves = _moves(len(order), 6, rng)[:25]
    for move in moves:
        candidate = _apply(order, move)
        assert sorted(candidate) == sorted(order)
        tables = OrderTables(g, order)  # what the search knows now
        screened = tables.screen(candidate)
        assert screened == pytest.approx(OrderTables(g, candidate).value, rel=1e-12, abs=1e-12)
        # A lower bound on the exact DM value of the candidate.
        assert screened <= opt.exact(candidate) + 1e-12


def test_joint_improves_or_keeps_the_start_and_verifies(inst):
    sol = JointOptimizer(
        inst, JointOptions(start_method="gm", start_max_orders=2, max_evaluations=100, time_limit=120)
    ).solve()
    assert sol.feasible
    assert sol.working_time <= sol.stats["start_working_time_s"] + 1e-12
    # The second start: LKH on the cheapest-move matrix, placed by DM; joint never ends above it.
    from planners.bound import goal_distance_matrix
    from planners.ordering import matrix_tour_order

    opt = JointOptimizer(inst, JointOptions(start_method="gm"))
    matrix_order = [int(g) for g in matrix_tour_order(goal_distance_matrix(opt.graph))]
    assert sol.working_time <= opt.exact(matrix_order) + 1e-12
    assert sol.stats["start_used"] in ("gm", "matrix_lkh")
    assert sol.stats["evaluations"] <= 100
    verdict = verify_solution(inst, sol.to_dict())
    assert verdict.valid, verdict.errors


def test_joint_is_deterministic_for_a_seed(inst):
    a = JointOptimizer(inst, JointOptions(start_method="gm", start_max_orders=2, max_evaluations=60, seed=4)).solve()
    b = JointOptimizer(inst, JointOptions(start_method="gm", start_max_orders=2, max_evaluations=60, seed=4)).solve()
    assert a.order == b.order and a.working_time == b.working_time


def test_robotsp_peer_verifies(inst):
    sol = solve_robotsp(inst)
    assert sol.feasible
    assert verify_solution(inst, sol.to_dict()).valid
