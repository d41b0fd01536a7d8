"""GoalOrdering-v0: replays against GM and DM, masks, failures, seeding."""

from __future__ import annotations

import numpy as np
import pytest

from armtable.envs.generator import FixedInstanceGenerator
from armtable.envs.goal_ordering import GoalOrderingEnv
from armtable.envs.reward import failure_penalty
from armtable.planners.methods.paper import Solver, SolverOptions
from armtable.planners.problem.generator import random_instance
from armtable.planners.problem.instance import Instance
from armtable.planners.search import greedy_search, move_cost
from armtable.planners.verify import verify_solution


def replay(env: GoalOrderingEnv, instance: Instance, order: list[int]) -> tuple[list[float], dict]:
    """Step ``order`` through ``env``; every action must be allowed. Returns the rewards and the last info."""
    _, info = env.reset(seed=0, options={"instance": instance})
    rewards, done = [], False
    for goal in order:
        assert not done
        assert info["action_mask"][goal] == 1
        _obs, reward, done, truncated, info = env.step(goal)
        assert not truncated
        rewards.append(reward)
    assert done and "failure" not in info
    return rewards, info


def test_exact_mode_replay_returns_minus_dm_time(dm_case):
    env = GoalOrderingEnv(generator=FixedInstanceGenerator([dm_case.instance]), reward="exact")
    rewards, info = replay(env, dm_case.instance, dm_case.order)
    reference = dm_case.result.working_time  # Solver(inst, SolverOptions(method="dm")).solve_order(order)
    assert rewards[:-1] == [0.0] * (len(dm_case.order) - 1)
    assert sum(rewards) == pytest.approx(-reference, rel=1e-9)
    solution = info["solution"]
    assert solution["working_time_s"] == pytest.approx(reference, rel=1e-9)
    assert solution["order"] == [dm_case.instance.goal_ids()[g] for g in dm_case.order]
    assert len(solution["path"]) == len(dm_case.order) + 2
    assert solution["at_goal"] == list(range(1, len(dm_case.order) + 1))
    verdict = verify_solution(Instance.from_dict(info["instance"]), solution)  # python-fcl collisions included
    assert verdict.valid, verdict.errors
    # DM never does worse than the GM placement the episode walked.
    assert solution["stats"]["placement_working_time_s"] >= reference - 1e-9


def test_greedy_mode_replay_is_gm_move_by_move(dm_case):
    inst, order = dm_case.instance, dm_case.order
    env = GoalOrderingEnv(generator=FixedInstanceGenerator([inst]), reward="greedy")
    rewards, info = replay(env, inst, order)
    solver = Solver(inst, SolverOptions(method="gm"))
    gm = greedy_search(solver.graph, order, [solver.graph.select(g) for g in order], max_backtracks=0)
    assert gm.path is not None
    steps = -move_cost(gm.path[:-1], gm.path[1:], inst.cell.max_speed)
    expected = [*steps[:-2], steps[-2] + steps[-1]]  # the last step also pays the move home
    assert rewards == pytest.approx(expected, rel=1e-12, abs=1e-12)
    np.testing.assert_allclose(np.array(info["solution"]["path"]), gm.path, atol=1e-12)
    assert sum(rewards) == pytest.approx(-info["working_time"], rel=1e-9)


def test_observation_mask_and_move_times_agree(pool):
    env = GoalOrderingEnv(generator=pool, max_goals=10)
    obs, info = env.reset(seed=3)
    n = env.state.n_goals
    rng = np.random.default_rng(0)
    while True:
        mask = env.action_masks()
        assert mask.dtype == bool and mask.shape == (10,)
        np.testing.assert_array_equal(info["action_mask"], mask.astype(np.int8))
        np.testing.assert_array_equal(obs["action_mask"], mask.astype(np.float32))
        assert not mask[n:].any() and not mask[env.state.visited.nonzero()[0]].any()
        assert np.all(obs["move_time"][mask] > 0) and np.all(obs["move_time"][~mask] == 0)
        np.testing.assert_array_equal(obs["goal_valid"], np.arange(10) < n)
        allowed = np.flatnonzero(mask)
        action = int(rng.choice(allowed))
        before = obs["move_time"][action]
        obs, reward, done, _truncated, info = env.step(action)
        if done:
            break
        assert reward == pytest.approx(-before, rel=1e-6)  # the observed time is what the move costs
    assert not env.action_masks().any()


