"""Generated instances: deterministic, reachable, on their faces, home as the paper defines it."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from armtable.planners.cell.collision import configurations_collide
from armtable.planners.cell.kinematics import tcp_pose
from armtable.planners.cell.model import HOME_TCP_POSITION, TOOL_DOWN
from armtable.planners.problem.candidates import goal_candidates, table_angles
from armtable.planners.problem.generator import PAPER_OBJECTS, face_goal_rotation, paper_instance, random_instance
from armtable.planners.problem.instance import FACES


def test_same_seed_same_instance_and_different_seeds_differ():
    a = random_instance(10, np.random.default_rng(7))
    b = random_instance(10, np.random.default_rng(7))
    c = random_instance(10, np.random.default_rng(8))
    assert a.to_dict() == b.to_dict()
    assert a.to_dict()["goals"] != c.to_dict()["goals"]


@pytest.mark.parametrize("name", ["obj1", "obj3"])
def test_paper_objects_are_reachable_balanced_and_on_faces(name):
    inst = paper_instance(name)
    n, _ = PAPER_OBJECTS[name]
    assert inst.n_goals == n
    assert Counter(inst.faces()) == {f: n // 5 for f in FACES}
    cell = inst.cell
    cand = goal_candidates(cell, inst.goal_poses(), table_angles(cell.table.lower, cell.table.upper, np.deg2rad(5)))
    assert cand.valid.any(axis=(1, 2)).all(), "every goal reachable without collision at some angle"
    wp = cell.workpiece_box()
    half, center = 0.5 * np.asarray(wp.size), np.asarray(wp.center)
    for goal in inst.goals:
        p = np.asarray(goal.position) - center
        R = np.asarray(goal.rotation)
        # 10 mm outside its face, inside the face's extent, approaching along the inward normal.
        if goal.face == "top":
            normal, dist = np.array([0, 0, 1.0]), p[2] - half[2]
            assert np.all(np.abs(p[:2]) < half[:2])
        else:
            axis = 0 if "x" in goal.face else 1
            sign = 1.0 if goal.face[0] == "+" else -1.0
            normal = sign * np.eye(3)[axis]
            dist = sign * p[axis] - half[axis]
            assert abs(p[1 - axis]) < half[1 - axis] and abs(p[2]) < half[2]
        assert dist == pytest.approx(0.010)
        np.testing.assert_allclose(R[:, 2], -normal, atol=1e-12)


@pytest.mark.parametrize(
    ("faces", "words"),
    [((), "at least one face"), (("top", "bottom"), "unknown face 'bottom'"), ("top", "not the string 'top'")],
)
def test_bad_faces_are_a_clear_value_error(faces, words):
    # Regression: () gave an instance with no goals, "bottom" a KeyError, "top" a KeyError on 't'.
    with pytest.raises(ValueError, match=words):
        random_instance(3, np.random.default_rng(0), faces=faces)


@pytest.mark.parametrize("face", FACES)
def test_every_single_face_with_spin_gives_the_goals_asked_for(face):
    inst = random_instance(6, np.random.default_rng(3), faces=[face], random_spin=True, free_spin=True)
    assert inst.n_goals == 6 and set(inst.faces()) == {face} and inst.free_spin().all()


def test_home_configuration_is_the_paper_home(obj1):
    cell = obj1.cell
    home = np.asarray(obj1.home)
    assert home[0] == 0.0
    world_tcp = cell.arm.world_from_base @ tcp_pose(cell.arm, home[1:])
    np.testing.assert_allclose(world_tcp[:3, 3], HOME_TCP_POSITION, atol=1e-9)
    np.testing.assert_allclose(world_tcp[:3, :3], TOOL_DOWN, atol=1e-9)
    assert not configurations_collide(cell, home)


def test_random_spin_keeps_approach_axis():
    for face in FACES:
        R0, R1 = face_goal_rotation(face), face_goal_rotation(face, 1.2)
        np.testing.assert_allclose(R0[:, 2], R1[:, 2])
        assert np.dot(R0[:, 0], R1[:, 0]) == pytest.approx(np.cos(1.2))
        np.testing.assert_allclose(R1.T @ R1, np.eye(3), atol=1e-12)
        assert np.linalg.det(R1) == pytest.approx(1.0)


def test_generate_random_count_spreads_n_and_matches_the_library(tmp_path, capsys):
    from armtable.cli import main
    from armtable.planners.problem.instance import load_instance

    argv = ["generate", "random", "--goals", "5", "9", "--count", "3", "--seed", "40", "--out", str(tmp_path)]
    assert main(argv) == 0
    files = sorted(tmp_path.glob("*.json"))
    assert [f.name for f in files] == ["random_n5_s40.json", "random_n7_s41.json", "random_n9_s42.json"]
    again = random_instance(7, np.random.default_rng(41), name="random_n7_s41")
    assert load_instance(files[1]).to_dict() == again.to_dict()
    for bad in (["--goals", "9", "5"], ["--goals", "5", "--count", "0"], ["--goals", "5", "6", "--count", "2",
                                                                         "--name", "x"]):  # fmt: skip
        assert main(["generate", "random", *bad, "--out", str(tmp_path / "bad")]) == 2
    assert not (tmp_path / "bad").exists()
