"""The runner end to end: outputs, verified solutions, Ctrl-C and resume, agents, the CLI."""

from __future__ import annotations

import argparse
import json
import multiprocessing
import subprocess
import sys

import pytest

from armtable.cli.experiments import register
from armtable.experiments.records import CSV_COLUMNS, read_results
from armtable.experiments.runner import Runner, RunnerOptions
from armtable.experiments.suite import InstanceRef
from armtable.planners.fileio import InputError, read_json
from armtable.planners.problem.instance import load_instance
from armtable.planners.verify import verify_solution


def test_tiny_suite_end_to_end(local_run):
    rows = read_results(local_run / "results.csv")
    assert [(r.instance, r.method) for r in rows] == [
        ("random_n6_s4", "gm"), ("random_n6_s4", "rs_gm1"), ("random_n8_s4", "gm"), ("random_n8_s4", "rs_gm1"),
    ]  # fmt: skip
    header = (local_run / "results.csv").read_text().splitlines()[0].split(",")
    assert tuple(header) == CSV_COLUMNS
    for r in rows:
        assert r.valid and r.status == "ok" and r.error == ""
        assert r.n_goals == int(r.instance.split("_")[1][1:])
        assert json.loads(json.dumps(r.settings))["max_orders"] == 2 and r.orders_tried <= 2
        assert r.calc_time_s > 0 and r.working_time_s > 0
        # Every solution on disk is valid for the instance on disk, with the T of its row.
        instance = load_instance(local_run / "instances" / f"{r.instance}.json")
        solution = read_json(local_run / r.solution)
        verdict = verify_solution(instance, solution, check_collisions=False)
        assert verdict.valid, verdict.errors
        assert verdict.working_time == pytest.approx(r.working_time_s, rel=1e-12)
    assert InstanceRef("random", "random_n6_s4", 6, seed=4).build().to_dict() == read_json(
        local_run / "instances" / "random_n6_s4.json"
    )
    assert len(list((local_run / "runs").glob("*.json"))) == 4
    for name in ("report.md", "fig6_working_time.png", "fig7_calc_time.png", "scaling_calc_time.png"):
        assert (local_run / name).stat().st_size > 1000, name
    assert "| gm |" in (local_run / "report.md").read_text()


