"""Instance generators: the defaults as in 0.3.0, broader distributions, and mixtures of generators."""

from __future__ import annotations

import doctest
import json
from collections import Counter
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import armtable.envs.generator as generator_module
from armtable.envs.generator import FixedInstanceGenerator, MixtureGenerator, RandomInstanceGenerator
from armtable.planners.cell.model import default_cell
from armtable.planners.problem.generator import random_instance

GOLDEN = json.loads((Path(__file__).parent / "data" / "default_generator.json").read_text())


def _without_cell(inst) -> dict:
    data = inst.to_dict()
    del data["cell"]
    return data


@pytest.mark.parametrize("case", GOLDEN["cases"], ids=lambda c: c["kind"] + str(c.get("rng_seed", c.get("index"))))
def test_default_generator_draws_the_instances_of_0_3_0(case):
    if case["kind"] == "fresh":
        inst = RandomInstanceGenerator(tuple(case["n_goals"]))(np.random.default_rng(case["rng_seed"]))
    else:
        gen = RandomInstanceGenerator(case["n_goals"], pool_size=case["index"] + 1, pool_seed=case["pool_seed"])
        inst = gen.pool_instance(case["index"])
    assert _without_cell(inst) == case["instance"]
    assert inst.distribution is None


def test_broader_random_generator_passes_its_distribution_on():
    gen = RandomInstanceGenerator((6, 9), face_weights={"top": 2, "-y": 1}, standoff=(0.005, 0.02),
                                  random_spin=True, pool_size=3, pool_seed=1)  # fmt: skip
    assert "face_weights" in repr(gen) and "standoff=(0.005, 0.02)" in repr(gen)
    assert repr(RandomInstanceGenerator()) == "RandomInstanceGenerator(n_goals=(10, 25))"
    for inst in gen.build_pool():
        assert 6 <= inst.n_goals <= 9
        counts = Counter(inst.faces())
        assert set(counts) == {"top", "-y"} and counts["top"] == round(2 * inst.n_goals / 3)
        assert inst.distribution == "faces=top:2,-y:1;spin=random;standoff=0.005-0.02"
    rng = np.random.default_rng([1, 0])
    n = int(rng.integers(6, 10))
    again = random_instance(n, rng, name="pool1-0", face_weights={"top": 2, "-y": 1}, standoff=(0.005, 0.02),
                            random_spin=True)  # fmt: skip
    assert gen.pool_instance(0) == again


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"face_weights": {"side": 1}}, "unknown face"),
        ({"face_weights": {"top": 0}}, "all 0"),
        ({"face_weights": {"top": 1}, "faces": ("top",)}, "not both"),
        ({"standoff": (0.03, 0.01)}, "low <= high"),
        ({"standoff": 1.0}, "standoff"),
        ({"n_goals": (5, 3)}, "n_goals"),
    ],
)
def test_random_generator_checks_its_distribution_when_made(kwargs, match):
    with pytest.raises(ValueError, match=match):
        RandomInstanceGenerator(**kwargs)


@pytest.fixture(scope="module")
def components():
    top = RandomInstanceGenerator((3, 4), face_weights={"top": 1}, pool_size=2, pool_seed=3)
    side = RandomInstanceGenerator(5, face_weights={"+x": 1, "-x": 1}, standoff=(0.01, 0.02), pool_size=2,
                                   pool_seed=4)  # fmt: skip
    return top, side


def test_mixture_is_reproducible_and_draws_every_component(components):
    mix = MixtureGenerator(components)
    assert mix.max_goals == 5 and mix.cell == components[0].cell
    first = [mix(np.random.default_rng(s)) for s in range(12)]
    again = [mix(np.random.default_rng(s)) for s in range(12)]
    assert [i.to_dict() for i in first] == [i.to_dict() for i in again]
    seen = Counter(inst.distribution for inst in first)
    assert set(seen) == {"faces=top:1;spin=fixed;standoff=0.01", "faces=+x:1,-x:1;spin=fixed;standoff=0.01-0.02"}
    # One stream: the component, then the component's draw from the same generator.
    rng, ref = np.random.default_rng(99), np.random.default_rng(99)
    for _ in range(6):
        k = int(ref.choice(2, p=[0.5, 0.5]))
        assert mix(rng) == components[k](ref)


def test_mixture_weights_set_how_often_each_component_is_drawn(components):
    mix = MixtureGenerator(components, weights=[3, 1])
    rng = np.random.default_rng(0)
    counts = Counter(mix.component(rng) for _ in range(2000))
    assert 0.70 < counts[0] / 2000 < 0.80
    only_second = MixtureGenerator(components, weights=[0, 2.5])
    rng = np.random.default_rng(1)
    assert {only_second(rng).distribution for _ in range(10)} == {components[1].pool_instance(0).distribution}


def test_mixture_in_an_env_fixes_the_instance_by_the_reset_seed(components):
    env = gym.make("armtable/GoalOrdering-v0", generator=MixtureGenerator(components, weights=[1, 1]))
    names = []
    for seed in (5, 6, 7, 8, 5):
        env.reset(seed=seed)
        inst = env.unwrapped.state.instance
        names.append((inst.name, inst.distribution))
    assert names[0] == names[-1]
    assert len({d for _, d in names}) == 2, names  # both components over these seeds
    env.close()


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (([],), "at least one"),
        (([object()],), "InstanceGenerator"),
        (("gens", [1.0]), "weights for"),
        (("gens", [1.0, -1.0]), ">= 0"),
        (("gens", [0, 0]), "not all 0"),
        (("gens", [1.0, float("nan")]), "finite"),
        (("gens", [True, 1]), "numbers"),
    ],
)
def test_mixture_refuses_bad_components_and_weights(components, args, match):
    args = tuple(list(components) if a == "gens" else a for a in args)
    with pytest.raises(ValueError, match=match):
        MixtureGenerator(*args)


def test_mixture_components_must_share_a_cell(components):
    other = FixedInstanceGenerator([random_instance(3, np.random.default_rng(0), cell=default_cell("denso_vs6577"))])
    with pytest.raises(ValueError, match="one cell"):
        MixtureGenerator([components[0], other])


def test_generator_docstring_examples_run():
    result = doctest.testmod(generator_module, optionflags=doctest.ELLIPSIS)
    assert result.attempted >= 4 and result.failed == 0
