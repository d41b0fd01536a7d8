"""The attention model of Kool et al. (ICLR 2019) for goal ordering, for any number of goals.

A transformer encoder embeds the nodes (home and the N goals, :mod:`armtable.agents.features`); a pointer
decoder then builds the order one goal at a time. At step t its context is the mean node
embedding, the embedding of the current node and that of home; a multi-head glimpse over the
node embeddings refines it, and single-head compatibilities, clipped by ``C tanh(.)``, give the
logits over the goals not visited yet. One change to Kool's decoder: each logit gets a bias
``-w * D[current, j] / TIME_SCALE`` from the move-time matrix, with a learned ``w > 0``, so the
policy starts near the nearest-neighbour rule and learns where to depart from it.

Shapes: B instances, M + 1 nodes (padded), d = ``embed_dim``. The decoded ``orders`` are
``(B, M)`` goal indices (0-based, ``-1`` after an instance's N goals); ``log_prob`` ``(B,)`` is the
sum over an instance's steps; ``cost`` ``(B,)`` (s) its tour length on the matrix, home to home.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import torch
from torch import nn

from armtable.agents.batch import Batch
from armtable.agents.features import N_FEATURES

__all__ = ["AttentionConfig", "AttentionModel", "Decoded"]


@dataclass(frozen=True)
class AttentionConfig:
    """Sizes of :class:`AttentionModel` (Kool et al.'s defaults but the feed-forward width)."""

    embed_dim: int = 128
    n_heads: int = 8
    n_layers: int = 3
    ff_dim: int = 256
    clip: float = 10.0
    bias_init: float = 5.0

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass
class Decoded:
    """The result of :meth:`AttentionModel.decode` (see the module docstring for shapes)."""

    orders: torch.Tensor
    log_prob: torch.Tensor
    cost: torch.Tensor


class AttentionModel(nn.Module):
    """Encoder-decoder pointer policy over the goals (see the module docstring)."""

    def __init__(self, config: AttentionConfig | None = None) -> None:
        super().__init__()
        self.config = c = config or AttentionConfig()
        if c.embed_dim % c.n_heads:
            raise ValueError(f"embed_dim {c.embed_dim} is not a multiple of n_heads {c.n_heads}")
        d = c.embed_dim
        self.embed = nn.Linear(N_FEATURES, d)
        layer = nn.TransformerEncoderLayer(d, c.n_heads, c.ff_dim, dropout=0.0, batch_first=True)
        self.encoder = nn.TransformerEncoder(layer, c.n_layers, enable_nested_tensor=False)
        self.context = nn.Linear(3 * d, d, bias=False)
        self.glimpse_kv = nn.Linear(d, 2 * d, bias=False)
        self.logit_k = nn.Linear(d, d, bias=False)
        self.glimpse_out = nn.Linear(d, d, bias=False)
        # Zero compatibilities at the start: the first policy is softmax(-w D / s), nearest-neighbour-like,
        # and learning moves away from it, rather than from a random policy.
        nn.init.zeros_(self.logit_k.weight)
        # softplus(raw) = bias_init at the start
        self.bias_raw = nn.Parameter(torch.tensor(math.log(math.expm1(c.bias_init))))

    @property
    def distance_weight(self) -> torch.Tensor:
        """``w`` of the logit bias ``-w * D / s``."""
        return nn.functional.softplus(self.bias_raw)

    def encode(self, batch: Batch) -> torch.Tensor:
        """``(B, M + 1, d)`` node embeddings; padding attends to nothing and is attended by none."""
        h = self.embed(batch.features)
        return self.encoder(h, src_key_padding_mask=~batch.valid)

    def decode(
        self, batch: Batch, *, greedy: bool = False, generator: torch.Generator | None = None,
        forced: torch.Tensor | None = None,
    ) -> Decoded:  # fmt: skip
        """Build one order per instance: argmax (``greedy``) or sampled from the policy (``generator``).

        With ``forced`` ``(B, M)`` (goal indices, ``-1`` after N), the orders are those (teacher
        forcing) and ``log_prob`` is their log-likelihood under the policy.
        """
        c = self.config
        h = self.encode(batch)
        bsz, size, d = h.shape
        heads, dh = c.n_heads, d // c.n_heads
        valid = batch.valid
        graph = (h * valid[..., None]).sum(1) / valid.sum(1, keepdim=True)
        g_key, g_val = self.glimpse_kv(h).chunk(2, dim=-1)
        g_key = g_key.view(bsz, size, heads, dh).transpose(1, 2)  # (B, H, M+1, dh)
        g_val = g_val.view(bsz, size, heads, dh).transpose(1, 2)
        l_key = self.logit_k(h)  # (B, M+1, d)
        rows = torch.arange(bsz)
        visited = ~valid.clone()
        visited[:, 0] = True  # home is never chosen while goals remain
        current = torch.zeros(bsz, dtype=torch.int64)
        weight = (self.distance_weight / batch.scale)[:, None]  # (B, 1)
        n_steps = size - 1
        orders = torch.full((bsz, n_steps), -1, dtype=torch.int64)
        log_prob = torch.zeros(bsz)
        cost = torch.zeros(bsz)
        for t in range(n_steps):
            active = batch.n_goals > t  # (B,)
            query = self.context(torch.cat([graph, h[rows, current], h[:, 0]], dim=-1))
            q = query.view(bsz, heads, 1, dh)
            scores = (q @ g_key.transpose(-1, -2)) / math.sqrt(dh)  # (B, H, 1, M+1)
            blocked = visited.clone()
            blocked[~active, 0] = False  # finished instances stay home (a no-op step)
            scores = scores.masked_fill(blocked[:, None, None, :], float("-inf"))
            glimpse = (torch.softmax(scores, dim=-1) @ g_val).reshape(bsz, d)
            glimpse = self.glimpse_out(glimpse)
            logits = (l_key @ glimpse[:, :, None]).squeeze(-1) / math.sqrt(d)
            logits = c.clip * torch.tanh(logits) - weight * batch.distance[rows, current]
            logits = logits.masked_fill(blocked, float("-inf"))
            logp = torch.log_softmax(logits, dim=-1)
            if forced is not None:
                nxt = torch.where(active, forced[:, t] + 1, torch.zeros_like(current))
            elif greedy:
                nxt = logp.argmax(-1)
            else:
                nxt = torch.multinomial(logp.exp(), 1, generator=generator).squeeze(-1)
            log_prob = log_prob + torch.where(active, logp[rows, nxt], torch.zeros(()))
            cost = cost + torch.where(active, batch.distance[rows, current, nxt], torch.zeros(()))
            orders[:, t] = torch.where(active, nxt - 1, torch.full_like(nxt, -1))
            visited = visited.clone()
            visited[rows, nxt] = True
            current = torch.where(active, nxt, current)
        cost = cost + batch.distance[rows, current, 0]
        return Decoded(orders, log_prob, cost)
