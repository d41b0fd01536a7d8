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


def _error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert err and "Traceback" not in "\n".join(err)
    return err[-1]


def test_an_unwritable_output_is_refused_before_any_work(inst, tmp_path, capsys, monkeypatch):
    """A regular file where a folder should be (root ignores permissions, so this is the test)."""
    path = save_instance(inst, tmp_path / "ten.json")
    (tmp_path / "plain").write_text("not a folder")
    solved = []
    monkeypatch.setattr("armtable.planners.methods.solve", lambda *a, **k: solved.append(1))
    for argv in (["solve", str(path), "--method", "gm", "--quiet", "--out", str(tmp_path / "plain" / "s.json")],
                 ["urdf", str(path), "--out", str(tmp_path / "plain" / "a" / "c.urdf")],
                 ["bound", str(path), "--out", str(tmp_path / "plain" / "b.json")],
                 ["generate", "random", "--goals", "3", "--out", str(tmp_path / "plain" / "g.json")],
                 ["solve", str(path), "--method", "gm", "--quiet", "--out", str(tmp_path)]):  # fmt: skip
        capsys.readouterr()
        assert main(argv) == 2
        line = _error_line(capsys)
        assert line.startswith("armtable: error: ") and "--out" in line, line
    assert not solved
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plain", "ten.json"]


def test_verify_names_the_solution_file_it_cannot_read(inst, tmp_path, capsys):
    """Issue 20's defect: an empty solution file was reported as a --margin error."""
    path = save_instance(inst, tmp_path / "ten.json")
    empty = tmp_path / "empty.json"
    empty.write_text("")
    capsys.readouterr()
    assert main(["verify", str(path), str(empty)]) == 2
    assert _error_line(capsys).startswith(f"armtable: error: {empty}: line 1 column 1: invalid JSON")


@pytest.mark.parametrize(
    "argv",
    [["info", "obj1", "--step-deg", "-1"], ["info", "obj1", "--step-deg", "1e-9"],
     ["solve", "obj1", "--time-limit", "inf", "--out", "x.json"], ["solve", "obj1", "--seed", "-3", "--out", "x.json"],
     ["solve", "obj1", "--margin", "nan", "--out", "x.json"], ["generate", "random", "--goals", "1000000000",
                                                               "--out", "x.json"],
     ["animate", "obj1", "s.json", "--step", "0", "--out", "x.gif"], ["train", "--timesteps", "0", "--out", "r"],
     ["experiments", "run", "paper", "--workers", "0", "--out", "o"]],
)  # fmt: skip
def test_numbers_out_of_range_are_usage_errors(tmp_path, capsys, monkeypatch, argv):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    line = _error_line(capsys)
    assert line.startswith("armtable: error: <command line>: --") and ("must be" in line or "expected" in line), line
    assert not list(tmp_path.iterdir())


def test_the_version_is_pyprojects(capsys):
    import tomllib
    from pathlib import Path

    project = tomllib.loads((Path(__file__).parents[2] / "pyproject.toml").read_text())["project"]
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"armtable {project['version']}"
