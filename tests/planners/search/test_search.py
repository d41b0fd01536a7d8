"""GM and DM over the layered graph: DM equals brute force, DM <= GM, lazy checks change nothing."""

from __future__ import annotations

import numpy as np
import pytest

from armtable.planners.cell.timing import move_time
from armtable.planners.problem.candidates import goal_candidates, table_angles
from armtable.planners.problem.generator import random_instance
from armtable.planners.search import HOME, SearchGraph, dijkstra_search, greedy_search, move_cost


def make_graph(instance, step_deg: float, time_model: str = "velocity") -> SearchGraph:
    cell = instance.cell
    angles = table_angles(cell.table.lower, cell.table.upper, np.deg2rad(step_deg))
    candidates = goal_candidates(cell, instance.goal_poses(), angles)
    return SearchGraph(cell, np.asarray(instance.home), candidates, time_model=time_model)


@pytest.fixture(scope="module")
def tiny():
    return random_instance(4, np.random.default_rng(3), faces=("top", "top", "+x", "+x"))


@pytest.fixture(scope="module")
def small():
    return random_instance(8, np.random.default_rng(11))


def brute_force(graph: SearchGraph, order, selections) -> float:
    """Minimum T over every combination of vertices (the full tensor), with every move checked.

    Move times come from the vertices and the time model directly, not from the graph's cost matrices.
    """
    goals = [HOME, *order, HOME]
    sel = [np.zeros(1, dtype=int), *selections, np.zeros(1, dtype=int)]
    n = len(goals)
    total = np.zeros([len(x) for x in sel])
    for s in range(n - 1):
        ii, jj = np.meshgrid(sel[s], sel[s + 1], indexing="ij")
        hit = graph.collides(goals[s], ii.ravel(), goals[s + 1], jj.ravel()).reshape(ii.shape)
        qa, qb = graph.vertices(goals[s])[sel[s]], graph.vertices(goals[s + 1])[sel[s + 1]]
        times = move_time(qa[:, None] - qb[None], graph.max_speed, graph.max_acceleration, graph.time_model)
        w = np.where(hit, np.inf, times)
        shape = [1] * n
        shape[s], shape[s + 1] = w.shape
        total = total + w.reshape(shape)
    return float(total.min())


@pytest.mark.parametrize(
    "n_goals,one_branch,step,time_model",
    [(2, False, 30, "velocity"), (3, False, 30, "velocity"), (2, True, 5, "velocity"), (4, False, 45, "velocity"),
     (3, False, 30, "trapezoid"), (4, False, 45, "trapezoid")],
)  # fmt: skip
def test_dm_equals_brute_force(tiny, n_goals, one_branch, step, time_model):
    graph = make_graph(tiny, step, time_model)
    order = list(range(n_goals))
    sel = [graph.select(g, one_branch=one_branch) for g in order]
    assert all(len(s) > 1 for s in sel)
    expected = brute_force(graph, order, sel)
    fresh = make_graph(tiny, step, time_model)  # no verdicts cached: DM must find them lazily
    result = dijkstra_search(fresh, order, sel)
    assert np.isfinite(expected)
    assert result.working_time == pytest.approx(expected, rel=1e-12)
    # The returned path is what it claims: its T, its vertices, collision-free edges.
    path = result.path
    assert path.shape == (n_goals + 2, 7)
    cell = tiny.cell
    timed = move_cost(path[:-1], path[1:], cell.max_speed, cell.max_acceleration, time_model)
    assert result.working_time == pytest.approx(np.sum(timed))
    goals = [HOME, *order, HOME]
    verts = [0, *result.vertices, 0]
    for s in range(len(goals) - 1):
        assert not fresh.collides(goals[s], verts[s], goals[s + 1], verts[s + 1])[0]


