"""What GoalOrdering-v0 and TableAngle-v0 share: instances, oracles, masks, failures, solutions.

An episode is one cycle on one instance: home, the N goals one step each, home. The subclass
decides what an action chooses (:meth:`ArmTableEnv._apply`) and which actions are allowed
(:meth:`ArmTableEnv._mask`); this base class handles the rest the same way for both:

- the instance comes from ``options["instance"]`` (an :class:`Instance` or its dict) or else
  from the generator, drawing from ``self.np_random``;
- the :class:`Oracle` of an instance is kept (least recently used, ``oracle_cache`` of them),
  so a pool of instances pays for candidates and collision checks once;
- an action outside the mask ends the episode with ``-penalty`` (no exception); so does a
  move after which no allowed action is left (a dead end);
- when the cycle is complete, ``info["solution"]`` is the solver's JSON form
  (``armtable-solution/1``) and ``info["instance"]`` the instance's, ready for
  :func:`armtable.planners.verify.verify_solution`.
"""

from __future__ import annotations

import operator
import os
import time
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from armtable.envs.generator import InstanceGenerator, RandomInstanceGenerator
from armtable.envs.oracle import Oracle, OraclePool
from armtable.envs.reward import failure_penalty
from armtable.envs.types import EpisodeState, ObservationBounds
from armtable.envs.viewer import CellViewer
from armtable.planners.cell.moves import check_collision_mode
from armtable.planners.cell.timing import check_time_model
from armtable.planners.problem.instance import Instance
from armtable.planners.solution import Solution
from armtable.planners.verify import path_working_time

__all__ = ["CHECKS", "MAX_REDRAWS", "ArmTableEnv", "NoFirstMoveError"]

#: How an env checks collisions: ``"eager"`` (v0: every candidate action each step, so the mask
#: is exact) or ``"lazy"`` (v1: only the action taken; the mask may let a blocked action through).
CHECKS: tuple[str, ...] = ("eager", "lazy")

#: Generated instances on which no first move is collision-free are drawn again, this many times at most.
MAX_REDRAWS = 20


class NoFirstMoveError(ValueError):
    """:meth:`ArmTableEnv.reset` found no allowed (collision-free) first move from home on the instance.

    A property of the instance and the env's action space (e.g. TableAngle-v0's first
    ``max_branches`` branches of the first goal all collide on the way from home), not bad input;
    an agent treats it like an episode that reached no complete cycle.
    """


def _as_index(action: object) -> int | None:
    """``action`` as an int, or None if it is not one integer (an invalid action, not an error)."""
    try:
        return operator.index(action)  # int, numpy integers, 0-d integer arrays
    except TypeError:
        arr = np.asarray(action)
        return int(arr.item()) if arr.size == 1 and np.issubdtype(arr.dtype, np.integer) else None


