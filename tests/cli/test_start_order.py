"""``armtable solve --method joint --start-order FILE``: warm starts from a solution file or a list
of goal ids; bad files and other methods are one-line errors (exit 2) that write nothing."""

from __future__ import annotations

import json

import numpy as np
import pytest

from armtable.cli import main
from armtable.planners.problem.generator import random_instance
from armtable.planners.problem.instance import save_instance

#: A warm-started joint run that spends its (short) time on the given order only.
WARM = ["--method", "joint", "--start-method", "none", "--no-matrix-start", "--max-kicks", "1", "--quiet",
        "--no-bound"]  # fmt: skip


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """The instance and a quick gm solution of it (its order is the warm start)."""
    folder = tmp_path_factory.mktemp("warm")
    path = save_instance(random_instance(8, np.random.default_rng(9), name="eight"), folder / "eight.json")
    gm = folder / "gm.json"
    assert main(["solve", str(path), "--method", "gm", "--max-orders", "1", "--quiet", "--no-bound", "--out",
                 str(gm)]) == 0  # fmt: skip
    return path, gm


def _error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    return err[0]


def test_warm_start_from_a_solution_or_a_list_of_ids(files, tmp_path):
    path, gm = files
    given = json.loads(gm.read_text())
    ids = tmp_path / "ids.json"
    ids.write_text(json.dumps(given["order"]))
    runs = []
    for k, start in enumerate((gm, ids)):
        out = tmp_path / f"warm{k}.json"
        assert main(["solve", str(path), *WARM, "--start-order", str(start), "--out", str(out)]) == 0
        runs.append(json.loads(out.read_text()))
    assert runs[0]["order"] == runs[1]["order"] and runs[0]["working_time_s"] == runs[1]["working_time_s"]
    warm = runs[0]
    assert warm["working_time_s"] <= given["working_time_s"] + 1e-12  # gm's placement, or DM's below it
    assert warm["stats"]["start_used"] == "start_order" and warm["stats"]["start_method"] == "none"
    assert main(["verify", str(path), str(tmp_path / "warm0.json")]) == 0
    # Beside the pipeline start and the matrix start (the defaults), with a short pipeline.
    out = tmp_path / "beside.json"
    argv = ["solve", str(path), "--method", "joint", "--start-method", "gm", "--start-time-limit", "2", "--max-kicks",
            "1", "--quiet", "--no-bound", "--start-order", str(gm), "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    beside = json.loads(out.read_text())
    assert set(beside["stats"]["start_working_times_s"]) == {"start_order", "gm", "matrix_lkh"}
    assert beside["working_time_s"] <= beside["stats"]["start_working_times_s"]["start_order"] + 1e-12


def _bad_files(gm: dict) -> dict[str, tuple[object, str]]:
    """name -> (file content, what the error line names after the file)."""
    ids = gm["order"]
    return {
        "unknown": ([*ids[:-1], "g99"], "order[7]: unknown goal id 'g99'"),
        "duplicate": ([*ids[:-1], ids[0]], "order[7]: goal id"),
        "missing": (ids[:-1], "order: 7 goal ids, but instance 'eight' has 8 goals"),
        "type": ([*ids[:-1], 3], "order[7]: expected a goal id (a string)"),
        "object": ({"order": ids}, "format: expected 'armtable-solution/1'"),
        "number": (17, "expected a solution (armtable-solution/1) or a JSON list of goal ids"),
        "other": ({**gm, "instance": "obj1"}, "instance: the solution is for 'obj1', not 'eight'"),
        "count": ({**gm, "order": [*ids, ids[0]]}, "order: 9 goal ids"),
    }


def test_bad_start_order_files_are_one_line_errors_that_write_nothing(files, tmp_path, capsys, monkeypatch):
    path, gm = files
    solved = []
    monkeypatch.setattr("armtable.planners.methods.solve", lambda *a, **k: solved.append(1))
    cases = _bad_files(json.loads(gm.read_text()))
    for name, (content, expected) in cases.items():
        start = tmp_path / f"{name}.json"
        start.write_text(json.dumps(content))
        out = tmp_path / f"out_{name}.json"
        capsys.readouterr()
        assert main(["solve", str(path), *WARM, "--start-order", str(start), "--out", str(out)]) == 2, name
        line = _error_line(capsys)
        assert line.startswith(f"armtable: error: {start}: ") and expected in line, line
        assert not out.exists()
    for start, expected in ((tmp_path / "absent.json", "no such file"), (path.parent, "is a directory")):
        capsys.readouterr()
        assert main(["solve", str(path), *WARM, "--start-order", str(start), "--out", str(tmp_path / "o.json")]) == 2
        line = _error_line(capsys)
        assert line.startswith(f"armtable: error: {start}: ") and expected in line, line
    (tmp_path / "empty.json").write_text("")
    capsys.readouterr()
    argv = ["solve", str(path), *WARM, "--start-order", str(tmp_path / "empty.json"), "--out", str(tmp_path / "o.json")]
    assert main(argv) == 2
    assert "line 1 column 1: invalid JSON" in _error_line(capsys)
    assert not solved and not (tmp_path / "o.json").exists()


@pytest.mark.parametrize("method", ["dm", "gm", "robotsp"])
def test_start_order_is_only_for_joint(files, tmp_path, capsys, method):
    path, gm = files
    out = tmp_path / "sol.json"
    capsys.readouterr()
    assert main(["solve", str(path), "--method", method, "--start-order", str(gm), "--quiet", "--out", str(out)]) == 2
    line = _error_line(capsys)
    expected = f"--start-order: only for --method joint ({method} builds its own orders)"
    assert line == f"armtable: error: <command line>: {expected}"
    for flag in (["--start-method", "none"], ["--no-matrix-start"], ["--start-time-limit", "3"]):
        assert main(["solve", str(path), "--method", method, *flag, "--quiet", "--out", str(out)]) == 2
        assert flag[0] in _error_line(capsys)
    assert not out.exists()


def test_joint_needs_a_start(files, tmp_path, capsys):
    path, _ = files
    out = tmp_path / "sol.json"
    capsys.readouterr()
    assert main(["solve", str(path), "--method", "joint", "--start-method", "none", "--no-matrix-start", "--quiet",
                 "--out", str(out)]) == 2  # fmt: skip
    line = _error_line(capsys)
    assert line.startswith("armtable: error: <command line>: --start-method: none with --no-matrix-start"), line
    assert not out.exists()


def test_start_max_orders_limits_the_pipeline_start(files, tmp_path, capsys):
    """``--start-max-orders K``: the pipeline start tries K orders (1: the first only); joint only."""
    path, _ = files
    runs = {}
    for k in (1, 3):
        out = tmp_path / f"k{k}.json"
        argv = ["solve", str(path), "--method", "joint", "--start-method", "gm", "--start-max-orders", str(k),
                "--max-kicks", "1", "--quiet", "--no-bound", "--out", str(out)]  # fmt: skip
        assert main(argv) == 0
        runs[k] = json.loads(out.read_text())
        assert runs[k]["settings"]["start_max_orders"] == k
    assert runs[1]["stats"]["orders_tried"] == 1 < runs[3]["stats"]["orders_tried"] <= 3
    # The pipeline's first order is the same in both, so its T with one order is never below its T with three.
    starts = [runs[k]["stats"]["start_working_time_s"] for k in (1, 3)]
    assert starts[1] <= starts[0] + 1e-12
    out = tmp_path / "bad.json"
    capsys.readouterr()
    assert main(["solve", str(path), "--method", "gm", "--start-max-orders", "1", "--quiet", "--out", str(out)]) == 2
    assert "--start-max-orders" in _error_line(capsys)
    assert main(["solve", str(path), "--method", "joint", "--start-max-orders", "0", "--quiet", "--out", str(out)]) == 2
    assert "--start-max-orders" in capsys.readouterr().err
    assert not out.exists()
