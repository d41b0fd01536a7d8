"""TableAngle-v0: the default order, a DM replay, slots, failures, seeding."""

from __future__ import annotations

import numpy as np
import pytest

from armtable.envs.generator import ClusteredOrder, FixedInstanceGenerator
from armtable.envs.reward import failure_penalty
from armtable.envs.table_angle import TableAngleEnv
from armtable.planners.problem.instance import Instance
from armtable.planners.search import HOME, move_cost
from armtable.planners.verify import verify_solution


def max_rank(case) -> int:
    return max(int(r.max()) for r in case.graph.branch_rank) + 1


def test_default_order_is_the_solvers_first_order(dm_case):
    env = TableAngleEnv(generator=FixedInstanceGenerator([dm_case.instance]))
    env.reset(seed=0)
    assert env.order.tolist() == dm_case.order  # what Solver.solve() evaluates first
    assert ClusteredOrder()(dm_case.instance).tolist() == dm_case.order


def test_dm_vertices_recover_dm_time(dm_case):
    inst, graph, result = dm_case.instance, dm_case.graph, dm_case.result
    k = max_rank(dm_case)  # every branch gets a slot
    env = TableAngleEnv(generator=FixedInstanceGenerator([inst]), max_branches=k)
    obs, info = env.reset(seed=0)
    assert env.action_space.n == len(env.angles) * k
    rewards, done = [], False
    for goal, vertex in zip(dm_case.order, result.vertices, strict=True):
        assert not done
        action = int(graph.angle_index[goal][vertex]) * k + int(graph.branch_rank[goal][vertex])
        assert env.slot_of(goal, vertex) == action
        assert info["action_mask"][action] == 1, "DM's configuration must be allowed"
        expected_time = move_cost(env.state.configuration, graph.vertices(goal)[vertex], inst.cell.max_speed)
        assert obs["candidate_move_time"][action] == pytest.approx(expected_time, rel=1e-6)
        obs, reward, done, _, info = env.step(action)
        rewards.append(reward)
    assert done and "failure" not in info
    assert sum(rewards) == pytest.approx(-result.working_time, rel=1e-9)
    np.testing.assert_allclose(np.array(info["solution"]["path"]), result.path, atol=1e-12)
    assert info["solution"]["working_time_s"] == pytest.approx(result.working_time, rel=1e-12)
    verdict = verify_solution(Instance.from_dict(info["instance"]), info["solution"])
    assert verdict.valid, verdict.errors


def test_slots_mask_and_lookahead(dm_case):
    env = TableAngleEnv(generator=FixedInstanceGenerator([dm_case.instance]), max_branches=3)
    obs, info = env.reset(seed=0)
    graph, goal = dm_case.graph, dm_case.order[0]
    mask = env.action_masks()
    assert mask.shape == (len(env.angles) * 3,) and mask.any()
    np.testing.assert_array_equal(info["action_mask"], mask.astype(np.int8))
    for action in np.flatnonzero(mask)[:20]:
        angle, branch = divmod(int(action), 3)
        vertex = int(env._slot_vertex[action])
        assert graph.angle_index[goal][vertex] == angle and graph.branch_rank[goal][vertex] == branch
        assert not graph.collides(HOME, np.zeros(1, dtype=int), goal, np.array([vertex]))[0]
        q_next = graph.vertices(dm_case.order[1])
        bound = move_cost(graph.vertices(goal)[vertex], q_next, dm_case.instance.cell.max_speed).min()
        assert obs["candidate_next_time"][action] == pytest.approx(bound, rel=1e-6)
    assert np.all(obs["candidate_move_time"][mask] > 0)
    np.testing.assert_array_equal(obs["next_goal"][: dm_case.instance.n_goals], np.eye(4)[goal])


def test_order_from_options_by_ids(dm_case):
    inst = dm_case.instance
    env = TableAngleEnv(generator=FixedInstanceGenerator([inst]))
    reverse = inst.goal_ids()[::-1]
    obs, _ = env.reset(seed=0, options={"order": reverse})
    assert env.order.tolist() == list(range(inst.n_goals))[::-1]
    np.testing.assert_allclose(obs["order_rank"][: inst.n_goals], (np.arange(4, 0, -1)) / 4)
    with pytest.raises(ValueError, match="permutation"):
        env.reset(options={"order": [0, 0, 1, 2]})


@pytest.mark.parametrize("kind", ["masked_slot", "out_of_range"])
def test_invalid_action_is_penalised_and_terminates(pool, kind):
    env = TableAngleEnv(generator=pool, max_goals=10, max_branches=2)
    seed = 0
    obs, info = env.reset(seed=seed)
    while info["action_mask"].all():  # a start where some slot is not allowed (deterministic search)
        seed += 1
        obs, info = env.reset(seed=seed)
    banned = int(np.flatnonzero(info["action_mask"] == 0)[0]) if kind == "masked_slot" else env.action_space.n
    obs, reward, done, truncated, info = env.step(banned)
    assert done and not truncated and info["failure"] == "invalid_action"
    assert reward == pytest.approx(-failure_penalty(env.state.instance))
    assert "solution" not in info and obs in env.observation_space


def test_reset_seed_makes_episodes_reproducible(pool):
    def run(env: TableAngleEnv, seed: int) -> tuple[list[np.ndarray], list[float]]:
        rng = np.random.default_rng(seed)
        obs, info = env.reset(seed=seed)
        seen, rewards, done = [obs["candidate_move_time"]], [], False
        while not done:
            obs, reward, done, _, info = env.step(int(rng.choice(np.flatnonzero(info["action_mask"]))))
            seen.append(np.concatenate([obs[k] for k in sorted(obs)]))
            rewards.append(reward)
        return seen, rewards

    a, b = (
        TableAngleEnv(generator=pool, max_goals=10, max_branches=2),
        TableAngleEnv(generator=pool, max_goals=10, max_branches=2),
    )
    run(b, 11)
    obs_a, rew_a = run(a, 3)
    obs_b, rew_b = run(b, 3)
    assert rew_a == rew_b
    for x, y in zip(obs_a, obs_b, strict=True):
        np.testing.assert_array_equal(x, y)


def test_no_allowed_first_move_is_a_named_value_error():
    # The first goal's home-nearest 8 branches per angle (free-spin variants) all collide from home.
    from armtable.envs.base import NoFirstMoveError
    from armtable.planners.problem.generator import random_instance

    instance = random_instance(2, np.random.default_rng(0), faces=("+y",), random_spin=True, free_spin=True)
    env = TableAngleEnv(generator=FixedInstanceGenerator([instance]))
    with pytest.raises(NoFirstMoveError, match="no collision-free first move from home") as caught:
        env.reset(seed=0, options={"instance": instance})
    assert isinstance(caught.value, ValueError)  # still the ValueError it always was
    _, info = TableAngleEnv(generator=FixedInstanceGenerator([instance]), max_branches=64).reset(seed=0)
    assert info["action_mask"].any()  # with every branch in the action space there is a first move