class ArmTableEnv(gym.Env[dict[str, np.ndarray], np.int64]):
    """Base class of the armtable envs (see the module docstring); not registered itself."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"], "render_fps": 4}
    #: The registered id, written into the solutions' settings.
    env_id: ClassVar[str] = "armtable/base"

    def __init__(
        self,
        *,
        generator: InstanceGenerator | None = None,
        max_goals: int | None = None,
        penalty: float | None = None,
        viewer: CellViewer | None = None,
        render_mode: str | None = None,
        oracle_cache: int = 64,
        collision: str = "certified",
        margin: float = 0.0,
        checks: str = "eager",
        verdict_cache: str | os.PathLike[str] | None = None,
        oracles: OraclePool | None = None,
        time_model: str = "velocity",
    ) -> None:
        check_collision_mode(collision, margin)
        self.time_model = check_time_model(time_model)
        if checks not in CHECKS:
            raise ValueError(f"checks must be one of {CHECKS}, got {checks!r}")
        self.collision, self.margin, self.checks = collision, float(margin), checks
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.generator = generator or RandomInstanceGenerator()
        self.max_goals = int(max_goals or self.generator.max_goals)
        if self.max_goals < self.generator.max_goals:
            raise ValueError(f"max_goals = {self.max_goals} is below the generator's {self.generator.max_goals}")
        if penalty is not None and not penalty >= 0:
            raise ValueError(f"penalty must be >= 0 or None, got {penalty}")
        self.penalty = penalty
        self.viewer = viewer or CellViewer()
        self.render_mode = render_mode
        if oracles is None:
            oracles = OraclePool(oracle_cache, collision=collision, margin=margin, verdict_cache=verdict_cache,
                                 time_model=time_model)  # fmt: skip
        elif (oracles.collision, oracles.margin) != (self.collision, self.margin):
            raise ValueError("the shared oracle pool checks moves another way (collision/margin) than this env")
        elif oracles.time_model != self.time_model:
            raise ValueError("the shared oracle pool times moves another way (time_model) than this env")
        self.oracles = oracles
        self.oracle_cache = oracles.capacity
        self.bounds = ObservationBounds.of(self.generator.cell, time_model)
        self._state: EpisodeState | None = None
        self._oracle: Oracle | None = None
        self._solution_path: np.ndarray | None = None
        self._blocked: int | None = None  # the action of this step, if a lazy check found it blocked

    # ------------------------------------------------------------------ for the subclasses
    def _begin(self, options: dict[str, Any]) -> None:
        """Set up a new episode on ``self.state`` / ``self.oracle`` (the first mask included)."""
        raise NotImplementedError

    def _apply(self, action: int) -> float:
        """Carry out an allowed action; returns its reward. Calls :meth:`_complete` on the last goal.

        A lazy (v1) subclass that finds the action blocked moves nothing, sets ``self._blocked``
        to it (reported as ``info["blocked"]``) and returns 0.
        """
        raise NotImplementedError

    def _mask(self) -> np.ndarray:
        """``(n_actions,)`` bool: the allowed actions now (not copied)."""
        raise NotImplementedError

    def _extra_observation(self) -> dict[str, np.ndarray]:
        """The subclass's own observation entries."""
        raise NotImplementedError

    def _settings(self) -> dict[str, Any]:
        """What the solutions' ``settings`` record besides the env id."""
        return {}

    def _complete(self, path: np.ndarray) -> None:
        """Record the path ``(N + 2, 7)`` that the episode's solution reports."""
        self._solution_path = np.asarray(path, dtype=float)

    # ------------------------------------------------------------------ state
    @property
    def state(self) -> EpisodeState:
        """The current episode; ``RuntimeError`` before the first :meth:`reset`."""
        if self._state is None:
            raise RuntimeError("call reset() before using the environment")
        return self._state

    @property
    def oracle(self) -> Oracle:
        """The oracle of the current episode's instance."""
        if self._oracle is None:
            raise RuntimeError("call reset() before using the environment")
        return self._oracle

    def oracle_for(self, instance: Instance) -> Oracle:
        """The cached oracle of ``instance`` (built on first use; see :class:`OraclePool`)."""
        return self.oracles.get(instance)

    def action_masks(self) -> np.ndarray:
        """``(n_actions,)`` bool, True for the actions allowed now (what MaskablePPO asks for).

        All False once the episode has ended.
        """
        mask = self._mask()
        return np.zeros_like(mask) if self.state.done else mask.copy()

    # ------------------------------------------------------------------ Gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        self._blocked = None
        options = dict(options or {})
        given = options.get("instance")
        for _ in range(1 if given is not None else MAX_REDRAWS):
            if given is None:
                instance = self.generator(self.np_random)
            else:
                instance = given if isinstance(given, Instance) else Instance.from_dict(given, "options['instance']")
            if instance.n_goals > self.max_goals:
                raise ValueError(f"instance {instance.name!r}: {instance.n_goals} goals > max_goals = {self.max_goals}")
            self._oracle = self.oracle_for(instance)
            self._state = EpisodeState(instance)
            self._solution_path = None
            self._begin(options)
            if self._mask().any():
                break
        else:
            where = "the given instance" if given is not None else f"{MAX_REDRAWS} draws of the generator"
            raise NoFirstMoveError(f"{where}: no collision-free first move from home")
        steps = self.spec.max_episode_steps if self.spec is not None else None
        if steps is not None and steps < self.state.n_goals:
            gym.logger.warn(f"max_episode_steps = {steps} truncates episodes of {self.state.n_goals} goals")
        if self.render_mode == "human":
            self.render()
        return self._observation(), self._info()

    def step(self, action: int | np.integer) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        state = self.state
        self._blocked = None
        if state.done:
            gym.logger.warn("step() called after the episode ended (terminated = True); call reset()")
            return self._observation(), 0.0, True, False, self._info()
        a = _as_index(action)
        mask = self._mask()
        if a is None or not 0 <= a < len(mask) or not mask[a]:
            state.fail("invalid_action")
            reward = -failure_penalty(state.instance, self.penalty, self.time_model)
        else:
            reward = self._apply(a)
            if not state.done and not self._mask().any():
                state.fail("dead_end")
                reward = -failure_penalty(state.instance, self.penalty, self.time_model)
        if self.render_mode == "human":
            self.render()
        return self._observation(), float(reward), state.done, False, self._info()

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            spec_id = self.spec.id if self.spec is not None else type(self).__name__
            gym.logger.warn(f'render() without a render mode; e.g. make("{spec_id}", render_mode="rgb_array")')
            return None
        st = self.state
        current = st.order[-1] if st.order and not st.complete else None
        title = f"{st.instance.name}: {int(st.visited.sum())}/{st.n_goals} goals, t = {st.elapsed:.2f} s"
        if self.render_mode == "rgb_array":
            return self.viewer.rgb_array(st.instance, st.configuration, st.visited, current, title)
        self.viewer.show(st.instance, st.configuration, st.visited, current, title)
        return None

    def close(self) -> None:
        self.oracles.save()  # the new collision verdicts, if a verdict cache folder was given
        self.viewer.close()

    # ------------------------------------------------------------------ observation and info
    def _padded(self, values: np.ndarray) -> np.ndarray:
        out = np.zeros(self.max_goals, dtype=np.float32)
        out[: len(values)] = values
        return out

    def _observation(self) -> dict[str, np.ndarray]:
        st, b = self.state, self.bounds
        f = self.oracle.goal_features(self.max_goals)
        obs = {
            "goal_position": b.clip_position(f["goal_position"]).ravel(),
            "goal_axis": f["goal_axis"].astype(np.float32).ravel(),
            "goal_face": f["goal_face"].astype(np.float32).ravel(),
            "goal_valid": f["goal_valid"].astype(np.float32),
            "visited": self._padded(st.visited),
            "configuration": b.clip_q(st.configuration),
            "tcp_position": b.clip_position(self.oracle.tcp_in_object(st.position)),
        }
        obs.update(self._extra_observation())
        return obs

    def _info(self) -> dict[str, Any]:
        st = self.state
        info: dict[str, Any] = {"action_mask": self.action_masks().astype(np.int8), "n_goals": st.n_goals}
        if st.failure is not None:
            info["failure"] = st.failure
        if self._blocked is not None:
            info["blocked"] = self._blocked
        if st.done:
            info["instance"] = st.instance.to_dict()
        if st.complete and self._solution_path is not None:
            info["solution"] = self._solution()
            info["working_time"] = info["solution"]["working_time_s"]
        return info

    def _solution(self) -> dict[str, Any]:
        st, path = self.state, self._solution_path
        solution = Solution(
            instance=st.instance,
            method=f"env:{self.env_id}",
            order=list(st.order),
            path=path,
            working_time=path_working_time(st.instance, path, self.time_model),
            calc_time=time.perf_counter() - st.started,
            settings={"env": self.env_id, "collision": self.collision, "margin": self.margin,
                      "time_model": self.time_model, **self._settings()},
            stats={"steps": len(st.order), "placement_working_time_s": st.elapsed},
        )
        return solution.to_dict()
