"""Methods a user would try instead of the paper's, run on the same candidate sets.

- ``gtsp`` (:mod:`planners.gtsp`): the problem as a generalised TSP solved by OR-Tools.
- ``robotsp``: the two-stage method of RoboTSP (Suarez-Ruiz, Pham, Ota, 2018): LKH on task-space
  (Euclidean) distances over all goals, without clustering, then the exact configuration search
  (DM) over that one order.
"""

from __future__ import annotations

import time

import numpy as np

from planners.instance import Instance
from planners.ordering import tour_order
from planners.solver import Solution, Solver, SolverOptions, home_position_in_object

__all__ = ["PEER_METHODS", "solve_robotsp"]

PEER_METHODS: tuple[str, ...] = ("robotsp", "gtsp")


def solve_robotsp(instance: Instance, *, seed: int = 0) -> Solution:
    """RoboTSP: one LKH tour over all goals by Euclidean distance, configurations by DM."""
    clock = time.perf_counter()
    solver = Solver(instance, SolverOptions(method="dm", seed=seed))
    order = [int(i) for i in tour_order(instance.goal_positions(), home_position_in_object(instance), seed=seed)]
    result = solver.solve_order(order)
    stats = {
        "orders_tried": 1,
        "orders_infeasible": 0 if result.path is not None else 1,
        "collision_checks": solver.graph.checks,
        "interrupted": False,
        "time_limit_reached": False,
    }
    settings = {"name": "robotsp", "search": "dm", "step": float(np.deg2rad(5.0)), "seed": seed}
    return Solution(
        instance,
        "robotsp",
        order if result.path is not None else None,
        result.path,
        result.working_time,
        time.perf_counter() - clock,
        settings,
        stats,
    )
