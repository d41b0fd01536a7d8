"""MaskablePPO on both envs: run directories, loading, resuming, deterministic evaluation, verified plans."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from sb3_contrib import MaskablePPO

from armtable.agents.evaluate import solve_with
from armtable.agents.policies import PPOOrderingAgent, PPOTableAngleAgent, load_agent
from armtable.agents.ppo import PPOConfig, train_ppo
from armtable.planners.verify import verify_solution

pytestmark = pytest.mark.slow  # MaskablePPO training runs


def _tiny(env: str, **changes) -> PPOConfig:
    base = dict(env=env, timesteps=128, n_goals=(4, 5), max_goals=8, pool_size=2, eval_pool_size=1, n_steps=64,
                batch_size=32, n_epochs=1, eval_freq=64, checkpoint_freq=64, n_envs=1, imitation_episodes=4,
                imitation_epochs=1, dagger_rounds=1)  # fmt: skip
    return PPOConfig(**{**base, **changes})


@pytest.fixture(scope="module")
def order_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ppo_order")
    train_ppo(_tiny("goal_ordering"), out, progress=False)
    return out


def test_a_run_directory_has_what_evaluation_and_resuming_need(order_run):
    for name in ("config.json", "summary.json", "best_model.zip", "final.zip", "checkpoints/ppo_64_steps.zip",
                 "best_model.policy.pt", "final.policy.pt", "checkpoints/ppo_64_steps.policy.pt"):
        assert (order_run / name).is_file(), name
    assert any((order_run / "tb").rglob("events.*"))
    summary = json.loads((order_run / "summary.json").read_text())
    assert summary["timesteps"] == MaskablePPO.load(order_run / "final.zip").num_timesteps >= 128


def test_resuming_continues_the_step_count(order_run, tmp_path):
    summary = train_ppo(_tiny("goal_ordering", timesteps=192), tmp_path, resume=order_run / "checkpoints" /
                        "ppo_64_steps.zip", progress=False)  # fmt: skip
    assert 192 <= summary["timesteps"] < 128 + 192  # 64 done before, the rest added: not 192 more


def test_ordering_agent_plans_are_permutations_and_reproducible(order_run, small_instances):
    agent = load_agent(order_run)
    assert isinstance(agent, PPOOrderingAgent) and agent.max_goals == 8
    instance = small_instances[0]
    greedy = agent.plan(instance)
    assert sorted(greedy.order) == list(range(instance.n_goals)) and greedy.path is None
    assert agent.plan(instance).order == greedy.order
    a = agent.plan(instance, decode="sample", samples=3, seed=5)
    b = agent.plan(instance, decode="sample", samples=3, seed=5)
    assert a.order == b.order and a.stats == b.stats
    # The sampled plan is the best of its episodes, so never worse than the first of them alone.
    one = agent.plan(instance, decode="sample", samples=1, seed=5)
    assert a.stats["episode_working_time_s"] <= one.stats["episode_working_time_s"] + 1e-12


def test_table_angle_agent_places_the_goals_and_its_plan_verifies(tmp_path, small_instances):
    train_ppo(_tiny("table_angle"), tmp_path, progress=False)
    agent = load_agent(tmp_path / "final.zip")
    assert isinstance(agent, PPOTableAngleAgent) and agent.places
    instance = small_instances[0]
    solution = solve_with(agent, instance, placement="agent")
    verdict = verify_solution(instance, solution.to_dict())
    assert verdict.valid, verdict.errors
    assert np.asarray(solution.path).shape == (instance.n_goals + 2, 7)
    with pytest.raises(ValueError, match="placement must be agent"):
        solve_with(agent, instance, placement="gm")


def test_bad_configs_are_refused():
    with pytest.raises(ValueError, match="env must be one of"):
        PPOConfig(env="chess")
    with pytest.raises(ValueError, match="n_goals"):
        PPOConfig(n_goals=(10, 80), max_goals=75)


def test_an_object_larger_than_the_policy_observation_is_a_clear_error(order_run):
    from armtable.planners.problem.generator import random_instance

    agent = load_agent(order_run)
    big = random_instance(10, np.random.default_rng(3), name="big")
    with pytest.raises(RuntimeError, match=r"'big' has 10 goals, more than the 8 this policy's observation holds"):
        agent.plan(big)
