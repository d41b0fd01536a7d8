"""Tests for armtable.planners.ordering (clustered goal ordering, Gueta et al. IV-A).

Expected values come from brute force or from properties of the rules;
nothing is a recorded output of the code under test.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from armtable.planners.ordering import (
    cluster_by_face,
    clustered_order,
    connecting_goals,
    lkh,
    nearest_neighbour_order,
    open_path,
    order_clusters,
    path_length,
    two_opt_neighbours,
)

FACES = ("top", "+x", "-x", "+y", "-y")
HOME = np.array([0.3, -0.9, 0.8])


# --------------------------------------------------------------------------
# helpers (independent of the module under test)
# --------------------------------------------------------------------------


def _length(points: np.ndarray, seq) -> float:
    """Length of an open polyline through points[seq], by a plain loop."""
    total = 0.0
    for a, b in itertools.pairwise(seq):
        total += float(np.sqrt(np.sum((points[a] - points[b]) ** 2)))
    return total


def _brute_open_path(points: np.ndarray, first: int, last: int) -> float:
    """Optimal open-path length from first to last through all points."""
    middle = [i for i in range(len(points)) if i not in (first, last)]
    return min(_length(points, [first, *perm, last]) for perm in itertools.permutations(middle))


def _closed_tour(means: np.ndarray, home: np.ndarray, order) -> float:
    """Length of home -> means[order] -> home."""
    pts = np.vstack([home, means[list(order)], home]) if len(order) else np.vstack([home, home])
    return _length(pts, range(len(pts)))


def _brute_closed_tour(means: np.ndarray, home: np.ndarray) -> float:
    return min(_closed_tour(means, home, p) for p in itertools.permutations(range(len(means))))


def _box_goals(rng: np.random.Generator, n: int, faces=FACES):
    """n goals on the faces of a 0.6 x 0.4 x 0.3 m box, with their face names."""
    size = np.array([0.6, 0.4, 0.3])
    names = [faces[i % len(faces)] for i in range(n)]
    rng.shuffle(names)
    pts = rng.random((n, 3)) * size
    for i, face in enumerate(names):
        if face == "top":
            pts[i, 2] = size[2]
        else:
            axis = {"x": 0, "y": 1}[face[1]]
            pts[i, axis] = size[axis] if face[0] == "+" else 0.0
    return pts, names


def _dist(a, b) -> float:
    return float(np.linalg.norm(np.asarray(a, float) - np.asarray(b, float)))


# --------------------------------------------------------------------------
# a) cluster_by_face
# --------------------------------------------------------------------------


def test_cluster_by_face_groups_in_first_appearance_order():
    rng = np.random.default_rng(1)
    faces = [FACES[i] for i in rng.integers(0, 5, size=50)]
    clusters = cluster_by_face(faces)
    expected_keys = list(dict.fromkeys(faces))
    assert list(clusters) == expected_keys
    covered = np.sort(np.concatenate(list(clusters.values())))
    assert np.array_equal(covered, np.arange(50))
    for face, idx in clusters.items():
        assert np.issubdtype(idx.dtype, np.integer)
        assert np.all(np.diff(idx) > 0)
        assert all(faces[i] == face for i in idx)
    assert cluster_by_face([]) == {}
    assert list(cluster_by_face(np.array(["-x", "top", "-x"]))) == ["-x", "top"]


@pytest.mark.parametrize("faces", ["top", ["top", 3], ["top", ""], [None]])
def test_cluster_by_face_rejects_bad_input(faces):
    with pytest.raises(ValueError, match="face"):
        cluster_by_face(faces)


# --------------------------------------------------------------------------
# d) open_path
# --------------------------------------------------------------------------


@pytest.mark.parametrize("m", [4, 5, 6, 7, 8])
@pytest.mark.parametrize("instance", range(4))
def test_open_path_is_brute_force_optimal(m, instance):
    rng = np.random.default_rng(1000 * m + instance)
    pts = rng.random((m, 3)) * np.array([0.6, 0.4, 0.3])
    first, last = (int(v) for v in rng.choice(m, size=2, replace=False))
    best = _brute_open_path(pts, first, last)
    # Integer rounding in LKH costs at most one weight unit (1e-6 of the
    # largest distance) per edge.
    dmax = max(_dist(a, b) for a in pts for b in pts)
    tol = m * dmax * 1e-6
    for seed in (0, 7):
        order = open_path(pts, first, last, seed=seed)
        assert sorted(order.tolist()) == list(range(m))
        assert order[0] == first
        assert order[-1] == last
        assert abs(_length(pts, order) - best) <= tol


@pytest.mark.parametrize("m", [1, 2, 3])
def test_open_path_tiny_sets_are_exact(m):
    rng = np.random.default_rng(m)
    pts = rng.random((m, 3))
    pairs = [(0, 0)] if m == 1 else list(itertools.permutations(range(m), 2))
    for first, last in pairs:
        order = open_path(pts, first, last)
        assert sorted(order.tolist()) == list(range(m))
        assert (order[0], order[-1]) == (first, last)
        assert _length(pts, order) == pytest.approx(_brute_open_path(pts, first, last) if m > 1 else 0.0)


def test_open_path_with_duplicate_and_coincident_points():
    rng = np.random.default_rng(5)
    base = rng.random((4, 3))
    pts = np.vstack([base, base[:3]])  # three points duplicated
    order = open_path(pts, 0, 6)
    assert (order[0], order[-1]) == (0, 6)
    assert sorted(order.tolist()) == list(range(7))
    assert _length(pts, order) == pytest.approx(_brute_open_path(pts, 0, 6), abs=1e-5)
    same = np.ones((6, 3))
    order = open_path(same, 4, 1)
    assert (order[0], order[-1]) == (4, 1)
    assert sorted(order.tolist()) == list(range(6))


def test_open_path_is_scale_invariant_and_handles_large_coordinates():
    # Weights are normalised by the largest distance, so scaling by a power
    # of two (exact in floating point) must not change the order, and large
    # coordinates (km) must not overflow LKH's integer weights.
    rng = np.random.default_rng(11)
    pts = rng.random((40, 3))
    ref = open_path(pts, 3, 17)
    for factor in (2.0**-10, 2.0**10, 2.0**20):
        assert np.array_equal(open_path(pts * factor, 3, 17), ref)


def test_open_path_larger_set_is_valid_deterministic_and_beats_greedy():
    rng = np.random.default_rng(3)
    pts = rng.random((60, 3))
    first, last = 10, 42
    order = open_path(pts, first, last)
    assert sorted(order.tolist()) == list(range(60))
    assert (order[0], order[-1]) == (first, last)
    assert np.array_equal(order, open_path(pts, first, last))
    assert np.array_equal(open_path(pts, first, last, seed=5), open_path(pts, first, last, seed=5))
    # greedy nearest-neighbour path from `first`, `last` appended at the end
    todo = set(range(60)) - {first, last}
    greedy = [first]
    while todo:
        nxt = min(todo, key=lambda j: _dist(pts[greedy[-1]], pts[j]))
        greedy.append(nxt)
        todo.remove(nxt)
    greedy.append(last)
    assert _length(pts, order) < _length(pts, greedy)


def test_fixed_endpoints_repair_bound():
    # Fallback used if LKH ever left the dummy through a non-endpoint edge.
    rng = np.random.default_rng(8)
    for _ in range(50):
        m = int(rng.integers(2, 12))
        pts = rng.random((m, 3))
        path = [int(v) for v in rng.permutation(m)]
        first, last = (int(v) for v in rng.choice(m, size=2, replace=False))
        fixed = lkh._fixed_endpoints(path, first, last)
        assert sorted(fixed) == list(range(m))
        assert (fixed[0], fixed[-1]) == (first, last)
        dmax = max(_dist(a, b) for a in pts for b in pts)
        assert _length(pts, fixed) <= _length(pts, path) + 2 * dmax + 1e-12


@pytest.mark.parametrize(
    ("positions", "first", "last", "kwargs", "match"),
    [
        (np.zeros((0, 3)), 0, 0, {}, "at least one point"),
        (np.zeros((4, 2)), 0, 1, {}, r"shape \(N, 3\)"),
        (np.zeros(3), 0, 1, {}, r"shape \(N, 3\)"),
        (np.array([[0.0, 0, 0], [np.nan, 0, 0]]), 0, 1, {}, "finite"),
        (np.array([[0.0, 0, 0], [np.inf, 0, 0]]), 0, 1, {}, "finite"),
        (np.eye(3), 0, 3, {}, "last = 3 is out of range"),
        (np.eye(3), -1, 2, {}, "first = -1 is out of range"),
        (np.eye(3), 1, 1, {}, "must differ"),
        (np.eye(3), 0.0, 1, {}, "first must be an integer"),
        (np.eye(3), True, 2, {}, "first must be an integer"),
        (np.eye(3), 0, 1, {"seed": -1}, "seed"),
        (np.eye(3), 0, 1, {"seed": 1.5}, "seed"),
        ([["a", "b", "c"]], 0, 0, {}, "numeric"),
    ],
)
def test_open_path_rejects_bad_input(positions, first, last, kwargs, match):
    with pytest.raises(ValueError, match=match):
        open_path(positions, first, last, **kwargs)


# --------------------------------------------------------------------------
# b) order_clusters and e) two_opt_neighbours
# --------------------------------------------------------------------------


@pytest.mark.parametrize("k", range(9))
def test_order_clusters_is_two_opt_local_optimum(k):
    for instance in range(6):
        rng = np.random.default_rng(100 * k + instance)
        means = rng.random((k, 3))
        home = rng.random(3)
        order = order_clusters(means, home)
        assert sorted(order) == list(range(k))
        length = _closed_tour(means, home, order)
        for neighbour in two_opt_neighbours(order):
            assert length <= _closed_tour(means, home, neighbour) + 1e-12
        if k <= 6:
            assert length >= _brute_closed_tour(means, home) - 1e-12


@pytest.mark.parametrize("k", [1, 2, 3])
def test_order_clusters_is_optimal_for_up_to_three_clusters(k):
    # With home fixed, the reversal neighbourhood of 3 clusters contains all
    # three distinct tours, so the 2-opt optimum is the global optimum.
    for instance in range(20):
        rng = np.random.default_rng(10 * k + instance)
        means = rng.normal(size=(k, 3))
        home = rng.normal(size=3)
        order = order_clusters(means, home)
        assert _closed_tour(means, home, order) == pytest.approx(_brute_closed_tour(means, home), abs=1e-12)


@pytest.mark.parametrize("k", [4, 5, 6, 9])
def test_order_clusters_is_optimal_for_points_in_convex_position(k):
    # Home and means on a circle: a 2-opt local optimum has no crossing
    # edges, and the only non-crossing tour is the circle order, which is
    # optimal.
    rng = np.random.default_rng(k)
    angles = np.sort(rng.uniform(0, 2 * np.pi, size=k + 1))
    circle = np.column_stack([np.cos(angles), np.sin(angles), np.full(k + 1, 0.5)])
    perimeter = _length(np.vstack([circle, circle[:1]]), range(k + 2))
    home, means = circle[0], circle[1:][rng.permutation(k)]
    order = order_clusters(means, home)
    assert _closed_tour(means, home, order) == pytest.approx(perimeter, abs=1e-12)
    if k <= 6:
        assert perimeter == pytest.approx(_brute_closed_tour(means, home), abs=1e-12)


def test_order_clusters_is_deterministic_and_validates():
    rng = np.random.default_rng(4)
    means, home = rng.random((7, 3)), rng.random(3)
    assert order_clusters(means, home) == order_clusters(means.copy(), home.copy())
    assert order_clusters(np.zeros((0, 3)), home) == []
    with pytest.raises(ValueError, match="means"):
        order_clusters(np.zeros((3, 2)), home)
    with pytest.raises(ValueError, match="home"):
        order_clusters(means, np.zeros(2))
    with pytest.raises(ValueError, match="finite"):
        order_clusters(np.full((2, 3), np.nan), home)


@pytest.mark.parametrize("k", range(8))
def test_two_opt_neighbours_are_all_segment_reversals(k):
    rng = np.random.default_rng(k)
    base = [int(v) for v in rng.permutation(np.arange(10, 10 + k))]
    original = list(base)
    neighbours = two_opt_neighbours(base)
    assert base == original  # input not mutated
    assert len(neighbours) == k * (k - 1) // 2
    assert len({tuple(n) for n in neighbours}) == len(neighbours)
    expected = set()
    for i in range(k):
        for j in range(i + 1, k):
            expected.add(tuple(base[:i] + base[i : j + 1][::-1] + base[j + 1 :]))
    assert {tuple(n) for n in neighbours} == expected
    for n in neighbours:
        assert sorted(n) == sorted(base)
        assert n != base
    assert two_opt_neighbours(base) == neighbours


def test_two_opt_neighbours_order_is_by_segment_start_then_end():
    base = [3, 1, 4, 0, 2]
    neighbours = two_opt_neighbours(base)
    segments = []
    for n in neighbours:
        diff = [p for p in range(len(base)) if n[p] != base[p]]
        segments.append((min(diff), max(diff)))
    assert segments == sorted(segments)


@pytest.mark.parametrize("bad", [[0, 1, 1], [[0, 1], [2, 3]], [0.0, 1.0]])
def test_two_opt_neighbours_rejects_bad_input(bad):
    with pytest.raises(ValueError, match="cluster_order"):
        two_opt_neighbours(bad)


# --------------------------------------------------------------------------
# c) connecting_goals
# --------------------------------------------------------------------------


def _check_connections(order, clusters, pts, home, result):
    """Check result against the IV-A c) rules; return the number of collisions."""
    assert len(result) == len(order)
    collisions = 0
    for k, c in enumerate(order):
        goals = np.asarray(clusters[c])
        first, last = result[k]
        assert first in goals
        assert last in goals
        if len(goals) == 1:
            assert first == last
            continue
        assert first != last
        is_last = k == len(order) - 1
        entry = home if k == 0 else pts[result[k - 1][1]]
        exit_ref = home if is_last else pts[clusters[order[k + 1]]].mean(axis=0)
        d_entry = {int(g): _dist(pts[g], entry) for g in goals}
        d_exit = {int(g): _dist(pts[g], exit_ref) for g in goals}
        near_entry = min(d_entry, key=d_entry.get)
        near_exit = min(d_exit, key=d_exit.get)
        if near_entry != near_exit:
            assert (first, last) == (near_entry, near_exit)
            continue
        collisions += 1
        shared = near_entry
        other_exit = min((g for g in d_exit if g != shared), key=d_exit.get)
        other_entry = min((g for g in d_entry if g != shared), key=d_entry.get)
        assert (first, last) in {(shared, other_exit), (other_entry, shared)}

        def exit_cost(g, is_last=is_last, k=k):
            if is_last:
                return _dist(pts[g], home)
            return min(_dist(pts[g], pts[h]) for h in clusters[order[k + 1]])

        cost_a = d_entry[shared] + exit_cost(other_exit)
        cost_b = d_entry[other_entry] + exit_cost(shared)
        chosen = d_entry[first] + exit_cost(last)
        assert chosen == pytest.approx(min(cost_a, cost_b))
    return collisions


def test_connecting_goals_follow_rules_on_random_instances():
    collisions = 0
    for instance in range(40):
        rng = np.random.default_rng(instance)
        n = int(rng.integers(5, 30))
        pts, faces = _box_goals(rng, n, FACES[: int(rng.integers(1, 6))])
        clusters = list(cluster_by_face(faces).values())
        order = [int(v) for v in rng.permutation(len(clusters))]
        result = connecting_goals(order, clusters, pts, HOME)
        collisions += _check_connections(order, clusters, pts, HOME, result)
    assert collisions > 0  # the collision rule was exercised


def test_connecting_goals_single_cluster_uses_two_nearest_to_home():
    rng = np.random.default_rng(2)
    pts = rng.random((9, 3))
    goals = np.array([1, 3, 4, 6, 8])
    ((first, last),) = connecting_goals([0], [goals], pts, HOME)
    by_distance = sorted(goals.tolist(), key=lambda g: _dist(pts[g], HOME))
    assert (first, last) == (by_distance[0], by_distance[1])


def test_connecting_goals_single_goal_clusters():
    pts = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [2, 1, 0]])
    clusters = [np.array([1]), np.array([0, 3]), np.array([2])]
    result = connecting_goals([0, 1, 2], clusters, pts, np.zeros(3))
    assert result[0] == (1, 1)
    assert result[2] == (2, 2)
    _check_connections([0, 1, 2], clusters, pts, np.zeros(3), result)


def test_connecting_goals_collision_prefers_cheaper_option():
    # Cluster 0: goal 0 is nearest to home and to cluster 1's mean.  Moving
    # the first goal (to goal 1) is cheaper than moving the last goal.
    pts = np.array([[1.0, 0, 0], [0, 1.2, 0], [0, -1.3, 0], [3, 0, 0], [3, 0.5, 0]])
    clusters = [np.array([0, 1, 2]), np.array([3, 4])]
    home = np.zeros(3)
    result = connecting_goals([0, 1], clusters, pts, home)
    assert _check_connections([0, 1], clusters, pts, home, result) >= 1
    first, last = result[0]
    moved_first = _dist(pts[1], home) + _dist(pts[0], pts[3])
    moved_last = _dist(pts[0], home) + min(_dist(pts[1], pts[3]), _dist(pts[2], pts[3]))
    assert moved_first < moved_last
    assert (first, last) == (1, 0)


@pytest.mark.parametrize(
    ("order", "clusters", "match"),
    [
        ([0, 0], [np.array([0]), np.array([1])], "permutation"),
        ([0], [np.array([0]), np.array([1])], "permutation"),
        ([0, 1], [np.array([0]), np.array([], dtype=int)], "empty"),
        ([0, 1], [np.array([0]), np.array([5])], "out of range"),
        ([0, 1], [np.array([0, 1]), np.array([1])], "disjoint"),
        ([0], [np.array([0, 0])], "duplicate"),
        ([0], [np.array([0.5])], "integers"),
    ],
)
def test_connecting_goals_rejects_bad_input(order, clusters, match):
    pts = np.eye(3)
    with pytest.raises(ValueError, match=match):
        connecting_goals(order, clusters, pts, HOME)


# --------------------------------------------------------------------------
# a)-d) clustered_order
# --------------------------------------------------------------------------


def _blocks(order, faces):
    """Split an order into maximal runs of equal face; return [(face, run)]."""
    runs = []
    for g in order:
        if runs and runs[-1][0] == faces[g]:
            runs[-1][1].append(int(g))
        else:
            runs.append((faces[g], [int(g)]))
    return runs


@pytest.mark.parametrize("instance", range(6))
def test_clustered_order_structure(instance):
    rng = np.random.default_rng(50 + instance)
    pts, faces = _box_goals(rng, 35)
    order = clustered_order(pts, faces, HOME)
    assert sorted(order.tolist()) == list(range(35))
    clusters = cluster_by_face(faces)
    keys = list(clusters)
    runs = _blocks(order, faces)
    assert len(runs) == len(clusters)  # each cluster contiguous
    means = np.array([pts[c].mean(axis=0) for c in clusters.values()])
    cluster_order = order_clusters(means, HOME)
    assert [face for face, _ in runs] == [keys[c] for c in cluster_order]
    ends = connecting_goals(cluster_order, list(clusters.values()), pts, HOME)
    assert [(run[0], run[-1]) for _, run in runs] == ends
    assert np.array_equal(order, clustered_order(pts, faces, HOME, cluster_order=cluster_order))


def test_clustered_order_blocks_are_optimal_for_small_clusters():
    rng = np.random.default_rng(9)
    pts, faces = _box_goals(rng, 30)  # 6 goals per face
    order = clustered_order(pts, faces, HOME)
    for _, run in _blocks(order, faces):
        sub = pts[run]
        best = _brute_open_path(sub, 0, len(run) - 1)
        assert _length(sub, range(len(run))) == pytest.approx(best, abs=1e-5)


def test_clustered_order_respects_given_cluster_order_and_is_deterministic():
    rng = np.random.default_rng(21)
    pts, faces = _box_goals(rng, 120)
    keys = list(cluster_by_face(faces))
    for cluster_order in ([4, 3, 2, 1, 0], [2, 0, 4, 1, 3]):
        order = clustered_order(pts, faces, HOME, cluster_order=cluster_order, seed=3)
        assert [face for face, _ in _blocks(order, faces)] == [keys[c] for c in cluster_order]
        again = clustered_order(pts.copy(), list(faces), HOME.copy(), cluster_order=cluster_order, seed=3)
        assert np.array_equal(order, again)
    assert np.array_equal(clustered_order(pts, faces, HOME), clustered_order(pts, faces, HOME))


def test_clustered_order_edge_cases():
    assert clustered_order(np.zeros((0, 3)), [], HOME).size == 0
    one = clustered_order(np.array([[0.1, 0.2, 0.3]]), ["top"], HOME)
    assert one.tolist() == [0]
    rng = np.random.default_rng(6)
    pts = rng.random((7, 3))
    order = clustered_order(pts, ["top"] * 7, HOME)
    by_distance = sorted(range(7), key=lambda g: _dist(pts[g], HOME))
    assert (order[0], order[-1]) == (by_distance[0], by_distance[1])
    assert _length(pts, order) == pytest.approx(_brute_open_path(pts, order[0], order[-1]), abs=1e-5)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"faces": ["top"] * 3}, "faces"),
        ({"faces": "top"}, "faces"),
        ({"positions": np.full((4, 3), np.nan)}, "finite"),
        ({"home": np.zeros(4)}, "home"),
        ({"cluster_order": [0, 0]}, "cluster_order"),
        ({"cluster_order": [0, 1, 2]}, "cluster_order"),
        ({"seed": -2}, "seed"),
    ],
)
def test_clustered_order_rejects_bad_input(kwargs, match):
    args = {"positions": np.eye(4, 3), "faces": ["top", "+x", "top", "+x"], "home": HOME}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        clustered_order(args.pop("positions"), args.pop("faces"), args.pop("home"), **args)


# --------------------------------------------------------------------------
# path_length and nearest_neighbour_order
# --------------------------------------------------------------------------


def test_path_length_open_and_closed():
    rng = np.random.default_rng(12)
    pts = rng.random((8, 3))
    order = [int(v) for v in rng.permutation(8)]
    assert path_length(pts, order) == pytest.approx(_length(pts, order))
    closed = _length(np.vstack([HOME, pts[order], HOME]), range(10))
    assert path_length(pts, order, HOME) == pytest.approx(closed)
    assert path_length(pts, []) == 0.0
    assert path_length(pts, [], HOME) == 0.0
    assert path_length(pts, [3]) == 0.0
    assert path_length(pts, [3], HOME) == pytest.approx(2 * _dist(pts[3], HOME))
    with pytest.raises(ValueError, match="order"):
        path_length(pts, [0, 8])
    with pytest.raises(ValueError, match="order"):
        path_length(pts, [0.5])


def test_nearest_neighbour_order_is_greedy():
    rng = np.random.default_rng(13)
    pts = rng.random((25, 3))
    order = nearest_neighbour_order(pts, HOME).tolist()
    assert sorted(order) == list(range(25))
    current = HOME
    for step, g in enumerate(order):
        remaining = order[step:]
        assert _dist(pts[g], current) == min(_dist(pts[h], current) for h in remaining)
        current = pts[g]
    assert nearest_neighbour_order(np.zeros((0, 3)), HOME).size == 0
    with pytest.raises(ValueError, match="positions"):
        nearest_neighbour_order(np.zeros((3, 4)), HOME)


@pytest.mark.parametrize("seed", range(6))
def test_tour_order_is_an_optimal_closed_tour_on_small_sets(seed):
    from itertools import permutations

    from armtable.planners.ordering import tour_order

    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 8))
    pts, home = rng.uniform(-1, 1, size=(n, 3)), rng.uniform(-1, 1, size=3)
    order = tour_order(pts, home, seed=seed)
    assert sorted(order.tolist()) == list(range(n))
    best = min(path_length(pts, list(p), home) for p in permutations(range(n)))
    assert path_length(pts, order, home) == pytest.approx(best, rel=1e-5)


def test_two_opt_matrix_reaches_a_local_optimum_never_longer_than_its_start():
    from armtable.planners.ordering import two_opt_matrix

    rng = np.random.default_rng(5)
    pts = rng.uniform(size=(12, 2))
    dist = np.linalg.norm(pts[:, None] - pts[None], axis=-1)

    def length(order):
        nodes = [0, *(c + 1 for c in order), 0]
        return sum(dist[a, b] for a, b in itertools.pairwise(nodes))

    start = list(rng.permutation(11))
    better = two_opt_matrix(start, dist)
    assert sorted(better) == list(range(11)) and length(better) <= length(start) + 1e-12
    for i in range(11):  # no single reversal improves it
        for j in range(i + 1, 11):
            moved = better[:i] + better[i : j + 1][::-1] + better[j + 1 :]
            assert length(moved) >= length(better) - 1e-9
