"""LKH through elkai: symmetric TSPs on a weight matrix, and open paths with fixed end points.

This is the one adapter on elkai's private entry point ``elkai._elkai.solve_problem``; every
LKH call of the project goes through :func:`lkh_tour`.

Notes on ``elkai`` 2.0.1 (LKH-3), found by reading its source and testing:

* The public API (``elkai.DistanceMatrix(...).solve_tsp(runs=10)``) writes a
  TSPLIB problem and calls ``elkai._elkai.solve_problem(params, problem)``
  with ``params = "RUNS = <runs>\\nPROBLEM_FILE = :stdin:\\n"``.  It does not
  expose LKH's ``SEED`` (so it always uses LKH's default ``SEED = 1``); this
  module calls ``_elkai.solve_problem`` itself with the same parameters plus
  ``SEED = seed + 1``.  ``seed = 0`` therefore reproduces the public API
  exactly; LKH's ``SEED = 0`` would mean "seed from the system clock" and is
  never passed.
* LKH multiplies explicit weights by its internal ``PRECISION`` (100) and
  keeps them in C ``int``: weights above about 1e7 overflow and make LKH
  *abort the whole Python process* (``assert Gain % Precision == 0``).  The
  weights are therefore normalised here (see :func:`open_path`) instead of
  using a fixed metre -> micrometre factor, which would crash for workpieces
  larger than a few metres.
* A malformed problem (e.g. too few weights) silently returns a bogus tour,
  and ``FIXED_EDGES_SECTION`` segfaults, so the problem text is generated
  here in one fixed, checked format and endpoints are fixed with a dummy
  node instead of fixed edges.
* The solver holds the GIL and prints nothing; with a fixed seed its result
  is reproducible across calls (it keeps no state between problems).
"""

from __future__ import annotations

import numpy as np
from elkai import _elkai

from armtable.planners.ordering.validate import as_index, as_points, as_seed, distance_matrix

__all__ = ["LKH_RUNS", "WEIGHT_UNITS", "lkh_tour", "open_path"]

#: Number of LKH runs per problem (elkai's own default).
LKH_RUNS = 10
#: Integer weight that the largest pairwise distance of a problem maps to.
WEIGHT_UNITS = 1_000_000
#: Weight of the dummy node's edges to goals other than the fixed endpoints.
#: Any value > 2 * WEIGHT_UNITS makes every optimal tour use the dummy's two
#: zero edges (see :func:`_fixed_endpoints`); 3e6 * PRECISION(100) = 3e8 stays
#: far below LKH's C ``int`` limit.
_DUMMY_FAR = 3 * WEIGHT_UNITS


def lkh_tour(weights: np.ndarray, seed: int, runs: int = LKH_RUNS) -> list[int]:
    """Solve a symmetric TSP on an integer weight matrix with LKH (elkai).

    Mirrors ``elkai.DistanceMatrix.solve_tsp`` but also passes LKH's SEED and RUNS.
    Returns the 0-based tour (each node once, no return to start).
    """
    size = weights.shape[0]
    params = f"RUNS = {runs}\nSEED = {seed + 1}\nPROBLEM_FILE = :stdin:\n"
    rows = "\n".join(" ".join(map(str, row)) for row in weights.tolist())
    problem = (
        f"TYPE : TSP\nDIMENSION : {size}\nEDGE_WEIGHT_TYPE : EXPLICIT\n"
        f"EDGE_WEIGHT_FORMAT : FULL_MATRIX\nEDGE_WEIGHT_SECTION\n{rows}\nEOF\n"
    )
    tour = [int(v) - 1 for v in _elkai.solve_problem(params, problem)]
    if sorted(tour) != list(range(size)):
        raise RuntimeError(f"elkai returned an invalid tour of {size} nodes: {tour}")
    return tour


def _fixed_endpoints(path: list[int], first: int, last: int) -> list[int]:
    """Turn a Hamiltonian path into one from ``first`` to ``last``.

    Used only if LKH's tour did not use both zero edges of the dummy node
    (not observed; an optimal tour always does).  With the path
    ``v_0 .. v_{M-1}``, ``first = v_i``, ``last = v_j``, ``i < j``, the result
    ``v_i .. v_0, v_{i+1} .. v_{j-1}, v_{M-1} .. v_{j+1}, v_j`` adds at most
    two edges, so it is at most ``2 * max distance`` longer.  This bound is
    why a dummy weight above twice the largest distance makes every optimal
    tour respect the endpoints.
    """
    i, j = path.index(first), path.index(last)
    if i > j:
        path = path[::-1]
        i, j = len(path) - 1 - i, len(path) - 1 - j
    return path[i::-1] + path[i + 1 : j] + path[j + 1 :][::-1] + [path[j]]


def open_path(positions: np.ndarray, first: int, last: int, *, seed: int = 0) -> np.ndarray:
    """Near-optimal open path through points with fixed first and last point.

    M <= 3 points are solved exactly without LKH.  Otherwise the Euclidean
    distance matrix (metres) is scaled so that its largest entry becomes
    1,000,000 and rounded to integers (resolution 1e-6 of the largest
    distance, e.g. 1 micrometre on a 1 m cluster; unlike a fixed
    metre -> micrometre factor this cannot overflow LKH's integer weights).
    A dummy node is added with weight 0 to ``first`` and ``last`` and
    3,000,000 (> twice any distance) to every other point, so an optimal
    tour enters and leaves the dummy through ``first`` and ``last``; removing
    the dummy gives the path.  LKH runs ``RUNS = 10`` times with
    ``SEED = seed + 1``; the result is deterministic for given inputs and
    seed.  If the points all coincide, the order is ``first``, the other
    indices ascending, ``last``.

    Args:
        positions: point positions in metres, shape (M, 3), M >= 1.
        first: index of the first point, in ``[0, M)``.
        last: index of the last point, in ``[0, M)``; may equal ``first``
            only when M == 1.
        seed: non-negative LKH seed (``seed + 1`` is passed to LKH).

    Returns:
        int64 array, a permutation of ``range(M)`` starting with ``first``
        and ending with ``last``.
    """
    pts = as_points(positions)
    m = pts.shape[0]
    if m == 0:
        raise ValueError("positions must contain at least one point")
    first = as_index(first, m, "first")
    last = as_index(last, m, "last")
    seed = as_seed(seed)
    if m == 1:
        return np.zeros(1, dtype=np.int64)
    if first == last:
        raise ValueError("first and last must differ when there are >= 2 points")
    middle = [i for i in range(m) if i not in (first, last)]
    if m <= 3:
        return np.asarray([first, *middle, last], dtype=np.int64)

    dist = distance_matrix(pts)
    dmax = float(dist.max())
    if not dmax > 0.0:
        return np.asarray([first, *middle, last], dtype=np.int64)
    weights = np.zeros((m + 1, m + 1), dtype=np.int64)
    # dist is exactly symmetric with a zero diagonal, so the rounded weights
    # are too (LKH is then given a symmetric TSP).
    weights[:m, :m] = np.rint(dist * (WEIGHT_UNITS / dmax)).astype(np.int64)
    weights[m, :m] = _DUMMY_FAR
    weights[m, [first, last]] = 0
    weights[:m, m] = weights[m, :m]

    tour = lkh_tour(weights, seed)
    k = tour.index(m)
    path = tour[k + 1 :] + tour[:k]
    if path[0] == last and path[-1] == first:
        path.reverse()
    if path[0] != first or path[-1] != last:
        path = _fixed_endpoints(path, first, last)
    return np.asarray(path, dtype=np.int64)


