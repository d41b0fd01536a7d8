"""Trained agents and classical baselines behind one interface: an instance in, a plan out.

Every :class:`Planner` here answers :meth:`Planner.plan` with a :class:`Plan`: the goal order and,
where the agent also chose the configurations, the path. Orders without a path are placed by
:func:`agents.evaluate.place` with a planner method (``gm``, ``dm``, ``rs_dm1``, ...). Kinds:

- :class:`PointerAgent` - the attention model (:mod:`agents.attention`): ``greedy`` decoding, or
  ``sample`` decoding of ``samples`` orders, the one shortest on the move-time matrix kept;
- :class:`PPOOrderingAgent` - MaskablePPO on ``GoalOrdering-v0``: the policy's actions, with the
  env's action masks; ``sample`` draws ``samples`` episodes and keeps the shortest;
- :class:`PPOTableAngleAgent` - MaskablePPO on ``TableAngle-v0``: the paper's first order, the
  policy's table angles and IK branches (its own path: no placement);
- :class:`NearestNeighbourOrder` - the Euclidean nearest-neighbour order from home (a baseline);
- :class:`ClusteredOrder` - the paper's first order: face clusters by 2-opt, LKH inside (a baseline);
- :class:`MatrixLKHOrder` - LKH on the move-time matrix the pointer model is trained on (a baseline).

:func:`load_agent` reads a run directory or a checkpoint file of ``armtable train``.
"""

from __future__ import annotations

import abc
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from agents.features import collate, instance_tensors
from planners.instance import Instance
from planners.ordering import nearest_neighbour_order
from planners.solver import Solver, SolverOptions, home_position_in_object

__all__ = [
    "BASELINES",
    "DECODES",
    "REPOSITORY_ROOT",
    "ClusteredOrder",
    "MatrixLKHOrder",
    "NearestNeighbourOrder",
    "PPOOrderingAgent",
    "PPOTableAngleAgent",
    "Plan",
    "Planner",
    "PointerAgent",
    "load_agent",
    "resolve_planner",
]

#: Decoding modes of the agents: the policy's most likely action, or the best of several samples.
DECODES = ("greedy", "sample")


@dataclass
class Plan:
    """An agent's answer: ``order`` (N goal indices); ``path`` ``(N + 2, 7)`` (rad) if it placed the goals too."""

    order: list[int]
    path: np.ndarray | None = None
    stats: dict[str, Any] = field(default_factory=dict)


class Planner(abc.ABC):
    """Something that plans an instance (see the module docstring)."""

    #: Short name used in tables and file names.
    name: str = "planner"
    #: True if :meth:`plan` returns the path too (no placement by a planner method).
    places: bool = False
    #: The decodings that mean something for this planner (baselines are deterministic).
    decodes: tuple[str, ...] = ("greedy",)

    @abc.abstractmethod
    def plan(self, instance: Instance, *, decode: str = "greedy", samples: int = 16, seed: int = 0) -> Plan:
        """Plan ``instance``; ``decode`` in :data:`DECODES`, ``samples`` for ``"sample"``, ``seed`` for its draws."""

    def describe(self) -> dict[str, Any]:
        """What the results record about this planner."""
        return {"planner": self.name}


def _check_decode(decode: str, samples: int) -> None:
    if decode not in DECODES:
        raise ValueError(f"decode must be one of {DECODES}, got {decode!r}")
    if samples < 1:
        raise ValueError(f"samples must be >= 1, got {samples}")


class NearestNeighbourOrder(Planner):
    """Baseline: from home, always the nearest unvisited goal (Euclidean, workpiece frame)."""

    name = "nearest_neighbour"

    def plan(self, instance: Instance, *, decode: str = "greedy", samples: int = 16, seed: int = 0) -> Plan:
        order = nearest_neighbour_order(instance.goal_positions(), home_position_in_object(instance))
        return Plan([int(g) for g in order])


