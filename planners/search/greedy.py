"""GM, the paper's greedy nearest-neighbour method (IV-B-a), with backtracking at dead ends.

Stage by stage, the cheapest collision-free move from the vertex chosen so far. At the last goal
only vertices with a collision-free move home are eligible; at a dead end GM backtracks (depth
first, bounded).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from armtable.planners.search.graph import HOME, SearchGraph, SearchResult, finish_path, layer_stages

__all__ = ["greedy_search"]


def greedy_search(
    graph: SearchGraph,
    order: Sequence[int],
    selections: Sequence[np.ndarray],
    *,
    batch: int = 8,
    max_backtracks: int | None = None,
) -> SearchResult:
    """GM: greedy nearest neighbour over the layered graph.

    ``selections[s]`` are the vertex indices allowed for goal ``order[s]``. At each stage the
    candidates are tried in increasing move time from the vertex chosen so far (ties by vertex
    index), ``batch`` at a time, and the first collision-free one is taken; at the last goal the
    candidate must also have a collision-free move home. If a stage has no collision-free
    candidate at all (a dead end the paper leaves open), GM backtracks to the previous stage and
    takes its next-best candidate, depth first, at most ``max_backtracks`` times (default
    ``10 * N``); without dead ends it is exactly the paper's GM.
    """
    goals, sel = layer_stages(order, selections)
    n_stages = len(goals)
    budget = 10 * len(order) if max_backtracks is None else max_backtracks
    chosen = [0]
    ranked: list[np.ndarray] = [np.zeros(1, dtype=int)]
    cursor: list[int] = [1]
    backtracks = 0
    failed_stage = None
    while len(chosen) < n_stages:
        s = len(chosen)
        if len(ranked) <= s:  # entering stage s from chosen[-1]
            costs = graph.cost_matrix(goals[s - 1], goals[s])[chosen[-1], sel[s]]
            ranked.append(sel[s][np.argsort(costs, kind="stable")])
            cursor.append(0)
        pick = None
        cands = ranked[s]
        while pick is None and cursor[s] < len(cands):
            chunk = cands[cursor[s] : cursor[s] + batch]
            free = ~graph.collides(goals[s - 1], np.full(len(chunk), chosen[-1]), goals[s], chunk)
            if s == n_stages - 2:  # last goal: it must also have a way home
                ok = np.flatnonzero(free)
                if len(ok):
                    free[ok] &= ~graph.collides(goals[s], chunk[ok], HOME, np.zeros(len(ok), dtype=int))
            if free.any():
                k = int(np.argmax(free))
                pick = int(chunk[k])
                cursor[s] += k + 1
            else:
                cursor[s] += len(chunk)
        if pick is not None:
            chosen.append(pick)
            continue
        failed_stage = s if failed_stage is None else failed_stage
        if s == 1 or backtracks >= budget:
            return SearchResult(None, None, np.inf, failed_stage=failed_stage, lazy_rounds=backtracks)
        backtracks += 1
        ranked.pop()
        cursor.pop()
        chosen.pop()
    return finish_path(graph, goals, chosen, backtracks)
