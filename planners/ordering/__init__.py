"""Goal ordering: the paper's clustering rules, the TSP backends, general tours, baselines.

- :mod:`armtable.planners.ordering.clusters` - the paper's section IV-A: face clusters, cluster
  order by 2-opt, connecting goals, a TSP path inside each cluster with fixed end points;
- :mod:`armtable.planners.ordering.tsp` - every TSP through one call, :func:`solve_tsp`, on the
  backend named ``"lkh"`` (default) or ``"ortools"`` (LKH-free);
- :mod:`armtable.planners.ordering.lkh` - plain TSPs and fixed-end paths by LKH-3 (elkai), imported lazily;
- :mod:`armtable.planners.ordering.lkh_problem` - the one adapter on elkai's private entry point (full
  LKH parameters, an initial tour, ascent penalties);
- :mod:`armtable.planners.ordering.noon_bean` - the Noon-Bean transformation of a generalised TSP to an ATSP;
- :mod:`armtable.planners.ordering.ortools_tsp` - the OR-Tools routing adapter;
- :mod:`armtable.planners.ordering.tours` - 2-opt on a matrix, tours on a matrix or on
  positions, open paths with fixed end points, path lengths, nearest neighbour;
- :mod:`armtable.planners.ordering.baselines` - baseline orders of an instance;
- :mod:`armtable.planners.ordering.validate` - the argument checks they share.
"""

from armtable.planners.ordering.baselines import nearest_neighbour_baseline, paper_first_order
from armtable.planners.ordering.clusters import (
    cluster_by_face,
    clustered_order,
    connecting_goals,
    order_clusters,
    two_opt_neighbours,
)
from armtable.planners.ordering.tours import (
    matrix_tour_order,
    nearest_neighbour_order,
    open_path,
    path_length,
    tour_order,
    two_opt_matrix,
)
from armtable.planners.ordering.tsp import DEFAULT_TSP, TSP_BACKENDS, check_tsp, solve_tsp

__all__ = [
    "DEFAULT_TSP",
    "TSP_BACKENDS",
    "check_tsp",
    "cluster_by_face",
    "clustered_order",
    "connecting_goals",
    "matrix_tour_order",
    "nearest_neighbour_baseline",
    "nearest_neighbour_order",
    "open_path",
    "order_clusters",
    "paper_first_order",
    "path_length",
    "solve_tsp",
    "tour_order",
    "two_opt_matrix",
    "two_opt_neighbours",
]
