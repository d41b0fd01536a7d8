"""solve_tsp, both backends: brute-force optimal on small matrices, end points kept, deterministic."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from armtable.planners.ordering import TSP_BACKENDS, check_tsp, matrix_tour_order, open_path, solve_tsp
from armtable.planners.ordering.lkh import WEIGHT_UNITS

pytest.importorskip("ortools")


def _cost(m: np.ndarray, nodes, closed: bool) -> float:
    stops = [*nodes, nodes[0]] if closed else list(nodes)
    return float(sum(m[a, b] for a, b in itertools.pairwise(stops)))


def _brute(m: np.ndarray, ends) -> float:
    n = len(m)
    if ends is None:
        return min(_cost(m, [0, *p], True) for p in itertools.permutations(range(1, n)))
    first, last = ends
    middle = [i for i in range(n) if i not in ends]
    return min(_cost(m, [first, *p, last], False) for p in itertools.permutations(middle))


def _matrix(rng: np.random.Generator, n: int, symmetric: bool) -> np.ndarray:
    if symmetric:  # Euclidean: what the cluster paths and RoboTSP solve
        p = rng.random((n, 3))
        return np.linalg.norm(p[:, None] - p[None], axis=2)
    m = rng.uniform(0.1, 2.0, size=(n, n))  # e.g. moves whose time depends on the direction
    np.fill_diagonal(m, 0.0)
    return m


@pytest.mark.parametrize("backend", TSP_BACKENDS)
@pytest.mark.parametrize("symmetric", [True, False])
@pytest.mark.parametrize("fixed", [False, True])
def test_small_problems_are_solved_optimally_and_keep_their_end_points(backend, symmetric, fixed):
    rng = np.random.default_rng([TSP_BACKENDS.index(backend), int(symmetric), int(fixed)])
    for _ in range(12):
        n = int(rng.integers(1, 9))
        m = _matrix(rng, n, symmetric)
        ends = None
        if fixed and n >= 2:
            ends = tuple(int(v) for v in rng.choice(n, size=2, replace=False))
        nodes = solve_tsp(m, fixed_ends=ends, backend=backend, seed=int(rng.integers(100)))
        assert nodes.dtype == np.int64 and sorted(nodes.tolist()) == list(range(n))
        if ends is None:
            assert nodes[0] == 0
        else:
            assert (nodes[0], nodes[-1]) == ends
        if n >= 2:
            # Costs are rounded to 1e-6 of the largest entry: equal to brute force up to that.
            tol = n * m.max() / WEIGHT_UNITS
            assert _cost(m, nodes, ends is None) == pytest.approx(_brute(m, ends), abs=tol)


@pytest.mark.parametrize("backend", TSP_BACKENDS)
def test_same_input_same_tour(backend):
    rng = np.random.default_rng(7)
    for symmetric in (True, False):
        m = _matrix(rng, 25, symmetric)
        tours = [solve_tsp(m.copy(), backend=backend, seed=3) for _ in range(2)]
        paths = [solve_tsp(m.copy(), fixed_ends=(5, 17), backend=backend, seed=3) for _ in range(2)]
        np.testing.assert_array_equal(tours[0], tours[1])
        np.testing.assert_array_equal(paths[0], paths[1])
        assert (paths[0][0], paths[0][-1]) == (5, 17)


def test_ortools_is_close_to_lkh_on_a_larger_tour():
    rng = np.random.default_rng(3)
    p = rng.random((40, 3))
    m = np.linalg.norm(p[:, None] - p[None], axis=2)
    lkh = _cost(m, solve_tsp(m, backend="lkh"), True)
    ortools = _cost(m, solve_tsp(m, backend="ortools"), True)
    assert lkh <= ortools + 1e-9 * lkh  # LKH is the stronger solver ...
    assert ortools <= 1.10 * lkh  # ... and OR-Tools' deterministic budget stays near it


def test_the_wrappers_pass_the_backend_on():
    rng = np.random.default_rng(5)
    pts = rng.random((9, 3))
    for backend in TSP_BACKENDS:
        order = open_path(pts, 2, 6, tsp=backend)
        assert (order[0], order[-1]) == (2, 6)
        dist = np.linalg.norm(pts[:, None] - pts[None], axis=2)
        tour = matrix_tour_order(dist, tsp=backend)
        assert sorted(tour.tolist()) == list(range(8))
        assert _cost(dist, [0, *(tour + 1)], True) == pytest.approx(_brute(dist, None), abs=1e-5)


def test_bad_arguments_are_refused():
    m = np.ones((4, 4))
    with pytest.raises(ValueError, match="unknown TSP backend 'concorde'; known: lkh, ortools"):
        solve_tsp(m, backend="concorde")
    with pytest.raises(ValueError, match="unknown TSP backend"):
        check_tsp(None)
    with pytest.raises(ValueError, match="square"):
        solve_tsp(np.ones((3, 4)))
    with pytest.raises(ValueError, match="non-negative"):
        solve_tsp(-m)
    with pytest.raises(ValueError, match="non-negative"):
        solve_tsp(np.full((4, 4), np.inf))
    with pytest.raises(ValueError, match="two different nodes"):
        solve_tsp(m, fixed_ends=(1, 1))
    with pytest.raises(ValueError, match="out of range"):
        solve_tsp(m, fixed_ends=(0, 4))
    with pytest.raises(ValueError, match="solution_limit"):
        solve_tsp(np.random.default_rng(0).random((6, 6)), backend="ortools", solution_limit=0)
