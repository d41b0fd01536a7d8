"""GM, the paper's greedy nearest-neighbour method (IV-B-a), with backtracking at dead ends; and greedy_move.

Stage by stage, the cheapest collision-free move from the vertex chosen so far. At the last goal
only vertices with a collision-free move home are eligible; at a dead end GM backtracks (depth
first, bounded). :func:`greedy_move` applies the same rule to the goals too: the next goal is
the one whose cheapest collision-free move is the quickest. Both take one step by
:func:`first_free`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from armtable.planners.search.graph import HOME, SearchGraph, SearchResult, finish_path, layer_stages

__all__ = ["first_free", "greedy_move", "greedy_search"]


def first_free(
    graph: SearchGraph, source: tuple[int, int], goals: np.ndarray, vertices: np.ndarray, *, home_check: bool,
    batch: int = 8, start: int = 0,
) -> tuple[int, int]:
    """GM's step: the first candidate ``(goals[k], vertices[k])``, ``k >= start``, free to move to from ``source``.

    ``source`` is ``(goal, vertex)`` (``(HOME, 0)``: home). The candidates are taken in the
    given order (the caller ranks them by move time), ``batch`` at a time, each batch checked in
    one call of the graph's cached move check; with ``home_check`` a candidate must also have a
    collision-free move home. Returns ``(k, cursor)``: ``k = -1`` if no candidate from ``start``
    on is free; ``cursor`` is where a further call goes on (``k + 1``, or the end).
    """
    k = start
    while k < len(vertices):
        g, v = goals[k : k + batch], vertices[k : k + batch]
        src = np.full(len(v), source[1])
        groups = [np.flatnonzero(g == goal) for goal in np.unique(g)]  # one request per goal pair, one batch
        free = np.zeros(len(v), dtype=bool)
        verdicts = graph.check([(source[0], int(g[i[0]]), src[i], v[i]) for i in groups])
        for idx, hit in zip(groups, verdicts, strict=True):
            free[idx] = ~hit
        if home_check and free.any():
            home = [i[free[i]] for i in groups if free[i].any()]
            verdicts = graph.check([(int(g[i[0]]), HOME, v[i], np.zeros(len(i), dtype=int)) for i in home])
            for idx, hit in zip(home, verdicts, strict=True):
                free[idx] = ~hit
        if free.any():
            j = int(np.argmax(free))
            return k + j, k + j + 1
        k += len(v)
    return -1, k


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
        cands = ranked[s]
        k, cursor[s] = first_free(graph, (goals[s - 1], chosen[-1]), np.full(len(cands), goals[s]), cands,
                                  home_check=s == n_stages - 2, batch=batch, start=cursor[s])  # fmt: skip
        if k >= 0:
            chosen.append(int(cands[k]))
            continue
        failed_stage = s if failed_stage is None else failed_stage
        if s == 1 or backtracks >= budget:
            return SearchResult(None, None, np.inf, failed_stage=failed_stage, lazy_rounds=backtracks)
        backtracks += 1
        ranked.pop()
        cursor.pop()
        chosen.pop()
    return finish_path(graph, goals, chosen, backtracks)


def greedy_move(
    graph: SearchGraph, goals: Sequence[int] | None = None, *, batch: int = 8
) -> tuple[list[int], SearchResult]:
    """greedy_move: GM's rule over the goals as well as their configurations; the order and its path.

    From home, again and again, the unvisited goal (of ``goals``; None: all) whose quickest
    collision-free move from the current configuration, over all its vertices (every table
    angle and IK branch of the graph), is the smallest; ties go to the lowest goal index, then
    the lowest vertex index. The last goal's vertex must also have a collision-free move home
    (GM's rule); then home. Candidates of all unvisited goals are ranked together by move time
    and checked by :func:`first_free`, so a step checks few moves, not one per goal. No
    backtracking: at a dead end (no unvisited goal has a collision-free move) the result's
    ``path`` is None, ``failed_stage`` the stage no move reached, and ``order`` the goals reached.
    """
    todo = sorted({int(g) for g in (range(graph.candidates.n_goals) if goals is None else goals)})
    order, chosen = [], [0]
    source = (HOME, 0)
    while todo:
        q = graph.vertices(source[0])[source[1]]
        sizes = [len(graph.vertices(g)) for g in todo]
        cand_goal = np.repeat(todo, sizes)
        cand_vertex = np.concatenate([np.arange(n) for n in sizes])
        times = np.concatenate([graph.move_time(q, graph.vertices(g)) for g in todo])
        rank = np.argsort(times, kind="stable")  # stable: ties by goal, then vertex (the concatenation's order)
        k, _ = first_free(graph, source, cand_goal[rank], cand_vertex[rank], home_check=len(todo) == 1, batch=batch)
        if k < 0:
            return order, SearchResult(None, None, np.inf, failed_stage=len(order) + 1)
        goal, vertex = int(cand_goal[rank[k]]), int(cand_vertex[rank[k]])
        order.append(goal)
        chosen.append(vertex)
        todo.remove(goal)
        source = (goal, vertex)
    return order, finish_path(graph, [HOME, *order, HOME], [*chosen, 0], 0)
