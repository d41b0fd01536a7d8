"""Candidate configurations of every goal: all table angles x all IK branches, in one call.

For a goal ``p_i`` and a table angle ``theta0(l) = theta_min + l * k`` (paper eq. 2) the arm's IK
gives up to ``S`` configurations; each valid one (inside the joint limits and, by default, with
no arm box overlapping a table box) is a vertex of the layered search graph. None of this
depends on the goal order, so it is computed once per instance and reused.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from armtable.planners.cell.collision import CellBoxes, configurations_collide
from armtable.planners.cell.kinematics import inverse_kinematics, object_goal_to_base_flange
from armtable.planners.cell.model import Cell

__all__ = ["FINE_STEP", "CandidateSet", "goal_candidates", "table_angles"]

#: The table-angle grid of every method's candidates (rad): the paper's k = 5 degrees (Table II).
FINE_STEP: float = float(np.deg2rad(5.0))


def table_angles(lower: float, upper: float, step: float) -> np.ndarray:
    """Discretised table angles of eq. (2), ``(l_max + 1,)`` rad.

    ``theta0(l) = lower + l * step`` for ``l = 0 .. l_max``, ``l_max = round((upper - lower) / step)``;
    the last one is clipped to ``upper``.
    """
    if step <= 0:
        raise ValueError(f"table step must be > 0, got {step}")
    if upper < lower:
        raise ValueError(f"table range is empty: [{lower}, {upper}]")
    l_max = int((upper - lower) / step + 0.5)
    return np.minimum(lower + step * np.arange(l_max + 1), upper)


@dataclass(frozen=True)
class CandidateSet:
    """Vertices of the search graph for N goals.

    angles : (A,) table angles (rad);
    q : (N, A, S, 7) configurations, table angle first (rad), NaN where invalid;
    valid : (N, A, S) bool.
    """

    angles: np.ndarray
    q: np.ndarray
    valid: np.ndarray

    @property
    def n_goals(self) -> int:
        return self.q.shape[0]

    def counts_per_goal(self) -> np.ndarray:
        """``(N,)`` number of valid configurations of each goal."""
        return self.valid.sum(axis=(1, 2))

    def valid_angles_per_goal(self) -> np.ndarray:
        """``(N,)`` number of table angles at which each goal has a valid configuration."""
        return self.valid.any(axis=2).sum(axis=1)

    def vertices(self, goal: int) -> np.ndarray:
        """``(V, 7)`` the valid configurations of one goal, by angle then IK slot."""
        return self.q[goal][self.valid[goal]]


def goal_candidates(
    cell: Cell,
    object_from_tcp: ArrayLike,
    angles: ArrayLike,
    *,
    check_collision: bool = True,
    boxes: CellBoxes | None = None,
) -> CandidateSet:
    """All valid configurations of goals ``(N, 4, 4)`` (workpiece frame) at table angles ``(A,)``.

    With ``check_collision`` a configuration whose arm boxes overlap the table or workpiece is
    invalid (a move that ends there can never be collision-free).
    """
    poses = np.asarray(object_from_tcp, dtype=float).reshape(-1, 4, 4)
    angles = np.asarray(angles, dtype=float).reshape(-1)
    targets = object_goal_to_base_flange(cell, poses[:, None], angles[None, :])  # (N, A, 4, 4)
    q_arm, valid = inverse_kinematics(cell.arm, targets)  # (N, A, S, 6)
    q = np.concatenate([np.broadcast_to(angles[None, :, None, None], (*q_arm.shape[:-1], 1)), q_arm], axis=-1)
    if check_collision and valid.any():
        hit = configurations_collide(cell, q[valid], boxes)
        idx = np.flatnonzero(valid.reshape(-1))
        flat = valid.reshape(-1).copy()
        flat[idx[hit]] = False
        valid = flat.reshape(valid.shape)
        q = np.where(valid[..., None], q, np.nan)
    return CandidateSet(angles=angles, q=q, valid=valid)
