"""greedy_move: GM's rule over goals and configurations, checked by brute force, in the env, the CLI and suites."""

from __future__ import annotations

import csv

import gymnasium as gym
import numpy as np
import pytest

import armtable.envs  # noqa: F401 - registers the env ids
from armtable.agents.baselines import BASELINES, GreedyMoveOrder
from armtable.agents.evaluate import evaluate, solve_with
from armtable.agents.policies import resolve_planner
from armtable.cli import main
from armtable.envs.generator import FixedInstanceGenerator
from armtable.envs.goal_ordering import greedy_move_action
from armtable.planners.cell.moves import moves_collide_in_mode
from armtable.planners.methods.paper import Solver, SolverOptions
from armtable.planners.problem.instance import Instance, save_instance
from armtable.planners.search import build_graph, greedy_move, move_cost
from armtable.planners.verify import path_working_time, verify_solution


@pytest.fixture(scope="module")
def instance(small_instances) -> Instance:
    """The 6-goal held-out object."""
    assert small_instances[0].n_goals == 6
    return small_instances[0]


def _brute_force_steps(instance: Instance, order: list[int], collision: str = "certified"):
    """Along ``order``: at each step, the (time, goal, configuration) of the quickest collision-free move.

    Every candidate configuration of every unvisited goal is checked directly (no graph cache,
    no ranking, no batches); the last goal's configuration must also have a free move home.
    Ties: the lowest goal, then the first configuration.
    """
    graph = build_graph(instance, collision=collision)
    cell, speed, home = instance.cell, instance.cell.max_speed, np.asarray(instance.home, dtype=float)
    q, todo, steps = home, set(range(instance.n_goals)), []
    for chosen in order:
        best: tuple[float, int, np.ndarray] | None = None
        for g in sorted(todo):
            cand = graph.vertices(g)
            free = ~moves_collide_in_mode(cell, np.tile(q, (len(cand), 1)), cand, collision=collision)
            if len(todo) == 1:
                free &= ~moves_collide_in_mode(cell, cand, np.tile(home, (len(cand), 1)), collision=collision)
            if free.any():
                t = move_cost(q, cand[free], speed)
                k = int(np.argmin(t))
                if best is None or t[k] < best[0]:
                    best = (float(t[k]), g, cand[free][k])
        steps.append(best)
        if best is None:
            break
        q = best[2]
        todo.discard(chosen)
    return steps, float(move_cost(q, home, speed))


def test_every_step_is_the_brute_force_quickest_collision_free_move(instance):
    plan = GreedyMoveOrder().plan(instance)
    assert sorted(plan.order) == list(range(instance.n_goals)) and plan.path.shape == (instance.n_goals + 2, 7)
    steps, home_move = _brute_force_steps(instance, plan.order)
    for s, (goal, step) in enumerate(zip(plan.order, steps, strict=True)):
        assert step is not None, f"step {s}: brute force finds no collision-free move"
        t, best_goal, best_q = step
        assert goal == best_goal, f"step {s}"
        np.testing.assert_array_equal(plan.path[s + 1], best_q)
        assert move_cost(plan.path[s], plan.path[s + 1], instance.cell.max_speed) == t
    total = sum(t for t, _, _ in steps) + home_move
    assert path_working_time(instance, plan.path) == pytest.approx(total, rel=1e-12)


def test_its_solution_verifies_and_dm_on_its_order_is_never_worse(instance):
    own = solve_with(GreedyMoveOrder(), instance)  # default placement: its own path
    assert own.settings["placement"] == "agent" and own.method == "greedy_move/greedy/agent"
    data = own.to_dict()
    assert verify_solution(instance, data).valid  # python-fcl collisions included
    # gm and dm place orders on the same graph: every table angle at 5 degrees, every IK branch.
    dm_graph = Solver(instance, SolverOptions(method="dm")).graph
    graph = build_graph(instance)
    np.testing.assert_array_equal(dm_graph.candidates.angles, graph.candidates.angles)
    assert all(np.array_equal(a, b) for a, b in zip(dm_graph.q, graph.q, strict=True))
    assert (dm_graph.collision, dm_graph.margin, dm_graph.spin_step) == (graph.collision, graph.margin, graph.spin_step)
    gm = solve_with(GreedyMoveOrder(), instance, placement="gm")
    dm = solve_with(GreedyMoveOrder(), instance, placement="dm")
    assert gm.order == dm.order == own.order
    # GM on its order takes the same steps (GM's rule, goal by goal); DM is exact for the order.
    np.testing.assert_array_equal(gm.path, own.path)
    assert dm.working_time <= own.working_time + 1e-9
    assert verify_solution(instance, dm.to_dict()).valid