@pytest.mark.parametrize("kind", ["padding", "visited", "out_of_range", "not_an_integer"])
def test_invalid_action_is_penalised_and_terminates(pool, kind):
    env = GoalOrderingEnv(generator=pool, max_goals=10)
    obs, info = env.reset(seed=1)
    inst = env.state.instance
    first = int(np.flatnonzero(info["action_mask"])[0])
    if kind == "visited":
        obs, reward, done, _, info = env.step(first)
        assert not done
    action = {"padding": inst.n_goals, "visited": first, "out_of_range": 99, "not_an_integer": 0.5}[kind]
    obs, reward, done, truncated, info = env.step(action)
    assert done and not truncated
    assert reward == pytest.approx(-failure_penalty(inst))
    assert info["failure"] == "invalid_action" and "solution" not in info
    assert Instance.from_dict(info["instance"]) == inst
    assert obs in env.observation_space
    with pytest.warns(UserWarning, match="after the episode ended"):
        _, reward, done, _, _ = env.step(first)
    assert done and reward == 0.0


def test_default_penalty_exceeds_any_cycle_and_can_be_set(pool):
    env = GoalOrderingEnv(generator=pool, max_goals=10, penalty=3.5)
    env.reset(seed=2)
    _, reward, done, _, _ = env.step(9)
    assert done and reward == -3.5
    inst = env.state.instance
    cell = inst.cell
    # (N + 1) moves of at most the slowest full-range joint motion each.
    assert failure_penalty(inst) == pytest.approx(
        (inst.n_goals + 1) * np.max((cell.upper - cell.lower) / cell.max_speed)
    )
    with pytest.raises(ValueError):
        failure_penalty(inst, -1.0)


def rollout(env: GoalOrderingEnv, seed: int, n_episodes: int) -> tuple[list[dict], list[float]]:
    rng = np.random.default_rng(seed)
    observations, rewards = [], []
    obs, info = env.reset(seed=seed)
    for _ in range(n_episodes):
        observations.append(obs)
        done = False
        while not done:
            obs, reward, done, _, info = env.step(int(rng.choice(np.flatnonzero(info["action_mask"]))))
            observations.append(obs)
            rewards.append(reward)
        obs, info = env.reset()
    return observations, rewards


@pytest.mark.parametrize("reward", ["greedy", "exact"])
def test_reset_seed_makes_episodes_reproducible(pool, reward):
    episodes = 2 if reward == "greedy" else 1  # DM per finished episode in the exact mode
    fresh = GoalOrderingEnv(generator=pool, max_goals=10, reward=reward)
    warm = GoalOrderingEnv(generator=pool, max_goals=10, reward=reward)
    rollout(warm, seed=99, n_episodes=episodes)  # a different cache state must not change anything
    obs_a, rew_a = rollout(fresh, seed=5, n_episodes=episodes)
    obs_b, rew_b = rollout(warm, seed=5, n_episodes=episodes)
    assert rew_a == rew_b
    assert len(obs_a) == len(obs_b)
    for a, b in zip(obs_a, obs_b, strict=True):
        assert a.keys() == b.keys()
        for key in a:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    names = {fresh.reset(seed=s)[0]["goal_position"].tobytes() for s in range(6)}
    assert len(names) > 1  # different seeds draw different instances of the pool


def test_instance_from_options_as_object_or_dict(pool):
    env = GoalOrderingEnv(generator=pool, max_goals=10)
    inst = pool.pool_instance(2)
    a, _ = env.reset(options={"instance": inst})
    b, _ = env.reset(options={"instance": inst.to_dict()})
    assert env.state.instance == inst
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    n = inst.n_goals
    np.testing.assert_allclose(a["goal_position"].reshape(10, 3)[:n], inst.goal_positions(), atol=1e-6)
    np.testing.assert_array_equal(a["goal_face"].reshape(10, 5)[:n].sum(axis=1), np.ones(n))
    np.testing.assert_allclose(a["configuration"], inst.home, atol=1e-6)
    small = GoalOrderingEnv(generator=FixedInstanceGenerator([random_instance(2, np.random.default_rng(0))]))
    assert small.max_goals == 2 < n
    with pytest.raises(ValueError, match="max_goals"):
        small.reset(options={"instance": inst})


@pytest.mark.parametrize("collision", ["certified", "sampled"])
def test_the_env_follows_its_collision_mode(dm_case, collision):
    """Masks, move times and the placement are GM's under the env's own definition of a free move."""
    inst, order = dm_case.instance, dm_case.order
    env = GoalOrderingEnv(generator=FixedInstanceGenerator([inst]), reward="greedy", collision=collision)
    _rewards, info = replay(env, inst, order)
    solver = Solver(inst, SolverOptions(method="gm", collision=collision))
    gm = greedy_search(solver.graph, order, [solver.graph.select(g) for g in order], max_backtracks=0)
    np.testing.assert_allclose(np.array(info["solution"]["path"]), gm.path, atol=1e-12)
    assert info["solution"]["settings"]["collision"] == collision
    with pytest.raises(ValueError, match="margin needs collision='certified'"):
        GoalOrderingEnv(generator=FixedInstanceGenerator([inst]), collision="sampled", margin=0.01)
