"""The collision mode of the search: certified moves are never less safe, and their plans stay free between samples."""

from __future__ import annotations

import json

import numpy as np
import pytest

from armtable.cli import main
from armtable.planners.cell.collision import moves_collide
from armtable.planners.methods import make_options, solve
from armtable.planners.methods.paper import Solver, SolverOptions
from armtable.planners.problem.generator import random_instance
from armtable.planners.problem.instance import save_instance
from armtable.planners.verify import verify_solution


@pytest.fixture(scope="module")
def inst():
    return random_instance(8, np.random.default_rng(21), name="eight")


def test_certified_dm_is_never_below_sampled_dm_on_the_same_order(inst):
    """Certified free moves are a subset of the sampled free ones, so DM's optimum can only rise."""
    sampled = Solver(inst, SolverOptions(method="dm", collision="sampled"))
    certified = Solver(inst, SolverOptions(method="dm", collision="certified"))
    margin = Solver(inst, SolverOptions(method="dm", collision="certified", margin=0.01))
    order = [int(g) for g in sampled.order_for(sampled.reference_cluster_order())]
    t_s, t_c, t_m = (s.solve_order(order).working_time for s in (sampled, certified, margin))
    assert t_s <= t_c + 1e-12 <= t_m + 2e-12


def test_a_certified_plan_is_free_at_fine_samples_and_records_its_mode(inst):
    sol = solve(inst, "dm", make_options("dm", collision="certified", max_orders=2))
    assert sol.feasible and sol.settings["collision"] == "certified" and sol.settings["margin"] == 0.0
    assert verify_solution(inst, sol.to_dict()).valid
    path = sol.path
    fine = moves_collide(inst.cell, path[:-1], path[1:], step=np.deg2rad(0.05))
    assert not fine.any(), "a certified move collides between 0.05-degree samples"


def test_joint_takes_the_mode_to_its_start_and_search(inst):
    sol = solve(inst, "joint", make_options("joint", collision="certified", max_kicks=2, time_limit=60))
    assert sol.settings["collision"] == "certified"
    assert not moves_collide(inst.cell, sol.path[:-1], sol.path[1:], step=np.deg2rad(0.05)).any()


BAD_FLAGS = [
    (["--collision", "sampled", "--margin", "0.01"], "margin needs collision='certified'"),
    (["--collision", "certified", "--margin", "-0.1"], "--margin"),
    (["--collision", "certified", "--margin", "nan"], "margin"),
]


@pytest.mark.parametrize(("flags", "needle"), BAD_FLAGS)
def test_cli_collision_flags_are_checked(inst, tmp_path, capsys, flags, needle):
    path = save_instance(inst, tmp_path / "eight.json")
    out = tmp_path / "sol.json"
    capsys.readouterr()
    assert main(["solve", str(path), "--method", "gm", *flags, "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0] and not out.exists()


def test_cli_certified_solve_writes_its_mode(inst, tmp_path):
    path = save_instance(inst, tmp_path / "eight.json")
    out = tmp_path / "sol.json"
    args = ["solve", str(path), "--method", "gm", "--collision", "certified", "--max-orders", "1", "--quiet"]
    assert main([*args, "--out", str(out)]) == 0
    assert json.loads(out.read_text())["settings"]["collision"] == "certified"