class ClusteredOrder(Planner):
    """Baseline: the paper's first order (:meth:`planners.solver.Solver.reference_cluster_order`, LKH seed 0)."""

    name = "clustered_lkh"

    def plan(self, instance: Instance, *, decode: str = "greedy", samples: int = 16, seed: int = 0) -> Plan:
        solver = Solver(instance, SolverOptions(method="gm", seed=seed))
        return Plan([int(g) for g in solver.order_for(solver.reference_cluster_order())])


class MatrixLKHOrder(Planner):
    """Baseline: LKH's closed tour on the move-time matrix (:mod:`agents.features`), the pointer model's target."""

    name = "matrix_lkh"

    def plan(self, instance: Instance, *, decode: str = "greedy", samples: int = 16, seed: int = 0) -> Plan:
        from agents.reinforce import expert_order

        return Plan([int(g) for g in expert_order(instance_tensors(instance), seed)])


class PointerAgent(Planner):
    """The attention model of a ``.pt`` checkpoint (:func:`agents.reinforce.load_attention`)."""

    name = "pointer"
    decodes = DECODES

    def __init__(self, path: str | Path) -> None:
        from agents.reinforce import load_attention

        self.path = Path(path)
        self.model, self.meta = load_attention(self.path)

    def describe(self) -> dict[str, Any]:
        return {"planner": self.name, "checkpoint": str(self.path), "train_steps": self.meta.get("steps")}

    @torch.no_grad()
    def plan(self, instance: Instance, *, decode: str = "greedy", samples: int = 16, seed: int = 0) -> Plan:
        _check_decode(decode, samples)
        tensors = instance_tensors(instance)
        if decode == "greedy":
            out = self.model.decode(collate([tensors]), greedy=True)
        else:
            generator = torch.Generator().manual_seed(int(seed))
            out = self.model.decode(collate([tensors] * samples), greedy=False, generator=generator)
        best = int(torch.argmin(out.cost))
        order = out.orders[best]
        return Plan([int(g) for g in order[order >= 0]], stats={"matrix_tour_s": float(out.cost[best])})


class _PPOAgent(Planner):
    """A MaskablePPO policy of ``armtable train --algo ppo`` run in its env, one episode per draw."""

    decodes = DECODES

    def __init__(self, path: str | Path, model: Any | None = None) -> None:
        from sb3_contrib import MaskablePPO

        self.path = Path(path)
        self.model = model if model is not None else MaskablePPO.load(self.path, device="cpu")
        space = self.model.observation_space
        self.max_goals = int(space["goal_valid"].shape[0])

    def describe(self) -> dict[str, Any]:
        return {"planner": self.name, "checkpoint": str(self.path), "train_steps": int(self.model.num_timesteps)}

    def _env(self, instance: Instance) -> Any:
        raise NotImplementedError

    def _episode(self, env: Any, instance: Instance, deterministic: bool, seed: int) -> dict[str, Any] | None:
        obs, info = env.reset(seed=seed, options={"instance": instance})
        done = False
        while not done:
            action, _ = self.model.predict(obs, action_masks=env.action_masks(), deterministic=deterministic)
            obs, _, done, truncated, info = env.step(int(action))
            done = done or truncated
        return info.get("solution")

    def plan(self, instance: Instance, *, decode: str = "greedy", samples: int = 16, seed: int = 0) -> Plan:
        _check_decode(decode, samples)
        if instance.n_goals > self.max_goals:
            raise RuntimeError(f"{self.name}: {instance.name!r} has {instance.n_goals} goals, more than the "
                               f"{self.max_goals} this policy's observation holds ({self.path})")  # fmt: skip
        env = self._env(instance)
        if decode == "sample":
            self.model.set_random_seed(int(seed))
        draws = 1 if decode == "greedy" else samples
        best: dict[str, Any] | None = None
        for k in range(draws):
            solution = self._episode(env, instance, decode == "greedy", seed + k)
            if solution is not None and (best is None or solution["working_time_s"] < best["working_time_s"]):
                best = solution
        if best is None:
            raise RuntimeError(f"{self.name}: no complete cycle on {instance.name!r} in {draws} episode(s)")
        return Plan([instance.goal_ids().index(g) for g in best["order"]], np.asarray(best["path"]) if self.places
                    else None, stats={"episode_working_time_s": best["working_time_s"]})  # fmt: skip