@pytest.mark.slow
def test_ctrl_c_keeps_finished_runs_and_a_rerun_completes_the_rest(tiny_suite, local_run, tmp_path):
    out = tmp_path / "out"
    first: list[str] = []

    def interrupt_after_one(record):
        first.append(record.run_id)
        raise KeyboardInterrupt

    runner = Runner(str(tiny_suite), out, RunnerOptions(workers=2, progress=False), on_record=interrupt_after_one)
    with pytest.raises(KeyboardInterrupt):
        runner.run()
    assert multiprocessing.active_children() == [], "the worker processes were not stopped"
    stored = {p.stem: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")}
    assert list(stored) == first
    assert [r.run_id for r in read_results(out / "results.csv")] == first  # the CSV is current at the stop
    (out / "runs" / ".left-by-a-kill.json.tmp").write_text("{")

    second: list[str] = []
    Runner(
        str(tiny_suite), out, RunnerOptions(workers=1, progress=False), on_record=lambda r: second.append(r.run_id)
    ).run()
    assert len(second) == 3 and first[0] not in second, "a finished run was recomputed"
    assert {p.stem: p.stat().st_mtime_ns for p in (out / "runs").glob(first[0] + ".json")} == stored
    assert not list((out / "runs").glob(".*.tmp"))
    rows = read_results(out / "results.csv")
    assert len(rows) == 4 and len({r.run_id for r in rows}) == 4 and all(r.valid for r in rows)
    # Same answers as the uninterrupted run (order of rows, T, orders).
    reference = read_results(local_run / "results.csv")
    assert [(r.run_id, r.working_time_s, r.orders_tried) for r in rows] == [
        (r.run_id, r.working_time_s, r.orders_tried) for r in reference
    ]

    # A torn record (a kill mid-write outside write_atomic) and a failed run are to be redone; nothing else.
    ids = [r.run_id for r in rows]
    (out / "runs" / f"{ids[0]}.json").write_text('{"format": "armtable-')
    errored = json.loads((out / "runs" / f"{ids[1]}.json").read_text())
    errored.update(status="error", valid=False, error="MemoryError: ")
    (out / "runs" / f"{ids[1]}.json").write_text(json.dumps(errored))
    assert [s.run_id for s in runner.todo()] == ids[:2]


def test_agent_entries_run_beside_the_methods_and_verify(tmp_path):
    suite = tmp_path / "agents.yaml"
    suite.write_text("""\
instances: [{random: {goals: 6, seeds: 4}}]
methods:
  - {method: gm, max_orders: 1}
  - {agent: nearest_neighbour, label: nn_dm, placement: dm}
  - {agent: clustered_lkh, label: lkh_gm}
""")  # fmt: skip
    Runner(str(suite), tmp_path / "out", RunnerOptions(workers=1, progress=False)).run()
    rows = {r.method: r for r in read_results(tmp_path / "out" / "results.csv")}
    assert rows.keys() == {"gm", "nn_dm", "lkh_gm"} and all(r.valid for r in rows.values())
    # The single-order gm run and the clustered LKH order placed by gm are the same plan.
    assert rows["lkh_gm"].working_time_s == pytest.approx(rows["gm"].working_time_s)
    assert "nn_dm" in (tmp_path / "out" / "report.md").read_text()


@pytest.mark.slow
def test_joint_and_peer_entries_run_beside_the_paper_methods_and_verify(tmp_path):
    suite = tmp_path / "beyond.yaml"
    suite.write_text("""\
time_limit: 120
instances: [{random: {goals: 6, seeds: 4}}]
methods:
  - dm
  - {method: joint, max_kicks: 2}
  - robotsp
  - {method: gtsp, time_limit: 2, solution_limit: 20, angle_step_deg: 60}
""")  # fmt: skip
    Runner(str(suite), tmp_path / "out", RunnerOptions(workers=1, progress=False)).run()
    rows = {r.method: r for r in read_results(tmp_path / "out" / "results.csv")}
    assert rows.keys() == {"dm", "joint", "robotsp", "gtsp"} and all(r.valid for r in rows.values())
    # joint starts from the dm pipeline's result (same seed) and only accepts improvements.
    assert rows["joint"].working_time_s <= rows["dm"].working_time_s + 1e-9
    assert rows["joint"].settings == {"method": "joint", "time_limit": 120.0, "max_kicks": 2}
    assert "time_limit" not in rows["robotsp"].settings  # one tour and one DM: no limit to set


def test_a_missing_agent_checkpoint_fails_before_any_run(tmp_path):
    suite = tmp_path / "agents.yaml"
    suite.write_text("instances: [obj1]\nmethods:\n  - gm\n  - {agent: checkpoints/ppo.zip, label: ppo}\n")
    with pytest.raises(InputError, match=r"methods\[1\]\.agent: checkpoints/ppo.zip: no such checkpoint") as info:
        Runner(str(suite), tmp_path / "out", RunnerOptions(workers=1, progress=False)).run()
    assert info.value.source == str(suite)
    assert not (tmp_path / "out" / "results.csv").exists()


def test_cli_handlers_raise_input_errors_and_the_cli_prints_one_line(tmp_path, tiny_suite):
    parser = argparse.ArgumentParser(prog="armtable")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["experiments", "run", "nonexistent", "--out", str(tmp_path / "o")])
    with pytest.raises(InputError, match="SUITE"):
        args.func(args)
    from armtable.cli import main

    assert main(["experiments", "run", str(tiny_suite), "--out", str(tmp_path), "--time-limit", "0"]) == 2
    args = parser.parse_args(["experiments", "report", str(tmp_path / "empty")])
    with pytest.raises(InputError, match=r"results\.csv: no such file"):
        args.func(args)
    bad = tmp_path / "bad.yaml"
    bad.write_text("instances: [obj1]\nmethods: [{method: gm, max_orders: -2}]\n")
    proc = subprocess.run(
        [sys.executable, "-m", "armtable.cli", "experiments", "run", str(bad), "--out", str(tmp_path / "o")],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 2
    expected = f"armtable: error: {bad}: methods[0].max_orders: must be in [1, 1000000000], got -2"
    assert proc.stderr.strip().splitlines() == [expected]


def test_a_second_runner_on_the_same_folder_is_refused(tmp_path, tiny_suite):
    from armtable.experiments.store import RunStore

    store = RunStore(tmp_path / "out")
    store.lock()
    try:
        with pytest.raises(InputError, match="another `experiments run`"):
            Runner(str(tiny_suite), tmp_path / "out", RunnerOptions(workers=1, progress=False)).run()
    finally:
        store.unlock()
