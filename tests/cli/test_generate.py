"""``armtable generate random``: face weights, standoff ranges, the distribution record, and errors."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from armtable.cli import build_parser, main
from armtable.planners.problem.generator import random_instance
from armtable.planners.problem.instance import load_instance

GOLDEN_FILE = Path(__file__).parents[1] / "planners" / "problem" / "data" / "default_instances.json"
GOLDEN = json.loads(GOLDEN_FILE.read_text())


def _error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    return err[0]


def _face_distance(inst, goal) -> float:
    wp = inst.cell.workpiece_box()
    p, half = np.asarray(goal.position) - np.asarray(wp.center), 0.5 * np.asarray(wp.size)
    if goal.face == "top":
        return p[2] - half[2]
    axis, sign = (0 if "x" in goal.face else 1), (1.0 if goal.face[0] == "+" else -1.0)
    return sign * p[axis] - half[axis]


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["--face-weights", "top=4,-x=1"], "top=4,-x=1"),
        (["--face-weights=-x=2"], "-x=2"),
        (["--face-weights=-x=2,+y=1"], "-x=2,+y=1"),
    ],
)
def test_face_weights_with_a_dash_parse_as_one_argument(argv, expected):
    args = build_parser().parse_args(["generate", "random", "--goals", "5", *argv, "--out", "x"])
    assert args.face_weights == expected


def test_defaults_write_the_instance_of_0_3_0(tmp_path):
    case = GOLDEN["cases"][1]
    out = tmp_path / "g.json"
    argv = ["generate", "random", "--goals", str(case["n_goals"]), "--seed", str(case["seed"]),
            "--name", case["instance"]["name"], "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    data = json.loads(out.read_text())
    del data["cell"]
    assert data == case["instance"]


def test_face_weights_and_standoff_reach_the_instance(tmp_path):
    out = tmp_path / "w.json"
    argv = ["generate", "random", "--goals", "10", "--seed", "3", "--face-weights", "top=4,-x=1",
            "--standoff", "0.005", "0.02", "--random-spin", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    inst = load_instance(out)
    assert Counter(inst.faces()) == {"top": 8, "-x": 2}
    assert inst.distribution == "faces=top:4,-x:1;spin=random;standoff=0.005-0.02"
    assert all(0.005 - 1e-12 <= _face_distance(inst, g) <= 0.02 + 1e-12 for g in inst.goals)
    same = random_instance(10, np.random.default_rng(3), name="random_n10_s3", face_weights={"top": 4, "-x": 1},
                           standoff=(0.005, 0.02), random_spin=True)  # fmt: skip
    assert inst == same


def test_face_weights_equals_form_with_a_leading_dash_generates(tmp_path):
    out = tmp_path / "d.json"
    assert main(["generate", "random", "--goals", "4", "--face-weights=-x=2,+y=2", "--out", str(out)]) == 0
    inst = load_instance(out)
    assert Counter(inst.faces()) == {"-x": 2, "+y": 2}
    assert inst.distribution == "faces=-x:2,+y:2;spin=fixed;standoff=0.01"


@pytest.mark.parametrize(
    ("flags", "field", "reason"),
    [
        (["--face-weights", "top=1,bottom=1"], "--face-weights", "unknown face"),
        (["--face-weights", "top=abc"], "--face-weights", "expected a number"),
        (["--face-weights", "top=0,+x=0"], "--face-weights", "all 0"),
        (["--face-weights", "top=inf"], "--face-weights", "finite"),
        (["--face-weights", "top"], "--face-weights", "FACE=WEIGHT"),
        (["--standoff", "0.02", "0.01"], "--standoff", "exceeds"),
        (["--standoff", "0", "0.01"], "--standoff", "[0.001, 0.2]"),
        (["--standoff", "0.01", "nan"], "--standoff", "[0.001, 0.2]"),
        (["--standoff", "0.01"], "--standoff", "expected 2 arguments"),
    ],
)
def test_bad_distribution_flags_are_one_line_naming_the_flag(tmp_path, capsys, flags, field, reason):
    out = tmp_path / "bad"
    assert main(["generate", "random", "--goals", "5", *flags, "--out", str(out)]) == 2
    line = _error_line(capsys)
    assert field in line and reason in line
    assert not out.exists()


@pytest.mark.parametrize("flags", [["--face-weights", "top=1"], ["--standoff", "0.01", "0.02"]])
def test_distribution_flags_are_refused_for_the_paper_objects(tmp_path, capsys, flags):
    assert main(["generate", "paper", *flags, "--out", str(tmp_path / "p")]) == 2
    assert flags[0] in _error_line(capsys)
    assert not (tmp_path / "p").exists()
