"""OR-Tools routing (Apache-2.0) as a TSP solver: closed tours and open paths on an integer matrix.

The LKH-free backend of :func:`armtable.planners.ordering.tsp.solve_tsp`; ``ortools`` is imported
here only, when a tour is asked for (the optional ``peers`` extra).

Model: one vehicle over every node of the matrix (``RegisterTransitMatrix``, so the search never
calls back into Python); a closed tour is a route from node 0 back to node 0, an open path a
route from ``first`` to ``last`` (``RoutingIndexManager(n, 1, [first], [last])``: the end points
are fixed by the model itself, no dummy node is needed). Arc costs may be asymmetric: routing
treats every arc as directed. The search is ``PATH_CHEAPEST_ARC``, then guided local search.

Determinism: the routing search is single-threaded, and by default it stops after a *solution
limit* (:func:`default_solution_limit`) with no time limit, so how far it gets does not depend
on the machine's speed or load: the same matrix gives the same tour. The seed goes to the
solver's random generator (``Solver.ReSeed``); with these parameters it had no observable
effect (the model's node numbering decides the tie-breaks). A ``time_limit`` is a wall-clock
cap on top: when it is reached first, the tour can differ between runs.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SOLUTIONS_PER_RUN", "default_solution_limit", "ortools_route"]

#: Solutions of guided local search per LKH run asked for (see :func:`default_solution_limit`).
SOLUTIONS_PER_RUN = 10


def default_solution_limit(n_nodes: int, runs: int = 10) -> int:
    """The routing search's default solution limit: ``n_nodes + 10 * runs``.

    Every accepted local-search move counts as a solution: the first descent from the
    cheapest-arc tour takes up to about one per node, the rest goes to guided local search.
    ``runs`` is the effort the caller asks of LKH (its restarts; 10 by default, 1 for ``joint``'s
    many configuration tours), so that a cheap LKH call stays a cheap OR-Tools call. Measured with
    ``runs=10`` (2-core machine, loaded): of 600 random problems of 4 to 8 nodes (symmetric and
    asymmetric, closed and with fixed ends) all but one (an asymmetric open path) solved to the
    brute-force optimum, and 30 Euclidean open paths of 5 to 24 nodes as well as by LKH, in about
    1 to 2 ms per solution at 12 nodes (LKH: about 5 ms per problem); 76 nodes about 2 % above
    LKH's tour.
    """
    return int(n_nodes) + SOLUTIONS_PER_RUN * max(1, int(runs))


def ortools_route(
    weights: np.ndarray,
    first: int,
    last: int,
    *,
    seed: int = 0,
    runs: int = 10,
    solution_limit: int | None = None,
    time_limit: float | None = None,
) -> list[int]:
    """A near-optimal route through every node of ``weights`` by OR-Tools routing.

    Args:
        weights: non-negative integer arc costs, shape (M, M), M >= 2; ``weights[i, j]`` is the
            cost of going from i to j (any unit; need not be symmetric).
        first: the route's first node.
        last: its last node; ``last == first`` asks for a closed tour back to ``first``.
        seed: seed of the solver's random generator (no observable effect; see the module docstring).
        runs: the effort, as LKH's number of runs (see :func:`default_solution_limit`).
        solution_limit: stop after this many solutions (None: :func:`default_solution_limit`).
        time_limit: also stop after this many seconds of search (None: no time limit).

    Returns:
        The nodes in visiting order: a permutation of ``range(M)`` starting with ``first``
        (and, for an open path, ending with ``last``; a closed tour's return is not repeated).
    """
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2  # the optional "peers" extra

    n = int(weights.shape[0])
    limit = default_solution_limit(n, runs) if solution_limit is None else int(solution_limit)
    if limit < 1:
        raise ValueError(f"solution_limit must be >= 1, got {solution_limit}")
    if time_limit is not None and not time_limit > 0:
        raise ValueError(f"time_limit must be > 0 s, got {time_limit}")
    manager = pywrapcp.RoutingIndexManager(n, 1, [int(first)], [int(last)])
    routing = pywrapcp.RoutingModel(manager)
    routing.solver().ReSeed(int(seed))
    transit = routing.RegisterTransitMatrix(np.asarray(weights, dtype=np.int64).tolist())
    routing.SetArcCostEvaluatorOfAllVehicles(transit)
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.solution_limit = limit
    if time_limit is not None:
        params.time_limit.FromMilliseconds(max(1, round(1000 * time_limit)))
    assignment = routing.SolveWithParameters(params)
    if assignment is None:  # every arc exists, so a first solution always does
        status = routing_enums_pb2.RoutingSearchStatus.Value.Name(routing.status())
        raise RuntimeError(f"OR-Tools found no route through {n} nodes ({status})")
    nodes, index = [], routing.Start(0)
    while not routing.IsEnd(index):
        nodes.append(int(manager.IndexToNode(index)))
        index = assignment.Value(routing.NextVar(index))
    if last != first:
        nodes.append(int(last))
    if sorted(nodes) != list(range(n)):
        raise RuntimeError(f"OR-Tools returned an invalid route of {n} nodes: {nodes}")
    return nodes
