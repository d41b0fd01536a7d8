"""Learning that works: a short MaskablePPO run beats random orders and greedy_move on a tiny fixed set.

The objects (6 goals each) are ones where greedy_move is not optimal: a brute force over every
order (GM placement) finds quicker ones. Behaviour cloning of greedy_move, then PPO in the env on
its own reward, must end below greedy_move's T and below the mean of random orders, with every
plan verified. The policy is read back from its weights-only policy file.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from armtable.agents.baselines import GreedyMoveOrder
from armtable.agents.evaluate import solve_with
from armtable.agents.policies import load_agent, placed_working_times
from armtable.agents.ppo import PPOConfig, train_ppo
from armtable.planners.problem.generator import random_instance
from armtable.planners.problem.instance import save_instance
from armtable.planners.verify import verify_solution

pytestmark = pytest.mark.slow  # a training run of about half a minute

SEEDS = (0, 4)


@pytest.fixture(scope="module")
def tiny_set(tmp_path_factory: pytest.TempPathFactory) -> tuple[list, Path]:
    folder = tmp_path_factory.mktemp("tiny_set")
    instances = [random_instance(6, np.random.default_rng(s), name=f"tiny{s}") for s in SEEDS]
    for inst in instances:
        save_instance(inst, folder / f"{inst.name}.json")
    return instances, folder


@pytest.fixture(scope="module")
def trained(tiny_set, tmp_path_factory: pytest.TempPathFactory) -> Path:
    _, folder = tiny_set
    out = tmp_path_factory.mktemp("tiny_run")
    config = PPOConfig(timesteps=3000, instances=(str(folder),), n_goals=(6, 6), max_goals=6, imitation_episodes=16,
                       imitation_epochs=20, n_envs=2, n_steps=64, batch_size=64, n_epochs=4, eval_freq=128,
                       checkpoint_freq=10**6, embed_dim=32, learning_rate=3e-4, clip_range=0.2,
                       ent_coef=0.01)  # fmt: skip
    train_ppo(config, out, progress=False)
    return out


def test_a_short_run_beats_random_orders_and_greedy_move(tiny_set, trained):
    instances, _ = tiny_set
    agent = load_agent(trained / "best_model.zip")  # through best_model.policy.pt, weights only
    rng = np.random.default_rng(0)
    learned, greedy, random_mean = [], [], []
    for inst in instances:
        solution = solve_with(agent, inst, placement="gm")
        assert verify_solution(inst, solution.to_dict()).valid
        learned.append(solution.working_time)
        greedy.append(placed_working_times(inst, [GreedyMoveOrder().plan(inst).order])[0])
        randoms = placed_working_times(inst, [list(rng.permutation(inst.n_goals)) for _ in range(32)])
        random_mean.append(randoms[np.isfinite(randoms)].mean())
    assert np.mean(learned) < np.mean(greedy) < np.mean(random_mean)


def test_the_learning_curve_starts_at_the_clone_and_the_best_is_what_was_saved(trained):
    curve = json.loads((trained / "learning_curve.json").read_text())
    summary = json.loads((trained / "summary.json").read_text())
    assert curve[0]["steps"] == 0 and curve[0]["mean_return"] == summary["validation_return_cloned"]
    assert [p["steps"] for p in curve] == sorted(p["steps"] for p in curve)
    assert summary["best"]["mean_return"] == max(p["mean_return"] for p in curve)
    assert (trained / "best_model.policy.pt").is_file()
