"""The logits a masked actor-critic policy gives one observation (shared by the policy tests)."""

from __future__ import annotations

import numpy as np
import torch
from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy


def policy_logits(policy: MaskableActorCriticPolicy, obs: dict[str, np.ndarray], mask: np.ndarray) -> np.ndarray:
    """``(A,)`` logits of ``policy`` on the single observation ``obs`` with action mask ``mask``."""
    tensors = {k: torch.as_tensor(v)[None] for k, v in obs.items()}
    with torch.no_grad():
        dist = policy.get_distribution(tensors, action_masks=mask[None])
    return dist.distribution.logits[0].numpy()
