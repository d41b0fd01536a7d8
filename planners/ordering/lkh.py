"""LKH through elkai: closed tours and open paths with fixed end points on an integer weight matrix.

Every plain TSP of the project goes through :func:`lkh_tour`, on the one adapter of elkai's private
entry point (:func:`armtable.planners.ordering.lkh_problem.solve_lkh_problem`). It is the ``"lkh"``
backend of :func:`armtable.planners.ordering.tsp.solve_tsp`, which callers use. ``elkai`` is imported
inside that adapter's call only, so that the LKH-free backend (``"ortools"``) runs without it installed.

Notes on ``elkai`` 2.0.1 (LKH-3), found by reading its source and testing:

* The public API (``elkai.DistanceMatrix(...).solve_tsp(runs=10)``) writes a
  TSPLIB problem and calls ``elkai._elkai.solve_problem(params, problem)``
  with ``params = "RUNS = <runs>\\nPROBLEM_FILE = :stdin:\\n"``.  It does not
  expose LKH's ``SEED`` (so it always uses LKH's default ``SEED = 1``); this
  module calls ``_elkai.solve_problem`` (through the adapter) with the same parameters plus
  ``SEED = seed + 1``.  ``seed = 0`` therefore reproduces the public API
  exactly; LKH's ``SEED = 0`` would mean "seed from the system clock" and is
  never passed.
* LKH multiplies explicit weights by its internal ``PRECISION`` (100) and
  keeps them in C ``int``: weights above about 1e7 overflow and make LKH
  *abort the whole Python process* (``assert Gain % Precision == 0``).  The
  weights are therefore normalised (see :func:`armtable.planners.ordering.tsp.solve_tsp`) instead of
  using a fixed metre -> micrometre factor, which would crash for workpieces
  larger than a few metres.
* A malformed problem (e.g. too few weights) silently returns a bogus tour,
  and ``FIXED_EDGES_SECTION`` segfaults, so the problem text is generated
  here in one fixed, checked format and endpoints are fixed with a dummy
  node instead of fixed edges.
* An asymmetric matrix is given as ``TYPE : ATSP`` (LKH's own transformation to a symmetric
  problem of twice the size); a symmetric one as ``TYPE : TSP``, as elkai's public API does.
* The solver holds the GIL and prints nothing; with a fixed seed its result
  is reproducible across calls (it keeps no state between problems).
"""

from __future__ import annotations

import numpy as np

__all__ = ["LKH_RUNS", "WEIGHT_UNITS", "lkh_route", "lkh_tour"]

#: Number of LKH runs per problem (elkai's own default).
LKH_RUNS = 10
#: Integer weight that the largest pairwise distance of a problem maps to.
WEIGHT_UNITS = 1_000_000
#: Weight of the dummy node's edges to goals other than the fixed endpoints.
#: Any value > 2 * WEIGHT_UNITS makes every optimal tour use the dummy's two
#: zero edges (see :func:`_fixed_endpoints`); 3e6 * PRECISION(100) = 3e8 stays
#: far below LKH's C ``int`` limit.
_DUMMY_FAR = 3 * WEIGHT_UNITS


def lkh_tour(weights: np.ndarray, seed: int, runs: int = LKH_RUNS, max_trials: int | None = None) -> list[int]:
    """Solve a TSP on an integer weight matrix ``(M, M)`` with LKH (elkai); ATSP if it is asymmetric.

    Mirrors ``elkai.DistanceMatrix.solve_tsp`` but also passes LKH's SEED and RUNS, and
    ``max_trials`` as MAX_TRIALS (None: LKH's default, the node count).
    Returns the 0-based tour (each node once, no return to start; for an ATSP in the direction
    of travel).
    """
    from armtable.planners.ordering.lkh_problem import solve_lkh_problem

    return solve_lkh_problem(weights, seed=seed, runs=runs, max_trials=max_trials).tour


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


def lkh_route(
    weights: np.ndarray, first: int, last: int, *, seed: int = 0, runs: int = LKH_RUNS, max_trials: int | None = None
) -> list[int]:
    """A near-optimal route through every node of ``weights`` by LKH (:func:`lkh_tour`).

    Args:
        weights: non-negative integer weights, shape (M, M), M >= 2, entries at most
            :data:`WEIGHT_UNITS` (``weights[i, j]``: from i to j; need not be symmetric).
        first: the route's first node.
        last: its last node; ``last == first`` asks for a closed tour back to ``first``.
        seed: non-negative LKH seed (``seed + 1`` is passed to LKH).
        runs: LKH's RUNS (independent restarts, the best kept).
        max_trials: LKH's MAX_TRIALS per run (None: LKH's default, the node count).

    Returns:
        The nodes in visiting order, a permutation of ``range(M)`` starting with ``first`` (and,
        for an open path, ending with ``last``). An open path is solved as a tour with a dummy
        node: weight 0 from ``last`` to it and from it to ``first`` (both ways when symmetric),
        :data:`_DUMMY_FAR` (> twice any weight) to and from every other node, so an optimal
        tour enters and leaves the dummy through ``last`` and ``first``; removing the dummy gives
        the path. Deterministic for given weights, seed and runs.
    """
    m = weights.shape[0]
    symmetric = np.array_equal(weights, weights.T)
    if first == last:
        tour = lkh_tour(weights, seed, runs, max_trials)
        k = tour.index(first)
        return tour[k:] + tour[:k]
    full = np.full((m + 1, m + 1), _DUMMY_FAR, dtype=np.int64)
    full[:m, :m] = weights
    full[m, m] = 0
    full[m, first] = full[last, m] = 0
    if symmetric:
        full[first, m] = full[m, last] = 0
    tour = lkh_tour(full, seed, runs, max_trials)
    k = tour.index(m)
    path = tour[k + 1 :] + tour[:k]
    if symmetric and path[0] == last and path[-1] == first:
        path.reverse()
    if path[0] != first or path[-1] != last:
        if symmetric:
            path = _fixed_endpoints(path, first, last)
        else:  # not observed: take the end points out and put them at the ends
            path = [first, *(v for v in path if v not in (first, last)), last]
    return path
