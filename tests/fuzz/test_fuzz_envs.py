"""Envs under arbitrary actions and reset options: a transition or a ValueError, never a crash.

``step(action)`` with any object (out-of-range, negative, huge or fractional numbers, arrays,
strings, None) is a transition: an invalid action ends the episode with ``info["failure"] ==
"invalid_action"`` and the failure penalty; the observation stays in the observation space.
``reset(options=...)`` with a damaged instance dict or order raises ``ValueError`` with a
one-line message, or starts an episode.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from mutation import hostile_value, mutated

import armtable.envs  # noqa: F401  (registers the envs)
from armtable.envs.generator import RandomInstanceGenerator

pytestmark = pytest.mark.fuzz

_IDS = ("armtable/GoalOrdering-v1", "armtable/TableAngle-v1", "armtable/GoalOrdering-v0", "armtable/TableAngle-v0")


@pytest.fixture(scope="module")
def envs():
    generator = RandomInstanceGenerator((3, 4), pool_size=2, pool_seed=0)
    made = {env_id: gym.make(env_id, generator=generator) for env_id in _IDS}
    yield made
    for env in made.values():
        env.close()


def _actions() -> st.SearchStrategy[object]:
    return st.one_of(
        st.integers(-5, 40),
        st.integers(-(2**70), 2**70),
        hostile_value(),
        st.builds(np.int64, st.integers(-(2**63), 2**63 - 1)),
        st.builds(lambda v: np.array([v]), st.integers(-3, 30)),
        st.builds(lambda v: np.array(v, dtype=float), st.floats(-5, 40)),
        st.builds(lambda v: np.array([v, v]), st.integers(0, 3)),
    )


@given(env_index=st.integers(0, 3), seed=st.integers(0, 2**32 - 1), actions=st.lists(_actions(), max_size=8))
def test_any_action_is_a_transition(envs, env_index, seed, actions):
    env = envs[_IDS[env_index]]
    obs, info = env.reset(seed=seed)
    assert env.observation_space.contains(obs)
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        assert env.observation_space.contains(obs)
        assert np.isfinite(reward) and isinstance(terminated, bool) and not truncated
        if terminated:
            assert "failure" in info or "solution" in info
        elif "blocked" in info:  # v1: a blocked action moved nothing and is masked out now
            assert not info["action_mask"][info["blocked"]]
            break


@given(env_index=st.integers(0, 3), data=st.data())
def test_a_damaged_reset_option_starts_or_is_a_value_error(envs, small_instance, env_index, data):
    env = envs[_IDS[env_index]]
    options = {"instance": data.draw(st.one_of(mutated(small_instance.to_dict()), hostile_value()))}
    if "TableAngle" in _IDS[env_index] and data.draw(st.booleans()):
        options["order"] = data.draw(st.one_of(hostile_value(), st.lists(st.integers(-3, 5), max_size=5),
                                               st.permutations([0, 1, 2]), st.permutations(["g01", "g02", "g03"])))
    try:
        obs, _ = env.reset(seed=0, options=options)
    except ValueError as e:
        assert str(e) and "\n" not in str(e), repr(e)
        return
    assert env.observation_space.contains(obs)
