"""The cheapest-move matrix of a search graph: the cheapest move time between any two goals.

Used by the lower bound (:mod:`armtable.planners.bound`), by ``joint``'s second start, by the
``matrix_lkh`` baseline and as the pointer model's input.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from armtable.planners.search.graph import SearchGraph

__all__ = ["goal_distance_matrix", "pair_move_times"]


@njit(cache=True, parallel=True)
def _min_move_time(by_speed, by_accel, offsets, trapezoid):
    """``(G, G)`` min over point pairs of groups ``g`` and ``h`` of the move time (s).

    ``by_speed`` (P, 7) are the points divided by the joint speeds, ``by_accel`` by the joint
    accelerations (read only if ``trapezoid``), stacked group by group: group g is
    ``points[offsets[g]:offsets[g+1]]``. A pair's ``u`` and ``w`` are its Chebyshev distances in
    the two scalings; its time is ``u`` (eq. 3) or, for the trapezoid, ``m + w / m`` with
    ``m = max(u, sqrt(w))`` (:mod:`armtable.planners.cell.timing`). ``u`` (and ``2 sqrt(w)``)
    bound the time from below while the joints are summed up, so a pair stops as soon as it
    cannot beat the best.
    """
    n_groups = offsets.shape[0] - 1
    out = np.full((n_groups, n_groups), np.inf)
    for g in prange(n_groups):
        for h in range(g + 1, n_groups):
            best = np.inf
            for i in range(offsets[g], offsets[g + 1]):
                for j in range(offsets[h], offsets[h + 1]):
                    u, w, beaten = 0.0, 0.0, False
                    for k in range(by_speed.shape[1]):
                        u = max(u, abs(by_speed[i, k] - by_speed[j, k]))
                        if trapezoid:
                            w = max(w, abs(by_accel[i, k] - by_accel[j, k]))
                        if (max(u, 2.0 * np.sqrt(w)) if trapezoid else u) >= best:
                            beaten = True
                            break
                    if beaten:
                        continue
                    m = max(u, np.sqrt(w))
                    best = m + w / m if (trapezoid and m > 0) else u
            out[g, h] = best
    for g in range(n_groups):
        out[g, g] = 0.0
        for h in range(g):
            out[g, h] = out[h, g]
    return out


def pair_move_times(graph: SearchGraph, goal_a: int, goal_b: int) -> np.ndarray:
    """``(V_a, V_b)`` move times (s) between every vertex of two goals (``HOME``, ``VIA`` too), uncached.

    The same numbers as :meth:`SearchGraph.cost_matrix`, without keeping the matrix.
    """
    return graph.pairwise_move_time(graph.vertices(goal_a), graph.vertices(goal_b))


def goal_distance_matrix(graph: SearchGraph) -> np.ndarray:
    """``(N + 1, N + 1)`` cheapest move time (s) between any vertices; node 0 is home.

    ``m[a, b] = min_{u in a, v in b} c(u, v)`` with ``c`` the graph's move time (eq. 3,
    ``max_j |u_j - v_j| / v_max_j``, for the velocity model; :meth:`SearchGraph.move_time`);
    inf where a goal has no candidate configuration.
    """
    groups = [graph.home[None], *graph.q]
    points = np.concatenate(groups)
    offsets = np.concatenate([[0], np.cumsum([len(g) for g in groups])]).astype(np.int64)
    by_speed = np.ascontiguousarray(points / graph.max_speed)
    trapezoid = graph.time_model == "trapezoid"
    by_accel = np.ascontiguousarray(points / graph.max_acceleration) if trapezoid else by_speed
    return _min_move_time(by_speed, by_accel, offsets, trapezoid)
