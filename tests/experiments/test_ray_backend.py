"""The Ray backend on a local Ray instance gives the local backend's rows (all but calc time)."""

from __future__ import annotations

import pytest

from armtable.experiments.records import read_results
from armtable.experiments.runner import run_suite
from armtable.planners.fileio import read_json

pytestmark = pytest.mark.slow  # Ray: starts a local cluster

pytest.importorskip("ray", reason="ray is not installed (pip install 'armtable[ray]')")


def _comparable(out):
    rows = []
    for r in read_results(out / "results.csv"):
        solution = read_json(out / r.solution)
        row = r.to_row()
        del row["calc_time_s"]
        rows.append((row, solution["order"], solution["path"]))
    return rows


def test_ray_gives_the_same_rows_as_local(tiny_suite, local_run, tmp_path, monkeypatch):
    monkeypatch.delenv("ARMTABLE_RAY_ADDRESS", raising=False)
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    out = tmp_path / "ray"
    run_suite(str(tiny_suite), out, workers=2, backend="ray", progress=False)
    import ray

    assert not ray.is_initialized(), "the local Ray instance started by the runner was not shut down"
    assert _comparable(out) == _comparable(local_run)
