"""The verifier: a tampered plan (TCP off, T wrong, order broken, joint limits, a colliding move) is rejected."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from armtable.planners.cell.collision import moves_collide
from armtable.planners.methods.paper import Solver, SolverOptions
from armtable.planners.problem.generator import random_instance
from armtable.planners.search import build_graph
from armtable.planners.verify import path_working_time, verify_solution


@pytest.fixture(scope="module")
def inst():
    return random_instance(10, np.random.default_rng(5), name="ten")


@pytest.fixture(scope="module")
def solved(inst):
    return {m: Solver(inst, SolverOptions(method=m, time_limit=60, max_orders=4)).solve() for m in ("gm", "dm")}


def test_verify_rejects_tampered_solutions(inst, solved):
    good = solved["gm"].to_dict()
    assert verify_solution(inst, good).valid

    moved = copy.deepcopy(good)
    moved["path"][3][2] += 0.01
    moved["working_time_s"] = path_working_time(inst, np.array(moved["path"]))
    verdict = verify_solution(inst, moved, check_collisions=False)
    assert not verdict.valid and any("TCP off the goal" in e for e in verdict.errors)

    wrong_t = copy.deepcopy(good)
    wrong_t["working_time_s"] += 0.05
    verdict = verify_solution(inst, wrong_t, check_collisions=False)
    assert not verdict.valid and any("working_time_s" in e for e in verdict.errors)

    swapped = copy.deepcopy(good)
    swapped["order"][0] = swapped["order"][1]
    assert not verify_solution(inst, swapped).valid

    out_of_limits = copy.deepcopy(good)
    out_of_limits["path"][0][5] = 4.0
    assert any("outside its limits" in e for e in verify_solution(inst, out_of_limits, check_collisions=False).errors)


def test_verify_rejects_a_colliding_move(inst, solved):
    sol = solved["dm"]
    data = sol.to_dict()
    g = build_graph(inst)
    path = np.array(data["path"])
    # Replace the configuration of some goal by another of the same goal whose straight move
    # from the previous row collides (found with the planner's checker; verify uses fcl).
    for k, goal in enumerate(sol.order, start=1):
        cands = g.q[goal]
        hit = moves_collide(inst.cell, np.repeat(path[k - 1][None], len(cands), axis=0), cands)
        if hit.any():
            break
    else:
        pytest.fail("no colliding alternative found")
    data["path"][k] = [float(x) for x in cands[np.argmax(hit)]]
    data["working_time_s"] = path_working_time(inst, np.array(data["path"]))
    verdict = verify_solution(inst, data)
    assert not verdict.valid
    assert any(f"path[{k - 1}] -> path[{k}] collides" in e for e in verdict.errors)
    assert not any("TCP off" in e for e in verdict.errors), "the tampered row still reaches its goal"


def test_the_verifiers_certified_check_has_no_false_frees_and_passes_what_the_planner_certified():
    """verify_move (python-fcl distances) against the planner's kernel and dense samples, near contact."""
    from near_contact import DENSE, near_contact_moves

    from armtable.planners.cell.certified import certified_moves_collide
    from armtable.planners.cell.collision import FCLChecker
    from armtable.planners.problem.generator import paper_instance
    from armtable.planners.verify_moves import verify_move

    instance = paper_instance("obj1")
    cell = instance.cell
    q_a, q_b = near_contact_moves(instance, 300, np.random.default_rng(7))
    planner_free = ~certified_moves_collide(cell, q_a, q_b)
    dense_hit = moves_collide(cell, q_a, q_b, step=DENSE)
    fcl = FCLChecker(cell)
    verified = np.array([verify_move(fcl, a, b).free for a, b in zip(q_a, q_b, strict=True)])
    assert not (verified & dense_hit).any(), "the verifier passed a move that collides at 0.05-degree samples"
    assert not (planner_free & ~verified).any(), "the verifier rejected a move the planner certified"
    assert planner_free.sum() >= 30 and dense_hit.sum() >= 30  # both kinds are well represented


def test_plans_are_verified_by_their_own_definition(inst, solved):
    from armtable.planners.verify import planned_collision

    sampled = Solver(inst, SolverOptions(method="dm", collision="sampled", max_orders=2)).solve().to_dict()
    assert planned_collision(sampled) == {"collision": "sampled", "margin": 0.0}
    assert planned_collision(solved["dm"].to_dict()) == {"collision": "certified", "margin": 0.0}
    assert planned_collision({"settings": {"placement_settings": {"collision": "sampled", "margin": 0}}}) == {
        "collision": "sampled", "margin": 0.0}  # fmt: skip
    for broken in ({}, {"settings": 3}, {"settings": {"collision": "nope"}}, {"settings": {"margin": "x"}}):
        assert planned_collision(broken) == {"collision": "certified", "margin": 0.0}
    verdict = verify_solution(inst, solved["dm"].to_dict())
    assert verdict.valid and len(verdict.clearances) == len(solved["dm"].path) - 1
    assert min(verdict.clearances) > 0.0


@pytest.mark.parametrize("mode", ["certified", "sampled"])
@pytest.mark.parametrize("value", [1e308, -1e308, 1e20])
def test_a_huge_path_value_is_reported_not_sampled(inst, solved, mode, value):
    """Issue 20's defect: a path value of 1e308 crashed ``verify`` (sampling a move it had already
    found outside the joint limits). Now the row is reported and its moves are not checked."""
    bad = copy.deepcopy(solved["gm"].to_dict())
    bad["path"][3][2] = value
    verdict = verify_solution(inst, bad, collision=mode)
    assert not verdict.valid
    assert any(e.startswith("path[3]: joint 2") and "outside its limits" in e for e in verdict.errors)
    assert not any("move path[2]" in e or "move path[3]" in e for e in verdict.errors)
    assert all(len(e) < 200 for e in verdict.errors)
    if mode == "certified":
        assert np.isnan(verdict.clearances[2]) and np.isnan(verdict.clearances[3])
        assert np.isfinite(np.delete(verdict.clearances, [2, 3])).all()


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("at_goal", "big", "at_goal"),  # 10**30 overflowed numpy's int conversion
        ("at_goal", "float", "at_goal"),
        ("order", "ints", "order"),
        ("path", "bool", "path"),
        ("path", "short_row", "path: row 2"),
        ("working_time_s", "huge", "working_time_s"),
    ],
)
def test_malformed_fields_are_named_in_the_verdict(inst, solved, field, value, expected):
    bad = copy.deepcopy(solved["gm"].to_dict())
    if value == "big":
        bad["at_goal"][1] = 10**30
    elif value == "float":
        bad["at_goal"][1] = float(bad["at_goal"][1])
    elif value == "ints":
        bad["order"] = list(range(len(bad["order"])))
    elif value == "bool":
        bad["path"][1][1] = True
    elif value == "short_row":
        bad["path"][2] = bad["path"][2][:6]
    else:
        bad["working_time_s"] = 10**400
    verdict = verify_solution(inst, bad)
    assert not verdict.valid and any(e.startswith(expected) for e in verdict.errors), verdict.errors
