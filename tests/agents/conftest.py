"""Shared pieces of the agent tests: tiny instances and a pointer checkpoint trained in seconds."""

from __future__ import annotations

import os

os.environ.setdefault("MPLBACKEND", "Agg")

from pathlib import Path

import numpy as np
import pytest

from armtable.agents.attention import AttentionConfig
from armtable.agents.reinforce import ReinforceConfig, train_reinforce
from armtable.planners.problem.generator import random_instance
from armtable.planners.problem.instance import Instance

#: A small model: the tests check behaviour, not quality.
SMALL_MODEL = AttentionConfig(embed_dim=32, n_heads=4, n_layers=2, ff_dim=64)


def tiny_config(**changes) -> ReinforceConfig:
    """A run of a few seconds on objects of 5..7 goals."""
    base = dict(timesteps=800, n_goals=(5, 7), pool_size=6, val_size=4, batch_size=4, samples=4, epoch_batches=3,
                imitation_batches=3, model=SMALL_MODEL)  # fmt: skip
    return ReinforceConfig(**{**base, **changes})


@pytest.fixture(scope="session")
def pointer_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The run directory of a tiny pointer training (imitation, then REINFORCE)."""
    out = tmp_path_factory.mktemp("pointer")
    train_reinforce(tiny_config(), out, progress=False)
    return out


@pytest.fixture(scope="session")
def small_instances() -> list[Instance]:
    """Two held-out objects of 6 and 8 goals (seeds no pool uses)."""
    return [random_instance(n, np.random.default_rng(8000 + n), name=f"held_n{n}") for n in (6, 8)]
