"""What every method returns: :class:`Solution`, its JSON form, and the stats all methods share.

**calc_time** has one meaning for every method: the wall-clock seconds from the start of the
method to its answer, *candidates included* - IK of every goal at every table angle, the static
collision filter and the search graph (:func:`armtable.planners.search.build_graph`), then the
search itself. That is the user's view: what ``armtable solve`` costs. A method handed a graph
that is already built still counts the graph's ``build_time`` (its collision-verdict cache may
be warm, which only makes the search cheaper). The time limits of the methods count the same
way. ``stats["candidates_time_s"]`` says how much of ``calc_time`` the graph took.

The JSON form (``armtable-solution/1``, radians and seconds)::

    {"format": "armtable-solution/1", "instance": name, "method": name,
     "order": [goal ids], "path": [[7 joint values], ...], "at_goal": [path row of each goal],
     "working_time_s": T, "calc_time_s": s, "settings": {...}, "stats": {...}}

``path`` rows are the table angle then joints 1..6; row 0 and the last row are home; with via
points the path has more rows than ``N + 2`` and ``at_goal`` names the row of each goal of
``order``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from armtable.planners.problem.instance import Instance

__all__ = ["SOLUTION_FORMAT", "Solution", "SolveStats"]

#: The ``format`` field of a solution file.
SOLUTION_FORMAT = "armtable-solution/1"


@dataclass(frozen=True, kw_only=True)
class SolveStats:
    """The statistics every method reports (the common part of :attr:`Solution.stats`).

    orders_tried : goal orders whose configurations were searched.
    orders_infeasible : of those, orders with no collision-free path.
    collision_checks : moves collision-checked (verdicts computed, not cache hits).
    interrupted : Ctrl-C stopped the method; the solution is the best so far.
    time_limit_reached : the calculation-time limit stopped the method.
    candidates_time_s : seconds of ``calc_time`` spent building the candidates and graph.
    """

    orders_tried: int
    orders_infeasible: int
    collision_checks: int
    interrupted: bool = False
    time_limit_reached: bool = False
    candidates_time_s: float = 0.0

    def to_dict(self, **extra: Any) -> dict[str, Any]:
        """The stats as a JSON-ready dict, followed by the method's own ``extra`` entries."""
        return {**asdict(self), **extra}


@dataclass(kw_only=True)
class Solution:
    """A solved instance: the order (goal indices), the path ``(N + 2 + vias, 7)`` and statistics.

    ``working_time`` is T (s; inf when no order was feasible); ``calc_time`` is defined in the
    module docstring. ``stages`` gives the goal index of every path row (``HOME``, goals,
    ``VIA``) when the path has via points; None means rows 1..N are the goals of ``order``.
    """

    instance: Instance
    method: str
    order: list[int] | None
    path: np.ndarray | None
    working_time: float
    calc_time: float
    settings: dict[str, Any]
    stats: dict[str, Any] = field(default_factory=dict)
    stages: list[int] | None = None

    @classmethod
    def infeasible(
        cls, instance: Instance, method: str, *, calc_time: float, settings: dict[str, Any], stats: dict[str, Any]
    ) -> Solution:
        """The answer of a method that found no collision-free path."""
        return cls(instance=instance, method=method, order=None, path=None, working_time=np.inf,
                   calc_time=calc_time, settings=settings, stats=stats)  # fmt: skip

    @property
    def feasible(self) -> bool:
        return self.path is not None

    def at_goal(self) -> list[int]:
        """The path row of each goal of ``order``."""
        if self.stages is not None:
            return [r for r, goal in enumerate(self.stages) if goal >= 0]
        return list(range(1, len(self.order or []) + 1))

    def to_dict(self) -> dict[str, Any]:
        """The JSON form, format ``armtable-solution/1`` (radians, seconds)."""
        if self.path is None or self.order is None:
            raise ValueError("no feasible solution to write")
        ids = self.instance.goal_ids()
        return {
            "format": SOLUTION_FORMAT,
            "instance": self.instance.name,
            "method": self.method,
            "order": [ids[i] for i in self.order],
            "path": [[float(x) for x in row] for row in self.path],
            "at_goal": self.at_goal(),
            "working_time_s": float(self.working_time),
            "calc_time_s": float(self.calc_time),
            "settings": self.settings,
            "stats": self.stats,
        }
