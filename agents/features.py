"""What the pointer policy sees of an instance: node features and the goal-to-goal move-time matrix.

Node 0 is home, nodes 1..N are the goals (goal ``i`` is node ``i + 1``). Both arrays depend on
the instance only, so they are computed once per instance (:func:`instance_tensors`):

- ``features`` ``(N + 1, F)`` float32, ``F = N_FEATURES``: position in the workpiece frame
  divided by :data:`POSITION_SCALE` (home: the home TCP), approach axis (home: zeros), face
  one-hot over ``FACES`` (home: zeros), a home flag, and the cheapest move from home in units
  of :data:`TIME_SCALE`;
- ``distance`` ``(N + 1, N + 1)`` float32 (s): :func:`planners.bound.goal_distance_matrix`, the
  cheapest eq. (3) move between any candidate configurations of two nodes (table angles every
  5 degrees x every IK branch; collisions ignored). A tour's length on it is what the policy
  is trained to shorten, and also the lower bound's matrix.

The tensors of several instances are padded to one size by :func:`collate`.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from planners.bound import goal_distance_matrix
from planners.instance import FACES, Instance
from planners.solver import Solver, SolverOptions, home_position_in_object

__all__ = ["MAX_TIME", "N_FEATURES", "POSITION_SCALE", "TIME_SCALE", "Batch", "InstanceTensors", "collate",
           "instance_tensors"]  # fmt: skip

#: Positions are divided by this (m): about the workpiece's half-size, so features are O(1).
POSITION_SCALE: float = 0.3
#: Move times are divided by this (s) where they are features or logit biases.
TIME_SCALE: float = 0.1
#: Cap (s) on a move time; a goal with no candidate configuration would be infinitely far.
MAX_TIME: float = 10.0
#: Features per node: position (3), axis (3), face one-hot (5), home flag (1), time from home (1).
N_FEATURES: int = 3 + 3 + len(FACES) + 1 + 1


@dataclass(frozen=True)
class InstanceTensors:
    """The policy's view of one instance (see the module docstring); numpy, float32."""

    name: str
    features: np.ndarray  # (N + 1, F)
    distance: np.ndarray  # (N + 1, N + 1), seconds

    @property
    def n_goals(self) -> int:
        return self.features.shape[0] - 1


@functools.lru_cache(maxsize=16)
def instance_tensors(instance: Instance) -> InstanceTensors:
    """Features and move-time matrix of ``instance``.

    Cached per instance (the matrix costs ~0.4 s at N = 75): a plan, its improvement and the
    next planner on the same instance share one computation. The arrays must not be modified.
    """
    solver = Solver(instance, SolverOptions(method="gm"))
    distance = np.minimum(goal_distance_matrix(solver.graph), MAX_TIME)
    n = instance.n_goals
    poses = instance.goal_poses()
    features = np.zeros((n + 1, N_FEATURES), dtype=np.float64)
    features[0, :3] = home_position_in_object(instance) / POSITION_SCALE
    features[1:, :3] = poses[:, :3, 3] / POSITION_SCALE
    features[1:, 3:6] = poses[:, :3, 2]
    features[1 + np.arange(n), 6 + np.array([FACES.index(f) for f in instance.faces()], dtype=int)] = 1.0
    features[0, 11] = 1.0
    features[:, 12] = distance[0] / TIME_SCALE
    tensors = InstanceTensors(instance.name, features.astype(np.float32), distance.astype(np.float32))
    tensors.features.flags.writeable = tensors.distance.flags.writeable = False  # shared by the cache
    return tensors


@dataclass(frozen=True)
class Batch:
    """Instances padded to ``M + 1`` nodes, M the largest N: torch tensors.

    features ``(B, M + 1, F)``; distance ``(B, M + 1, M + 1)`` (s, 0 on padding);
    valid ``(B, M + 1)`` bool, True for home and the real goals; n_goals ``(B,)`` int64;
    scale ``(B,)`` (s): each instance's mean move time between distinct nodes.
    """

    features: torch.Tensor
    distance: torch.Tensor
    valid: torch.Tensor
    n_goals: torch.Tensor
    scale: torch.Tensor

    def __len__(self) -> int:
        return self.features.shape[0]


def collate(items: Sequence[InstanceTensors]) -> Batch:
    """Pad ``items`` to the largest of them (see :class:`Batch`)."""
    if not items:
        raise ValueError("collate needs at least one instance")
    size = max(it.n_goals for it in items) + 1
    b = len(items)
    features = np.zeros((b, size, N_FEATURES), dtype=np.float32)
    distance = np.zeros((b, size, size), dtype=np.float32)
    valid = np.zeros((b, size), dtype=bool)
    for k, it in enumerate(items):
        n1 = it.n_goals + 1
        features[k, :n1], distance[k, :n1, :n1], valid[k, :n1] = it.features, it.distance, True
    n_goals = torch.as_tensor([it.n_goals for it in items], dtype=torch.int64)
    scale = torch.as_tensor([max(float(it.distance.sum()) / (it.n_goals * (it.n_goals + 1)), 1e-6) for it in items])
    return Batch(torch.from_numpy(features), torch.from_numpy(distance), torch.from_numpy(valid), n_goals, scale)
