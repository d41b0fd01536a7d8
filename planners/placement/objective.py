"""The objective of a base pose: its working time T (s) if a verified plan exists, else a penalty.

A penalty is above every feasible T and still orders infeasible bases, so the optimiser has a
slope towards feasibility: :data:`PENALTY_S` plus one second per unreachable goal, plus
``N + 1`` more where the base stands in the table or the home pose is unreachable (worse than
any count of unreachable goals). A base whose goals are all reachable but that has no
collision-free plan (or whose plan the verifier rejects) scores :data:`PENALTY_S` itself.
"""

from __future__ import annotations

__all__ = ["PENALTY_S", "infeasible_objective"]

#: Objective of an infeasible base before its counts (s): far above any cycle of a robot cell.
PENALTY_S = 1.0e4


def infeasible_objective(n_goals: int, unreachable: int = 0, *, blocked: bool = False) -> float:
    """The penalty (s) of an infeasible base: ``unreachable`` goals, ``blocked`` (in the table or no home)."""
    if n_goals < 0 or unreachable < 0 or unreachable > n_goals:
        raise ValueError(f"need 0 <= unreachable ({unreachable}) <= n_goals ({n_goals})")
    return PENALTY_S + unreachable + (n_goals + 1 if blocked else 0)
