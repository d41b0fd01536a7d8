"""Mixed random objects and every emitter of solutions, for the verify test and benchmark (importable from every test).

An *emitter* is anything in armtable that hands out a solution: every planning method of the
registry, both Gymnasium envs (a seeded random masked policy run to the episode's end) and the
agents (the classical baselines and the shipped checkpoints, through
:func:`armtable.agents.evaluate.solve_with`). :data:`EMITTERS` maps a name to a function
``(instance, seed) -> solution JSON or None``; None means the emitter found no feasible plan
(infeasible: no collision-free path, a dead-end episode), which is not a failure. Whatever is
emitted must pass :func:`armtable.planners.verify.verify_solution`.

``tests/test_emitted_solutions.py`` and the ``verify`` section of ``benchmarks/run.py`` both use
:func:`mixed_objects` and :data:`EMITTERS` (the benchmark puts ``tests/`` on ``sys.path``).
"""

from __future__ import annotations

import contextlib
import functools
import io
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from armtable.planners.methods.paper import METHODS as PAPER_METHODS
from armtable.planners.problem.generator import random_instance
from armtable.planners.problem.instance import FACES, Instance

#: An emitter: ``(instance, seed)`` -> the solution's JSON form, or None when it found no plan.
Emitter = Callable[[Instance, int], "dict[str, Any] | None"]

#: Seed of object 0 of :func:`mixed_objects`; object ``i`` uses ``OBJECT_SEED + i``.
OBJECT_SEED = 20_000

#: The repository's root (the shipped checkpoints live under it).
ROOT = Path(__file__).resolve().parent.parent


def mixed_object(index: int, n_range: tuple[int, int], seed: int = OBJECT_SEED) -> Instance:
    """Random object ``index``: N, faces, spin and free spin all drawn from ``default_rng(seed + index)``.

    N is uniform in ``n_range`` (inclusive), the faces a random nonempty subset of ``FACES``
    (kept in ``FACES`` order), ``random_spin`` and ``free_spin`` each a coin flip. The goals are
    then drawn from the same generator by :func:`~armtable.planners.problem.generator.random_instance`.
    """
    rng = np.random.default_rng(seed + index)
    n = int(rng.integers(n_range[0], n_range[1] + 1))
    k = int(rng.integers(1, len(FACES) + 1))
    chosen = set(rng.choice(len(FACES), size=k, replace=False).tolist())
    faces = tuple(f for i, f in enumerate(FACES) if i in chosen)
    random_spin, free_spin = bool(rng.random() < 0.5), bool(rng.random() < 0.5)
    tag = "".join(f[0] if f == "top" else f for f in faces)
    name = f"mixed{index:02d}-n{n}-{tag}{'-spin' if random_spin else ''}{'-free' if free_spin else ''}"
    return random_instance(n, rng, name=name, faces=faces, random_spin=random_spin, free_spin=free_spin)


def mixed_objects(count: int = 50, n_range: tuple[int, int] = (5, 75), seed: int = OBJECT_SEED) -> list[Instance]:
    """``count`` objects of :func:`mixed_object` (indices ``0 .. count - 1``)."""
    return [mixed_object(i, n_range, seed) for i in range(count)]


# ---------------------------------------------------------------------------------------- methods
#: Caps that keep every method quick (fields of ``make_options``): two orders, one kick, GTSP on a
#: 60-degree grid stopped after 30 routing solutions (reproducible; the time limits are guards only);
#: exact stopped after 10 s (its proof may not finish: it then emits the best plan it knows).
METHOD_CAPS: dict[str, dict[str, Any]] = {
    **{m: {"max_orders": 2, "time_limit": 60.0} for m in PAPER_METHODS},
    "joint": {"max_kicks": 1, "start_max_orders": 1, "time_limit": 60.0},
    "robotsp": {},
    "gtsp": {"time_limit": 10.0, "solution_limit": 30, "angle_step_deg": 60.0},
    "exact": {"time_limit": 10.0},  # free-spin objects: its best plan by then, unproven
    "gtsp_lkh": {"max_lkh_calls": 1, "start_method": "none", "time_limit": 60.0},  # warm start: the matrix tour
}


def _method(method: str, instance: Instance, seed: int) -> dict[str, Any] | None:
    """The solution of registry method ``method`` (capped by :data:`METHOD_CAPS`), None if infeasible."""
    from armtable.planners.fileio import InputError
    from armtable.planners.methods import REGISTRY, make_options, solve

    try:
        REGISTRY[method].check(instance)
    except InputError:  # beyond the method's size (exact: N <= 12): it emits nothing
        return None
    solution = solve(instance, method, make_options(method, seed=seed, **METHOD_CAPS[method]))
    return solution.to_dict() if solution.feasible else None


# ---------------------------------------------------------------------------------------- envs
#: Episodes an env emitter tries (seeds ``seed``, ``seed + 1``, ...) before it calls the object infeasible.
ENV_EPISODES = 3


