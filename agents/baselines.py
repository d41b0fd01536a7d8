"""Classical baseline orders as :class:`~armtable.agents.planner.Planner` objects (no torch).

- :class:`NearestNeighbourOrder` - the Euclidean nearest-neighbour order from home;
- :class:`ClusteredLKHOrder` - the paper's first order: face clusters by 2-opt, LKH inside;
- :class:`MatrixLKHOrder` - LKH on the cheapest-move matrix the pointer model is trained on;

The two LKH baselines keep their names but take ``tsp="ortools"`` to solve their TSPs by OR-Tools
routing instead (LKH-free; ``armtable evaluate --tsp ortools``).
- :class:`GreedyMoveOrder` - ``greedy_move``: always the goal with the quickest collision-free move
  (GM's rule over goals and configurations); its own path, and its order for any placement.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from armtable.agents.features import InstanceTensors, instance_tensors
from armtable.agents.planner import Plan, Planner
from armtable.planners.cell.moves import check_collision_mode
from armtable.planners.ordering import (
    DEFAULT_TSP,
    check_tsp,
    matrix_tour_order,
    nearest_neighbour_baseline,
    paper_first_order,
)
from armtable.planners.problem.instance import Instance
from armtable.planners.search import build_graph, greedy_move

__all__ = [
    "BASELINES",
    "ClusteredLKHOrder",
    "GreedyMoveOrder",
    "MatrixLKHOrder",
    "NearestNeighbourOrder",
    "expert_order",
]


def expert_order(item: InstanceTensors, seed: int = 0, tsp: str = DEFAULT_TSP) -> np.ndarray:
    """LKH's (or the ``tsp`` backend's) closed tour on the instance's move-time matrix, as the goal
    order; the imitation target.

    Of the tour's two directions (equally long: the matrix is symmetric) the one whose first
    move is the shorter is taken, so the target is one order, not two.
    """
    order = matrix_tour_order(item.distance.astype(float), seed=seed, tsp=tsp)
    d = item.distance
    return order[::-1].copy() if len(order) > 1 and d[0, order[-1] + 1] < d[0, order[0] + 1] else order


class NearestNeighbourOrder(Planner):
    """Baseline: from home, always the nearest unvisited goal (Euclidean, workpiece frame)."""

    name = "nearest_neighbour"

    def plan(self, instance: Instance, *, decode: str = "greedy", samples: int = 16, seed: int = 0) -> Plan:
        return Plan([int(g) for g in nearest_neighbour_baseline(instance)])


class ClusteredLKHOrder(Planner):
    """Baseline: the paper's first order (:func:`armtable.planners.ordering.paper_first_order`, LKH ``seed``)."""

    name = "clustered_lkh"
    #: The TSP backend of its tour: ``"lkh"`` or ``"ortools"``.
    tsp: str = DEFAULT_TSP

    def __init__(self, tsp: str = DEFAULT_TSP) -> None:
        self.tsp = check_tsp(tsp)

    def describe(self) -> dict[str, Any]:
        return {"planner": self.name, "tsp": self.tsp}

    def plan(self, instance: Instance, *, decode: str = "greedy", samples: int = 16, seed: int = 0) -> Plan:
        return Plan([int(g) for g in paper_first_order(instance, seed=seed, tsp=self.tsp)])


class MatrixLKHOrder(Planner):
    """Baseline: LKH's closed tour on the move-time matrix (:mod:`armtable.agents.features`), the pointer's target."""

    name = "matrix_lkh"
    #: The TSP backend of its tour: ``"lkh"`` or ``"ortools"``.
    tsp: str = DEFAULT_TSP

    def __init__(self, tsp: str = DEFAULT_TSP) -> None:
        self.tsp = check_tsp(tsp)

    def describe(self) -> dict[str, Any]:
        return {"planner": self.name, "tsp": self.tsp}

    def plan(self, instance: Instance, *, decode: str = "greedy", samples: int = 16, seed: int = 0) -> Plan:
        return Plan([int(g) for g in expert_order(instance_tensors(instance), seed, self.tsp)])


class GreedyMoveOrder(Planner):
    """Baseline ``greedy_move``: from home, always the goal with the quickest collision-free move.

    GM's rule over goals and configurations (:func:`armtable.planners.search.greedy_move`) on the
    instance's search graph (:func:`armtable.planners.search.build_graph`: every table angle at 5
    degrees and every IK branch, the graph that ``gm`` and ``dm`` place orders on): the next goal
    is the unvisited one whose cheapest collision-free move from the current configuration is the
    quickest (ties: lowest goal index), the last one needs a collision-free move home, then home.
    It is what playing ``armtable/GoalOrdering-v1`` (or ``-v0``) by
    :func:`armtable.envs.goal_ordering.greedy_move_action` gives. The plan has its path (placement
    ``"agent"``), and the order may be placed by any planner method too (``replaceable``); ``gm``
    gives the same path back. At a dead end (no unvisited goal reachable) the plan has no path and
    ``stats["failure"]`` says where: infeasible under every placement.
    """

    name = "greedy_move"
    places = True
    replaceable = True

    def __init__(self, collision: str = "certified", margin: float = 0.0) -> None:
        check_collision_mode(collision, margin)
        self.collision, self.margin = collision, float(margin)

    def describe(self) -> dict[str, Any]:
        return {"planner": self.name, "collision": self.collision, "margin": self.margin}

    def plan(self, instance: Instance, *, decode: str = "greedy", samples: int = 16, seed: int = 0) -> Plan:
        graph = build_graph(instance, collision=self.collision, margin=self.margin)
        order, result = greedy_move(graph)
        stats: dict[str, Any] = {"collision_checks": graph.checks, "candidates_time_s": graph.build_time}
        if result.path is None:
            stats["failure"] = (f"greedy_move: dead end after {len(order)} of {instance.n_goals} goals: no "
                                "collision-free move to any unvisited goal")  # fmt: skip
        return Plan(order, result.path, stats)


#: Baseline planners known by name to :func:`armtable.agents.policies.resolve_planner`.
BASELINES: dict[str, type[Planner]] = {
    "nearest_neighbour": NearestNeighbourOrder,
    "clustered_lkh": ClusteredLKHOrder,
    "matrix_lkh": MatrixLKHOrder,
    "greedy_move": GreedyMoveOrder,
}
