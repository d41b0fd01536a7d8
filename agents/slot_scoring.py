"""A MaskablePPO policy for ``armtable/TableAngle-v1``: one shared head scores every (table angle, IK branch) slot.

SB3's ``MultiInputPolicy`` maps the padded observation to the ``A * K`` slot logits with one
dense layer: what it learns for the slot at -35 deg says nothing about the slot at -30 deg,
and the goal entries it sees are padded to ``max_goals``. Here every slot is a token of the
same per-slot features, scored by one shared MLP together with an embedding of the stage (the
arm's configuration, the goal to place now, how much of the order is left), so the weights do
not depend on N, on ``max_goals`` or on which slot is which. The critic pools the hidden
features of the allowed slots (mean and max) with the stage embedding.

Per-slot features (:data:`SLOT_FEATURES`, 10): ``candidate_move_time`` (s),
``candidate_next_time`` (s, the collision-free lower bound of the next move), allowed,
sin and cos of the slot's table angle minus the current one, that difference / pi (the table
does not wrap), the branch rank / K, the slot's table angle / pi, and the move and next times
minus their smallest allowed value (s). Stage features (:data:`STAGE_FEATURES`, 19): the
configuration (7, rad), the goal to place now (position 3 m, approach axis 3, face one-hot 5)
and the share of the order still to place. A slot's logit is a prior, minus
``exp(log_sharpness)`` (1/s) times its move time (the rule of GM), plus the learned score, whose
last layer starts at zero: an untrained policy is a softened GM.

Use it by name in ``policy_kwargs`` or the class itself::

    MaskablePPO(SlotScoringPolicy, env, policy_kwargs={"hidden": 64, "max_branches": 8})
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

__all__ = ["SLOT_FEATURES", "STAGE_FEATURES", "SlotScoringPolicy", "SlotTokens"]

#: Features per slot token.
SLOT_FEATURES = 10
#: Features of the stage token.
STAGE_FEATURES = 19
_FACES = 5


class SlotTokens(BaseFeaturesExtractor):
    """The Dict observation of ``TableAngle-v1`` as flat ``(B, C * SLOT_FEATURES + STAGE_FEATURES)``.

    C = ``A * K`` slots, ``action = l * K + k`` (table angle ``lower + l * step``, k-th branch).
    Layout: the slot tokens (slot-major), then the stage token. ``lower`` and ``step`` (rad) are
    the env's table grid (the paper's: -pi and 5 deg).
    """

    def __init__(self, observation_space: spaces.Dict, max_branches: int = 8, lower: float = -math.pi,
                 step: float = math.radians(5.0)) -> None:  # fmt: skip
        if "candidate_move_time" not in observation_space.spaces:
            raise ValueError("SlotTokens needs a TableAngle observation (no candidate_move_time entry)")
        self.n_slots = int(observation_space["candidate_move_time"].shape[0])
        if self.n_slots % max_branches:
            raise ValueError(f"{self.n_slots} slots are not a multiple of max_branches = {max_branches}")
        super().__init__(observation_space, self.n_slots * SLOT_FEATURES + STAGE_FEATURES)
        slots = np.arange(self.n_slots)
        self.register_buffer("angle", torch.as_tensor(lower + step * (slots // max_branches), dtype=torch.float32))
        self.register_buffer("rank", torch.as_tensor((slots % max_branches) / max_branches, dtype=torch.float32))

    def forward(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        move, nxt, allowed = obs["candidate_move_time"], obs["candidate_next_time"], obs["action_mask"]
        b, c = move.shape
        q = obs["configuration"]
        delta = self.angle[None, :] - q[:, :1]
        big = torch.full_like(move, 1e3)
        rel_move = move - torch.where(allowed > 0.5, move, big).amin(1, keepdim=True).clamp(max=1e2)
        rel_next = nxt - torch.where(allowed > 0.5, nxt, big).amin(1, keepdim=True).clamp(max=1e2)
        slots = torch.stack([move, nxt, allowed, torch.sin(delta), torch.cos(delta), delta / math.pi,
                             self.rank.expand(b, c), (self.angle / math.pi).expand(b, c), rel_move * allowed,
                             rel_next * allowed], dim=-1)  # fmt: skip
        m = obs["next_goal"].shape[1]
        pick = obs["next_goal"][..., None]  # (B, M, 1) one-hot of the goal placed now
        position = (obs["goal_position"].reshape(b, m, 3) * pick).sum(1)
        axis = (obs["goal_axis"].reshape(b, m, 3) * pick).sum(1)
        face = (obs["goal_face"].reshape(b, m, _FACES) * pick).sum(1)
        valid = obs["goal_valid"]
        left = (valid - obs["visited"]).clamp(min=0).sum(1, keepdim=True) / valid.sum(1, keepdim=True).clamp(min=1)
        stage = torch.cat([q, position, axis, face, left], dim=-1)
        return torch.cat([slots.reshape(b, -1), stage], dim=-1)


class SlotScorer(nn.Module):
    """SB3's ``mlp_extractor`` slot: ``(B, features) -> (logits (B, C), value latent (B, 3h))``.

    ``latent_dim_pi`` is C: the actor's latent *is* the logits (``action_net`` is the identity).
    """

    def __init__(self, n_slots: int, hidden: int = 64, prior_sharpness: float = 50.0) -> None:
        super().__init__()
        self.n_slots = n_slots
        self.latent_dim_pi = n_slots
        self.latent_dim_vf = 3 * hidden
        self.stage_in, self.slot_in = self._encoder(hidden)
        self.value_stage_in, self.value_slot_in = self._encoder(hidden)  # the critic's own: no shared gradients
        self.score = nn.Linear(hidden, 1)
        nn.init.zeros_(self.score.weight)  # the learned score starts at 0: the prior alone
        nn.init.zeros_(self.score.bias)
        self.log_sharpness = nn.Parameter(torch.tensor(math.log(prior_sharpness)))

    @staticmethod
    def _encoder(hidden: int) -> tuple[nn.Module, nn.Module]:
        stage = nn.Sequential(nn.Linear(STAGE_FEATURES, hidden), nn.ReLU())
        slot = nn.Sequential(nn.Linear(SLOT_FEATURES + hidden, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU())
        return stage, slot

    def _encode(self, features: torch.Tensor, critic: bool = False) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Slot hidden ``(B, C, h)``, stage embedding ``(B, h)``, raw slot features ``(B, C, F)``.

        ``critic``: through the critic's own encoders (its gradients never reach the actor's).
        """
        b, c = features.shape[0], self.n_slots
        slots = features[:, : c * SLOT_FEATURES].reshape(b, c, SLOT_FEATURES)
        stage_in, slot_in = (self.value_stage_in, self.value_slot_in) if critic else (self.stage_in, self.slot_in)
        stage = stage_in(features[:, c * SLOT_FEATURES :])
        hidden = slot_in(torch.cat([slots, stage[:, None, :].expand(b, c, stage.shape[-1])], dim=-1))
        return hidden, stage, slots

    def _logits(self, hidden: torch.Tensor, slots: torch.Tensor) -> torch.Tensor:
        return -self.log_sharpness.exp() * slots[..., 0] + self.score(hidden).squeeze(-1)

    def _value_latent(self, hidden: torch.Tensor, stage: torch.Tensor, slots: torch.Tensor) -> torch.Tensor:
        allowed = (slots[..., 2] > 0.5).unsqueeze(-1)
        count = allowed.sum(1).clamp(min=1)
        mean = (hidden * allowed).sum(1) / count
        peak = hidden.masked_fill(~allowed, -1e4).amax(1).masked_fill(allowed.sum(1) == 0, 0.0)
        return torch.cat([stage, mean, peak], dim=-1)

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.forward_actor(features), self.forward_critic(features)

    def forward_actor(self, features: torch.Tensor) -> torch.Tensor:
        hidden, _, slots = self._encode(features)
        return self._logits(hidden, slots)

    def forward_critic(self, features: torch.Tensor) -> torch.Tensor:
        hidden, stage, slots = self._encode(features, critic=True)
        return self._value_latent(hidden, stage, slots)


