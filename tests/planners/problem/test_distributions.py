"""Broader object distributions: face weights, standoff ranges, the ``distribution`` record.

The defaults must reproduce the instances armtable 0.3.0 made (``data/default_instances.json``,
written by the generator before these options existed), goal for goal and bit for bit.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from armtable.planners.fileio import InputError
from armtable.planners.problem.generator import (
    apportion,
    check_face_weights,
    check_standoff,
    describe_distribution,
    parse_face_weights,
    random_instance,
)
from armtable.planners.problem.instance import FACES, Instance, load_instance, save_instance

GOLDEN = json.loads((Path(__file__).parent / "data" / "default_instances.json").read_text())
EVEN_RANDOM_SPIN = "faces=top:1,+x:1,-x:1,+y:1,-y:1;spin=random;standoff=0.01"


def _without_cell(inst: Instance) -> dict:
    data = inst.to_dict()
    del data["cell"]
    return data


def face_distances(inst: Instance) -> np.ndarray:
    """``(N,)`` each goal's distance outside its face of the workpiece box (m)."""
    wp = inst.cell.workpiece_box()
    half, center = 0.5 * np.asarray(wp.size), np.asarray(wp.center)
    out = []
    for goal in inst.goals:
        p = np.asarray(goal.position) - center
        if goal.face == "top":
            out.append(p[2] - half[2])
        else:
            axis = 0 if "x" in goal.face else 1
            sign = 1.0 if goal.face[0] == "+" else -1.0
            out.append(sign * p[axis] - half[axis])
    return np.array(out)


@pytest.mark.parametrize("case", GOLDEN["cases"], ids=lambda c: f"n{c['n_goals']}_s{c['seed']}_spin{c['random_spin']}")
def test_defaults_reproduce_the_instances_of_0_3_0_exactly(case):
    inst = random_instance(case["n_goals"], np.random.default_rng(case["seed"]), name=case["instance"]["name"],
                           random_spin=case["random_spin"])  # fmt: skip
    expected = dict(case["instance"])
    if case["random_spin"]:  # the same goals, and now a record that the spin was random
        expected["distribution"] = EVEN_RANDOM_SPIN
    assert _without_cell(inst) == expected  # floats compared exactly (JSON keeps every bit of a double)
    assert inst.distribution == (EVEN_RANDOM_SPIN if case["random_spin"] else None)


def test_equal_weights_and_the_old_offset_name_are_the_default_exactly():
    case = GOLDEN["cases"][1]
    name, n, seed = case["instance"]["name"], case["n_goals"], case["seed"]
    for kwargs in ({"face_weights": dict.fromkeys(FACES, 2.5)}, {"offset": 0.010}, {"standoff": (0.010, 0.010)}):
        inst = random_instance(n, np.random.default_rng(seed), name=name, **kwargs)
        assert _without_cell(inst) == case["instance"], kwargs


