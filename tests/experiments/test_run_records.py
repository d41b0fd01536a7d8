"""A run's record: a solution the verifier rejects is a failed row, never a silent result."""

from __future__ import annotations

import copy

import pytest

from armtable.experiments.plan import RunSpec, make_run_id
from armtable.experiments.records import RunRecord
from armtable.experiments.suite import InstanceRef
from armtable.experiments.worker import record_solution
from armtable.planners.methods.paper import Solver


@pytest.fixture(scope="module")
def solved():
    ref = InstanceRef("random", "random_n6_s4", 6, seed=4)
    settings = {"method": "gm", "time_limit": 60.0, "one_branch": False, "max_orders": 2}
    spec = RunSpec(make_run_id(ref, settings, 0), ref, "gm", settings, 0)
    instance = ref.build()
    solution = Solver(instance, spec.method_options()).solve()
    return spec, instance, solution


def _record(solved, data):
    spec, instance, solution = solved
    return record_solution(spec, instance, data, solution.stats, {"setup_time_s": 0.1, "search_time_s": 0.2}).record


def test_a_valid_solution_is_an_ok_row(solved):
    record = _record(solved, solved[2].to_dict())
    assert record.status == "ok" and record.valid and record.error == ""
    assert record.calc_time_s == pytest.approx(0.3)
    assert record.solution == f"solutions/{record.run_id}.json"
    assert RunRecord.from_json(record.to_json()) == record


@pytest.mark.parametrize("tamper", ["working_time", "goal", "limits"])
def test_a_solution_the_verifier_rejects_is_a_failed_row(solved, tamper):
    data = copy.deepcopy(solved[2].to_dict())
    if tamper == "working_time":
        data["working_time_s"] *= 0.9
    elif tamper == "goal":
        data["path"][2][3] += 0.05
    else:
        data["path"][1][2] = 10.0
    record = _record(solved, data)
    assert record.status == "invalid" and not record.valid
    assert record.error.startswith("verifier: ")
    assert {"working_time": "working_time_s", "goal": "TCP off the goal", "limits": "outside its limits"}[tamper] in (
        record.error
    )
    assert record.to_row()["valid"] == "false"


def test_no_solution_is_an_infeasible_row(solved):
    record = _record(solved, None)
    assert record.status == "infeasible" and not record.valid and "no collision-free path" in record.error
    assert record.working_time_s is None and record.to_row()["working_time_s"] == ""


def test_record_status_and_validity_must_agree():
    with pytest.raises(ValueError, match="contradicts"):
        RunRecord("x", "obj1", 25, "gm", {}, 0, "ok", False)
    with pytest.raises(ValueError):
        RunRecord.from_json({"format": "armtable-run/1", "run_id": "x"})


def test_the_instance_s_distribution_is_a_column_and_old_results_files_still_read(solved, tmp_path):
    import dataclasses
    from pathlib import Path

    from armtable.experiments.records import CSV_COLUMNS, read_results, write_results

    spec, instance, solution = solved
    broad = dataclasses.replace(instance, distribution="faces=top:4,+x:1;spin=random;standoff=0.005-0.02")
    times = {"setup_time_s": 0.1, "search_time_s": 0.2}
    record = record_solution(spec, broad, solution.to_dict(), solution.stats, times).record
    plain = _record(solved, solution.to_dict())
    assert record.distribution == broad.distribution and plain.distribution is None
    assert RunRecord.from_json(record.to_json()) == record
    assert CSV_COLUMNS[-1] == "distribution" and list(record.to_row()) == list(CSV_COLUMNS)
    write_results(tmp_path / "results.csv", [record, plain])
    back = read_results(tmp_path / "results.csv")
    assert [r.distribution for r in back] == [broad.distribution, None]
    # A results.csv of before the column (the published paper run) reads, every distribution None.
    old = Path(__file__).parents[2] / "docs" / "results" / "paper" / "results.csv"
    assert "distribution" not in old.read_text().splitlines()[0]
    rows = read_results(old)
    assert rows and all(r.distribution is None for r in rows)
    # A record of before the field reads too.
    data = plain.to_json()
    del data["distribution"]
    assert RunRecord.from_json(data) == plain
