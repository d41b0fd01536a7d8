"""Tours on a cost matrix or on positions: 2-opt, TSP tours and paths, path lengths, nearest neighbour.

General TSP tools, not the paper's clustering: every function takes a matrix (home at index 0,
item ``c`` at ``c + 1``) or positions ``(N, 3)`` in metres and a home point ``(3,)``, and
returns orders as ``int64`` arrays or lists of indices. Deterministic for equal inputs and seed.
The tours and paths run through :func:`armtable.planners.ordering.tsp.solve_tsp`: ``tsp`` picks
its backend, ``"lkh"`` (default) or ``"ortools"`` (LKH-free).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np

from armtable.planners.ordering.lkh import LKH_RUNS
from armtable.planners.ordering.tsp import DEFAULT_TSP, solve_tsp
from armtable.planners.ordering.validate import as_index, as_index_array, as_point, as_points, distance_matrix

__all__ = ["closed_tour_length", "matrix_tour_order", "nearest_neighbour_order", "open_path", "path_length",
           "tour_order", "two_opt_matrix"]  # fmt: skip

#: Relative tolerance for accepting a 2-opt improvement (avoids cycling on floating-point noise).
_TWO_OPT_RTOL = 1e-12


def closed_tour_length(order: Sequence[int], dist: np.ndarray) -> float:
    """Length of home -> order -> home; ``dist`` has home at index 0 and
    cluster ``c`` at index ``c + 1``."""
    nodes = [0, *(c + 1 for c in order), 0]
    return float(sum(dist[a, b] for a, b in itertools.pairwise(nodes)))


def two_opt_matrix(order: Sequence[int], dist: np.ndarray) -> list[int]:
    """Best-improvement 2-opt of the closed tour ``home -> order -> home`` on a symmetric matrix.

    ``dist`` is ``(K + 1, K + 1)`` with home at index 0 and item ``c`` at ``c + 1``; home stays
    at both ends, so a move reverses one contiguous segment of ``order``. Applies the best
    improving reversal (ties: the first found, scanning segment start then end ascending) until
    none improves by more than a relative ``1e-12`` of the tour length: a 2-opt local optimum.
    """
    order = [int(c) for c in order]
    k = len(order)
    if k < 3:
        return order
    dist = np.asarray(dist, dtype=float)
    i_idx, j_idx = np.triu_indices(k, 1)  # row-major: segment start, then end, ascending
    while True:
        tol = _TWO_OPT_RTOL * max(closed_tour_length(order, dist), 1e-300)
        a = np.array([0, *(c + 1 for c in order), 0])  # a[p + 1] is order[p]
        prev, first, last, nxt = a[i_idx], a[i_idx + 1], a[j_idx + 1], a[j_idx + 2]
        delta = dist[prev, last] + dist[first, nxt] - dist[prev, first] - dist[last, nxt]
        m = int(np.argmin(delta))
        if not delta[m] < -tol:
            return order
        i, j = int(i_idx[m]), int(j_idx[m])
        order[i : j + 1] = order[i : j + 1][::-1]


def tour_order(positions: np.ndarray, home: np.ndarray, *, seed: int = 0, tsp: str = DEFAULT_TSP) -> np.ndarray:
    """A closed tour home -> all goals -> home on Euclidean distances, without clustering.

    The first stage of RoboTSP (Suarez-Ruiz, Pham, Ota 2018): a task-space TSP over every goal,
    by the ``tsp`` backend. Returns the goal order, a permutation of ``range(N)``.
    """
    pts = as_points(positions)
    h = as_point(home)
    return matrix_tour_order(distance_matrix(np.vstack([h[None], pts])), seed=seed, tsp=tsp)


def matrix_tour_order(
    dist: np.ndarray, *, seed: int = 0, runs: int = LKH_RUNS, tsp: str = DEFAULT_TSP, max_trials: int | None = None
) -> np.ndarray:
    """A closed tour over an ``(N + 1, N + 1)`` cost matrix whose node 0 is home, by the ``tsp`` backend.

    Costs (any unit) are scaled to integers by :func:`~armtable.planners.ordering.tsp.solve_tsp`;
    ``runs`` is LKH's RUNS (independent restarts, the best kept), ``max_trials`` its MAX_TRIALS per
    run (None: LKH's default; LKH only). The matrix may be asymmetric.
    Returns the goal order (node ``k`` is goal ``k - 1``), a permutation of ``range(N)``.
    """
    dist = np.asarray(dist, dtype=float)
    if dist.ndim != 2 or dist.shape[0] != dist.shape[1] or not np.all(np.isfinite(dist)):
        raise ValueError(f"dist must be a finite square matrix, got shape {dist.shape}")
    tour = solve_tsp(dist, backend=tsp, seed=seed, runs=runs, max_trials=max_trials)
    return tour[1:] - 1


def open_path(positions: np.ndarray, first: int, last: int, *, seed: int = 0, tsp: str = DEFAULT_TSP) -> np.ndarray:
    """Near-optimal open path through points with fixed first and last point.

    M <= 3 points are solved exactly without a TSP backend. Otherwise the Euclidean distance
    matrix (metres) goes to :func:`~armtable.planners.ordering.tsp.solve_tsp` with the end
    points fixed: with ``tsp="lkh"``, LKH with ``RUNS = 10`` and ``SEED = seed + 1`` on a dummy
    node (:func:`~armtable.planners.ordering.lkh.lkh_route`), with ``"ortools"`` OR-Tools routing
    from ``first`` to ``last``. The result is deterministic for given inputs and seed. If the
    points all coincide, the order is ``first``, the other indices ascending, ``last``.

    Args:
        positions: point positions in metres, shape (M, 3), M >= 1.
        first: index of the first point, in ``[0, M)``.
        last: index of the last point, in ``[0, M)``; may equal ``first`` only when M == 1.
        seed: non-negative seed (LKH's is ``seed + 1``).
        tsp: the TSP backend, ``"lkh"`` or ``"ortools"``.

    Returns:
        int64 array, a permutation of ``range(M)`` starting with ``first`` and ending with ``last``.
    """
    pts = as_points(positions)
    m = pts.shape[0]
    if m == 0:
        raise ValueError("positions must contain at least one point")
    first = as_index(first, m, "first")
    last = as_index(last, m, "last")
    if m >= 2 and first == last:
        raise ValueError("first and last must differ when there are >= 2 points")
    return solve_tsp(distance_matrix(pts), fixed_ends=(first, last), backend=tsp, seed=seed)


def path_length(positions: np.ndarray, order: Sequence[int], home: np.ndarray | None = None) -> float:
    """Euclidean length (metres) of visiting ``positions[order]`` in turn.

    Args:
        positions: positions in metres, shape (N, 3).
        order: goal indices in visiting order (any 1-D index sequence).
        home: if given (shape (3,)), the path starts and ends there
            (``home -> order -> home``); an empty order then has length 0.

    Returns:
        The path length in metres.
    """
    pos = as_points(positions)
    idx = as_index_array(order, pos.shape[0], "order")
    pts = pos[idx]
    if home is not None:
        p0 = as_point(home)
        if idx.size:
            pts = np.vstack([p0, pts, p0])
    if pts.shape[0] < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


def nearest_neighbour_order(positions: np.ndarray, home: np.ndarray) -> np.ndarray:
    """Greedy nearest-neighbour order starting from ``home`` (baseline).

    Starting at ``home``, repeatedly go to the nearest unvisited goal (ties:
    the lowest index).

    Args:
        positions: goal positions in metres, shape (N, 3).
        home: home point p0 in metres, shape (3,).

    Returns:
        int64 permutation of ``range(N)``.
    """
    pos = as_points(positions)
    current = as_point(home)
    n = pos.shape[0]
    visited = np.zeros(n, dtype=bool)
    order = np.empty(n, dtype=np.int64)
    for step in range(n):
        d = np.linalg.norm(pos - current, axis=1)
        d[visited] = math.inf
        nxt = int(np.argmin(d))
        order[step] = nxt
        visited[nxt] = True
        current = pos[nxt]
    return order
