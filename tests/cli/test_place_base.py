"""``armtable place-base``: resumes from its records, keeps a verified best never worse than the start
base, is seeded, and refuses bad input with one line, exit 2 and nothing written."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from armtable.cli import main
from armtable.experiments.placement.records import CSV_COLUMNS
from armtable.planners.fileio import read_json
from armtable.planners.placement import base_pose
from armtable.planners.problem.generator import random_instance
from armtable.planners.problem.instance import load_instance, save_instance
from armtable.planners.verify import verify_solution

BUDGET = 9  # popsize 3 x 2 dimensions: a first batch of 6 (the start base first), then 3


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    return save_instance(random_instance(5, np.random.default_rng(3), name="tiny"),
                         tmp_path_factory.mktemp("place") / "tiny.json")  # fmt: skip


def _args(instance: Path, out: Path, *extra: str, budget: int = BUDGET, seed: int = 0) -> list[str]:
    return ["place-base", str(instance), "--x", "-0.65", "-0.4", "--y", "-0.2", "0.2", "--method", "gm",
            "--max-orders", "1", "--budget", str(budget), "--time-limit", "600", "--popsize", "3",
            "--seed", str(seed), "--quiet", "--out", str(out), *extra]  # fmt: skip


def _rows(out: Path) -> list[dict[str, str]]:
    with (out / "evaluations.csv").open(newline="") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames) == CSV_COLUMNS
        return list(reader)


def _summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def first_run(tiny, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("place") / "run"
    assert main(_args(tiny, out)) == 0
    return out


def test_the_best_base_verifies_and_is_never_worse_than_the_start(tiny, first_run):
    rows = _rows(first_run)
    assert len(rows) == BUDGET  # all distinct: the optimiser's points do not repeat here
    summary = _summary(first_run)
    start = load_instance(tiny)
    home_base = base_pose(start.cell)
    assert (summary["start"]["x_m"], summary["start"]["y_m"]) == (home_base.x, home_base.y)
    assert (float(rows[0]["x_m"]), float(rows[0]["y_m"])) == (home_base.x, home_base.y)  # evaluated first
    best_instance = load_instance(first_run / "best_instance.json")
    verdict = verify_solution(best_instance, read_json(first_run / "best_solution.json"))
    assert verdict.valid, verdict.errors
    feasible = [float(r["working_time_s"]) for r in rows if r["feasible"] == "true"]
    assert verdict.working_time == pytest.approx(min(feasible)) == pytest.approx(summary["best"]["working_time_s"])
    assert summary["start"]["feasible"] and verdict.working_time <= summary["start"]["working_time_s"] + 1e-12
    best = base_pose(best_instance.cell)
    assert (best.x, best.y) == pytest.approx((summary["best"]["x_m"], summary["best"]["y_m"]), abs=1e-12)
    assert -0.65 <= best.x <= -0.4 and -0.2 <= best.y <= 0.2
    assert best_instance.goals == start.goals
    assert (first_run / "heatmap.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_rerun_evaluates_nothing_new_and_a_larger_budget_goes_on(tiny, first_run, tmp_path):
    out = tmp_path / "copy"
    out.mkdir()
    for p in first_run.iterdir():
        (out / p.name).write_bytes(p.read_bytes())
    before = _rows(out)
    assert main(_args(tiny, out)) == 0
    assert _rows(out) == before and _summary(out)["evaluated_this_run"] == 0
    assert _summary(out)["best"] == _summary(first_run)["best"]
    assert main(_args(tiny, out, budget=BUDGET + 3)) == 0
    assert _rows(out)[:BUDGET] == before and len(_rows(out)) == BUDGET + 3
    assert _summary(out)["evaluated_this_run"] == 3


def test_a_killed_run_resumes_with_only_the_missing_evaluations(tiny, first_run, tmp_path):
    """The folder as a kill leaves it: some rows appended, the last one cut short, no summary."""
    out = tmp_path / "killed"
    out.mkdir()
    (out / "placement.json").write_bytes((first_run / "placement.json").read_bytes())
    lines = (first_run / "evaluations.csv").read_text().splitlines(keepends=True)
    kept = 4
    (out / "evaluations.csv").write_text("".join(lines[: 1 + kept]) + lines[1 + kept][:25])
    assert main(_args(tiny, out)) == 0
    assert _summary(out)["evaluated_this_run"] == BUDGET - kept
    key = lambda r: (r["x_m"], r["y_m"], r["yaw_rad"], r["objective"], r["status"])  # noqa: E731
    assert sorted(map(key, _rows(out))) == sorted(map(key, _rows(first_run)))
    assert _summary(out)["best"]["objective"] == _summary(first_run)["best"]["objective"]
    assert verify_solution(load_instance(out / "best_instance.json"), read_json(out / "best_solution.json")).valid


def test_same_seed_same_result_other_seed_other_bases(tiny, first_run, tmp_path):
    columns = ("x_m", "y_m", "yaw_rad", "objective", "status")
    again, other = tmp_path / "again", tmp_path / "other"
    assert main(_args(tiny, again, "--workers", "2")) == 0  # the same bases, evaluated two at a time
    assert main(_args(tiny, other, seed=1)) == 0
    pick = lambda out: [tuple(r[c] for c in columns) for r in _rows(out)]  # noqa: E731
    assert sorted(pick(again)) == sorted(pick(first_run))
    assert sorted(pick(other)) != sorted(pick(first_run))
    timeless = lambda out: {k: v for k, v in _summary(out)["best"].items() if k != "calc_time_s"}  # noqa: E731
    assert timeless(again) == timeless(first_run)
    solution = lambda out: read_json(out / "best_solution.json")["path"]  # noqa: E731
    assert solution(again) == solution(first_run)


def test_a_yaw_range_searches_yawed_bases_whose_plans_verify(tiny, tmp_path):
    out = tmp_path / "yaw"
    assert main(_args(tiny, out, "--yaw", "-0.5", "0.5", budget=6)) == 0
    yaws = [float(r["yaw_rad"]) for r in _rows(out)]
    assert len(yaws) == 6 and yaws[0] == 0.0 and all(-0.5 <= y <= 0.5 for y in yaws) and len(set(yaws)) > 1
    best = load_instance(out / "best_instance.json")
    assert base_pose(best.cell).yaw == pytest.approx(_summary(out)["best"]["yaw_rad"], abs=1e-12)
    assert verify_solution(best, read_json(out / "best_solution.json")).valid


def test_other_arguments_in_a_used_folder_are_refused(tiny, first_run, capsys):
    before = sorted(p.name for p in first_run.iterdir())
    capsys.readouterr()
    assert main(_args(tiny, first_run, "--yaw", "-0.5", "0.5")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "placement.json" in err[0] and "yaw" in err[0]
    assert sorted(p.name for p in first_run.iterdir()) == before


def test_a_time_limit_before_any_feasible_base_exits_3_and_writes_nothing(tiny, tmp_path, capsys):
    args = _args(tiny, tmp_path / "out")
    args[args.index("--time-limit") + 1] = "1e-9"
    capsys.readouterr()
    assert main(args) == 3
    assert "time limit" in capsys.readouterr().err.strip().splitlines()[-1]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("change", "where"),
    [
        ({"--x": ["-0.4", "-0.65"]}, "--x"),
        ({"--y": ["0.2", "0.2"]}, "--y"),
        ({"--budget": ["0"]}, "--budget"),
        ({"--time-limit": ["0"]}, "--time-limit"),
        ({"--time-limit": ["-1"]}, "--time-limit"),
        ({"--x": ["-3.0", "-2.5"]}, "reach"),  # every goal out of reach: found before any solve
        ({"--x": ["-1.2", "-1.1"]}, "first"),  # passes the reach bound; the first batch is all infeasible
    ],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tiny, tmp_path, capsys, change, where):
    args = _args(tiny, tmp_path / "out")
    for flag, values in change.items():
        i = args.index(flag)
        args[i + 1 : i + 1 + len(values)] = values
    capsys.readouterr()
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()  # the error line, after at most the start line
    assert len(err) <= 2 and err[-1].startswith("armtable: error:") and where in err[-1]
    assert not any("Traceback" in line for line in err)
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_a_sigkilled_run_resumes_with_only_the_missing_evaluations(tiny, first_run, tmp_path):
    """A real ``SIGKILL`` while bases are being evaluated; the rerun evaluates only what is missing."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "sigkill"
    proc = subprocess.Popen([sys.executable, "-m", "armtable", *_args(tiny, out)], stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300  # not a measurement: only a guard against a hang (a cold numba cache)
    csv_path = out / "evaluations.csv"
    while time.monotonic() < deadline and proc.poll() is None:
        if csv_path.exists() and csv_path.read_text().count("\n") >= 4:  # the header and 3 bases
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = csv_path.read_text().count("\n") - 1
    assert 3 <= done < BUDGET
    assert main(_args(tiny, out)) == 0
    assert _summary(out)["evaluated_this_run"] == BUDGET - done
    key = lambda r: (r["x_m"], r["y_m"], r["yaw_rad"], r["objective"], r["status"])  # noqa: E731
    assert sorted(map(key, _rows(out))) == sorted(map(key, _rows(first_run)))


def test_the_time_model_reaches_every_evaluation(tiny, tmp_path):
    """``--time-model trapezoid``: the best solution is planned and verified under that model, and its T is
    the trapezoid T of its own path (above the velocity T of the same path)."""
    from armtable.planners.verify import path_working_time

    out = tmp_path / "trap"
    assert main(_args(tiny, out, "--time-model", "trapezoid", budget=3)) == 0
    solution = read_json(out / "best_solution.json")
    assert solution["settings"]["time_model"] == "trapezoid"
    best = load_instance(out / "best_instance.json")
    path = np.asarray(solution["path"])
    trapezoid = path_working_time(best, path, time_model="trapezoid")
    assert solution["working_time_s"] == pytest.approx(trapezoid, rel=1e-9)
    assert trapezoid > path_working_time(best, path)
    assert verify_solution(best, solution, check_collisions=False).valid
