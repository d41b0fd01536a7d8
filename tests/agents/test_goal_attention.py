"""The size-invariant GoalOrdering policy: one set of weights for any N and M, goals scored by a shared head."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from policy_probe import policy_logits

import armtable.envs  # noqa: F401
from armtable.agents.goal_attention import GoalAttentionPolicy
from armtable.envs.generator import FixedInstanceGenerator
from armtable.planners.problem.generator import random_instance


def _policy(env: gym.Env, seed: int = 0) -> GoalAttentionPolicy:
    torch.manual_seed(seed)
    return GoalAttentionPolicy(env.observation_space, env.action_space, lambda _: 1e-3, embed_dim=16, heads=2,
                               layers=1)  # fmt: skip


def _env(instance, max_goals: int) -> gym.Env:
    return gym.make("armtable/GoalOrdering-v1", generator=FixedInstanceGenerator([instance]), max_goals=max_goals)


@pytest.fixture(scope="module")
def instance():
    return random_instance(6, np.random.default_rng(5))


def test_no_weight_depends_on_the_padded_size_and_the_padding_changes_no_score(instance):
    small, large = _env(instance, 6), _env(instance, 11)
    a, b = _policy(small), _policy(large, seed=1)
    b.load_state_dict(a.state_dict())  # strict: the same parameter shapes for M = 6 and M = 11
    obs_a, _ = small.reset(seed=0)
    obs_b, _ = large.reset(seed=0)
    mask_a, mask_b = small.unwrapped.action_masks(), large.unwrapped.action_masks()
    la, lb = policy_logits(a, obs_a, mask_a), policy_logits(b, obs_b, mask_b)
    np.testing.assert_allclose(la[:6], lb[:6], rtol=1e-4, atol=1e-5)
    assert np.all(lb[6:] < -1e7)  # padding is masked out


def test_permuting_the_goals_permutes_the_scores(instance):
    """No position encoding: goal k's score depends on its features, not on its slot."""
    env = _env(instance, 6)
    policy = _policy(env)
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(int(np.flatnonzero(env.unwrapped.action_masks())[0]))
    mask = env.unwrapped.action_masks()
    perm = np.random.default_rng(0).permutation(6)
    permuted = {}
    for key, value in obs.items():
        width = value.size // 6
        permuted[key] = value.reshape(6, width)[perm].reshape(-1) if value.size in (6, 18, 30) else value
    logits, logits_p = policy_logits(policy, obs, mask), policy_logits(policy, permuted, mask[perm])
    np.testing.assert_allclose(logits_p, logits[perm], rtol=1e-4, atol=1e-5)


def test_the_critic_sees_a_batch_and_masked_actions_are_never_taken(instance):
    env = _env(instance, 8)
    policy = _policy(env)
    obs, _ = env.reset(seed=0)
    done = False
    while not done:
        mask = env.unwrapped.action_masks()
        action, _ = policy.predict(obs, action_masks=mask, deterministic=False)
        assert mask[int(action)]
        obs, _, done, truncated, info = env.step(int(action))
        done = done or truncated
    assert "solution" in info or info.get("failure") == "dead_end"
    tensors = {k: torch.as_tensor(np.stack([v, v])) for k, v in obs.items()}
    values = policy.predict_values(tensors)
    assert values.shape == (2, 1) and torch.isfinite(values).all()
