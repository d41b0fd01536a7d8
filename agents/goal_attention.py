"""A size-invariant MaskablePPO policy for ``armtable/GoalOrdering-v1``: one shared head scores every goal.

SB3's ``MultiInputPolicy`` flattens the padded observation into one vector and maps it to
``max_goals`` logits with a dense layer: what it learns for goal 7 says nothing about goal 8,
and a policy trained on N = 10..25 has never seen the slots 26..75 filled. Here every goal is a
token of the same per-goal features; a transformer encoder (self-attention over the goals and
one token of the arm's state) mixes them, and one shared head scores each goal against the
state token, so the same weights serve any N up to the observation's ``max_goals`` (and a
policy file can be loaded for another ``max_goals``: no weight depends on it). The critic pools
the tokens of the unvisited goals (mean and max) with the state token.

Per-goal features (:data:`GOAL_FEATURES`, 20): position (3, m, workpiece frame), approach axis
(3), face one-hot (5), valid, visited, ``move_time`` (s; v1: the exact collision-free time
where checked, else its lower bound), ``move_exact``, allowed, position relative to the TCP (3,
m) and its length (m). State features (:data:`STATE_FEATURES`, 11): the configuration (7, rad),
the TCP position (3, m) and the fraction of goals still to visit. Shapes below: B the batch, M
``max_goals``, d ``embed_dim``.

Use it by name through :data:`POLICY_KWARGS`-style ``policy_kwargs`` or the class itself::

    MaskablePPO(GoalAttentionPolicy, env, policy_kwargs={"embed_dim": 64})
"""

from __future__ import annotations

import math
from typing import Any

import torch
from gymnasium import spaces
from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

__all__ = ["GOAL_FEATURES", "STATE_FEATURES", "GoalAttentionPolicy", "GoalTokens"]

#: Features per goal token.
GOAL_FEATURES = 20
#: Features of the state token.
STATE_FEATURES = 11


