"""Batched envs: K episodes stepped in one call, their oracles shared, and an SB3 ``VecEnv`` of them.

``gymnasium.make_vec("armtable/GoalOrdering-v1", num_envs=K, vectorization_mode="vector_entry_point",
**kwargs)`` returns an :class:`ArmTableVectorEnv`: Gymnasium's ``SyncVectorEnv`` over K envs
built with the same ``kwargs`` and one :class:`armtable.envs.oracle.OraclePool`, so an instance
that several envs draw is built once and its collision verdicts are shared. Autoreset mode:
``NEXT_STEP`` (Gymnasium's default): the step after an episode ends resets that env, ignores
its action and returns reward 0 and the new episode's first observation. ``action_masks()``
gives the ``(K, n_actions)`` masks; :meth:`ArmTableVectorEnv.to_sb3` gives a Stable-Baselines3
``VecEnv`` over the same envs (SB3's own auto-reset convention, ``env_method("action_masks")``
for sb3-contrib's MaskablePPO).

The K envs draw from one generator each (the same object: a pooled generator serves all), and
``reset(seed=s)`` seeds env k with ``s + k`` (Gymnasium's convention). K envs in one process use
one core; for more cores run several processes (SB3's ``SubprocVecEnv``, forkserver start).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from armtable.envs.base import ArmTableEnv
from armtable.envs.oracle import OraclePool

__all__ = ["ArmTableVectorEnv", "make_goal_ordering_vector", "make_table_angle_vector"]


class ArmTableVectorEnv(SyncVectorEnv):
    """K armtable envs stepped together, sharing one oracle pool (see the module docstring)."""

    def __init__(self, env_fns: list[Callable[[], ArmTableEnv]]) -> None:
        super().__init__(env_fns, autoreset_mode=AutoresetMode.NEXT_STEP)

    def action_masks(self) -> np.ndarray:
        """``(K, n_actions)`` bool: each env's allowed actions (what MaskablePPO asks for)."""
        return np.stack([env.unwrapped.action_masks() for env in self.envs])

    def to_sb3(self) -> Any:
        """A Stable-Baselines3 ``DummyVecEnv`` over the same K envs (needs stable-baselines3).

        SB3 resets an env in the step that ends its episode (``infos[k]["terminal_observation"]``);
        ``env_method("action_masks")`` works, so ``MaskablePPO(..., env=vec.to_sb3())`` trains on it.
        """
        from stable_baselines3.common.vec_env import DummyVecEnv

        return DummyVecEnv([lambda env=env: env for env in self.envs])


def _vector(env_class: str, num_envs: int, kwargs: dict[str, Any]) -> ArmTableVectorEnv:
    if not isinstance(num_envs, int) or num_envs < 1:
        raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
    kwargs = dict(kwargs)
    kwargs.setdefault("checks", "lazy")
    if "oracles" not in kwargs:
        kwargs["oracles"] = OraclePool(
            kwargs.pop("oracle_cache", 64), collision=kwargs.get("collision", "certified"),
            margin=kwargs.get("margin", 0.0), verdict_cache=kwargs.pop("verdict_cache", None),
            time_model=kwargs.get("time_model", "velocity"),
        )  # fmt: skip
    make = gym.envs.registration.load_env_creator(env_class)
    steps = kwargs.pop("max_episode_steps", None)

    def one() -> gym.Env:
        env = make(**kwargs)
        return gym.wrappers.TimeLimit(env, steps) if steps else env

    return ArmTableVectorEnv([one for _ in range(num_envs)])


def make_goal_ordering_vector(num_envs: int = 1, **kwargs: Any) -> ArmTableVectorEnv:
    """The vector entry point of ``armtable/GoalOrdering-v1`` (``kwargs`` as the env's)."""
    return _vector("armtable.envs.goal_ordering:GoalOrderingEnv", num_envs, kwargs)


def make_table_angle_vector(num_envs: int = 1, **kwargs: Any) -> ArmTableVectorEnv:
    """The vector entry point of ``armtable/TableAngle-v1`` (``kwargs`` as the env's)."""
    return _vector("armtable.envs.table_angle:TableAngleEnv", num_envs, kwargs)
