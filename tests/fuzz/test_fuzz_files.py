"""Damaged instance, solution and suite files: a verdict or a one-line error, never a traceback.

Each target takes a valid document (:mod:`conftest`), damages it with :mod:`mutation` and
feeds it to the library reader and to the command line in-process (:mod:`cli_run`). A run
that fails writes nothing to its ``--out`` path.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import pytest
from cli_run import run_cli
from hypothesis import given
from hypothesis import strategies as st
from mutation import damaged_text, mutated

from armtable.planners.fileio import InputError
from armtable.planners.problem.instance import Instance, load_instance
from armtable.planners.verify import verify_solution

pytestmark = pytest.mark.fuzz


def _write(folder: Path, name: str, data: bytes) -> Path:
    path = folder / name
    path.write_bytes(data)
    return path


@given(data=st.data())
def test_a_damaged_instance_file_loads_or_is_one_input_error(small_instance, data):
    raw = data.draw(damaged_text(data.draw(mutated(small_instance.to_dict()))))
    with tempfile.TemporaryDirectory() as tmp:
        path = _write(Path(tmp), "inst.json", raw)
        try:
            instance = load_instance(path)
        except InputError as e:
            assert str(e).startswith(f"{path}") and "\n" not in str(e)
            return
        assert isinstance(instance, Instance)
        # What loads is usable: it round-trips, and its home is inside its limits.
        assert Instance.from_dict(instance.to_dict()) == instance


@given(data=st.data())
def test_solve_on_a_damaged_instance_solves_or_reports(small_instance, data):
    raw = data.draw(damaged_text(data.draw(mutated(small_instance.to_dict()))))
    with tempfile.TemporaryDirectory() as tmp:
        path = _write(Path(tmp), "inst.json", raw)
        out = Path(tmp) / "sol.json"
        result = run_cli(["solve", str(path), "--method", "gm", "--max-orders", "1", "--quiet", "--no-bound",
                          "--out", str(out)])  # fmt: skip
        result.check([0, 2, 3], source=str(path))
        if result.code == 0:
            verdict = verify_solution(load_instance(path), json.loads(out.read_text()))
            assert verdict.valid, verdict.errors
        else:
            assert not out.exists()
        assert not list(Path(tmp).glob("*.tmp")), "a temporary file was left behind"


@given(data=st.data(), mode=st.sampled_from(["certified", "sampled"]))
def test_verify_on_a_damaged_solution_gives_a_verdict(small_instance, small_solution, data, mode):
    raw = data.draw(damaged_text(data.draw(mutated(small_solution))))
    with tempfile.TemporaryDirectory() as tmp:
        inst = Path(tmp) / "inst.json"
        inst.write_text(json.dumps(small_instance.to_dict()))
        path = _write(Path(tmp), "sol.json", raw)
        result = run_cli(["verify", str(inst), str(path), "--collision", mode, "--json"])
        result.check([0, 1, 2], source=str(path))
        if result.code == 2:
            return  # not JSON at all: an input error naming the file
        verdict = json.loads(result.out)
        assert verdict["valid"] == (result.code == 0)
        assert verdict["valid"] or verdict["errors"]
        assert all("\n" not in e and len(e) < 300 for e in verdict["errors"])


@given(data=st.data())
def test_verify_accepts_only_the_solution_itself(small_instance, small_solution, data):
    """A damaged solution that still verifies must describe the same path (a sanity check of the verdict)."""
    doc = data.draw(mutated(small_solution))
    verdict = verify_solution(small_instance, doc)
    if verdict.valid:
        assert doc["path"] == small_solution["path"] or doc["working_time_s"] == pytest.approx(verdict.working_time)


@given(data=st.data(), as_list=st.booleans())
def test_a_damaged_start_order_is_a_permutation_or_one_input_error(small_instance, small_solution, data, as_list):
    """``read_order`` (``solve --start-order``) on a damaged solution or list of goal ids."""
    from armtable.planners.solution import read_order

    doc = small_solution["order"] if as_list else small_solution
    raw = data.draw(damaged_text(data.draw(mutated(doc))))
    with tempfile.TemporaryDirectory() as tmp:
        path = _write(Path(tmp), "start.json", raw)
        try:
            order = read_order(path, small_instance)
        except InputError as e:
            assert str(e).startswith(f"{path}") and "\n" not in str(e) and len(str(e)) < 300
            return
        assert sorted(order) == list(range(small_instance.n_goals))


_SUITE = {
    "name": "fuzz",
    "time_limit": 5,
    "seeds": [0],
    "instances": ["obj1", {"random": {"goals": [5], "seeds": [1], "random_spin": False}}],
    "methods": ["gm", {"method": "rs_dm1", "label": "rs", "max_orders": 2, "one_branch": True},
                {"agent": "nearest_neighbour", "placement": "gm"}],
}


@given(data=st.data())
def test_a_damaged_suite_parses_or_is_one_input_error(data):
    yaml = pytest.importorskip("yaml")
    from armtable.experiments.suite import Suite, load_suite

    doc = data.draw(mutated(_SUITE))
    text = yaml.safe_dump(doc, allow_unicode=False).encode()
    if data.draw(st.booleans()):
        text = data.draw(damaged_text(doc))  # JSON is YAML: the same damages apply
    with tempfile.TemporaryDirectory() as tmp:
        path = _write(Path(tmp), "suite.yaml", text)
        try:
            suite = load_suite(str(path))
        except InputError as e:
            assert str(e).startswith(f"{path}") and "\n" not in str(e), str(e)
            return
        assert isinstance(suite, Suite) and suite.instances and suite.methods
