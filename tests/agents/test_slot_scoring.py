"""The TableAngle slot policy and its DM teacher: shared slot scores, a GM prior, DM's placement replayed."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from policy_probe import policy_logits

import armtable.envs  # noqa: F401
from armtable.agents.slot_scoring import SlotScoringPolicy
from armtable.envs.generator import FixedInstanceGenerator
from armtable.envs.table_angle import dm_action
from armtable.planners.problem.generator import random_instance
from armtable.planners.search import dijkstra_search, greedy_search
from armtable.planners.verify import verify_solution


def _env(instance, max_goals: int, version: str = "v0") -> gym.Env:
    return gym.make(f"armtable/TableAngle-{version}", generator=FixedInstanceGenerator([instance]), max_goals=max_goals)


def _policy(env: gym.Env, seed: int = 0) -> SlotScoringPolicy:
    torch.manual_seed(seed)
    return SlotScoringPolicy(env.observation_space, env.action_space, lambda _: 1e-3, hidden=16)


@pytest.fixture(scope="module")
def instance():
    return random_instance(6, np.random.default_rng(11))


def _play(env: gym.Env, act) -> dict:
    obs, info = env.reset(seed=0)
    done = False
    while not done:
        obs, _, done, truncated, info = env.step(int(act(obs, env)))
        done = done or truncated
    return info


def test_dm_teacher_replays_dm_placement_of_the_order(instance):
    """An episode played by dm_action is DM's exact placement of the env's order: same T, and it verifies."""
    env = _env(instance, 6)
    info = _play(env, lambda obs, e: dm_action(e))
    base = env.unwrapped
    graph, order = base.oracle.graph, base.order.tolist()
    dm = dijkstra_search(graph, order, [graph.select(g) for g in order])
    gm = greedy_search(graph, order, [graph.select(g) for g in order])
    assert "solution" in info, info.get("failure")
    assert info["solution"]["working_time_s"] == pytest.approx(dm.working_time, abs=1e-9)
    assert dm.working_time <= gm.working_time + 1e-9
    assert verify_solution(instance, info["solution"], check_collisions=False).valid


def test_untrained_policy_is_gm_rule_and_its_weights_do_not_depend_on_the_padded_size(instance):
    """The score's last layer starts at 0: the argmax slot is the quickest allowed move (GM's step);
    weights built for M = 6 load strictly into M = 11 and score the slots the same."""
    small, large = _env(instance, 6), _env(instance, 11)
    a, b = _policy(small), _policy(large, seed=1)
    b.load_state_dict(a.state_dict())
    obs_a, _ = small.reset(seed=0)
    obs_b, _ = large.reset(seed=0)
    mask = small.unwrapped.action_masks()
    la, lb = policy_logits(a, obs_a, mask), policy_logits(b, obs_b, large.unwrapped.action_masks())
    np.testing.assert_allclose(la, lb, rtol=1e-4, atol=1e-4)
    times = np.where(mask, obs_a["candidate_move_time"], np.inf)
    assert np.argmax(la) == np.argmin(times)
    assert np.all(la[~mask] < -1e7)


def test_cloning_dm_beats_random_and_gm_rule_on_a_tiny_fixed_set():
    """A few epochs of behaviour cloning of dm_action on two tiny objects: the clone agrees with the teacher more
    often than the untrained policy (GM's rule), and its deterministic T on them is no worse than GM's rule and
    below a random policy's."""
    from armtable.agents.imitation import collect_demonstrations, pretrain

    instances = [random_instance(6, np.random.default_rng(s)) for s in (21, 22)]
    env = gym.make("armtable/TableAngle-v0", generator=FixedInstanceGenerator(instances), max_goals=6)
    demo = collect_demonstrations(env, dm_action, 8, seed=0)
    policy = _policy(env)

    def agreement() -> float:
        rows = ({k: v[i] for k, v in demo.obs.items()} for i in range(len(demo)))
        hits = [int(np.argmax(policy_logits(policy, obs, demo.masks[i]))) == demo.actions[i]
                for i, obs in enumerate(rows)]
        return float(np.mean(hits))

    before = agreement()
    assert before < 1.0  # DM's placement is not GM's rule here: there is something to learn
    pretrain(policy, demo, epochs=40, lr=3e-3, batch_size=32, seed=0)
    assert agreement() > before

    def mean_time(act) -> float:
        times = []
        for instance in instances:
            obs, info = env.reset(options={"instance": instance})
            done = False
            while not done:
                obs, _, done, truncated, info = env.step(int(act(obs, env)))
                done = done or truncated
            times.append(info["solution"]["working_time_s"] if "solution" in info else 100.0)
        return float(np.mean(times))

    def clone(obs, e):
        mask = e.unwrapped.action_masks()
        return int(np.argmax(policy_logits(policy, obs, mask)))

    def gm_rule(obs, e):
        mask = e.unwrapped.action_masks()
        return int(np.argmin(np.where(mask, obs["candidate_move_time"], np.inf)))

    rng = np.random.default_rng(0)

    def random_policy(obs, e):
        return int(rng.choice(np.flatnonzero(e.unwrapped.action_masks())))

    dm = mean_time(lambda obs, e: dm_action(e))
    learned = mean_time(clone)
    assert learned <= mean_time(gm_rule) + 1e-9
    assert learned < np.mean([mean_time(random_policy) for _ in range(3)])
    assert dm <= learned + 1e-9