class GoalTokens(BaseFeaturesExtractor):
    """The Dict observation of ``GoalOrdering-v1`` as flat ``(B, M * GOAL_FEATURES + STATE_FEATURES + M)``.

    Layout: the goal tokens (goal-major), the state token, then the padding mask (1 for real
    goals). SB3 needs one flat feature vector; :class:`GoalAttention` reshapes it back.
    """

    def __init__(self, observation_space: spaces.Dict) -> None:
        self.max_goals = int(observation_space["goal_valid"].shape[0])
        if "move_time" not in observation_space.spaces:
            raise ValueError("GoalTokens needs a GoalOrdering observation (no move_time entry)")
        super().__init__(observation_space, self.max_goals * (GOAL_FEATURES + 1) + STATE_FEATURES)

    def forward(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        b, m = obs["goal_valid"].shape
        position = obs["goal_position"].reshape(b, m, 3)
        tcp = obs["tcp_position"]
        relative = position - tcp[:, None, :]
        valid, visited = obs["goal_valid"], obs["visited"]
        exact = obs.get("move_exact", torch.ones_like(valid))
        goals = torch.cat([position, obs["goal_axis"].reshape(b, m, 3), obs["goal_face"].reshape(b, m, -1),
                           valid[..., None], visited[..., None], obs["move_time"][..., None], exact[..., None],
                           obs["action_mask"][..., None], relative, relative.norm(dim=-1, keepdim=True)],
                          dim=-1)  # fmt: skip
        left = ((valid - visited).clamp(min=0).sum(1, keepdim=True) / valid.sum(1, keepdim=True).clamp(min=1))
        state = torch.cat([obs["configuration"], tcp, left], dim=-1)
        return torch.cat([goals.reshape(b, -1), state, valid], dim=-1)


class GoalAttention(nn.Module):
    """SB3's ``mlp_extractor`` slot: ``(B, features) -> (logits (B, M), value latent (B, 3d))``.

    ``latent_dim_pi`` is M: the actor's latent *is* the logits (the policy's ``action_net`` is the
    identity), one per goal from one shared scoring head. A goal's logit is a prior, minus
    ``exp(log_sharpness)`` (1/s, learned; ``prior_sharpness`` at the start) times its
    ``move_time``, plus the learned score, whose last layer starts at zero: an untrained policy
    is a softened greedy_move on the observed move times, and learning changes it where the
    quickest move is not the best.
    """

    def __init__(self, max_goals: int, embed_dim: int = 64, heads: int = 4, layers: int = 2,
                 prior_sharpness: float = 50.0) -> None:  # fmt: skip
        super().__init__()
        self.max_goals = max_goals
        self.latent_dim_pi = max_goals
        self.latent_dim_vf = 3 * embed_dim
        self.goal_in = nn.Linear(GOAL_FEATURES, embed_dim)
        self.state_in = nn.Linear(STATE_FEATURES, embed_dim)
        layer = nn.TransformerEncoderLayer(embed_dim, heads, dim_feedforward=2 * embed_dim, dropout=0.0,
                                           batch_first=True, norm_first=True)  # fmt: skip
        self.encoder = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)
        self.score = nn.Sequential(nn.Linear(2 * embed_dim + 1, embed_dim), nn.ReLU(), nn.Linear(embed_dim, 1))
        nn.init.zeros_(self.score[-1].weight)  # the learned score starts at 0: the prior alone
        nn.init.zeros_(self.score[-1].bias)
        self.log_sharpness = nn.Parameter(torch.tensor(math.log(prior_sharpness)))

    def _encode(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """Goal tokens ``(B, M, d)``, state token ``(B, d)``, raw goal features ``(B, M, F)``, valid ``(B, M)``."""
        b, m = features.shape[0], self.max_goals
        goals = features[:, : m * GOAL_FEATURES].reshape(b, m, GOAL_FEATURES)
        state = features[:, m * GOAL_FEATURES : m * GOAL_FEATURES + STATE_FEATURES]
        valid = features[:, m * GOAL_FEATURES + STATE_FEATURES :] > 0.5
        tokens = torch.cat([self.state_in(state)[:, None, :], self.goal_in(goals)], dim=1)
        pad = torch.cat([torch.zeros(b, 1, dtype=torch.bool, device=features.device), ~valid], dim=1)
        out = self.encoder(tokens, src_key_padding_mask=pad)
        return out[:, 1:], out[:, 0], goals, valid

    def _logits(self, goal: torch.Tensor, state: torch.Tensor, raw: torch.Tensor) -> torch.Tensor:
        move_time = raw[..., 13:14]  # the feature greedy_move decides by, straight into the head
        pair = torch.cat([goal, state[:, None, :].expand_as(goal), move_time], dim=-1)
        prior = -self.log_sharpness.exp() * move_time.squeeze(-1)  # the quicker the move, the likelier
        return prior + self.score(pair).squeeze(-1)

    def _value_latent(self, goal: torch.Tensor, state: torch.Tensor, raw: torch.Tensor, valid: torch.Tensor
                      ) -> torch.Tensor:  # fmt: skip
        todo = (valid & (raw[..., 12] < 0.5)).unsqueeze(-1)  # real and not visited
        count = todo.sum(1).clamp(min=1)
        mean = (goal * todo).sum(1) / count
        peak = goal.masked_fill(~todo, -1e4).amax(1).masked_fill(todo.sum(1) == 0, 0.0)
        return torch.cat([state, mean, peak], dim=-1)

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        goal, state, raw, valid = self._encode(features)
        return self._logits(goal, state, raw), self._value_latent(goal, state, raw, valid)

    def forward_actor(self, features: torch.Tensor) -> torch.Tensor:
        goal, state, raw, _ = self._encode(features)
        return self._logits(goal, state, raw)

    def forward_critic(self, features: torch.Tensor) -> torch.Tensor:
        goal, state, raw, valid = self._encode(features)
        return self._value_latent(goal, state, raw, valid)


class GoalAttentionPolicy(MaskableActorCriticPolicy):
    """MaskablePPO's actor-critic with :class:`GoalTokens` and :class:`GoalAttention`: any N up to ``max_goals``.

    Keyword arguments beyond SB3's: ``embed_dim`` (d, 64), ``heads`` (4), ``layers`` (2),
    ``prior_sharpness`` (1/s, 50: see :class:`GoalAttention`), ``env_kwargs`` (the env settings
    the policy was trained with and must be run with, plain data, e.g. ``{"check_quickest":
    True}``; :class:`armtable.agents.policies.PPOOrderingAgent` makes its env with them). The
    value head is a small MLP over the pooled latent; weights keep PyTorch's default
    initialisation (``ortho_init=False``).
    """

    def __init__(self, observation_space: spaces.Dict, action_space: spaces.Discrete, lr_schedule: Any,
                 embed_dim: int = 64, heads: int = 4, layers: int = 2, prior_sharpness: float = 50.0,
                 env_kwargs: dict[str, Any] | None = None, **kwargs: Any) -> None:  # fmt: skip
        self.env_kwargs = dict(env_kwargs or {})
        self.embed_dim, self.heads, self.layers = int(embed_dim), int(heads), int(layers)
        self.prior_sharpness = float(prior_sharpness)
        kwargs.setdefault("ortho_init", False)
        kwargs["features_extractor_class"] = GoalTokens
        super().__init__(observation_space, action_space, lr_schedule, **kwargs)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(embed_dim=self.embed_dim, heads=self.heads, layers=self.layers,
                    prior_sharpness=self.prior_sharpness, env_kwargs=self.env_kwargs)  # fmt: skip
        return data

    def _build_mlp_extractor(self) -> None:
        self.mlp_extractor = GoalAttention(self.features_extractor.max_goals, self.embed_dim, self.heads, self.layers,
                                           self.prior_sharpness)  # fmt: skip

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        self.action_net = nn.Identity()  # the extractor's actor latent is already one logit per goal
        d = self.mlp_extractor.latent_dim_vf
        self.value_net = nn.Sequential(nn.Linear(d, self.embed_dim), nn.ReLU(), nn.Linear(self.embed_dim, 1))
        self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)
