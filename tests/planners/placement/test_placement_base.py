"""Moving the arm base: the moved cell's IK, FK and boxes follow the new pose; the checks are sound."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from armtable.planners.cell.collision import CellBoxes, configurations_collide
from armtable.planners.cell.kinematics import tcp_pose
from armtable.planners.placement import (
    PENALTY_S,
    BasePose,
    PlacementError,
    base_in_table,
    base_pose,
    infeasible_objective,
    move_base,
    region_problem,
    unreachable_goals,
)
from armtable.planners.problem.candidates import goal_candidates, table_angles
from armtable.planners.problem.instance import Instance


def _world_from_base(pose: BasePose, height: float) -> np.ndarray:
    """The base transform written out by hand (not through ArmModel.world_from_base)."""
    c, s = np.cos(pose.yaw), np.sin(pose.yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = [pose.x, pose.y, height]
    return T


def _world_goals(instance: Instance, theta0: np.ndarray) -> np.ndarray:
    """``(N, A, 4, 4)`` goal poses in the world at table angles ``theta0``, by hand."""
    table = instance.cell.table
    out = []
    for t in theta0:
        W = np.eye(4)
        W[:3, :3] = [[np.cos(t), -np.sin(t), 0.0], [np.sin(t), np.cos(t), 0.0], [0.0, 0.0, 1.0]]
        W[:3, 3] = W[:3, :3] @ np.asarray(table.object_origin) + [0.0, 0.0, table.top_height]
        out.append(W @ instance.goal_poses())
    return np.stack(out, axis=1)


poses = st.builds(BasePose, st.floats(-0.75, -0.35), st.floats(-0.3, 0.3), st.floats(-0.6, 0.6))


@settings(max_examples=12)
@given(pose=poses)
def test_ik_of_the_moved_cell_reaches_the_goals_under_fk(obj1, pose):
    """Every valid candidate of the moved instance puts the TCP on its goal (FK through a hand-built base)."""
    try:
        moved = move_base(obj1, pose)
    except PlacementError:
        return
    angles = table_angles(-np.pi, np.pi, np.deg2rad(30.0))
    cand = goal_candidates(moved.cell, moved.goal_poses(), angles)
    goals = _world_goals(moved, angles)  # (N, A, 4, 4)
    n, a, s = np.nonzero(cand.valid)
    assert len(n) > 0
    q = cand.q[n, a, s]
    world_tcp = _world_from_base(pose, obj1.cell.arm.base_position[2]) @ tcp_pose(moved.cell.arm, q[:, 1:])
    np.testing.assert_allclose(world_tcp, goals[n, a], atol=1e-7)
    np.testing.assert_allclose(q[:, 0], angles[a])
    # The collision boxes are posed from the same base.
    np.testing.assert_allclose(CellBoxes.of(moved.cell).world_from_base, _world_from_base(pose, 0.3), atol=1e-12)


@settings(max_examples=10)
@given(pose=poses)
def test_the_home_follows_the_base(obj1, pose):
    """joints: the same home joints; tcp: the same home TCP world pose, from IK at the new base."""
    height = obj1.cell.arm.base_position[2]
    old_tcp = obj1.cell.arm.world_from_base @ tcp_pose(obj1.cell.arm, np.asarray(obj1.home[1:]))
    try:
        moved = move_base(obj1, pose, home="tcp")
    except PlacementError:
        pass
    else:
        new_tcp = _world_from_base(pose, height) @ tcp_pose(moved.cell.arm, np.asarray(moved.home[1:]))
        np.testing.assert_allclose(new_tcp, old_tcp, atol=1e-7)
        assert moved.home[0] == obj1.home[0]
        assert not configurations_collide(moved.cell, np.asarray(moved.home))
    try:
        same = move_base(obj1, pose, home="joints")
    except PlacementError:  # only where the old home joints collide at the new base
        R = tuple(map(tuple, _world_from_base(pose, height)[:3, :3]))
        arm = replace(obj1.cell.arm, base_position=(pose.x, pose.y, height), base_rotation=R)
        assert configurations_collide(replace(obj1.cell, arm=arm), np.asarray(obj1.home))
    else:
        assert same.home == obj1.home
    assert move_base(obj1, base_pose(obj1.cell), home="tcp").home == pytest.approx(obj1.home, abs=1e-9)


def test_a_yawed_base_round_trips_through_json(obj1):
    moved = move_base(obj1, BasePose(-0.5, 0.1, 0.4))
    again = Instance.from_dict(moved.to_dict())
    np.testing.assert_allclose(again.cell.arm.world_from_base, moved.cell.arm.world_from_base, atol=1e-12)
    assert base_pose(again.cell) == pytest.approx(BasePose(-0.5, 0.1, 0.4))
    assert again.home == moved.home and again.goals == moved.goals


def test_a_base_in_the_table_has_no_collision_free_configuration(obj1, rng):
    """Brute force: random configurations at a base flagged in the table all collide; one outside does not."""
    cell = move_base(obj1, BasePose(-0.5, 0.0, 0.0)).cell
    flagged = replace(cell, arm=replace(cell.arm, base_position=(-0.2, 0.1, 0.3)))
    assert base_in_table(flagged) and not base_in_table(cell)
    q = rng.uniform(flagged.lower, flagged.upper, size=(2000, 7))
    assert configurations_collide(flagged, q).all()
    assert not configurations_collide(cell, q).all()


def test_unreachable_goals_match_the_candidates_and_the_penalty_orders_them(obj1):
    far = move_base(obj1, BasePose(-0.8, 0.3, 0.0))
    missing = unreachable_goals(far)
    angles = table_angles(far.cell.table.lower, far.cell.table.upper, np.deg2rad(5.0))
    counts = goal_candidates(far.cell, far.goal_poses(), angles).counts_per_goal()
    assert missing.any() and np.array_equal(missing, counts == 0)
    assert not unreachable_goals(obj1).any()
    n = obj1.n_goals
    values = [infeasible_objective(n, k) for k in range(n + 1)] + [infeasible_objective(n, 0, blocked=True)]
    assert values[0] >= PENALTY_S and all(a < b for a, b in itertools.pairwise(values))


def test_region_problem_names_a_region_out_of_reach_and_one_in_the_table(obj1):
    assert region_problem(obj1, (-0.8, -0.3), (-0.3, 0.3)) is None
    far = region_problem(obj1, (-3.0, -2.5), (0.0, 1.0))
    assert far is not None and "reach" in far
    table = region_problem(obj1, (-0.1, 0.1), (-0.1, 0.1))
    assert table is not None and "table" in table
    # Sound: a region it passes may still be infeasible, but one it rejects has no feasible base at all.
    for x in np.linspace(-3.0, -2.5, 3):
        assert unreachable_goals(move_base(obj1, BasePose(float(x), 0.5, 0.0))).all()
