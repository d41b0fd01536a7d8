"""The cheapest-move matrix of a search graph: the cheapest move time between any two goals.

Used by the lower bound (:mod:`armtable.planners.bound`), by ``joint``'s second start, by the
``matrix_lkh`` baseline and as the pointer model's input.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from armtable.planners.search.graph import SearchGraph

__all__ = ["goal_distance_matrix"]


@njit(cache=True, parallel=True)
def _min_chebyshev(points, offsets):
    """``(G, G)`` min over point pairs of the Chebyshev distance between groups ``g`` and ``h``.

    ``points`` (P, 7) are stacked group by group; group g is ``points[offsets[g]:offsets[g+1]]``.
    """
    n_groups = offsets.shape[0] - 1
    out = np.full((n_groups, n_groups), np.inf)
    for g in prange(n_groups):
        for h in range(g + 1, n_groups):
            best = np.inf
            for i in range(offsets[g], offsets[g + 1]):
                for j in range(offsets[h], offsets[h + 1]):
                    d = 0.0
                    for k in range(points.shape[1]):
                        x = abs(points[i, k] - points[j, k])
                        if x > d:
                            d = x
                            if d >= best:
                                break
                    if d < best:
                        best = d
            out[g, h] = best
    for g in range(n_groups):
        out[g, g] = 0.0
        for h in range(g):
            out[g, h] = out[h, g]
    return out


def goal_distance_matrix(graph: SearchGraph) -> np.ndarray:
    """``(N + 1, N + 1)`` cheapest move time (s) between any vertices; node 0 is home.

    ``m[a, b] = min_{u in a, v in b} max_j |u_j - v_j| / v_max_j``; inf where a goal has no
    candidate configuration.
    """
    groups = [graph.home[None], *graph.q]
    scaled = np.concatenate(groups) / graph.max_speed
    offsets = np.concatenate([[0], np.cumsum([len(g) for g in groups])]).astype(np.int64)
    return _min_chebyshev(np.ascontiguousarray(scaled), offsets)
