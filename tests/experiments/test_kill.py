"""``armtable experiments run`` killed with SIGKILL, and two runners on one folder.

The runner is a real subprocess (``sys.executable -m armtable``), killed with SIGKILL (no
handler runs, nothing is flushed) at seeded random moments while it works, then run to
completion. Whatever moment the kill hit, the folder must hold every run exactly once, a
results.csv that parses with its header once, and only complete JSON files; a kill frees the
folder's lock. A second runner on a folder whose lock is held must exit 2 with one line.
"""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from armtable.cli import main
from armtable.experiments.records import CSV_COLUMNS, read_results

#: 12 cheap runs (gm, one order, N = 5..8): a fraction of a second each once numba's cache is warm.
SUITE = """\
name: kill
instances:
  - random: {goals: [5, 6, 7, 8], seeds: [1, 2, 3]}
methods:
  - {method: gm, max_orders: 1}
"""
KILLS = 3
HANG_GUARD_S = 300  # not a measurement: only stops a test that would otherwise wait for ever (a cold numba cache)


@pytest.fixture
def suite(tmp_path: Path) -> Path:
    path = tmp_path / "kill.yaml"
    path.write_text(SUITE)
    return path


def _command(suite: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "armtable", "experiments", "run", str(suite), "--out", str(out), "--workers", "1",
            *extra]  # fmt: skip


def _records(out: Path) -> set[str]:
    """The run ids with a record in ``runs/`` (write_atomic's temp files are ``.<name>.<random>.tmp``)."""
    return {p.stem for p in (out / "runs").glob("[!.]*.json")} if (out / "runs").is_dir() else set()


def _csv_run_ids(path: Path) -> list[str]:
    """The run_id column of results.csv, checking that it parses with one header and full rows."""
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    assert rows and tuple(rows[0]) == CSV_COLUMNS
    assert all(len(row) == len(CSV_COLUMNS) for row in rows[1:]), "a torn row"
    assert all(tuple(row) != CSV_COLUMNS for row in rows[1:]), "the header twice"
    return [row[CSV_COLUMNS.index("run_id")] for row in rows[1:]]


def _check_consistent(out: Path) -> None:
    """What any moment of a run (a kill included) may leave: complete files, each CSV row backed by a record."""
    for folder in ("runs", "solutions", "instances"):
        for path in (out / folder).glob("*") if (out / folder).is_dir() else []:
            if path.suffix == ".json" and not path.name.startswith("."):
                json.loads(path.read_text())  # a half-written file fails here
            else:
                assert path.name.startswith(".") and path.name.endswith(".tmp"), path
    if (out / "results.csv").exists():
        ids = _csv_run_ids(out / "results.csv")
        assert len(ids) == len(set(ids)), "a run twice in results.csv"
        assert set(ids) <= _records(out), "a row without its record"


@pytest.mark.slow  # five runner processes
def test_sigkill_at_random_moments_then_a_rerun_gives_every_run_once(suite, tmp_path):
    out = tmp_path / "out"
    rng = np.random.default_rng(20)
    kills = 0
    for _ in range(KILLS):
        done_before = _records(out)
        log = (tmp_path / f"kill{kills}.log").open("w")
        proc = subprocess.Popen(_command(suite, out, "--quiet"), stdout=log, stderr=subprocess.STDOUT)
        try:
            # Kill only a runner that is working: it got the lock (a killed predecessor's did not
            # block it) and stored a run; then wait a random moment more (inside a run, between
            # the files of one, while results.csv is rewritten...).
            deadline = time.monotonic() + HANG_GUARD_S
            while len(_records(out)) == len(done_before) and proc.poll() is None:
                assert time.monotonic() < deadline, "the runner stored no run"
                time.sleep(0.01)
            time.sleep(rng.uniform(0.0, 0.4))
        finally:
            proc.send_signal(signal.SIGKILL)
            proc.wait()
            log.close()
        assert proc.returncode == -signal.SIGKILL, (tmp_path / f"kill{kills}.log").read_text()
        kills += 1
        _check_consistent(out)
        assert len(_records(out)) > len(done_before)
    assert len(_records(out)) < 12, "the runs were too fast to kill the runner while it worked"

    # What a kill inside write_atomic leaves, wherever it hit (the report's figures included): the
    # next runner removes it under the lock.
    for stale in (".results.csv.k1ll3d.tmp", ".fig6_working_time.png.k1ll3d.tmp", "instances/.random_n5_s1.json.k1.tmp",
                  "solutions/.x.json.k1ll3d.tmp", "runs/.x.json.k1ll3d.tmp"):  # fmt: skip
        (out / stale).parent.mkdir(exist_ok=True)
        (out / stale).write_text("{half")
    finish = subprocess.run(_command(suite, out, "--quiet"), capture_output=True, text=True, timeout=HANG_GUARD_S)
    assert finish.returncode == 0, finish.stderr
    _check_consistent(out)
    planned = [run["run_id"] for run in json.loads((out / "suite.json").read_text())["runs"]]
    assert len(planned) == 12
    ids = _csv_run_ids(out / "results.csv")
    assert sorted(ids) == sorted(planned)  # every run exactly once
    assert _records(out) == set(planned)
    rows = read_results(out / "results.csv")
    assert all(r.valid for r in rows)
    for r in rows:
        solution = json.loads((out / r.solution).read_text())
        assert solution["working_time_s"] == pytest.approx(r.working_time_s)
    leftovers = [p.relative_to(out) for p in out.rglob("*.tmp")]
    assert not leftovers, f"temp files left after a complete run: {leftovers}"


def _hold_lock(out: Path) -> subprocess.Popen:
    """A process that takes ``out``'s lock (as a runner does) and sleeps; returns once it holds it."""
    code = ("import sys, time; from armtable.experiments.store import RunStore; "
            "store = RunStore(sys.argv[1]); store.lock(); print('locked', flush=True); time.sleep(600)")  # fmt: skip
    holder = subprocess.Popen([sys.executable, "-c", code, str(out)], stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "locked"
    return holder


def test_a_second_runner_exits_2_with_one_line_and_a_killed_holder_frees_the_folder(suite, tmp_path, capsys):
    out = tmp_path / "out"
    holder = _hold_lock(out)
    try:
        refused = subprocess.run(_command(suite, out), capture_output=True, text=True, timeout=HANG_GUARD_S)
        # `experiments report` writes in the folder too: refused the same way (in this process, fast).
        assert main(["experiments", "report", str(out)]) == 2
        assert capsys.readouterr().err.splitlines() == [
            f"armtable: error: {out}: DIR: another `experiments run` is working in this folder"
        ]
        assert holder.poll() is None  # still holding the lock
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
        holder.stdout.close()
    assert refused.returncode == 2
    assert refused.stderr.splitlines() == [
        f"armtable: error: {out}: --out: another `experiments run` is working in this folder"
    ]
    assert refused.stdout == ""
    assert sorted(p.name for p in out.iterdir()) == [".lock", "runs"]  # the refused runner wrote nothing

    # The holder died without unlocking: flock frees the lock with the process.
    small = tmp_path / "small.yaml"
    small.write_text(SUITE.replace("[5, 6, 7, 8], seeds: [1, 2, 3]", "[5], seeds: [1]"))
    finish = subprocess.run(_command(small, out, "--quiet"), capture_output=True, text=True, timeout=HANG_GUARD_S)
    assert finish.returncode == 0, finish.stderr
    assert len(read_results(out / "results.csv")) == 1
