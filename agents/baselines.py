"""Classical baseline orders as :class:`~armtable.agents.planner.Planner` objects (no torch).

- :class:`NearestNeighbourOrder` - the Euclidean nearest-neighbour order from home;
- :class:`ClusteredLKHOrder` - the paper's first order: face clusters by 2-opt, LKH inside;
- :class:`MatrixLKHOrder` - LKH on the cheapest-move matrix the pointer model is trained on.
"""

from __future__ import annotations

import numpy as np

from armtable.agents.features import InstanceTensors, instance_tensors
from armtable.agents.planner import Plan, Planner
from armtable.planners.ordering import matrix_tour_order, nearest_neighbour_baseline, paper_first_order
from armtable.planners.problem.instance import Instance

__all__ = ["BASELINES", "ClusteredLKHOrder", "MatrixLKHOrder", "NearestNeighbourOrder", "expert_order"]


def expert_order(item: InstanceTensors, seed: int = 0) -> np.ndarray:
    """LKH's closed tour on the instance's move-time matrix, as the goal order; the imitation target.

    Of the tour's two directions (equally long: the matrix is symmetric) the one whose first
    move is the shorter is taken, so the target is one order, not two.
    """
    order = matrix_tour_order(item.distance.astype(float), seed=seed)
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

    def plan(self, instance: Instance, *, decode: str = "greedy", samples: int = 16, seed: int = 0) -> Plan:
        return Plan([int(g) for g in paper_first_order(instance, seed=seed)])


class MatrixLKHOrder(Planner):
    """Baseline: LKH's closed tour on the move-time matrix (:mod:`armtable.agents.features`), the pointer's target."""

    name = "matrix_lkh"

    def plan(self, instance: Instance, *, decode: str = "greedy", samples: int = 16, seed: int = 0) -> Plan:
        return Plan([int(g) for g in expert_order(instance_tensors(instance), seed)])


#: Baseline planners known by name to :func:`armtable.agents.policies.resolve_planner`.
BASELINES: dict[str, type[Planner]] = {
    "nearest_neighbour": NearestNeighbourOrder,
    "clustered_lkh": ClusteredLKHOrder,
    "matrix_lkh": MatrixLKHOrder,
}
