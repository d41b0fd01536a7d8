"""The free-move matrix and its bound against brute force: every move of a small instance checked."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from armtable.planners.bound import free_move_bound, lower_bound
from armtable.planners.problem.candidates import goal_candidates, table_angles
from armtable.planners.problem.generator import random_instance
from armtable.planners.search import HOME, VIA, SearchGraph, dijkstra_search
from armtable.planners.search.free_moves import FreeMoveMatrix


def _graph(seed: int, n: int = 4, step_deg: float = 30.0) -> SearchGraph:
    inst = random_instance(n, np.random.default_rng(seed), faces=("top", "+x", "-y", "top", "+y")[:n])
    angles = table_angles(inst.cell.table.lower, inst.cell.table.upper, np.deg2rad(step_deg))
    return SearchGraph(inst.cell, np.asarray(inst.home), goal_candidates(inst.cell, inst.goal_poses(), angles))


def _true_matrix(graph: SearchGraph) -> np.ndarray:
    """Brute force: every move between two nodes checked; the cheapest free one, or the via detour's bound."""
    nodes = [HOME, *range(len(graph.q))]

    def cheapest_free(a: int, b: int) -> float:
        qa, qb = graph.vertices(a), graph.vertices(b)
        ia, ib = (g.ravel() for g in np.meshgrid(np.arange(len(qa)), np.arange(len(qb)), indexing="ij"))
        hit = graph.collides(a, ia, b, ib)
        cost = graph.move_time(qa[ia], qb[ib])
        return float(cost[~hit].min()) if (~hit).any() else np.inf

    via = np.array([cheapest_free(g, VIA) for g in nodes])
    straight = lower_bound(graph).matrix  # a detour costs at least the straight move (triangle inequality)
    m = np.zeros((len(nodes), len(nodes)))
    for i, j in itertools.combinations(range(len(nodes)), 2):
        m[i, j] = m[j, i] = min(cheapest_free(nodes[i], nodes[j]), max(via[i] + via[j], straight[i, j]))
    return m


@pytest.mark.parametrize("seed", [3, 11])
def test_free_matrix_never_above_brute_force_and_exact_once_settled(seed):
    graph = _graph(seed)
    truth = _true_matrix(_graph(seed))  # a separate graph: no shared verdict cache
    free = FreeMoveMatrix(graph)
    pairs = list(itertools.combinations(range(len(free.nodes)), 2))
    rounds = 0
    while True:
        m, settled = free.matrix(), free.settled()
        assert np.all(m <= truth + 1e-12), "an entry went above the cheapest free move"
        np.testing.assert_allclose(m[settled], truth[settled], rtol=1e-12)
        if settled.all():
            break
        assert free.refine(pairs) > 0
        rounds += 1
    assert rounds > 1  # the cheapest moves of some pair collide: refinement had work to do
    assert np.any(truth > lower_bound(graph).matrix + 1e-3)  # and it raised entries above the cheapest move


def test_free_bound_below_every_order_and_above_the_cheapest_move_bound():
    graph = _graph(5, n=5)
    bound = free_move_bound(graph)
    assert bound.converged and bound.method == "held_karp_free_moves"
    # Brute force: every order, its configurations placed by DM (the straight-move optimum per order).
    best = min(
        dijkstra_search(graph, list(order), [graph.select(g) for g in order]).working_time
        for order in itertools.permutations(range(5))
    )
    assert np.isfinite(best)
    cheapest = lower_bound(graph).value
    assert cheapest < bound.value <= best + 1e-9
    # The optimal tour on the brute-force matrix is a bound too, and the Held-Karp value never exceeds it.
    truth = _true_matrix(_graph(5, n=5))
    tour = min(
        sum(truth[a, b] for a, b in zip((0, *p), (*p, 0), strict=True))
        for p in itertools.permutations(range(1, 6))
    )
    assert bound.value <= tour + 1e-9 <= best + 2e-9


def test_a_budget_stops_the_refinement_with_a_valid_bound():
    graph = _graph(5, n=5)
    full = free_move_bound(_graph(5, n=5))
    small = free_move_bound(graph, max_moves=200)
    assert not small.converged and small.moves_examined >= 200
    assert lower_bound(graph).value - 1e-12 <= small.value <= full.value + 1e-9
