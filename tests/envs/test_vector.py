"""Vectorised runs: Gymnasium's make_vec, SB3's SubprocVecEnv, and MaskablePPO using action_masks()."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import SubprocVecEnv

import armtable.envs as envs

SMALL = {env_id: {"max_branches": 2} if "TableAngle" in env_id else {} for env_id in envs.ENV_IDS}


def masked_actions(rng: np.random.Generator, masks: np.ndarray) -> np.ndarray:
    return np.array([rng.choice(np.flatnonzero(m)) for m in masks])


@pytest.mark.parametrize("env_id", sorted(envs.ENV_IDS))
def test_make_vec_sync_shapes(env_id, pool):
    vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="sync", generator=pool, max_goals=8, **SMALL[env_id])
    single = vec.single_observation_space
    obs, info = vec.reset(seed=0)
    n_actions = vec.single_action_space.n
    rng = np.random.default_rng(0)
    for _ in range(12):  # crosses episode ends: autoreset keeps the shapes
        assert set(obs) == set(single.spaces)
        for key, space in single.spaces.items():
            assert obs[key].shape == (2, *space.shape) and obs[key].dtype == np.float32
        assert info["action_mask"].shape == (2, n_actions)
        np.testing.assert_array_equal(info["action_mask"], obs["action_mask"].astype(np.int8))
        masks = info["action_mask"].astype(bool)
        masks[~masks.any(axis=1)] = True  # an autoreset step ignores the action
        obs, reward, terminated, truncated, info = vec.step(masked_actions(rng, masks))
        assert reward.shape == terminated.shape == truncated.shape == (2,)
        assert np.all(reward <= 0)
    vec.close()


def _make_goal_ordering(generator):  # module level: picklable for the worker processes
    return lambda: gym.make("armtable/GoalOrdering-v0", generator=generator, max_goals=8)


@pytest.mark.slow
def test_subproc_vec_env_and_maskable_ppo(pool):
    from sb3_contrib import MaskablePPO

    pool.build_pool()  # built once here, shipped to the workers with the env factories
    vec = SubprocVecEnv([_make_goal_ordering(pool) for _ in range(2)])
    try:
        obs = vec.reset()
        for key, space in vec.observation_space.spaces.items():
            assert obs[key].shape == (2, *space.shape)
        masks = np.stack(vec.env_method("action_masks"))
        assert masks.shape == (2, 8) and masks.dtype == bool and masks.any(axis=1).all()
        np.testing.assert_array_equal(masks, obs["action_mask"].astype(bool))
        obs, reward, done, infos = vec.step(masked_actions(np.random.default_rng(0), masks))
        assert reward.shape == done.shape == (2,) and len(infos) == 2
        model = MaskablePPO("MultiInputPolicy", vec, n_steps=16, batch_size=16, n_epochs=1, seed=0, device="cpu")
        model.learn(total_timesteps=32)
        assert model.num_timesteps >= 32
    finally:
        vec.close()
