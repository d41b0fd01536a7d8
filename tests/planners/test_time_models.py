"""The time model end to end: accelerations in the instance, methods, verify, trajectories, envs."""

from __future__ import annotations

import copy
import csv
import json

import numpy as np
import pytest

from armtable.cli import main
from armtable.envs.generator import FixedInstanceGenerator
from armtable.envs.goal_ordering import GoalOrderingEnv
from armtable.envs.table_angle import TableAngleEnv
from armtable.planners.cell.model import RAMP_TIME
from armtable.planners.methods import make_options, solve
from armtable.planners.methods.registry import graph_for
from armtable.planners.problem.generator import random_instance
from armtable.planners.problem.instance import Instance, save_instance
from armtable.planners.trajectory import JOINT_NAMES
from armtable.planners.verify import path_working_time, verify_solution


@pytest.fixture(scope="module")
def inst():
    return random_instance(5, np.random.default_rng(7), name="five")


@pytest.fixture(scope="module")
def plans(inst):
    """DM's plan of the instance under each time model (one order, every configuration)."""
    return {m: solve(inst, "dm", make_options("dm", max_orders=2, time_model=m)) for m in ("velocity", "trapezoid")}


def _error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    return err[0]


def test_accelerations_round_trip_default_for_old_files_and_are_checked(inst, tmp_path, capsys):
    cell = inst.cell
    assert cell.max_acceleration.shape == (7,)
    np.testing.assert_allclose(cell.max_acceleration, cell.max_speed / RAMP_TIME)
    data = inst.to_dict()
    data["cell"]["arm"]["max_acceleration"] = [float(x) for x in np.arange(1.0, 7.0)]
    data["cell"]["table"]["max_acceleration"] = 9.5
    back = Instance.from_dict(json.loads(json.dumps(data)))
    np.testing.assert_allclose(back.cell.max_acceleration, [9.5, 1, 2, 3, 4, 5, 6])
    assert Instance.from_dict(back.to_dict()) == back
    old = inst.to_dict()
    del old["cell"]["arm"]["max_acceleration"], old["cell"]["table"]["max_acceleration"]
    assert Instance.from_dict(old) == inst  # a file from before the field: the defaults
    for where, value in (("arm", [1.0, 2.0, -3.0, 4.0, 5.0, 6.0]), ("table", 0.0), ("arm", [1.0] * 5),
                         ("table", float("inf"))):  # fmt: skip
        bad = inst.to_dict()
        bad["cell"][where]["max_acceleration"] = value
        path = tmp_path / "bad.json"
        path.write_text(json.dumps(bad).replace("Infinity", "1e999"))
        out = tmp_path / "s.json"
        assert main(["solve", str(path), "--method", "gm", "--out", str(out)]) == 2
        line = _error_line(capsys)
        assert str(path) in line and f"cell.{where}.max_acceleration" in line
        assert not out.exists()


def test_every_method_takes_the_time_model_and_a_graph_serves_one_model(inst):
    for method in ("gm", "dm", "rs_dm1", "joint", "robotsp", "gtsp"):
        options = make_options(method, time_model="trapezoid")
        assert options.time_model == "trapezoid"
        with pytest.raises(ValueError, match="time_model"):
            make_options(method, time_model="jerk")
    velocity_graph = graph_for(inst, make_options("dm"))
    assert velocity_graph.time_model == "velocity"
    assert graph_for(inst, make_options("dm", time_model="trapezoid")).time_model == "trapezoid"
    for method in ("dm", "joint", "gtsp", "robotsp"):
        with pytest.raises(ValueError, match="trapezoid"):
            solve(inst, method, make_options(method, time_model="trapezoid", time_limit=5.0)
                  if method != "robotsp" else make_options(method, time_model="trapezoid"), graph=velocity_graph)


