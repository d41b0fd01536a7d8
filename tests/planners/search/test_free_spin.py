"""Free-spin goals: more redundancy, never a worse DM, verified with the approach axis only."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from armtable.planners.cell.kinematics import tcp_pose
from armtable.planners.fileio import InputError
from armtable.planners.methods.paper import Solver, SolverOptions
from armtable.planners.problem.candidates import goal_candidates, table_angles
from armtable.planners.problem.generator import random_instance
from armtable.planners.problem.instance import Instance
from armtable.planners.search import SearchGraph, dijkstra_search
from armtable.planners.verify import verify_solution


@pytest.fixture(scope="module")
def pair():
    fixed = random_instance(4, np.random.default_rng(17), faces=("top", "top", "+x", "-y"))
    free = replace(fixed, goals=tuple(replace(g, free_spin=True) for g in fixed.goals))
    return fixed, free


def graphs(fixed, free, step_deg=30.0):
    cell = fixed.cell
    cand = goal_candidates(
        cell, fixed.goal_poses(), table_angles(cell.table.lower, cell.table.upper, np.deg2rad(step_deg))
    )
    home = np.asarray(fixed.home)
    return SearchGraph(cell, home, cand), SearchGraph(cell, home, cand, free.free_spin(), np.deg2rad(90.0))


def test_spin_variants_keep_the_approach_axis_and_add_vertices(pair):
    fixed, free = pair
    g_fixed, g_free = graphs(fixed, free)
    cell = fixed.cell
    for goal in range(fixed.n_goals):
        assert len(g_free.q[goal]) > len(g_fixed.q[goal])
        q = g_free.q[goal]
        world_tcp = cell.arm.world_from_base @ tcp_pose(cell.arm, q[:, 1:])
        world_goal = cell.table.world_from_object(q[:, 0]) @ fixed.goal_poses()[goal]
        np.testing.assert_allclose(world_tcp[:, :3, 3], world_goal[:, :3, 3], atol=1e-9)
        np.testing.assert_allclose(world_tcp[:, :3, 2], world_goal[:, :3, 2], atol=1e-9)
        assert np.all(q[:, 6] >= cell.arm.lower[5] - 1e-12) and np.all(q[:, 6] <= cell.arm.upper[5] + 1e-12)


def test_free_spin_dm_never_worse_and_verifies(pair):
    fixed, free = pair
    g_fixed, g_free = graphs(fixed, free)
    order = list(range(fixed.n_goals))
    t_fixed = dijkstra_search(g_fixed, order, [g_fixed.select(i) for i in order]).working_time
    t_free = dijkstra_search(g_free, order, [g_free.select(i) for i in order]).working_time
    assert t_free <= t_fixed + 1e-12
    sol = Solver(free, SolverOptions(method="gm", max_orders=1)).solve()
    assert verify_solution(free, sol.to_dict()).valid


def test_verify_accepts_a_turned_tool_only_on_free_spin_goals(pair):
    fixed, free = pair
    data = Solver(fixed, SolverOptions(method="gm", max_orders=1)).solve().to_dict()
    row = data["path"][1]
    row[6] += np.pi / 2 if row[6] < 0 else -np.pi / 2  # turn the tool about its axis
    data["working_time_s"] = verify_solution(fixed, data, check_collisions=False).working_time
    on_fixed = verify_solution(fixed, data, check_collisions=False)
    on_free = verify_solution(free, data, check_collisions=False)
    assert any("TCP off the goal" in e for e in on_fixed.errors)
    assert on_free.valid, on_free.errors


def test_free_spin_round_trip_and_bad_value(pair):
    _, free = pair
    data = json.loads(json.dumps(free.to_dict()))
    assert all(g["free_spin"] is True for g in data["goals"])
    assert Instance.from_dict(data) == free
    data["goals"][0]["free_spin"] = "yes"
    with pytest.raises(InputError, match=r"goals\[0\]\.free_spin"):
        Instance.from_dict(data)
