"""results.csv rows aggregated per (instance, method): the numbers behind the tables and figures.

Over a cell's seeds, T is the mean over the valid runs and the calculation time the mean over
the runs that have one (valid, invalid or infeasible). Instances and methods keep the order in
which they first appear in the rows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from armtable.experiments.records import RunRecord

__all__ = ["Summary", "SummaryCell", "summarize"]


@dataclass(frozen=True)
class SummaryCell:
    """One (instance, method): mean T and calc time (s; None if no run gave one), run counts."""

    working_time: float | None
    calc_time: float | None
    runs: int
    valid: int
    time_limit_reached: int


@dataclass(frozen=True)
class Summary:
    """The aggregate of a results table."""

    instances: tuple[str, ...]
    n_goals: dict[str, int]
    methods: tuple[str, ...]
    cells: dict[tuple[str, str], SummaryCell]

    def cell(self, instance: str, method: str) -> SummaryCell | None:
        return self.cells.get((instance, method))

    def T(self, instance: str, method: str) -> float | None:
        c = self.cells.get((instance, method))
        return c.working_time if c else None

    def calc(self, instance: str, method: str) -> float | None:
        c = self.cells.get((instance, method))
        return c.calc_time if c else None


def _mean(values: list[float]) -> float | None:
    return float(np.mean(values)) if values else None


def summarize(records: list[RunRecord]) -> Summary:
    """Aggregate ``records`` (rows of results.csv) per (instance, method)."""
    groups: dict[tuple[str, str], list[RunRecord]] = {}
    n_goals: dict[str, int] = {}
    for r in records:
        groups.setdefault((r.instance, r.method), []).append(r)
        n_goals.setdefault(r.instance, r.n_goals)
    cells = {
        key: SummaryCell(
            working_time=_mean([r.working_time_s for r in rs if r.valid and r.working_time_s is not None]),
            calc_time=_mean([r.calc_time_s for r in rs if r.calc_time_s is not None]),
            runs=len(rs),
            valid=sum(r.valid for r in rs),
            time_limit_reached=sum(bool(r.time_limit_reached) for r in rs),
        )
        for key, rs in groups.items()
    }
    instances = tuple(dict.fromkeys(r.instance for r in records))
    methods = tuple(dict.fromkeys(r.method for r in records))
    return Summary(instances, n_goals, methods, cells)