@pytest.mark.parametrize(("version", "collision"), [("v0", "certified"), ("v0", "sampled"), ("v1", "certified")])
def test_playing_greedy_move_in_the_env_gives_the_baselines_order_and_t(instance, version, collision):
    env = gym.make(f"armtable/GoalOrdering-{version}", reward="greedy", collision=collision,
                   generator=FixedInstanceGenerator([instance]))  # fmt: skip
    obs, info = env.reset(seed=0, options={"instance": instance})
    done, ret = False, 0.0
    while not done:
        action = greedy_move_action(env)
        if version == "v0":  # the observation's float32 move times give the same choice here
            assert action == int(np.argmax(np.where(info["action_mask"], -obs["move_time"], -np.inf)))
        obs, reward, done, truncated, info = env.step(action)
        ret += reward
        assert not truncated
    assert "failure" not in info
    plan = GreedyMoveOrder(collision=collision).plan(instance)
    ids = instance.goal_ids()
    assert [ids.index(g) for g in info["solution"]["order"]] == plan.order
    np.testing.assert_array_equal(np.asarray(info["solution"]["path"]), plan.path)
    assert -ret == pytest.approx(path_working_time(instance, plan.path), rel=1e-12)
    assert info["working_time"] == pytest.approx(-ret, rel=1e-12)
    with pytest.raises(ValueError, match="no allowed action"):
        greedy_move_action(env)


def test_greedy_move_ties_go_to_the_lowest_goal_index(instance):
    """Two copies of one goal: the same move times to both; the first copy is taken first."""
    data = instance.to_dict()
    goals = data["goals"]
    twin = {**goals[0], "id": f"{goals[0]['id']}_twin"}
    data["goals"] = [goals[0], twin, *goals[1:]]
    twins = Instance.from_dict(data, "twins")
    order, result = greedy_move(build_graph(twins))
    assert result.path is not None and order.index(0) < order.index(1)
    assert abs(order.index(0) - order.index(1)) == 1  # the twin is zero seconds away: next


def test_a_dead_end_is_an_infeasible_result_not_a_crash(instance, tmp_path, monkeypatch):
    first_order, first = greedy_move(build_graph(instance))
    g0, v0 = first_order[0], first.vertices[0]

    def stuck_graph(inst, *args, **kwargs):
        graph = build_graph(inst, *args, **kwargs)
        for g in range(inst.n_goals):  # every move out of the first configuration collides
            if g != g0:
                graph.state(g0, g)[v0, :] = 2
        return graph

    order, result = greedy_move(stuck_graph(instance))
    assert order == [g0] and result.path is None and result.failed_stage == 2
    monkeypatch.setattr("armtable.agents.baselines.build_graph", stuck_graph)
    plan = GreedyMoveOrder().plan(instance)
    assert plan.path is None and plan.stats["failure"].startswith("greedy_move: dead end after 1 of 6 goals")
    for placement in ("agent", "gm", "dm"):
        solution = solve_with(GreedyMoveOrder(), instance, placement=placement)
        assert not solution.feasible and solution.stats["failure"] == plan.stats["failure"]
    rows = evaluate([GreedyMoveOrder()], [instance], tmp_path / "r.csv", placements=("dm",), bound=False,
                    progress=lambda msg: None)  # fmt: skip
    assert [r.placement for r in rows] == ["agent", "dm"]
    assert all(not r.feasible and r.error.startswith("greedy_move: dead end") for r in rows)


def test_greedy_move_is_known_by_name_and_in_suites(instance, tmp_path):
    from armtable.experiments.plan import plan_runs
    from armtable.experiments.suite import parse_suite
    from armtable.experiments.worker import execute_run
    from armtable.planners.fileio import InputError

    assert isinstance(resolve_planner("greedy_move"), GreedyMoveOrder) and BASELINES["greedy_move"] is GreedyMoveOrder
    path = tmp_path / "small.json"
    save_instance(instance, path)

    def suite(*methods):
        return parse_suite({"instances": [str(path)], "methods": list(methods)}, str(tmp_path / "s.yaml"))

    s = suite({"agent": "greedy_move"}, {"agent": "greedy_move", "label": "gmv_dm", "placement": "dm"},
              {"agent": "greedy_move", "label": "gmv_2opt_gm", "placement": "gm", "improve": "2opt"})  # fmt: skip
    assert [m.label for m in s.methods] == ["greedy_move", "gmv_dm", "gmv_2opt_gm"]
    records = [execute_run(spec).record for spec in plan_runs(s)]
    assert [r.status for r in records] == ["ok"] * 3 and all(r.valid for r in records)
    own, dm, _ = records
    assert dm.working_time_s <= own.working_time_s + 1e-9
    for bad, field in [({"agent": "greedy_move", "improve": "2opt"}, "improve"),
                       ({"agent": "greedy_move", "placement": "fast"}, "placement")]:  # fmt: skip
        with pytest.raises(InputError, match=field):
            suite(bad)


def test_evaluate_command_writes_its_own_path_and_each_placement(instance, tmp_path, capsys):
    path = tmp_path / "small.json"
    save_instance(instance, path)
    out = tmp_path / "x.csv"
    code = main(["evaluate", "greedy_move", "--instances", str(path), "--placement", "gm", "dm", "--no-bound",
                 "--out", str(out)])  # fmt: skip
    assert code == 0
    rows = list(csv.DictReader(out.open()))
    assert [(r["planner"], r["placement"]) for r in rows] == [("greedy_move", p) for p in ("agent", "gm", "dm")]
    assert all(r["verified"] == "True" and (out.parent / r["solution"]).is_file() for r in rows)
    t = {r["placement"]: float(r["working_time_s"]) for r in rows}
    assert t["gm"] == pytest.approx(t["agent"], rel=1e-12) and t["dm"] <= t["agent"] + 1e-9


def test_greedy_move_needs_no_torch():
    import subprocess
    import sys

    code = "import sys, armtable.agents.baselines; sys.exit('torch' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0
