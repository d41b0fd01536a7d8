"""Instances padded into one batch of torch tensors for the pointer model."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from armtable.agents.features import N_FEATURES, InstanceTensors

__all__ = ["Batch", "collate"]


@dataclass(frozen=True)
class Batch:
    """Instances padded to ``M + 1`` nodes, M the largest N: torch tensors.

    features ``(B, M + 1, F)``; distance ``(B, M + 1, M + 1)`` (s, 0 on padding);
    valid ``(B, M + 1)`` bool, True for home and the real goals; n_goals ``(B,)`` int64;
    scale ``(B,)`` (s): each instance's mean move time between distinct nodes.
    """

    features: torch.Tensor
    distance: torch.Tensor
    valid: torch.Tensor
    n_goals: torch.Tensor
    scale: torch.Tensor

    def __len__(self) -> int:
        return self.features.shape[0]


def collate(items: Sequence[InstanceTensors]) -> Batch:
    """Pad ``items`` to the largest of them (see :class:`Batch`)."""
    if not items:
        raise ValueError("collate needs at least one instance")
    size = max(it.n_goals for it in items) + 1
    b = len(items)
    features = np.zeros((b, size, N_FEATURES), dtype=np.float32)
    distance = np.zeros((b, size, size), dtype=np.float32)
    valid = np.zeros((b, size), dtype=bool)
    for k, it in enumerate(items):
        n1 = it.n_goals + 1
        features[k, :n1], distance[k, :n1, :n1], valid[k, :n1] = it.features, it.distance, True
    n_goals = torch.as_tensor([it.n_goals for it in items], dtype=torch.int64)
    scale = torch.as_tensor([max(float(it.distance.sum()) / (it.n_goals * (it.n_goals + 1)), 1e-6) for it in items])
    return Batch(torch.from_numpy(features), torch.from_numpy(distance), torch.from_numpy(valid), n_goals, scale)
