"""Baseline goal orders of an instance: what an RL comparison measures itself against.

Each takes an :class:`~armtable.planners.problem.instance.Instance` and returns a permutation
``(N,)`` of its goal indices (int64); all are deterministic for a seed.
"""

from __future__ import annotations

import numpy as np

from armtable.planners.ordering.clusters import clustered_order
from armtable.planners.ordering.tours import nearest_neighbour_order
from armtable.planners.ordering.tsp import DEFAULT_TSP
from armtable.planners.problem.instance import Instance

__all__ = ["nearest_neighbour_baseline", "paper_first_order"]


def paper_first_order(instance: Instance, *, seed: int = 0, tsp: str = DEFAULT_TSP) -> np.ndarray:
    """The paper's first order: face clusters ordered by 2-opt on their means, a TSP path (``seed``,
    backend ``tsp``: ``"lkh"`` or ``"ortools"``) inside."""
    return clustered_order(instance.goal_positions(), instance.faces(), instance.home_tcp_in_object(), seed=seed,
                           tsp=tsp)  # fmt: skip


def nearest_neighbour_baseline(instance: Instance) -> np.ndarray:
    """From home, always the nearest unvisited goal (Euclidean, workpiece frame)."""
    return nearest_neighbour_order(instance.goal_positions(), instance.home_tcp_in_object())