class SlotScoringPolicy(MaskableActorCriticPolicy):
    """MaskablePPO's actor-critic with :class:`SlotTokens` and :class:`SlotScorer`: any N up to ``max_goals``.

    Keyword arguments beyond SB3's: ``hidden`` (h, 64), ``max_branches`` (K of the env, 8),
    ``table_lower`` / ``table_step`` (rad: the env's table grid, -pi and 5 deg),
    ``prior_sharpness`` (1/s, 50), ``env_kwargs`` (the env settings it was trained with and must
    be run with, plain data; :class:`armtable.agents.policies.PPOTableAngleAgent` makes its env
    with them). Weights keep PyTorch's default initialisation (``ortho_init=False``).
    """

    def __init__(self, observation_space: spaces.Dict, action_space: spaces.Discrete, lr_schedule: Any,
                 hidden: int = 64, max_branches: int = 8, table_lower: float = -math.pi,
                 table_step: float = math.radians(5.0), prior_sharpness: float = 50.0,
                 env_kwargs: dict[str, Any] | None = None, **kwargs: Any) -> None:  # fmt: skip
        self.env_kwargs = dict(env_kwargs or {})
        self.hidden, self.max_branches = int(hidden), int(max_branches)
        self.table_lower, self.table_step = float(table_lower), float(table_step)
        self.prior_sharpness = float(prior_sharpness)
        kwargs.setdefault("ortho_init", False)
        kwargs["features_extractor_class"] = SlotTokens
        kwargs["features_extractor_kwargs"] = {"max_branches": self.max_branches, "lower": self.table_lower,
                                               "step": self.table_step}  # fmt: skip
        super().__init__(observation_space, action_space, lr_schedule, **kwargs)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.pop("features_extractor_kwargs", None)
        data.update(hidden=self.hidden, max_branches=self.max_branches, table_lower=self.table_lower,
                    table_step=self.table_step, prior_sharpness=self.prior_sharpness,
                    env_kwargs=self.env_kwargs)  # fmt: skip
        return data

    def _build_mlp_extractor(self) -> None:
        self.mlp_extractor = SlotScorer(self.features_extractor.n_slots, self.hidden, self.prior_sharpness)

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        self.action_net = nn.Identity()  # the extractor's actor latent is already one logit per slot
        d = self.mlp_extractor.latent_dim_vf
        self.value_net = nn.Sequential(nn.Linear(d, self.hidden), nn.ReLU(), nn.Linear(self.hidden, 1))
        self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)