def test_dm_between_fixed_ends_equals_brute_force(tiny):
    """``ends``: the shortest free path from one fixed configuration through the order to another."""
    graph = make_graph(tiny, 30)
    first, last = (0, 3), (3, 1)  # goal 0 at its vertex 3 and goal 3 at its vertex 1, the window goals 1 and 2
    window = [1, 2]
    sel = [graph.select(g) for g in window]
    goals = [first[0], *window, last[0]]
    best = np.inf
    for v1 in sel[0]:
        for v2 in sel[1]:
            verts = [first[1], int(v1), int(v2), last[1]]
            moves = [(goals[s], verts[s], goals[s + 1], verts[s + 1]) for s in range(3)]
            if graph.check_moves(moves).any():
                continue
            q = graph.path_of(goals, verts)
            best = min(best, float(np.sum(move_cost(q[:-1], q[1:], graph.max_speed))))
    assert np.isfinite(best)
    fresh = make_graph(tiny, 30)  # no verdicts cached
    result = dijkstra_search(fresh, window, sel, ends=(first, last))
    assert result.working_time == pytest.approx(best, rel=1e-12)
    assert result.path.shape == (4, 7)
    np.testing.assert_array_equal(result.path[0], graph.vertices(0)[3])
    np.testing.assert_array_equal(result.path[-1], graph.vertices(3)[1])
    assert len(result.vertices) == 2
    # A cutoff at the optimum cannot be beaten; just above it, the same answer.
    assert dijkstra_search(fresh, window, sel, ends=(first, last), cutoff=best).cut_off
    again = dijkstra_search(fresh, window, sel, ends=(first, last), cutoff=best + 1e-9)
    assert again.working_time == result.working_time and again.vertices == result.vertices


def test_dm_never_worse_than_gm_and_gm_is_greedy(small):
    graph = make_graph(small, 10)
    rng = np.random.default_rng(0)
    compared = 0
    for _ in range(6):
        order = list(rng.permutation(small.n_goals))
        sel = [graph.select(g) for g in order]
        gm = greedy_search(graph, order, sel)
        dm = dijkstra_search(graph, order, sel)
        assert dm.working_time <= gm.working_time + 1e-12
        if gm.path is not None and gm.lazy_rounds == 0:
            compared += 1
            # Without backtracking, each GM step is the cheapest collision-free move available.
            goals = [HOME, *order]
            verts = [0, *gm.vertices]
            for s in range(1, len(order)):
                costs = graph.cost_matrix(goals[s - 1], goals[s])[verts[s - 1], sel[s - 1]]
                hit = graph.collides(goals[s - 1], np.full(len(sel[s - 1]), verts[s - 1]), goals[s], sel[s - 1])
                assert costs[sel[s - 1] == verts[s]][0] == pytest.approx(np.min(np.where(hit, np.inf, costs)))
    assert compared >= 1


def test_lazy_expansion_does_not_change_dm(small):
    order = list(range(small.n_goals))
    results = []
    for expand in (0, 8, 256):
        graph = make_graph(small, 10)
        sel = [graph.select(g) for g in order]
        results.append(dijkstra_search(graph, order, sel, expand=expand))
    assert results[0].working_time == pytest.approx(results[1].working_time, rel=1e-12)
    assert results[0].working_time == pytest.approx(results[2].working_time, rel=1e-12)


def test_one_branch_keeps_the_quickest_branch_from_home(small):
    graph = make_graph(small, 30)
    for g in range(small.n_goals):
        one = graph.select(g, one_branch=True)
        angles = graph.angle_index[g][one]
        assert len(np.unique(angles)) == len(angles), "one vertex per table angle"
        assert set(angles) == set(graph.angle_index[g])
        t_home = move_cost(graph.q[g], graph.home, graph.max_speed)
        for v in one:
            same = graph.angle_index[g] == graph.angle_index[g][v]
            assert t_home[v] == pytest.approx(t_home[same].min())


def test_verdict_cache_checks_each_move_once(small):
    graph = make_graph(small, 30)
    order = list(range(small.n_goals))
    sel = [graph.select(g) for g in order]
    dijkstra_search(graph, order, sel)
    checks = graph.checks
    again = dijkstra_search(graph, order, sel)
    assert graph.checks == checks, "a repeated search needs no new collision checks"
    assert np.isfinite(again.working_time)


