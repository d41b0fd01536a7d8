"""Goal ordering: the paper's clustering rules, the LKH adapter, general tours, baselines.

- :mod:`armtable.planners.ordering.clusters` - the paper's section IV-A: face clusters, cluster
  order by 2-opt, connecting goals, LKH inside each cluster with fixed end points;
- :mod:`armtable.planners.ordering.lkh` - the one adapter on elkai (LKH-3): matrix tours and
  open paths with fixed end points;
- :mod:`armtable.planners.ordering.tours` - 2-opt on a matrix, LKH tours on a matrix or on
  positions, path lengths, nearest neighbour;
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
from armtable.planners.ordering.lkh import open_path
from armtable.planners.ordering.tours import (
    matrix_tour_order,
    nearest_neighbour_order,
    path_length,
    tour_order,
    two_opt_matrix,
)

__all__ = [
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
    "tour_order",
    "two_opt_matrix",
    "two_opt_neighbours",
]
