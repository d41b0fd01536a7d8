"""REINFORCE training: it learns, its checkpoints load, and a resumed run equals an uninterrupted one."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
import torch

from armtable.agents.attention import AttentionConfig
from armtable.agents.batch import collate
from armtable.agents.features import instance_tensors
from armtable.agents.reinforce import load_attention, train_reinforce
from armtable.envs.generator import RandomInstanceGenerator
from tests.agents.conftest import tiny_config

pytestmark = pytest.mark.slow  # REINFORCE training runs


def _tour_cost(distance: np.ndarray, order) -> float:
    tour = [0, *[g + 1 for g in order], 0]
    return float(sum(distance[a, b] for a, b in itertools.pairwise(tour)))


def test_short_reinforce_run_beats_a_random_policy_by_a_clear_margin(tmp_path):
    """One fixed 7-goal object; a policy that starts with no nearest-neighbour prior (w ~ 0)."""
    model = AttentionConfig(embed_dim=32, n_heads=4, n_layers=2, ff_dim=64, bias_init=1e-3)
    config = tiny_config(n_goals=(7, 7), pool_size=1, imitation_batches=0, timesteps=7 * 8 * 8 * 60, batch_size=8,
                         samples=8, epoch_batches=20, lr=3e-3, model=model)  # fmt: skip
    train_reinforce(config, tmp_path, progress=False)
    instance = RandomInstanceGenerator((7, 7), pool_size=1, pool_seed=config.pool_seed).pool_instance(0)
    item = instance_tensors(instance)
    policy, _ = load_attention(tmp_path / "final.pt")
    learned = _tour_cost(item.distance, policy.decode(collate([item]), greedy=True).orders[0].tolist())
    costs = [_tour_cost(item.distance, p) for p in itertools.permutations(range(7))]
    optimum, random_mean = min(costs), float(np.mean(costs))
    # A clear margin: the learned tour closes at least 3/4 of the gap between a random order and the optimum.
    assert learned - optimum <= 0.25 * (random_mean - optimum), (learned, optimum, random_mean)


def test_checkpoints_round_trip_and_record_the_run(pointer_run):
    summary = json.loads((pointer_run / "summary.json").read_text())
    config = json.loads((pointer_run / "config.json").read_text())
    assert summary["timesteps"] >= config["timesteps"] and summary["imitation_batches"] == config["imitation_batches"]
    final, meta = load_attention(pointer_run / "final.pt")
    state = torch.load(pointer_run / "final.pt", weights_only=True)
    for name, tensor in final.state_dict().items():
        assert torch.equal(tensor, state["model"][name])
    assert meta["steps"] == summary["timesteps"]
    best, _ = load_attention(pointer_run / "best.pt")
    assert list((pointer_run / "checkpoints").glob("*.pt")) and list((pointer_run / "tb").iterdir())
    # best.pt is a policy only (small): no optimizer or baseline state.
    assert "optimizer" not in torch.load(pointer_run / "best.pt", weights_only=True)
    assert best.config == final.config


def test_a_resumed_run_equals_an_uninterrupted_one(tmp_path):
    config = tiny_config(timesteps=500)
    train_reinforce(config, tmp_path / "whole", progress=False)
    first = tiny_config(timesteps=200)
    train_reinforce(first, tmp_path / "part", progress=False)
    resume_from = max((tmp_path / "part" / "checkpoints").glob("*.pt"), key=lambda p: p.stat().st_mtime)
    train_reinforce(config, tmp_path / "part", resume=resume_from, progress=False)
    a = torch.load(tmp_path / "whole" / "final.pt", weights_only=True)
    b = torch.load(tmp_path / "part" / "final.pt", weights_only=True)
    assert a["steps"] == b["steps"]
    for name in a["model"]:
        assert torch.allclose(a["model"][name], b["model"][name], atol=1e-6), name


def test_bad_checkpoints_are_named_errors(tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match=r"bad\.pt: checkpoint: not a readable checkpoint"):
        load_attention(bad)
    torch.save({"format": "something-else"}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match=r"other\.pt: format"):
        load_attention(tmp_path / "other.pt")
    with pytest.raises(ValueError, match="baseline must be"):
        tiny_config(baseline="none")
