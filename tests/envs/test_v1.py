"""The v1 envs: lazy checks change costs and masks, never a feasible action's outcome.

- v1 and v0 agree on every transition of an action both allow (observation, reward, the
  final solution), and v1's ``move_time`` never exceeds v0's (a lower bound until checked);
- a blocked action in v1 moves nothing, pays 0, is masked out, and the episode goes on;
- a persisted verdict cache gives the answers of a cold one, with fewer checks;
- the batched vector env equals K single envs step by step (NEXT_STEP autoreset), and its SB3
  adapter serves MaskablePPO.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import armtable.envs  # noqa: F401  (registers the ids)
from armtable.envs.generator import RandomInstanceGenerator

_LAZY_KEYS = {"move_time", "move_exact", "action_mask"}


def _pair(name: str, pool, **kwargs):
    extra = {"max_branches": 2} if name == "TableAngle" else {}
    v0 = gym.make(f"armtable/{name}-v0", generator=pool, max_goals=8, **extra, **kwargs).unwrapped
    v1 = gym.make(f"armtable/{name}-v1", generator=pool, max_goals=8, **extra, **kwargs).unwrapped
    return v0, v1


@pytest.mark.parametrize("name", ["GoalOrdering", "TableAngle"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_v1_equals_v0_on_actions_both_allow(pool, masked_choice, name, seed):
    v0, v1 = _pair(name, pool)
    (o0, i0), (o1, i1) = v0.reset(seed=seed), v1.reset(seed=seed)
    rng = np.random.default_rng(seed)
    done, blocked = False, 0
    while not done:
        for key in o0:
            if key not in _LAZY_KEYS:
                np.testing.assert_array_equal(o0[key], o1[key], err_msg=key)
        # v0's mask is exact: v1 allows at least as much.
        assert np.all(i1["action_mask"] >= i0["action_mask"])
        if name == "GoalOrdering":  # a lower bound where unchecked, exact where checked
            assert np.all(o1["move_time"][i0["action_mask"] > 0] <= o0["move_time"][i0["action_mask"] > 0] + 1e-6)
            exact = (o1["move_exact"] > 0) & (i0["action_mask"] > 0)
            np.testing.assert_allclose(o1["move_time"][exact], o0["move_time"][exact])
        # Try an action v1 allows: blocked ones must be exactly those v0 masks out.
        a = masked_choice(rng, i1["action_mask"])
        if not i0["action_mask"][a]:
            o1, r1, d1, _, i1 = v1.step(a)
            assert i1["blocked"] == a and r1 == 0.0 and not d1 and not i1["action_mask"][a]
            blocked += 1
            continue
        (o0, r0, done, _, i0), (o1, r1, d1, _, i1) = v0.step(a), v1.step(a)
        if i0.get("failure") == "dead_end" and not d1:
            # v0 knew at once that nothing is reachable; v1 finds out by trying: every allowed
            # action is then blocked, and the last block ends the episode as a dead end.
            while not d1:
                a = masked_choice(rng, i1["action_mask"])
                o1, r1, d1, _, i1 = v1.step(a)
                assert i1.get("blocked") == a
            assert i1["failure"] == "dead_end" and r1 == r0  # both pay the failure penalty
            return
        assert r0 == r1 and done == d1 and i0.get("failure") == i1.get("failure")
    if "solution" in i0:
        s0, s1 = i0["solution"], i1["solution"]
        assert s0["order"] == s1["order"] and s0["path"] == s1["path"]
        assert s0["working_time_s"] == s1["working_time_s"]


def test_a_blocked_goal_moves_nothing_and_the_episode_goes_on(pool, monkeypatch):
    _, v1 = _pair("GoalOrdering", pool)
    obs, info = v1.reset(seed=3)
    graph = v1.oracle.graph
    target = int(np.flatnonzero(info["action_mask"])[0])
    real = graph._collide

    def collide_into_target(q_a, q_b):  # every move onto the target goal's configurations collides
        hit = real(q_a, q_b)
        on_target = (q_b[:, None, :] == graph.vertices(target)[None]).all(axis=2).any(axis=1)
        return hit | on_target

    monkeypatch.setattr(graph, "_collide", collide_into_target)
    before = v1.state.configuration.copy()
    obs2, reward, terminated, truncated, info2 = v1.step(target)
    assert info2["blocked"] == target and reward == 0.0 and not terminated and not truncated
    np.testing.assert_array_equal(v1.state.configuration, before)
    assert not info2["action_mask"][target] and info2["action_mask"].sum() == info["action_mask"].sum() - 1
    assert obs2["visited"].sum() == obs["visited"].sum()
    # "blocked" belongs to the step that found the block: taking the goal again is invalid, not blocked.
    _, _, terminated, _, info3 = v1.step(target)
    assert terminated and info3["failure"] == "invalid_action" and "blocked" not in info3


@pytest.mark.parametrize("name", ["GoalOrdering", "TableAngle"])
def test_a_persisted_verdict_cache_gives_the_cold_answers_with_fewer_checks(pool, masked_choice, tmp_path, name):
    extra = {"max_branches": 2} if name == "TableAngle" else {}

    def episode(cache):
        env = gym.make(f"armtable/{name}-v1", generator=RandomInstanceGenerator(5, pool_size=1, pool_seed=4),
                       max_goals=8, verdict_cache=cache, **extra).unwrapped  # fmt: skip
        obs, info = env.reset(seed=0)
        rng, trace, done = np.random.default_rng(0), [], False
        while not done:
            a = masked_choice(rng, info["action_mask"])
            obs, reward, done, _, info = env.step(a)
            trace.append((a, reward, info.get("blocked"), obs["configuration"].tolist()))
        checks, loaded = env.oracle.graph.checks, env.oracle.loaded
        env.close()  # writes the verdicts
        return trace, info.get("solution", {}).get("path"), checks, loaded

    cold = episode(None)
    first = episode(tmp_path / "verdicts")
    again = episode(tmp_path / "verdicts")
    assert cold[:2] == first[:2] == again[:2]  # same actions, rewards, blocks, path
    assert first[3] == 0 and again[3] > 0
    assert again[2] < first[2] == cold[2]
    assert len(list((tmp_path / "verdicts").glob("*.npz"))) == 1


def test_a_damaged_cache_file_is_ignored(pool, tmp_path):
    from armtable.planners.search.verdicts import VerdictStore, verdict_key

    env = gym.make("armtable/GoalOrdering-v1", generator=pool, max_goals=8).unwrapped
    env.reset(seed=0)
    graph, instance = env.oracle.graph, env.oracle.instance
    store = VerdictStore(tmp_path)
    store.path(verdict_key(instance, graph)).parent.mkdir(parents=True, exist_ok=True)
    store.path(verdict_key(instance, graph)).write_bytes(b"PK\x03\x04 not a zip")
    assert store.load(graph, verdict_key(instance, graph)) == 0


@pytest.mark.parametrize("name", ["GoalOrdering", "TableAngle"])
def test_the_vector_env_equals_k_single_envs(pool, name):
    extra = {"max_branches": 2} if name == "TableAngle" else {}
    k, seed = 3, 5
    vec = gym.make_vec(f"armtable/{name}-v1", num_envs=k, vectorization_mode="vector_entry_point", generator=pool,
                       max_goals=8, **extra)  # fmt: skip
    singles = [gym.make(f"armtable/{name}-v1", generator=pool, max_goals=8, **extra).unwrapped for _ in range(k)]
    obs, _ = vec.reset(seed=seed)
    single_obs = [env.reset(seed=seed + i)[0] for i, env in enumerate(singles)]
    ended = [False] * k
    rng = np.random.default_rng(0)
    for _ in range(25):
        for i in range(k):
            for key in obs:
                np.testing.assert_array_equal(obs[key][i], single_obs[i][key], err_msg=f"env {i} {key}")
        masks = vec.action_masks()
        np.testing.assert_array_equal(masks, np.stack([env.action_masks() for env in singles]))
        actions = np.array([rng.choice(np.flatnonzero(m)) if m.any() else 0 for m in masks])
        obs, reward, terminated, _, _ = vec.step(actions)
        for i, env in enumerate(singles):
            if ended[i]:  # NEXT_STEP autoreset: this step reset the env, ignoring its action
                single_obs[i], _ = env.reset()
                assert reward[i] == 0.0 and not terminated[i]
                ended[i] = False
                continue
            single_obs[i], r, term, trunc, _ = env.step(actions[i])
            assert r == reward[i] and term == terminated[i]
            ended[i] = term or trunc
    vec.close()


def test_the_vector_env_shares_one_oracle_per_instance(pool):
    vec = gym.make_vec("armtable/GoalOrdering-v1", num_envs=3, vectorization_mode="vector_entry_point",
                       generator=RandomInstanceGenerator(5, pool_size=1, pool_seed=2), max_goals=8)  # fmt: skip
    vec.reset(seed=0)
    oracles = {id(env.unwrapped.oracle) for env in vec.envs}
    assert len(oracles) == 1 and len(vec.envs[0].unwrapped.oracles) == 1


def test_maskable_ppo_trains_on_the_sb3_adapter(pool):
    sb3_contrib = pytest.importorskip("sb3_contrib")
    vec = gym.make_vec("armtable/GoalOrdering-v1", num_envs=2, vectorization_mode="vector_entry_point",
                       generator=pool, max_goals=8)  # fmt: skip
    venv = vec.to_sb3()
    venv.seed(0)
    venv.reset()
    masks = np.stack(venv.env_method("action_masks"))
    np.testing.assert_array_equal(masks, vec.action_masks())
    model = sb3_contrib.MaskablePPO("MultiInputPolicy", venv, n_steps=16, batch_size=16, n_epochs=1, seed=0)
    model.learn(32)
    assert model.num_timesteps >= 32


@pytest.mark.parametrize("name", ["GoalOrdering", "TableAngle"])
def test_an_episode_does_not_depend_on_the_episodes_before_it(pool, masked_choice, name):
    """Oracle caches persist across episodes; what the agent sees must not."""
    _, env = _pair(name, pool)

    def trace():
        obs, info = env.reset(seed=11)
        rng, out, done = np.random.default_rng(11), [], False
        while not done:
            a = masked_choice(rng, info["action_mask"])
            out.append((a, {k: v.tolist() for k, v in obs.items()}))
            obs, reward, done, _, info = env.step(a)
            out.append(reward)
        return out

    first = trace()
    for seed in (1, 2):  # other episodes warm the caches in between
        env.reset(seed=seed)
    assert trace() == first


def test_the_lower_bound_of_a_goal_without_configurations_is_infinite():
    """Found by the long fuzz profile: a goal no configuration reaches broke the lower bound."""
    from armtable.envs.oracle import Oracle
    from armtable.planners.problem.generator import random_instance
    from armtable.planners.search import move_cost

    instance = random_instance(4, np.random.default_rng(2))
    oracle = Oracle(instance)
    for g in (0, 2, 3):  # empty a goal in the middle and at the end
        oracle.graph.q[g] = oracle.graph.q[g][:0]
    bound = oracle.lower_bound((-1, 0))
    assert np.isinf(bound[[0, 2, 3]]).all()
    home = np.asarray(instance.home)
    assert bound[1] == pytest.approx(move_cost(home, oracle.graph.vertices(1), instance.cell.max_speed).min())


@pytest.mark.parametrize("bad", [[2**70, 1, 2], [0.0, 1, 2], [True, 1, 2]])
def test_a_table_angle_order_of_huge_fractional_or_boolean_entries_is_a_value_error(pool, bad):
    """Found by the long fuzz profile: 2**70 in options['order'] was an OverflowError."""
    from armtable.planners.problem.generator import random_instance

    env = gym.make("armtable/TableAngle-v1", generator=pool, max_goals=8, max_branches=2).unwrapped
    instance = random_instance(3, np.random.default_rng(1))
    with pytest.raises(ValueError, match=r"options\['order'\]: not goal indices"):
        env.reset(seed=0, options={"instance": instance, "order": bad})


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_check_quickest_makes_the_quickest_move_certain_from_the_observation(pool, masked_choice, seed):
    """With ``check_quickest`` the observation alone gives greedy_move's choice, and what it shows
    is v0's exact time wherever it says exact; unchecked bounds are never below the quickest."""
    from armtable.envs.goal_ordering import greedy_move_action

    v0, _ = _pair("GoalOrdering", pool)
    quick = gym.make("armtable/GoalOrdering-v1", generator=pool, max_goals=8, check_quickest=True).unwrapped
    (o0, i0), (o1, i1) = v0.reset(seed=seed), quick.reset(seed=seed)
    rng = np.random.default_rng(seed)
    done = False
    while not done:
        allowed = i1["action_mask"] > 0
        exact = (o1["move_exact"] > 0) & allowed
        assert exact.any()
        np.testing.assert_allclose(o1["move_time"][exact], o0["move_time"][exact], rtol=1e-6)
        quickest = o1["move_time"][exact].min()
        assert np.all(o1["move_time"][allowed & ~exact] >= quickest - 1e-6)
        assert np.isclose(quickest, o0["move_time"][i0["action_mask"] > 0].min(), rtol=1e-6)
        assert greedy_move_action(quick) == greedy_move_action(v0)
        a = masked_choice(rng, i0["action_mask"])  # an action both allow: the same transition
        (o0, r0, done, _, i0), (o1, r1, d1, _, i1) = v0.step(a), quick.step(a)
        assert r0 == pytest.approx(r1) and done == d1


def test_check_quickest_is_only_for_lazy_checks(pool):
    with pytest.raises(ValueError, match="check_quickest"):
        gym.make("armtable/GoalOrdering-v0", generator=pool, max_goals=8, check_quickest=True)
