"""The planning commands: solve, verify and their exit codes; flags the method does not take."""

from __future__ import annotations

import json

import numpy as np
import pytest

from armtable.cli import main
from armtable.planners.problem.generator import random_instance
from armtable.planners.problem.instance import save_instance


@pytest.fixture(scope="module")
def inst():
    return random_instance(10, np.random.default_rng(5), name="ten")


def test_cli_solve_verify_and_exit_codes(inst, tmp_path, monkeypatch, capsys):
    path = save_instance(inst, tmp_path / "ten.json")
    out = tmp_path / "sol.json"
    assert main(["solve", str(path), "--method", "gm", "--max-orders", "2", "--quiet", "--out", str(out)]) == 0
    assert main(["verify", str(path), str(out)]) == 0
    data = json.loads(out.read_text())
    data["working_time_s"] *= 1.1
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    assert main(["verify", str(path), str(bad), "--no-collision"]) == 1
    assert main(["solve", str(path), "--method", "nope", "--out", str(out)]) == 2
    # With every move colliding there is no path: exit 3, naming the moves, nothing written.
    always = lambda cell, qa, qb, **kw: np.ones(len(qa), bool)  # noqa: E731
    monkeypatch.setattr("armtable.planners.cell.moves.moves_collide", always)
    monkeypatch.setattr("armtable.planners.cell.moves.certified_moves_collide", always)
    none = tmp_path / "none.json"
    capsys.readouterr()
    assert main(["solve", str(path), "--method", "dm", "--max-orders", "2", "--quiet", "--out", str(none)]) == 3
    assert "home -> g" in capsys.readouterr().err
    assert not none.exists()


@pytest.mark.parametrize(("method", "flag"), [("dm", ["--max-kicks", "3"]), ("joint", ["--one-branch"]),
                                              ("robotsp", ["--max-orders", "2"])])  # fmt: skip
def test_solve_refuses_a_flag_the_method_does_not_take(inst, tmp_path, capsys, method, flag):
    path = save_instance(inst, tmp_path / "ten.json")
    out = tmp_path / "sol.json"
    capsys.readouterr()
    assert main(["solve", str(path), "--method", method, *flag, "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and flag[0] in err[0] and method in err[0]
    assert not out.exists()
