"""What the pointer policy sees of an instance: node features and the goal-to-goal move-time matrix.

Node 0 is home, nodes 1..N are the goals (goal ``i`` is node ``i + 1``). Both arrays depend on
the instance only, so they are computed once per instance (:func:`instance_tensors`):

- ``features`` ``(N + 1, F)`` float32, ``F = N_FEATURES``: position in the workpiece frame
  divided by :data:`POSITION_SCALE` (home: the home TCP), approach axis (home: zeros), face
  one-hot over ``FACES`` (home: zeros), a home flag, and the cheapest move from home in units
  of :data:`TIME_SCALE`;
- ``distance`` ``(N + 1, N + 1)`` float32 (s): :func:`armtable.planners.search.matrix.goal_distance_matrix`, the
  cheapest eq. (3) move between any candidate configurations of two nodes (table angles every
  5 degrees x every IK branch; collisions ignored). A tour's length on it is what the policy
  is trained to shorten, and also the lower bound's matrix.

The arrays of several instances are padded to one size by :func:`armtable.agents.batch.collate`.
No torch in here: the baselines use these arrays too.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from armtable.planners.problem.instance import FACES, Instance
from armtable.planners.search import build_graph
from armtable.planners.search.matrix import goal_distance_matrix

__all__ = ["MAX_TIME", "N_FEATURES", "POSITION_SCALE", "TIME_SCALE", "InstanceTensors", "instance_tensors"]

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
    distance = np.minimum(goal_distance_matrix(build_graph(instance)), MAX_TIME)
    n = instance.n_goals
    poses = instance.goal_poses()
    features = np.zeros((n + 1, N_FEATURES), dtype=np.float64)
    features[0, :3] = instance.home_tcp_in_object() / POSITION_SCALE
    features[1:, :3] = poses[:, :3, 3] / POSITION_SCALE
    features[1:, 3:6] = poses[:, :3, 2]
    features[1 + np.arange(n), 6 + np.array([FACES.index(f) for f in instance.faces()], dtype=int)] = 1.0
    features[0, 11] = 1.0
    features[:, 12] = distance[0] / TIME_SCALE
    tensors = InstanceTensors(instance.name, features.astype(np.float32), distance.astype(np.float32))
    tensors.features.flags.writeable = tensors.distance.flags.writeable = False  # shared by the cache
    return tensors
