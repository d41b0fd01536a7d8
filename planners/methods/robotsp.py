"""Peer method ``robotsp``: RoboTSP's two stages (Suarez-Ruiz, Pham, Ota, 2018) on our candidates.

LKH on task-space (Euclidean) distances over all goals, without clustering, then the exact
configuration search (DM) over that one order.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from armtable.planners.cell.timing import check_time_model
from armtable.planners.methods.paper import Solver, SolverOptions
from armtable.planners.ordering import tour_order
from armtable.planners.problem.candidates import FINE_STEP
from armtable.planners.problem.instance import Instance
from armtable.planners.search import SearchGraph
from armtable.planners.solution import Solution, SolveStats

__all__ = ["RobotspOptions", "solve_robotsp"]


@dataclass(frozen=True)
class RobotspOptions:
    """Options of the ``robotsp`` peer: the seed of its LKH tour and the time model DM minimises."""

    seed: int = 0
    time_model: str = "velocity"

    def __post_init__(self) -> None:
        check_time_model(self.time_model)


def solve_robotsp(
    instance: Instance, *, seed: int = 0, graph: SearchGraph | None = None, time_model: str = "velocity"
) -> Solution:
    """RoboTSP: one LKH tour over all goals by Euclidean distance, configurations by DM.

    ``graph``: a prebuilt :func:`~armtable.planners.search.build_graph` of ``instance`` (None: built
    here); ``time_model``: the move time DM minimises (:mod:`armtable.planners.cell.timing`).
    """
    clock = time.perf_counter() - (graph.build_time if graph is not None else 0.0)  # counts the candidates
    solver = Solver(instance, SolverOptions(method="dm", seed=seed, time_model=time_model), graph)
    order = [int(i) for i in tour_order(instance.goal_positions(), instance.home_tcp_in_object(), seed=seed)]
    result = solver.solve_order(order)
    feasible = result.path is not None
    stats = SolveStats(orders_tried=1, orders_infeasible=0 if feasible else 1, collision_checks=solver.graph.checks,
                       candidates_time_s=solver.graph.build_time)  # fmt: skip
    settings = {"name": "robotsp", "search": "dm", "step": FINE_STEP, "seed": seed,
                "collision": solver.graph.collision, "margin": solver.graph.margin,
                "time_model": solver.graph.time_model}  # fmt: skip
    return Solution(instance=instance, method="robotsp", order=order if feasible else None, path=result.path,
                    working_time=result.working_time, calc_time=time.perf_counter() - clock,
                    settings=settings, stats=stats.to_dict())  # fmt: skip