class PPOOrderingAgent(_PPOAgent):
    """MaskablePPO on ``GoalOrdering-v0``: the order is the policy's; placement is left to a planner method."""

    name = "ppo_order"

    def _env(self, instance: Instance) -> Any:
        from envs.generator import FixedInstanceGenerator
        from envs.goal_ordering import GoalOrderingEnv

        return GoalOrderingEnv(generator=FixedInstanceGenerator([instance]), max_goals=self.max_goals)


class PPOTableAngleAgent(_PPOAgent):
    """MaskablePPO on ``TableAngle-v0``: the paper's first order, table angles and IK branches by the policy."""

    name = "ppo_angle"
    places = True

    def _env(self, instance: Instance) -> Any:
        from envs.generator import FixedInstanceGenerator
        from envs.table_angle import TableAngleEnv
        from planners.candidates import table_angles
        from planners.solver import METHODS

        table = instance.cell.table
        n_angles = len(table_angles(table.lower, table.upper, METHODS["dm"].step))
        branches, rest = divmod(int(self.model.action_space.n), n_angles)
        if rest:
            raise ValueError(f"{self.path}: {self.model.action_space.n} actions do not fit {n_angles} table angles")
        return TableAngleEnv(generator=FixedInstanceGenerator([instance]), max_goals=self.max_goals,
                             max_branches=branches)  # fmt: skip


def _ppo_agent(path: Path) -> _PPOAgent:
    from sb3_contrib import MaskablePPO

    try:
        model = MaskablePPO.load(path, device="cpu")
    except Exception as exc:  # zip, pickle and shape errors of SB3
        raise ValueError(f"{path}: not a MaskablePPO checkpoint ({type(exc).__name__}: {exc})") from None
    cls = PPOTableAngleAgent if "next_goal" in model.observation_space.spaces else PPOOrderingAgent
    return cls(path, model)


#: Baseline planners known by name to :func:`resolve_planner` (``armtable evaluate``, suites' ``agent:``).
BASELINES: dict[str, type[Planner]] = {
    "nearest_neighbour": NearestNeighbourOrder,
    "clustered_lkh": ClusteredOrder,
    "matrix_lkh": MatrixLKHOrder,
}

#: Where relative checkpoint paths are also looked up: the repository (shipped checkpoints).
REPOSITORY_ROOT = Path(__file__).resolve().parent.parent


def resolve_planner(spec: str) -> Planner:
    """A baseline by name (:data:`BASELINES`) or the agent of a checkpoint / run directory.

    A relative path that does not exist from the working directory is looked up from the
    repository root too, so suites name shipped checkpoints as ``agents/checkpoints/...``.
    ``ValueError`` naming the spec if it is neither.
    """
    if spec in BASELINES:
        return BASELINES[spec]()
    path = Path(spec)
    if not path.exists() and not path.is_absolute() and (REPOSITORY_ROOT / path).exists():
        path = REPOSITORY_ROOT / path
    if not path.exists():
        raise ValueError(f"{spec}: no such checkpoint file or run directory, nor a baseline ({', '.join(BASELINES)})")
    return load_agent(path)


def load_agent(path: str | Path) -> Planner:
    """The agent of a run directory (its ``best.pt`` or ``best_model.zip``) or of a checkpoint file.

    ``ValueError`` naming the path if it holds no agent.
    """
    path = Path(path)
    if path.is_dir():
        for name in ("best.pt", "best_model.zip", "final.pt", "final.zip"):
            if (path / name).is_file():
                return load_agent(path / name)
        config = path / "config.json"
        hint = f" (config.json: algo {json.loads(config.read_text()).get('algo')})" if config.is_file() else ""
        raise ValueError(f"{path}: no best.pt, best_model.zip, final.pt or final.zip in this run directory{hint}")
    if not path.is_file():
        raise ValueError(f"{path}: no such checkpoint file or run directory")
    if path.suffix == ".pt":
        return PointerAgent(path)
    if path.suffix == ".zip":
        return _ppo_agent(path)
    raise ValueError(f"{path}: unknown checkpoint type (expected .pt for the pointer model or .zip for MaskablePPO)")
