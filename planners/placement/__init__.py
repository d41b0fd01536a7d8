"""Where to put the arm: the base pose that minimises a method's working time T.

- :mod:`~armtable.planners.placement.base` - an instance with the base moved, and the cheap
  checks that prove a base or a whole region infeasible;
- :mod:`~armtable.planners.placement.objective` - the objective of a base: T, or an ordered
  penalty for an infeasible one;
- :mod:`~armtable.planners.placement.search` - the optimiser (scipy's differential evolution,
  batch by batch, seeded).

Evaluating bases in parallel, the records and the files of a placement run are
:mod:`armtable.experiments.placement`'s.
"""

from armtable.planners.placement.base import (
    HOME_MODES,
    BasePose,
    PlacementError,
    arm_reach,
    base_in_table,
    base_pose,
    move_base,
    region_problem,
    unreachable_goals,
)
from armtable.planners.placement.objective import PENALTY_S, infeasible_objective
from armtable.planners.placement.search import DEFAULT_POPSIZE, SearchOutcome, StopSearch, search_box

__all__ = [
    "DEFAULT_POPSIZE",
    "HOME_MODES",
    "PENALTY_S",
    "BasePose",
    "PlacementError",
    "SearchOutcome",
    "StopSearch",
    "arm_reach",
    "base_in_table",
    "base_pose",
    "infeasible_objective",
    "move_base",
    "region_problem",
    "search_box",
    "unreachable_goals",
]