def test_min_plus_kernels_equal_numpy():
    from armtable.planners.search.kernels import min_plus_backward, min_plus_forward

    rng = np.random.default_rng(0)
    w = rng.random((37, 53))
    w[rng.random(w.shape) < 0.3] = np.inf
    w[:, 5] = np.inf  # a vertex no move reaches
    dist = rng.random(37)
    dist[[2, 9]] = np.inf
    out, pred = min_plus_forward(dist, w)
    total = dist[:, None] + w
    np.testing.assert_array_equal(out, total.min(axis=0))
    reachable = np.isfinite(out)
    np.testing.assert_array_equal(pred[reachable], np.argmin(total, axis=0)[reachable])
    back = rng.random(53)
    np.testing.assert_array_equal(min_plus_backward(w, back), (w + back[None, :]).min(axis=1))


def test_min_only_kernel_and_column_argmin_equal_min_plus_forward():
    """DM's forward pass keeps only the minima; the argmin it backtracks is taken per column: the same bits."""
    from armtable.planners.search.kernels import column_argmin, min_plus, min_plus_forward

    rng = np.random.default_rng(3)
    for _ in range(20):
        n_a, n_b = (int(x) for x in rng.integers(1, 60, size=2))
        w = np.round(rng.random((n_a, n_b)), 2)  # rounded: many ties, which must go to the lowest index
        w[rng.random(w.shape) < 0.3] = np.inf
        dist = np.round(rng.random(n_a), 2)
        dist[rng.random(n_a) < 0.2] = np.inf
        out, pred = min_plus_forward(dist, w)
        np.testing.assert_array_equal(min_plus(dist, w), out)
        assert [column_argmin(dist, w, j) for j in range(n_b)] == pred.tolist()


def test_weight_matrices_follow_every_recorded_verdict(small):
    """The cached weights are the costs with inf at known collisions, both directions, through the LRU cap."""
    g = make_graph(small, 30)
    n = small.n_goals
    pairs = [(a, b) for a in range(-1, n) for b in range(-1, n) if a != b]
    first = g.weight_matrix(0, 1).copy()  # made before any verdict: all finite
    assert np.isfinite(first).all()
    g.cost_cache_bytes = 3 * first.nbytes  # small: matrices are evicted and rebuilt
    rng = np.random.default_rng(5)
    for step in range(60):
        a, b = pairs[int(rng.integers(len(pairs)))]
        g.weight_matrix(a, b)
        g.weight_matrix(b, a)
        size = (len(g.vertices(a)), len(g.vertices(b)))
        k = int(rng.integers(1, 40))
        rows, cols = rng.integers(size[0], size=k), rng.integers(size[1], size=k)
        if step % 2:
            g.check([(a, b, rows, cols)])
        else:
            g.check_moves([(a, int(i), b, int(j)) for i, j in zip(rows, cols, strict=True)])
        for key in ((a, b), (b, a)):  # cached before the checks: updated in place, not rebuilt
            expected = np.where(g.state(*key) == 2, np.inf, g.cost_matrix(*key))
            np.testing.assert_array_equal(g._weights.items[key], expected)
    assert (np.concatenate([m.ravel() for m in g.verdict_matrices().values()]) == 2).any()
    for a, b in pairs:
        expected = np.where(g.state(a, b) == 2, np.inf, g.cost_matrix(a, b))
        np.testing.assert_array_equal(g.weight_matrix(a, b), expected)
    assert g._weights.nbytes <= 3 * first.nbytes + max(m.nbytes for m in g._weights.items.values())


def test_check_moves_agrees_with_check_and_caches(small):
    g = make_graph(small, 30)
    rng = np.random.default_rng(1)
    moves = []
    for _ in range(400):
        a, b = (int(x) for x in rng.choice(np.arange(-1, small.n_goals), size=2, replace=False))
        moves.append((a, int(rng.integers(len(g.vertices(a)))), b, int(rng.integers(len(g.vertices(b))))))
    hit = g.check_moves(moves)
    assert 0 < hit.sum() < len(hit)  # both verdicts occur
    fresh = make_graph(small, 30)  # verdicts by the batched path, on a cold cache
    assert list(hit) == [fresh.collides(a, np.array([va]), b, np.array([vb]))[0] for a, va, b, vb in moves]
    checks = g.checks
    cached = [g.collides(a, np.array([va]), b, np.array([vb]))[0] for a, va, b, vb in moves]
    assert list(hit) == cached and g.checks == checks  # stored in the right cells, none checked again
