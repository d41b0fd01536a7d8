"""The option checks that every planning method of the registry shares."""

from __future__ import annotations

from typing import Any

from armtable.planners.cell.moves import check_collision_mode
from armtable.planners.cell.timing import check_time_model
from armtable.planners.ordering import check_tsp

__all__ = ["check_search_options"]


def check_search_options(options: Any) -> None:
    """``ValueError`` unless ``options``' shared fields are sound: ``tsp``, ``time_model``, ``time_limit`` (s, > 0),
    ``collision`` with ``margin`` (m), each checked where the options have it."""
    if hasattr(options, "tsp"):
        check_tsp(options.tsp)
    if hasattr(options, "time_model"):
        check_time_model(options.time_model)
    if hasattr(options, "time_limit") and not options.time_limit > 0:
        raise ValueError(f"time_limit must be > 0 s, got {options.time_limit}")
    if hasattr(options, "collision"):
        check_collision_mode(options.collision, getattr(options, "margin", 0.0))
