"""DM, the paper's Dijkstra method (IV-B-b): the exact shortest collision-free path of an order.

Stage-wise dynamic programming over the layered graph with backtracking. Collisions are checked
lazily: solve without the unchecked edges' verdicts, check the edges of the shortest path, drop
those that collide and repeat. The result is exact, since every dropped edge really collides and
the final path is verified edge by edge. The min-plus recursions run in numba
(:mod:`armtable.planners.search.kernels`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from armtable.planners.search.graph import SearchGraph, SearchResult, finish_path, layer_stages
from armtable.planners.search.kernels import column_argmin, min_plus, min_plus_backward

__all__ = ["dijkstra_search"]


def dijkstra_search(
    graph: SearchGraph,
    order: Sequence[int],
    selections: Sequence[np.ndarray],
    *,
    expand: int = 128,
    max_expand: int = 1024,
    upper_bound: float = np.inf,
    cutoff: float = np.inf,
    max_rounds: int = 100_000,
    ends: tuple[tuple[int, int], tuple[int, int]] | None = None,
) -> SearchResult:
    """DM: exact shortest collision-free path over the layered graph, lazy collision checks.

    ``selections[s]`` are the vertex indices allowed for goal ``order[s]``. Each round solves
    the stage-wise recursion ``C^s_l = min_n (c^s(n, l) + C^{s-1}_n)`` over the edges not known
    to collide, backtracks the shortest path and checks its edges. In a stage whose path edge
    collides, the unchecked edges most likely to be next (smallest forward + edge + backward
    cost, at most ``expand``, doubling each time the stage collides again up to ``max_expand``,
    and never above ``upper_bound``, e.g. a known feasible T) are checked in the same batch. Colliding edges are
    removed and the round repeats. The answer is exact and does not depend on ``expand``: only
    edges that really collide are removed, and the returned path is checked edge by edge.

    Each round's value only grows and bounds T from below, so with a ``cutoff`` the search stops
    as soon as that value reaches it (the order cannot beat the cutoff) and says so.

    ``ends``: ``((goal, vertex), (goal, vertex))``, fixed first and last stages in place of home:
    the shortest path from that first configuration through the order to that last one, a
    segment of a longer plan (e.g. between two goals of a tour whose other configurations are
    kept); the result's ``path`` then starts and ends there, and ``working_time`` is the
    segment's time.
    """
    goals, sel = layer_stages(order, selections)
    if ends is not None:
        (goals[0], first), (goals[-1], last) = ends
        sel[0], sel[-1] = np.array([first]), np.array([last])
    n_stages = len(goals)
    weights, states = [], []
    full = [np.array_equal(sel[s], np.arange(len(graph.vertices(goals[s])))) for s in range(n_stages)]
    for s in range(n_stages - 1):
        # All vertices: the graph's own weight and verdict matrices (it keeps the weights current,
        # and every inf written here is a move that collides); a sub-selection (RS, one branch): copies.
        w, st = graph.weight_matrix(goals[s], goals[s + 1]), graph.state(goals[s], goals[s + 1])
        if not (full[s] and full[s + 1]):
            ix = np.ix_(sel[s], sel[s + 1])
            w, st = w[ix], st[ix]
        weights.append(w)
        states.append(st)
    budget = [expand] * (n_stages - 1)
    dist: list[np.ndarray] = [np.zeros(1)] + [np.empty(0)] * (n_stages - 1)
    back: list[np.ndarray] = [np.empty(0)] * (n_stages - 1) + [np.zeros(1)]
    stale = n_stages - 2
    dirty = 0
    for rounds in range(1, max_rounds + 1):
        for s in range(dirty, n_stages - 1):
            dist[s + 1] = min_plus(dist[s], weights[s])
        if not np.isfinite(dist[-1][0]):
            failed = next((s for s in range(1, n_stages) if not np.isfinite(dist[s]).any()), n_stages - 1)
            return SearchResult(None, None, np.inf, failed_stage=failed, lazy_rounds=rounds)
        if dist[-1][0] >= cutoff:
            return SearchResult(None, None, float(dist[-1][0]), lazy_rounds=rounds, cut_off=True)
        local = [0] * n_stages
        for s in range(n_stages - 1, 0, -1):  # the argmin min_plus_forward would have kept, on the path only
            local[s - 1] = column_argmin(dist[s - 1], weights[s - 1], local[s])
        chosen = [int(sel[s][local[s]]) for s in range(n_stages)]
        moves = [(goals[s], chosen[s], goals[s + 1], chosen[s + 1]) for s in range(n_stages - 1)]
        path_hit = graph.check_moves(moves).tolist()
        if not any(path_hit):
            return finish_path(graph, goals, chosen, rounds)
        # Costs-to-go, for ranking the unchecked edges of the stages that collided. back[s]
        # depends on the weights of stages s.. only: those above ``stale`` are still current.
        bad_stages = [s for s in range(n_stages - 1) if path_hit[s]]
        for s in range(stale, min(bad_stages), -1):
            back[s] = min_plus_backward(weights[s], back[s + 1])
        stale = max(bad_stages)  # this round changes the weights of the bad stages
        expansion = []
        for s in bad_stages:
            i, j = local[s], local[s + 1]
            weights[s][i, j] = np.inf
            f = dist[s][:, None] + weights[s] + back[s + 1][None, :]
            f[states[s] != 0] = np.inf
            f[f > upper_bound] = np.inf
            k = min(budget[s], f.size)
            flat = np.argpartition(f.ravel(), k - 1)[:k] if k < f.size else np.arange(f.size)
            flat = flat[np.isfinite(f.ravel()[flat])]
            budget[s] = min(2 * budget[s], max_expand)
            if len(flat):
                ii, jj = np.unravel_index(flat, f.shape)
                expansion.append((s, ii, jj))
        # Distinct flat indices of distinct stages: no move repeats, so none needs deduplicating.
        hits = graph.check(
            [(goals[s], goals[s + 1], sel[s][ii], sel[s + 1][jj]) for s, ii, jj in expansion], distinct=True
        )
        for (s, ii, jj), h in zip(expansion, hits, strict=True):
            weights[s][ii[h], jj[h]] = np.inf
        dirty = min(bad_stages)
    raise RuntimeError(f"DM did not converge in {max_rounds} rounds")