def _env(env_id: str, instance: Instance, seed: int, *, nearest: bool = False, **kwargs: Any) -> dict[str, Any] | None:
    """An episode of ``env_id`` on ``instance`` with a random masked policy seeded by ``seed``.

    With ``nearest`` (GoalOrdering only) the policy is the built-in baseline instead: the allowed
    goal of the quickest move (``obs["move_time"]``). Returns the env's ``info["solution"]`` of
    the first of :data:`ENV_EPISODES` episodes that completes the cycle; None if all end in a
    dead end or the env has no allowed first move.
    """
    import gymnasium as gym

    import armtable.envs  # noqa: F401  (registers the ids)
    from armtable.envs.base import NoFirstMoveError
    from armtable.envs.generator import FixedInstanceGenerator

    env = gym.make(env_id, generator=FixedInstanceGenerator([instance]), **kwargs)
    try:
        for episode in range(ENV_EPISODES):
            rng = np.random.default_rng([seed, episode])
            try:
                obs, info = env.reset(seed=seed + episode)
            except NoFirstMoveError:
                return None
            done = False
            while not done:
                allowed = np.flatnonzero(info["action_mask"])
                action = int(allowed[np.argmin(obs["move_time"][allowed])] if nearest else rng.choice(allowed))
                obs, _, terminated, truncated, info = env.step(action)
                done = terminated or truncated
            if "solution" in info:
                return info["solution"]
            if info.get("failure") != "dead_end":
                raise AssertionError(f"{env_id}: episode ended without a solution: {info.get('failure')!r}")
    finally:
        env.close()
    return None


# ---------------------------------------------------------------------------------------- agents
@functools.cache
def _planner(spec: str) -> Any:
    """A baseline by name or a shipped checkpoint (path under the repository), loaded once."""
    from armtable.agents.policies import resolve_planner

    return resolve_planner(spec)


#: Placements of an order-only agent, taken in turn by the seed (object index).
PLACEMENTS = ("gm", "dm", "rs_dm1")


#: Orders (pointer) or episodes (PPO) an agent samples with ``decode="sample"``.
SAMPLES = 4


def _agent(spec: str, instance: Instance, seed: int) -> dict[str, Any] | None:
    """The agent's (or baseline's) plan; an order is placed by ``PLACEMENTS[seed % 3]``.

    Agents that can sample decode greedily for an even ``seed`` and sample :data:`SAMPLES` for an
    odd one. None when the agent reached no complete cycle or its order has no collision-free
    placement.
    """
    from armtable.agents.evaluate import solve_with

    planner = _planner(spec)
    placement = "agent" if planner.places else PLACEMENTS[seed % len(PLACEMENTS)]
    decode = "sample" if "sample" in planner.decodes and seed % 2 else "greedy"
    try:
        solution = solve_with(planner, instance, placement=placement, decode=decode, samples=SAMPLES, seed=seed)
    except RuntimeError as exc:  # a PPO policy without a complete cycle in any episode
        if "no complete cycle" in str(exc):
            return None
        raise
    return solution.to_dict() if solution.feasible else None


#: Every emitter by name.
EMITTERS: dict[str, Emitter] = {
    **{f"method:{m}": functools.partial(_method, m) for m in METHOD_CAPS},
    "env:GoalOrdering-v0/greedy": functools.partial(_env, "armtable/GoalOrdering-v0", reward="greedy"),
    # The exact reward runs DM on the finished order: on a random order of a free-spin object that takes minutes.
    "env:GoalOrdering-v0/exact": functools.partial(_env, "armtable/GoalOrdering-v0", nearest=True, reward="exact"),
    "env:TableAngle-v0": functools.partial(_env, "armtable/TableAngle-v0"),
    **{f"agent:{b}": functools.partial(_agent, b) for b in ("nearest_neighbour", "clustered_lkh", "matrix_lkh")},
    "agent:pointer_attention": functools.partial(_agent, "agents/checkpoints/pointer_attention.pt"),
    "agent:ppo_goal_ordering": functools.partial(_agent, "agents/checkpoints/ppo_goal_ordering.zip"),
    "agent:ppo_table_angle": functools.partial(_agent, "agents/checkpoints/ppo_table_angle.zip"),
}


# ---------------------------------------------------------------------------------------- checking
@dataclass
class Outcome:
    """What one emitter did on one object: ``status`` is ``"valid"``, ``"invalid"`` or ``"infeasible"``.

    ``errors``: the verifier's reasons (invalid only); ``emit_s`` / ``verify_s``: wall times (s).
    """

    emitter: str
    instance: str
    n_goals: int
    status: str
    errors: list[str] = field(default_factory=list)
    working_time_s: float | None = None
    emit_s: float = 0.0
    verify_s: float = 0.0


def emit_and_verify(name: str, instance: Instance, seed: int) -> tuple[Outcome, dict[str, Any] | None]:
    """Run emitter ``name`` on ``instance`` and verify what it emits (certified collisions, the default).

    Returns the outcome and the emitted solution (None if infeasible). An emitter's exception propagates.
    """
    from armtable.planners.verify import verify_solution

    clock = time.perf_counter()
    solution = EMITTERS[name](instance, seed)
    emit_s = time.perf_counter() - clock
    if solution is None:
        return Outcome(name, instance.name, instance.n_goals, "infeasible", emit_s=emit_s), None
    clock = time.perf_counter()
    verdict = verify_solution(instance, solution)
    verify_s = time.perf_counter() - clock
    status = "valid" if verdict.valid else "invalid"
    return Outcome(name, instance.name, instance.n_goals, status, verdict.errors, float(solution["working_time_s"]),
                   emit_s, verify_s), solution  # fmt: skip


def cli_verify(instance: Instance, solution: dict[str, Any], folder: Path) -> int:
    """Exit code of ``armtable verify INSTANCE.json SOLUTION.json`` on both written to ``folder`` (0: valid)."""
    from armtable.cli import main
    from armtable.planners.fileio import write_json
    from armtable.planners.problem.instance import save_instance

    stem = "".join(c if c.isalnum() or c in "-_." else "_" for c in f"{instance.name}__{solution['method']}")
    inst_path = save_instance(instance, folder / f"{stem}.instance.json")
    sol_path = write_json(folder / f"{stem}.solution.json", solution)
    with contextlib.redirect_stdout(io.StringIO()):
        return main(["verify", str(inst_path), str(sol_path)])