def test_plans_minimise_their_own_model_and_verify_recomputes_t_under_it(inst, plans):
    fast, slow = plans["velocity"], plans["trapezoid"]
    assert fast.settings["time_model"] == "velocity" and slow.settings["time_model"] == "trapezoid"
    assert slow.working_time == pytest.approx(path_working_time(inst, slow.path, "trapezoid"), rel=1e-12)
    # Each plan is at least as good as the other under its own model (same orders searched, DM exact).
    assert slow.working_time <= path_working_time(inst, fast.path, "trapezoid") + 1e-9
    assert fast.working_time <= path_working_time(inst, slow.path, "velocity") + 1e-9
    assert slow.working_time > fast.working_time  # accelerations only cost
    data = slow.to_dict()
    verdict = verify_solution(inst, data, check_collisions=False)
    assert verdict.valid and verdict.working_time == pytest.approx(slow.working_time, rel=1e-12)
    lie = copy.deepcopy(data)  # the velocity T under the trapezoid label
    lie["working_time_s"] = path_working_time(inst, slow.path, "velocity")
    verdict = verify_solution(inst, lie, check_collisions=False)
    assert not verdict.valid and any("working_time_s" in e and "trapezoid" in e for e in verdict.errors)
    unlabelled = copy.deepcopy(data)  # no time_model: read as the velocity model (files before the field)
    del unlabelled["settings"]["time_model"]
    assert not verify_solution(inst, unlabelled, check_collisions=False).valid
    unlabelled["working_time_s"] = path_working_time(inst, slow.path, "velocity")
    assert verify_solution(inst, unlabelled, check_collisions=False).valid
    unknown = copy.deepcopy(data)
    unknown["settings"]["time_model"] = "jerk"
    assert any("settings.time_model" in e for e in verify_solution(inst, unknown, check_collisions=False).errors)


def _read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def test_trajectory_stays_within_limits_and_meets_each_goal_on_time(inst, plans, tmp_path, capsys):
    save_instance(inst, tmp_path / "i.json")
    sol = plans["trapezoid"].to_dict()
    (tmp_path / "s.json").write_text(json.dumps(sol))
    out, period = tmp_path / "traj.csv", 0.004
    assert main(["trajectory", str(tmp_path / "i.json"), str(tmp_path / "s.json"), "--period", str(period),
                 "--out", str(out)]) == 0  # fmt: skip
    header, rows = _read_csv(out)
    assert header == ["time_s", *(f"{j}_{k}" for j in JOINT_NAMES for k in ("pos", "vel"))]
    t, q, dq = rows[:, 0], rows[:, 1::2], rows[:, 2::2]
    cell, path = inst.cell, np.array(sol["path"])
    assert t[0] == 0.0 and np.all(np.diff(t) > 0) and np.all(np.diff(t) <= period + 1e-12)
    assert t[-1] == pytest.approx(sol["working_time_s"], rel=1e-12)
    np.testing.assert_allclose(q[0], path[0], atol=1e-12)  # home to home, at rest
    np.testing.assert_allclose(q[-1], path[-1], atol=1e-12)
    assert np.abs(dq[[0, -1]]).max() < 1e-9
    # At each goal's arrival time (a row of its own), the goal's configuration, at rest.
    arrival = np.concatenate([[0.0], np.cumsum(
        [path_working_time(inst, path[r : r + 2], "trapezoid") for r in range(len(path) - 1)])])  # fmt: skip
    for r in sol["at_goal"]:
        k = int(np.argmin(np.abs(t - arrival[r])))
        assert t[k] == pytest.approx(arrival[r], abs=1e-12)
        np.testing.assert_allclose(q[k], path[r], atol=1e-12)
        assert np.abs(dq[k]).max() < 1e-9
    # Within the limits: the stated velocities, and finite differences of positions and velocities.
    h = np.diff(t)[:, None]
    assert np.all(np.abs(dq) <= cell.max_speed * (1 + 1e-9))
    assert np.all(np.abs(np.diff(q, axis=0)) / h <= cell.max_speed * (1 + 1e-6))
    assert np.all(np.abs(np.diff(dq, axis=0)) / h <= cell.max_acceleration * (1 + 1e-6))


def test_trajectory_bad_input_exits_2_and_writes_nothing(inst, plans, tmp_path, capsys):
    save_instance(inst, tmp_path / "i.json")
    sol = plans["trapezoid"].to_dict()
    (tmp_path / "s.json").write_text(json.dumps(sol))
    out = tmp_path / "traj.csv"
    for period in ("0", "-0.004", "nan"):
        assert main(["trajectory", str(tmp_path / "i.json"), str(tmp_path / "s.json"), "--period", period,
                     "--out", str(out)]) == 2  # fmt: skip
        assert "--period" in _error_line(capsys)
    wrong = dict(sol, working_time_s=sol["working_time_s"] + 0.1)
    (tmp_path / "w.json").write_text(json.dumps(wrong))
    assert main(["trajectory", str(tmp_path / "i.json"), str(tmp_path / "w.json"), "--out", str(out)]) == 2
    assert "w.json" in _error_line(capsys)
    other = random_instance(5, np.random.default_rng(8), name="other")
    save_instance(other, tmp_path / "o.json")
    assert main(["trajectory", str(tmp_path / "o.json"), str(tmp_path / "s.json"), "--out", str(out)]) == 2
    assert "s.json" in _error_line(capsys)
    assert not out.exists()


