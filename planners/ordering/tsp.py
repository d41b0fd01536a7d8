"""Every TSP of the project through one call, :func:`solve_tsp`, with the backend picked by name.

Backends (:data:`TSP_BACKENDS`):

- ``"lkh"`` (the default): LKH-3 through elkai (:mod:`armtable.planners.ordering.lkh`). LKH is
  free for academic and non-commercial research use only;
- ``"ortools"``: OR-Tools routing (Apache-2.0; :mod:`armtable.planners.ordering.ortools_tsp`),
  the LKH-free mode. It never imports elkai.

Both take the same float cost matrix, scaled here once to integers (the largest entry becomes
:data:`~armtable.planners.ordering.lkh.WEIGHT_UNITS`, i.e. a resolution of 1e-6 of the largest
cost; LKH's C ``int`` weights cannot overflow), and both are deterministic for equal inputs and
seed. Problems of at most three nodes, and matrices whose entries are all zero, are solved here
without a backend.
"""

from __future__ import annotations

import importlib
import itertools

import numpy as np

from armtable.planners.ordering.lkh import LKH_RUNS, WEIGHT_UNITS
from armtable.planners.ordering.validate import as_index, as_seed

__all__ = ["DEFAULT_TSP", "TSP_BACKENDS", "check_tsp", "require_tsp", "solve_tsp"]

#: The TSP backends by name: LKH (elkai) and OR-Tools routing (LKH-free).
TSP_BACKENDS: tuple[str, ...] = ("lkh", "ortools")
#: The backend every method uses unless told otherwise.
DEFAULT_TSP = "lkh"


def check_tsp(backend: object) -> str:
    """``backend`` if it names a TSP backend; ValueError naming the known ones if not."""
    if backend not in TSP_BACKENDS:
        raise ValueError(f"unknown TSP backend {backend!r}; known: {', '.join(TSP_BACKENDS)}")
    return str(backend)


#: The package each backend imports, and the line that installs it.
_PACKAGES = {"lkh": ("elkai", "pip install elkai"), "ortools": ("ortools", "pip install 'armtable[peers]'")}


def require_tsp(backend: str) -> None:
    """ImportError naming the package and its install line if ``backend``'s solver is not installed.

    Imports that package (elkai for ``"lkh"``, ortools for ``"ortools"``) and nothing else.
    """
    package, install = _PACKAGES[check_tsp(backend)]
    try:
        importlib.import_module(package)
    except ImportError:
        other = next(b for b in TSP_BACKENDS if b != backend)
        raise ImportError(f"the {backend} TSP backend needs {package}, which is not installed ({install});"
                          f" or use the {other} backend") from None  # fmt: skip


def _route_cost(matrix: np.ndarray, nodes: list[int], closed: bool) -> float:
    stops = [*nodes, nodes[0]] if closed else nodes
    return float(sum(matrix[a, b] for a, b in itertools.pairwise(stops)))


def solve_tsp(
    matrix: np.ndarray,
    *,
    fixed_ends: tuple[int, int] | None = None,
    backend: str = DEFAULT_TSP,
    seed: int = 0,
    runs: int = LKH_RUNS,
    solution_limit: int | None = None,
    time_limit: float | None = None,
    max_trials: int | None = None,
) -> np.ndarray:
    """A near-optimal closed tour, or open path with fixed end points, over every node of ``matrix``.

    Args:
        matrix: finite, non-negative costs, shape (M, M), M >= 1; ``matrix[i, j]`` is the cost of
            going from node i to node j (any unit, e.g. s or m). It may be asymmetric: LKH then
            solves an ATSP, OR-Tools routes directed arcs anyway. The diagonal is ignored.
        fixed_ends: None for a closed tour; ``(first, last)`` (two different nodes when M >= 2)
            for an open path from ``first`` to ``last``.
        backend: ``"lkh"`` or ``"ortools"`` (:data:`TSP_BACKENDS`).
        seed: non-negative seed; LKH's SEED is ``seed + 1``. OR-Tools is deterministic without
            one (it seeds its solver with it; no observable effect).
        runs: LKH's RUNS (restarts, the best kept); for OR-Tools the effort of its default
            solution limit (:func:`~armtable.planners.ordering.ortools_tsp.default_solution_limit`).
        solution_limit: OR-Tools only: stop its search after this many solutions (None:
            :func:`~armtable.planners.ordering.ortools_tsp.default_solution_limit`). This limit,
            with no time limit, is what makes OR-Tools deterministic.
        time_limit: OR-Tools only: also stop its search after this many seconds (None: none);
            a run that reaches it can differ from the next.
        max_trials: LKH only: its MAX_TRIALS per run, >= 1 (None: LKH's default, the node count);
            with ``backend="ortools"`` it must be None.

    Returns:
        int64 permutation of ``range(M)``: a closed tour starting at node 0 (its return to node
        0 implied), or a path starting with ``first`` and ending with ``last``. A symmetric
        closed tour of M <= 3 nodes, or one on an all-zero matrix, is ``range(M)``; an open path
        on an all-zero matrix is ``first``, the other nodes ascending, ``last``.
    """
    backend = check_tsp(backend)
    dist = np.asarray(matrix, dtype=float)
    if dist.ndim != 2 or dist.shape[0] != dist.shape[1] or dist.shape[0] == 0:
        raise ValueError(f"matrix must be a non-empty square matrix, got shape {dist.shape}")
    if not np.all(np.isfinite(dist)) or np.any(dist < 0):
        raise ValueError("matrix must hold finite, non-negative costs")
    seed = as_seed(seed)
    if max_trials is not None and (backend != "lkh" or not max_trials >= 1):
        raise ValueError(f"max_trials is LKH's MAX_TRIALS (>= 1, backend 'lkh'), got {max_trials} with {backend!r}")
    m = dist.shape[0]
    if fixed_ends is None:
        first = last = 0
    else:
        first, last = (as_index(v, m, name) for v, name in zip(fixed_ends, ("first", "last"), strict=True))
        if m >= 2 and first == last:
            raise ValueError("fixed_ends must be two different nodes when there are >= 2 nodes")
    middle = [i for i in range(m) if i not in (first, last)]
    dist = dist.copy()
    np.fill_diagonal(dist, 0.0)
    dmax = float(dist.max())
    if m <= 3 or not dmax > 0.0:
        if fixed_ends is not None:
            return np.asarray([first, *middle, last][:m], dtype=np.int64)
        if np.array_equal(dist, dist.T):
            return np.arange(m, dtype=np.int64)  # both directions of a tour cost the same
        tours = [[0, *p] for p in itertools.permutations(range(1, m))]
        return np.asarray(min(tours, key=lambda t: _route_cost(dist, t, True)), dtype=np.int64)
    weights = np.rint(dist * (WEIGHT_UNITS / dmax)).astype(np.int64)
    if backend == "lkh":
        from armtable.planners.ordering.lkh import lkh_route

        nodes = lkh_route(weights, first, last, seed=seed, runs=runs, max_trials=max_trials)
    else:
        from armtable.planners.ordering.ortools_tsp import ortools_route

        nodes = ortools_route(weights, first, last, seed=seed, runs=runs, solution_limit=solution_limit,
                              time_limit=time_limit)  # fmt: skip
    return np.asarray(nodes, dtype=np.int64)
