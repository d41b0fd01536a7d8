"""Via points: a move with no collision-free straight line goes through the home pose instead."""

from __future__ import annotations

import numpy as np

from armtable.planners.methods.paper import Solver, SolverOptions
from armtable.planners.problem.generator import random_instance
from armtable.planners.search import HOME, VIA
from armtable.planners.solution import Solution
from armtable.planners.verify import verify_solution


def test_a_blocked_move_is_routed_through_a_via_point():
    inst = random_instance(5, np.random.default_rng(8), name="five")
    solver = Solver(inst, SolverOptions(method="dm"))
    g = solver.graph
    order = [int(i) for i in solver.order_for([0, 1, 2, 3, 4])]
    # Declare every straight move between the 2nd and 3rd goal colliding (the planner's own
    # knowledge only; python-fcl in the verifier knows better but never sees those moves).
    a, b = order[1], order[2]
    g.state(a, b)[:] = 2
    result = solver.solve_order(order)
    assert result.path is not None
    assert result.stages == [HOME, order[0], order[1], VIA, *order[2:], HOME]
    via_row = result.path[3]
    np.testing.assert_allclose(via_row[1:], inst.home[1:])
    # The solution with its via row verifies independently.
    sol = Solution(instance=inst, method="dm", order=order, path=result.path, working_time=result.working_time,
                   calc_time=0.0, settings={}, stages=result.stages)
    data = sol.to_dict()
    assert data["at_goal"] == [1, 2, 4, 5, 6]
    assert len(data["path"]) == inst.n_goals + 3
    verdict = verify_solution(inst, data)
    assert verdict.valid, verdict.errors
    # Without via points the same order has no path.
    strict = Solver(inst, SolverOptions(method="dm", via_points=False))
    strict.graph.state(a, b)[:] = 2
    assert strict.solve_order(order).path is None