@pytest.mark.parametrize("env_class", [GoalOrderingEnv, TableAngleEnv])
def test_trapezoid_env_returns_minus_the_verified_t_under_that_model(inst, env_class):
    env = env_class(generator=FixedInstanceGenerator([inst]), time_model="trapezoid")
    _, info = env.reset(seed=0, options={"instance": inst})
    total, done = 0.0, False
    while not done:
        action = int(np.flatnonzero(info["action_mask"])[0])
        _, reward, done, _, info = env.step(action)
        total += reward
    assert "failure" not in info
    solution = info["solution"]
    assert solution["settings"]["time_model"] == "trapezoid"
    verdict = verify_solution(inst, solution, check_collisions=False)
    assert verdict.valid
    assert total == pytest.approx(-verdict.working_time, rel=1e-9)
    assert verdict.working_time > path_working_time(inst, np.array(solution["path"]), "velocity")
    velocity = env_class(generator=FixedInstanceGenerator([inst]))
    assert velocity.bounds.time < env.bounds.time  # the longest move takes longer with accelerations


def test_solve_records_the_cli_model_and_a_velocity_trajectory_says_its_accelerations_are_infinite(
    inst, tmp_path, capsys
):
    save_instance(inst, tmp_path / "i.json")
    for model in ("trapezoid", "velocity"):
        out = tmp_path / f"{model}.json"
        assert main(["solve", str(tmp_path / "i.json"), "--method", "gm", "--max-orders", "1", "--quiet",
                     "--no-bound", "--time-model", model, "--out", str(out)]) == 0  # fmt: skip
        sol = json.loads(out.read_text())
        assert sol["settings"]["time_model"] == model
        path = np.array(sol["path"])
        assert sol["working_time_s"] == pytest.approx(path_working_time(inst, path, model), rel=1e-12)
    capsys.readouterr()
    csv_path = tmp_path / "v.csv"
    assert main(["trajectory", str(tmp_path / "i.json"), str(tmp_path / "velocity.json"), "--period", "0.01",
                 "--out", str(csv_path)]) == 0  # fmt: skip
    assert "infinite accelerations" in capsys.readouterr().err
    _, rows = _read_csv(csv_path)
    t, q, dq = rows[:, 0], rows[:, 1::2], rows[:, 2::2]
    durations = [path_working_time(inst, path[r : r + 2], "velocity") for r in range(len(path) - 1)]
    arrival = np.concatenate([[0.0], np.cumsum(durations)])
    for r in range(len(path)):
        k = int(np.argmin(np.abs(t - arrival[r])))
        np.testing.assert_allclose(q[k], path[r], atol=1e-12)
    assert np.all(np.abs(dq) <= inst.cell.max_speed * (1 + 1e-9))  # constant speed, within the speed limits


def test_a_suite_sets_the_time_model_and_the_velocity_default_keeps_run_ids():
    from armtable.experiments.plan import plan_runs
    from armtable.experiments.suite import parse_suite
    from armtable.planners.fileio import InputError

    def suite(entry):
        return parse_suite({"name": "t", "instances": ["obj1"], "methods": [entry]}, "t.yaml")

    plain, same = plan_runs(suite("dm"))[0], plan_runs(suite({"method": "dm", "time_model": "velocity"}))[0]
    assert plain.run_id == same.run_id and "time_model" not in plain.settings  # a default is not a setting
    trap = plan_runs(suite({"method": "dm", "time_model": "trapezoid"}))[0]
    assert trap.run_id != plain.run_id and trap.method_options().time_model == "trapezoid"
    with pytest.raises(InputError, match="time_model"):
        suite({"method": "joint", "time_model": "jerk"})


@pytest.mark.parametrize("time_model", ["velocity", "trapezoid"])
def test_pairwise_move_time_is_move_time_bit_for_bit(time_model):
    from armtable.planners.cell.timing import move_time, pairwise_move_time

    rng = np.random.default_rng(4)
    for _ in range(25):
        a = rng.uniform(-4, 4, (int(rng.integers(1, 40)), 7))
        b = rng.uniform(-4, 4, (int(rng.integers(1, 40)), 7))
        b[: min(3, len(b))] = a[0]  # zero-length moves too
        speed, accel = rng.uniform(0.5, 7, 7), rng.uniform(1, 30, 7)
        expected = move_time(a[:, None] - b[None], speed, accel, time_model)
        assert np.array_equal(pairwise_move_time(a, b, speed, accel, time_model), expected)
