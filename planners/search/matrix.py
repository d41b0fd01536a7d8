"""The cheapest-move matrix of a search graph: the cheapest move time between any two goals.

Used by the lower bound (:mod:`armtable.planners.bound`), by ``joint``'s second start, by the
``matrix_lkh`` baseline and as the pointer model's input; :func:`point_group_times` (each vertex's
cheapest move to each goal) by ``gtsp_lkh``'s pruning.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from armtable.planners.search.graph import SearchGraph

__all__ = ["goal_distance_matrix", "pair_move_times", "point_group_times"]


@njit(cache=True)
def _pair_time(by_speed, by_accel, i, j, trapezoid, best):
    """Move time (s) between points i and j (scalings as in :func:`_min_move_time`), or inf as soon as it
    cannot beat ``best``."""
    u, w = 0.0, 0.0
    for k in range(by_speed.shape[1]):
        u = max(u, abs(by_speed[i, k] - by_speed[j, k]))
        if trapezoid:
            w = max(w, abs(by_accel[i, k] - by_accel[j, k]))
        if (max(u, 2.0 * np.sqrt(w)) if trapezoid else u) >= best:
            return np.inf
    m = max(u, np.sqrt(w))
    return m + w / m if (trapezoid and m > 0) else u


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
                    best = min(best, _pair_time(by_speed, by_accel, i, j, trapezoid, best))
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


@njit(cache=True, parallel=True)
def _point_group_min(by_speed, by_accel, offsets, trapezoid):
    """``(P, G)`` min over the points of group ``h`` of the move time (s) from point ``i``; the scalings,
    the early exit and the stacking as in :func:`_min_move_time` (a point's own group included)."""
    n_points, n_groups = by_speed.shape[0], offsets.shape[0] - 1
    out = np.full((n_points, n_groups), np.inf)
    for i in prange(n_points):
        for h in range(n_groups):
            best = np.inf
            for j in range(offsets[h], offsets[h + 1]):
                best = min(best, _pair_time(by_speed, by_accel, i, j, trapezoid, best))
            out[i, h] = best
    return out


def _scaled_points(graph: SearchGraph) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    groups = [graph.home[None], *graph.q]
    points = np.concatenate(groups)
    offsets = np.concatenate([[0], np.cumsum([len(g) for g in groups])]).astype(np.int64)
    by_speed = np.ascontiguousarray(points / graph.max_speed)
    trapezoid = graph.time_model == "trapezoid"
    by_accel = np.ascontiguousarray(points / graph.max_acceleration) if trapezoid else by_speed
    return by_speed, by_accel, offsets, trapezoid


def point_group_times(graph: SearchGraph) -> list[np.ndarray]:
    """Per goal g, ``(V_g, N + 1)``: the cheapest move time (s) from each of its vertices to any vertex of
    home (column 0) and of each goal (column h + 1); its own goal's column is inf."""
    by_speed, by_accel, offsets, trapezoid = _scaled_points(graph)
    table = _point_group_min(by_speed, by_accel, offsets, trapezoid)
    out = []
    for g in range(len(graph.q)):
        block = table[offsets[g + 1] : offsets[g + 2]].copy()
        block[:, g + 1] = np.inf
        out.append(block)
    return out


def goal_distance_matrix(graph: SearchGraph) -> np.ndarray:
    """``(N + 1, N + 1)`` cheapest move time (s) between any vertices; node 0 is home.

    ``m[a, b] = min_{u in a, v in b} c(u, v)`` with ``c`` the graph's move time (eq. 3,
    ``max_j |u_j - v_j| / v_max_j``, for the velocity model; :meth:`SearchGraph.move_time`);
    inf where a goal has no candidate configuration.
    """
    return _min_move_time(*_scaled_points(graph))
