"""``--tsp`` of ``armtable solve`` and ``armtable evaluate``: reaches the options, is recorded, bad uses exit 2."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from armtable.cli import main
from armtable.planners.problem.generator import random_instance
from armtable.planners.problem.instance import save_instance

pytest.importorskip("ortools")


@pytest.fixture(scope="module")
def inst():
    return random_instance(8, np.random.default_rng(5), name="eight")


def _error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert err and "Traceback" not in "\n".join(err)
    return err[-1]


def test_solve_records_the_backend_and_the_plan_verifies(inst, tmp_path):
    path = save_instance(inst, tmp_path / "eight.json")
    for tsp in ("lkh", "ortools"):
        out = tmp_path / f"{tsp}.json"
        args = ["solve", str(path), "--method", "rs_dm1", "--max-orders", "2", "--tsp", tsp, "--quiet", "--no-bound"]
        assert main([*args, "--out", str(out)]) == 0
        assert json.loads(out.read_text())["settings"]["tsp"] == tsp
        assert main(["verify", str(path), str(out)]) == 0
    default = tmp_path / "default.json"
    assert main(["solve", str(path), "--method", "gm", "--max-orders", "1", "--quiet", "--no-bound",
                 "--out", str(default)]) == 0  # fmt: skip
    assert json.loads(default.read_text())["settings"]["tsp"] == "lkh"


def test_bad_backends_are_one_line_usage_errors(inst, tmp_path, capsys, monkeypatch):
    path = save_instance(inst, tmp_path / "eight.json")
    out = tmp_path / "sol.json"
    capsys.readouterr()
    assert main(["solve", str(path), "--tsp", "concorde", "--out", str(out)]) == 2  # not a choice
    assert "--tsp" in _error_line(capsys)
    assert main(["solve", str(path), "--method", "gtsp", "--tsp", "lkh", "--quiet", "--out", str(out)]) == 2
    assert "tsp" in _error_line(capsys)
    # A backend whose package is missing: named, with its install line, before any work.
    import armtable.planners.ordering.tsp as tsp_module

    monkeypatch.setitem(tsp_module._PACKAGES, "ortools", ("no_such_package_xyz", "pip install 'armtable[peers]'"))
    assert main(["solve", str(path), "--method", "gm", "--tsp", "ortools", "--quiet", "--out", str(out)]) == 2
    line = _error_line(capsys)
    assert "--tsp" in line and "armtable[peers]" in line
    assert not out.exists()


def test_evaluate_runs_the_lkh_baselines_on_ortools(inst, tmp_path):
    path = save_instance(inst, tmp_path / "eight.json")
    out = tmp_path / "eval.csv"
    assert main(["evaluate", "clustered_lkh", "matrix_lkh", "--instances", str(path), "--tsp", "ortools",
                 "--no-bound", "--out", str(out)]) == 0  # fmt: skip
    rows = list(csv.DictReader(out.open()))
    assert [r["planner"] for r in rows] == ["clustered_lkh", "matrix_lkh"]
    solutions = sorted((tmp_path / "solutions").rglob("*.json"))
    assert len(solutions) == 2
    assert all(json.loads(s.read_text())["settings"]["tsp"] == "ortools" for s in solutions)
