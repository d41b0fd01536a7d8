"""Registration, both API checkers and the docstring examples, over every registered armtable env."""

from __future__ import annotations

import doctest
import warnings

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import armtable.envs as envs
from armtable.envs.goal_ordering import GoalOrderingEnv
from armtable.envs.table_angle import TableAngleEnv

CLASSES = {"armtable/GoalOrdering-v1": GoalOrderingEnv, "armtable/TableAngle-v1": TableAngleEnv,
           "armtable/GoalOrdering-v0": GoalOrderingEnv, "armtable/TableAngle-v0": TableAngleEnv}  # fmt: skip
#: Small settings per env, to keep the checkers quick.
SMALL = {env_id: {"max_branches": 2} if "TableAngle" in env_id else {} for env_id in CLASSES}


def make_small(env_id: str, pool, **kwargs) -> gym.Env:
    return gym.make(env_id, generator=pool, max_goals=8, **SMALL[env_id], **kwargs)


def test_both_ids_registered_with_string_entry_points():
    assert set(envs.ENV_IDS) == set(CLASSES)
    for env_id, entry_point in envs.ENV_IDS.items():
        spec = gym.spec(env_id)
        assert spec.entry_point == entry_point and isinstance(spec.entry_point, str)
        assert spec.max_episode_steps == envs.MAX_EPISODE_STEPS
    assert set(envs.__all__) == {"ENV_IDS", "ENV_KWARGS", "MAX_EPISODE_STEPS", "VECTOR_ENTRY_POINTS"}
    for env_id in envs.ENV_IDS:  # v1 checks lazily, v0 as before; only v1 has a batched vector env
        assert gym.spec(env_id).kwargs["checks"] == ("lazy" if env_id.endswith("-v1") else "eager")
        assert (gym.spec(env_id).vector_entry_point is not None) == env_id.endswith("-v1")


@pytest.mark.parametrize("env_id", sorted(CLASSES))
def test_make_with_module_prefix(env_id, pool):
    env = gym.make(f"armtable.envs:{env_id}", generator=pool, max_goals=8, **SMALL[env_id])
    assert isinstance(env.unwrapped, CLASSES[env_id])
    assert env.spec.max_episode_steps == envs.MAX_EPISODE_STEPS
    obs, _info = env.reset(seed=0)
    assert obs in env.observation_space
    env.close()


@pytest.mark.parametrize("env_id", sorted(CLASSES))
def test_gymnasium_checker_passes_without_warnings(env_id, pool):
    env = make_small(env_id, pool)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gymnasium_check_env(env.unwrapped)  # render modes included, via env.spec
    assert [str(w.message) for w in caught] == []
    env.close()


@pytest.mark.parametrize("env_id", sorted(CLASSES))
def test_sb3_checker_passes_without_warnings(env_id, pool):
    env = make_small(env_id, pool)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_check_env(env, warn=True)
    assert [str(w.message) for w in caught] == []
    env.close()


@pytest.mark.parametrize("env_class", [GoalOrderingEnv, TableAngleEnv])
def test_docstring_is_structured_and_its_example_runs(env_class):
    doc = env_class.__doc__
    for section in (
        "Description",
        "Action Space",
        "Observation Space",
        "Rewards",
        "Starting State",
        "Episode End",
        "Arguments",
        "Version History",
        "Example",
    ):
        assert f"## {section}" in doc, section
    finder = doctest.DocTestFinder(recurse=False)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    for test in finder.find(env_class, env_class.__name__, globs={}):
        runner.run(test)
    assert runner.summarize(verbose=False).failed == 0
    assert runner.summarize(verbose=False).attempted > 5


def test_bad_arguments_raise(pool):
    with pytest.raises(ValueError, match="render_mode"):
        GoalOrderingEnv(generator=pool, render_mode="video")
    with pytest.raises(ValueError, match="max_goals"):
        GoalOrderingEnv(generator=pool, max_goals=3)
    with pytest.raises(ValueError, match="reward"):
        GoalOrderingEnv(generator=pool, reward="fast")
    with pytest.raises(ValueError, match="max_branches"):
        TableAngleEnv(generator=pool, max_branches=0)