def test_apportion_with_equal_weights_is_the_old_even_split():
    for k in range(1, 6):
        for n in range(0, 61):
            assert apportion(n, [1.0] * k) == [n // k + (i < n % k) for i in range(k)]


def test_apportion_is_proportional_within_one_and_gives_zero_weights_nothing():
    assert apportion(100, [4, 1]) == [80, 20]
    assert apportion(7, [4, 1]) == [6, 1]  # quotas 5.6 and 1.4
    assert apportion(10, [0, 3, 0, 1, 1]) == [0, 6, 0, 2, 2]
    rng = np.random.default_rng(3)
    for _ in range(200):
        w = rng.uniform(0, 5, size=5) * (rng.random(5) < 0.7)
        if not w.any():
            continue
        n = int(rng.integers(0, 200))
        shares = apportion(n, w.tolist())
        assert sum(shares) == n
        quotas = n * w / w.sum()
        assert np.all(np.abs(np.array(shares) - quotas) < 1 + 1e-9)
        assert all(s == 0 for s, x in zip(shares, w, strict=True) if x == 0)


def test_a_face_listed_twice_gets_two_shares_as_before():
    inst = random_instance(8, np.random.default_rng(17), faces=("top", "top", "+x", "-y"))
    assert inst.faces() == ["top"] * 4 + ["+x"] * 2 + ["-y"] * 2
    assert inst.distribution == "faces=top:2,+x:1,-y:1;spin=fixed;standoff=0.01"


def test_face_weights_set_the_goals_per_face():
    inst = random_instance(20, np.random.default_rng(5), face_weights={"top": 4, "+x": 1, "-x": 0})
    assert Counter(inst.faces()) == {"top": 16, "+x": 4}
    assert [g.id for g in inst.goals] == [f"g{i:02d}" for i in range(1, 21)]
    assert inst.distribution == "faces=top:4,+x:1;spin=fixed;standoff=0.01"
    assert np.allclose(face_distances(inst), 0.010)


def test_standoff_range_is_drawn_per_goal_within_it():
    inst = random_instance(15, np.random.default_rng(6), standoff=(0.005, 0.03), random_spin=True)
    d = face_distances(inst)
    assert np.all(d >= 0.005 - 1e-12) and np.all(d <= 0.03 + 1e-12)
    assert d.max() - d.min() > 0.01, "drawn, not fixed"
    assert inst.distribution == "faces=top:1,+x:1,-x:1,+y:1,-y:1;spin=random;standoff=0.005-0.03"
    fixed = random_instance(5, np.random.default_rng(6), standoff=0.02)
    assert np.allclose(face_distances(fixed), 0.02, atol=1e-12)
    again = random_instance(15, np.random.default_rng(6), standoff=(0.005, 0.03), random_spin=True)
    assert again.to_dict() == inst.to_dict()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"face_weights": {"bottom": 1}}, "unknown face"),
        ({"face_weights": {"top": -1}}, ">= 0"),
        ({"face_weights": {"top": math.nan}}, "finite"),
        ({"face_weights": {"top": math.inf}}, "finite"),
        ({"face_weights": {"top": True}}, "number"),
        ({"face_weights": {"top": 0, "+x": 0.0}}, "all 0"),
        ({"face_weights": {"top": 1}, "faces": ("top",)}, "not both"),
        ({"faces": ("top", "side")}, "unknown face .side."),
        ({"faces": ()}, "at least one face"),
        ({"standoff": (0.02, 0.01)}, "low <= high"),
        ({"standoff": (0.0, 0.01)}, r"\[0.001, 0.2\]"),
        ({"standoff": math.nan}, r"\[0.001, 0.2\]"),
        ({"standoff": (0.01, 0.02, 0.03)}, "pair"),
        ({"standoff": 0.02, "offset": 0.01}, "not both"),
    ],
)
def test_bad_distribution_options_are_value_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        random_instance(5, np.random.default_rng(0), **kwargs)


def test_parse_face_weights():
    assert parse_face_weights("top=4,+x=1,-x=1") == {"top": 4.0, "+x": 1.0, "-x": 1.0, "+y": 0.0, "-y": 0.0}
    assert parse_face_weights(" -y = 0.5 ") == check_face_weights({"-y": 0.5})
    for text, match in [("top=4,x=1", "unknown face"), ("top=four", "expected a number"), ("top", "FACE=WEIGHT"),
                        ("top=0,-x=0", "all 0"), ("top=1,top=2", "twice"), ("top=nan", "finite"),
                        ("top=-1", ">= 0"), ("", "FACE=WEIGHT")]:  # fmt: skip
        with pytest.raises(ValueError, match=match):
            parse_face_weights(text)


def test_check_standoff_and_describe():
    assert check_standoff(0.01) == (0.01, 0.01)
    assert check_standoff([0.005, 0.02]) == (0.005, 0.02)
    weights = check_face_weights({"top": 4, "+x": 1})
    assert describe_distribution(weights, random_spin=True, standoff=(0.005, 0.02)) == (
        "faces=top:4,+x:1;spin=random;standoff=0.005-0.02"
    )


def test_distribution_round_trips_and_old_files_read_as_none(tmp_path):
    inst = random_instance(6, np.random.default_rng(2), face_weights={"top": 1, "-y": 2}, standoff=(0.01, 0.02))
    assert inst.to_dict()["distribution"] == "faces=top:1,-y:2;spin=fixed;standoff=0.01-0.02"
    assert Instance.from_dict(inst.to_dict()) == inst
    assert load_instance(save_instance(inst, tmp_path / "i.json")) == inst
    old = inst.to_dict()
    del old["distribution"]  # a file of 0.3.0
    assert Instance.from_dict(old).distribution is None
    assert "distribution" not in Instance.from_dict(old).to_dict()
    assert Instance.from_dict({**old, "distribution": None}).distribution is None


@pytest.mark.parametrize("bad", ["", "a\nb", "x" * 201, 7, ["faces=top:1"]])
def test_a_bad_distribution_record_is_an_input_error_naming_it(bad):
    data = random_instance(3, np.random.default_rng(1)).to_dict() | {"distribution": bad}
    with pytest.raises(InputError, match="distribution"):
        Instance.from_dict(data, "f.json")
