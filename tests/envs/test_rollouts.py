"""Random masked rollouts on mixed N: nothing raises, every finished cycle verifies."""

from __future__ import annotations

import numpy as np
import pytest

from armtable.envs.generator import RandomInstanceGenerator
from armtable.envs.goal_ordering import GoalOrderingEnv
from armtable.envs.reward import failure_penalty
from armtable.envs.table_angle import TableAngleEnv
from armtable.planners.problem.instance import Instance
from armtable.planners.verify import verify_solution


def random_rollouts(env, n_episodes: int, seed: int, masked_choice, *, fcl_checks: int = 3) -> dict[str, int]:
    """Run episodes of uniformly random allowed actions; check every step and every ending.

    Every solution is verified (reach, limits, T); the first ``fcl_checks`` also with
    python-fcl collision checks. Returns counts of the ways episodes ended.
    """
    rng = np.random.default_rng(seed)
    counts = {"complete": 0, "dead_end": 0}
    sizes = set()
    obs, info = env.reset(seed=seed)
    for _ in range(n_episodes):
        inst = env.unwrapped.state.instance
        sizes.add(inst.n_goals)
        total, done, steps = 0.0, False, 0
        while not done:
            obs, reward, done, truncated, info = env.step(masked_choice(rng, info["action_mask"]))
            assert obs in env.observation_space and not truncated
            total += reward
            steps += 1
        assert steps <= inst.n_goals
        if "solution" in info:
            counts["complete"] += 1
            assert steps == inst.n_goals and "failure" not in info
            solution = info["solution"]
            assert len(solution["path"]) == inst.n_goals + 2
            verdict = verify_solution(
                Instance.from_dict(info["instance"]), solution, check_collisions=counts["complete"] <= fcl_checks
            )
            assert verdict.valid, verdict.errors
            # In every mode the return of a cycle is minus the T of the path it reports.
            assert total == pytest.approx(-solution["working_time_s"], rel=1e-9)
        else:
            # Masked actions are never invalid; the only way to fail is a dead end.
            assert info["failure"] == "dead_end"
            counts["dead_end"] += 1
            assert reward == pytest.approx(-failure_penalty(inst))
        obs, info = env.reset()
    assert len(sizes) > 1, "the pool should mix instance sizes"
    assert counts["complete"] > 0
    return counts


def test_goal_ordering_random_masked_rollouts(pool, masked_choice):
    env = GoalOrderingEnv(generator=pool, max_goals=8)
    counts = random_rollouts(env, 200, seed=0, masked_choice=masked_choice)
    assert sum(counts.values()) == 200


def test_table_angle_random_masked_rollouts(pool, masked_choice):
    env = TableAngleEnv(generator=pool, max_goals=8, max_branches=3)
    counts = random_rollouts(env, 30, seed=1, masked_choice=masked_choice)
    assert sum(counts.values()) == 30


@pytest.mark.slow
@pytest.mark.parametrize(
    ("make", "episodes"),
    [
        (lambda gen: GoalOrderingEnv(generator=gen, max_goals=8), 1000),
        (lambda gen: TableAngleEnv(generator=gen, max_goals=8), 1000),
        (lambda gen: GoalOrderingEnv(generator=gen, max_goals=8, reward="exact"), 200),  # one DM per cycle
    ],
    ids=["goal_ordering_greedy", "table_angle", "goal_ordering_exact"],
)
def test_random_masked_rollouts_many_episodes(masked_choice, make, episodes):
    mixed = RandomInstanceGenerator((4, 8), pool_size=6, pool_seed=1)
    counts = random_rollouts(make(mixed), episodes, seed=2, masked_choice=masked_choice, fcl_checks=20)
    assert sum(counts.values()) == episodes
