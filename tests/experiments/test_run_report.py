"""report.md and the figures from results.csv alone; the paper's findings computed from data."""

from __future__ import annotations

import shutil
import struct

import pytest

from armtable.cli.experiments import register
from armtable.experiments.findings import paper_findings
from armtable.experiments.records import RunRecord, read_results, write_results
from armtable.experiments.report import build_report
from armtable.experiments.summary import summarize

FIGURES = ("fig6_working_time.png", "fig7_calc_time.png", "scaling_calc_time.png")


def _png_size(path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path.name} is not a PNG"
    return struct.unpack(">II", data[16:24])


def test_report_is_rebuilt_from_results_csv_alone(local_run, tmp_path):
    out = tmp_path / "copy"
    shutil.copytree(local_run, out)
    before = (out / "report.md").read_text()
    for name in ("report.md", *FIGURES):
        (out / name).unlink()
    shutil.rmtree(out / "runs")
    shutil.rmtree(out / "solutions")
    shutil.rmtree(out / "instances")

    import argparse

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["experiments", "report", str(out)])
    assert args.func(args) == 0
    after = (out / "report.md").read_text()
    assert after == before
    for name in FIGURES:
        width, height = _png_size(out / name)
        assert width >= 600 and height >= 400, name
    tables = after.split("## The paper's findings")[0]
    rows = read_results(out / "results.csv")
    for r in rows:  # every T in results.csv shows in the T table, 4 decimals
        assert f"{r.working_time_s:.4f}" in tables
    assert "| gm |" in tables and "| rs_gm1 |" in tables and "random_n8_s4 (N=8)" in tables


def _record(instance: str, method: str, T: float | None, calc: float, n: int = 25) -> RunRecord:
    status = "ok" if T is not None else "infeasible"
    return RunRecord(
        f"{instance}-{method}", instance, n, method, {"method": method, "time_limit": 60.0}, 0, status, T is not None,
        working_time_s=T, calc_time_s=calc, orders_tried=3, time_limit_reached=False,
    )  # fmt: skip


def _by_claim(records):
    return {f.claim: f for f in paper_findings(summarize(records))}


def test_findings_follow_the_data():
    records = [
        _record("obj1", "gm", 4.0, 1.0), _record("obj1", "dm", 3.6, 30.0),
        _record("obj2", "gm", 4.0, 1.0), _record("obj2", "dm", 3.4, 50.0),
    ]  # fmt: skip
    f = _by_claim(records)
    first = f["DM gives a shorter working time than GM on every object"]
    assert first.verdict == "holds" and first.here == "2 of 2"
    assert f["GM calculates faster than DM on every object"].verdict == "holds"
    at25 = f["On the N = 25 objects DM improves T over GM and calculates longer (verdict: the direction)"]
    assert (
        at25.verdict == "holds"
        and "obj1: 10.0% better T at 30.0x the calc time" in at25.here
        and "obj2: 15.0% better" in at25.here
    )
    assert f["RS_GM1 gives a shorter working time than GM on every object"].verdict == "n/a"

    records[3] = _record("obj2", "dm", 4.2, 50.0)  # DM worse than GM on obj2
    first = _by_claim(records)["DM gives a shorter working time than GM on every object"]
    assert first.verdict == "partly (1 of 2)" and "not: obj2 (dm vs gm)" in first.here

    records[1] = _record("obj1", "dm", None, 30.0)  # no DM solution on obj1: that comparison is not possible
    first = _by_claim(records)["DM gives a shorter working time than GM on every object"]
    assert first.verdict == "does not hold" and first.here.startswith("0 of 1")


def test_failed_rows_are_listed_and_not_averaged(tmp_path):
    records = [_record("obj1", "gm", 4.0, 1.0), _record("obj1", "dm", None, 9.0)]
    write_results(tmp_path / "results.csv", records)
    text = build_report(tmp_path).read_text()
    assert "## Failed runs" in text and "| obj1 | dm | 0 | infeasible |" in text
    t_table = text.split("## Working time T [s] (Fig. 6)")[1].split("##")[0]
    assert "| dm | - (1 failed) |" in t_table


@pytest.mark.parametrize(
    ("text", "where"),
    [
        ("instance,N\nobj1,25\n", "header"),
        (None, "line 2 column N"),
    ],
)
def test_a_bad_results_csv_is_an_input_error(tmp_path, text, where):
    from armtable.planners.fileio import InputError

    path = tmp_path / "results.csv"
    if text is None:
        write_results(path, [_record("obj1", "gm", 4.0, 1.0)])
        text = path.read_text().replace("obj1,25,", "obj1,twenty-five,")
    path.write_text(text)
    with pytest.raises(InputError, match=where):
        build_report(tmp_path)
