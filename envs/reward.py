"""Rewards of the armtable envs: minus working time, per move or for the whole cycle.

All rewards are minus seconds of working time T (eq. 1 with eq. 3 of the paper, or with the
trapezoid move time under ``time_model="trapezoid"``: :mod:`armtable.planners.cell.timing`). A step that
ends an episode without a cycle (an action the mask forbids, or a dead end: a state from which
the oracle can reach no remaining goal without collision) gets ``-penalty`` instead of its own
reward; see :func:`failure_penalty`.
"""

from __future__ import annotations

import abc

import numpy as np

from armtable.envs.oracle import Oracle
from armtable.envs.types import EpisodeState, max_move_time
from armtable.planners.problem.instance import Instance

__all__ = ["REWARDS", "ExactReward", "GreedyReward", "RewardFn", "failure_penalty", "make_reward"]


def failure_penalty(instance: Instance, penalty: float | None = None, time_model: str = "velocity") -> float:
    """The reward of a failing step is ``-failure_penalty`` (s).

    ``penalty`` if given, else ``(N + 1) * t_max`` with ``t_max`` the longest single move of the
    cell under ``time_model``: no cycle of N + 1 moves takes longer, so from any state finishing
    the episode pays more than failing.
    """
    if penalty is not None:
        if not penalty >= 0:
            raise ValueError(f"penalty must be >= 0, got {penalty}")
        return float(penalty)
    return (instance.n_goals + 1) * max_move_time(instance.cell, time_model)


class RewardFn(abc.ABC):
    """How GoalOrdering-v0 scores moves; ``name`` is the mode's name in the solution's settings."""

    name: str = "custom"

    @abc.abstractmethod
    def transition(self, state: EpisodeState, move_time: float) -> float:
        """Reward of a move (of ``move_time`` s) that leaves goals to visit."""

    @abc.abstractmethod
    def completion(self, state: EpisodeState, oracle: Oracle) -> tuple[float, np.ndarray]:
        """Reward of the last step and the cycle's path ``(N + 2, 7)`` to report.

        Called after the last goal's move and the move home are recorded in ``state``.
        """


class GreedyReward(RewardFn):
    """``"greedy"``: minus each move's time as it is made (GM's cheapest collision-free move).

    The last step also pays the move home, so an episode's return is minus the T of the
    configurations the oracle placed.
    """

    name = "greedy"

    def transition(self, state: EpisodeState, move_time: float) -> float:
        return -float(move_time)

    def completion(self, state: EpisodeState, oracle: Oracle) -> tuple[float, np.ndarray]:
        return -float(state.move_times[-2] + state.move_times[-1]), np.array(state.path)

    def __repr__(self) -> str:
        return "GreedyReward()"


class ExactReward(RewardFn):
    """``"exact"``: zero per step, then minus DM's T of the finished order.

    DM (:func:`armtable.planners.search.dijkstra_search`) searches every table angle (5 degrees) and IK
    branch of the order, so the return is the best T any placement of that order achieves; the
    reported path is DM's.
    """

    name = "exact"

    def transition(self, state: EpisodeState, move_time: float) -> float:
        return 0.0

    def completion(self, state: EpisodeState, oracle: Oracle) -> tuple[float, np.ndarray]:
        result = oracle.exact(state.order, upper_bound=state.elapsed)
        if result.path is None:  # cannot happen: the episode's own placement is feasible
            raise RuntimeError(f"DM found no path for an order the oracle completed: {state.order}")
        return -float(result.working_time), result.path

    def __repr__(self) -> str:
        return "ExactReward()"


#: The built-in reward modes by name.
REWARDS: dict[str, type[RewardFn]] = {"greedy": GreedyReward, "exact": ExactReward}


def make_reward(reward: str | RewardFn) -> RewardFn:
    """A :class:`RewardFn` from a mode name of :data:`REWARDS`, or ``reward`` itself."""
    if isinstance(reward, RewardFn):
        return reward
    if reward not in REWARDS:
        raise ValueError(f"unknown reward mode {reward!r}; known: {list(REWARDS)}")
    return REWARDS[reward]()
