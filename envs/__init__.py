"""Gymnasium environments over the armtable planners, with the solver as the cost oracle.

Importing this package registers:

- ``armtable/GoalOrdering-v0`` (:class:`armtable.envs.goal_ordering.GoalOrderingEnv`): the agent picks
  the next goal; the oracle places table and arm by GM's rule; reward ``"greedy"`` (minus
  each move's time) or ``"exact"`` (minus DM's T of the finished order);
- ``armtable/TableAngle-v0`` (:class:`armtable.envs.table_angle.TableAngleEnv`): the order is given (the
  paper's clustered LKH order by default); the agent picks the table angle and IK branch of
  each goal; reward minus each move's time.

``gymnasium.make("armtable.envs:armtable/GoalOrdering-v0")`` imports and makes in one call. Both envs
have Dict observations of fixed-size float32 vectors, ``action_masks()`` for sb3-contrib's
MaskablePPO, and at the end of a cycle ``info["solution"]`` in the solver's JSON form.

Vector envs: ``gymnasium.make_vec(..., vectorization_mode="sync")`` and SB3's
``SubprocVecEnv`` (its default start method, forkserver) work. Do not *fork* worker processes
from a process that has already run the planners' collision kernel: numba's GNU OpenMP thread
pool aborts the child ("fork() called from a process already using GNU OpenMP"). For
Gymnasium's ``AsyncVectorEnv`` pass ``vector_kwargs={"context": "forkserver"}`` (or
``"spawn"``).

The pieces, one concern per module:

- :mod:`armtable.envs.types` - episode state, observation bounds;
- :mod:`armtable.envs.generator` - instance generators (random, pooled, fixed, mixtures) and goal orders;
- :mod:`armtable.envs.oracle` - the per-instance planner queries, cached;
- :mod:`armtable.envs.reward` - reward modes and the failure penalty;
- :mod:`armtable.envs.viewer` - ``render()`` pictures and :func:`armtable.envs.viewer.animate_solution` GIFs;
- :mod:`armtable.envs.base`, :mod:`armtable.envs.goal_ordering`, :mod:`armtable.envs.table_angle` - the envs.
"""

from gymnasium.envs.registration import register, registry

__all__ = ["ENV_IDS", "ENV_KWARGS", "MAX_EPISODE_STEPS", "VECTOR_ENTRY_POINTS"]

#: ``max_episode_steps`` of both ids: a guard only, since an episode ends by itself after N steps
#: (N <= max_goals; the paper's largest objects have 75 goals).
MAX_EPISODE_STEPS = 100

#: The registered ids and their entry points.
ENV_IDS: dict[str, str] = {
    "armtable/GoalOrdering-v1": "armtable.envs.goal_ordering:GoalOrderingEnv",
    "armtable/TableAngle-v1": "armtable.envs.table_angle:TableAngleEnv",
    "armtable/GoalOrdering-v0": "armtable.envs.goal_ordering:GoalOrderingEnv",
    "armtable/TableAngle-v0": "armtable.envs.table_angle:TableAngleEnv",
}
#: The keyword arguments each id fixes (v1: lazy collision checks).
ENV_KWARGS: dict[str, dict[str, str]] = {
    "armtable/GoalOrdering-v1": {"checks": "lazy"},
    "armtable/TableAngle-v1": {"checks": "lazy"},
    "armtable/GoalOrdering-v0": {"checks": "eager"},
    "armtable/TableAngle-v0": {"checks": "eager"},
}
#: The vector entry points (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``).
VECTOR_ENTRY_POINTS: dict[str, str] = {
    "armtable/GoalOrdering-v1": "armtable.envs.vector:make_goal_ordering_vector",
    "armtable/TableAngle-v1": "armtable.envs.vector:make_table_angle_vector",
}

for _env_id, _entry_point in ENV_IDS.items():
    if _env_id not in registry:
        register(id=_env_id, entry_point=_entry_point, vector_entry_point=VECTOR_ENTRY_POINTS.get(_env_id),
                 max_episode_steps=MAX_EPISODE_STEPS, kwargs=ENV_KWARGS[_env_id])  # fmt: skip
