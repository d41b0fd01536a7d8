"""Numba kernels of the exact method: Held-Karp over (visited set, last goal, configuration).

The vertices of all goals are stacked, goal g owning rows ``offsets[g]:offsets[g + 1]`` of the
flat index. ``table[S, v]`` (``(2^N, V)``, s) is the cheapest path from home that visits exactly
the goals of the bit set ``S`` and ends at vertex v of a goal in ``S`` (inf elsewhere)::

    table[{g}, v] = home_cost[v]
    table[S, v]   = min_{h in S - {g}, w of h} table[S - {g}, w] + weights[w, v]      (v of g)

``weights`` (``(V, V)``, s) holds the move times, inf for moves known to collide. A state that
cannot lead below ``upper`` is pruned (set to inf): its cost plus a lower bound on the rest of the
tour, ``max_{u not in S} reach[v, u] + home_reach[u]`` (the cheapest move from v to any vertex of u
and from there home; eq. (3) is a norm, so the triangle inequality makes it a bound) or the move
home ``reach[v, N]``, exceeds it.

Moves are symmetric (cost and verdict), so ``table[S, v]`` is also the cheapest path from v through
the goals of ``S`` back home; :func:`through_move` uses that to price every move of a goal pair.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from armtable.planners.search.kernels import min_plus_into

__all__ = ["held_karp_layer", "through_move"]


@njit(cache=True)
def held_karp_layer(
    table: np.ndarray,
    masks: np.ndarray,
    weights: np.ndarray,
    offsets: np.ndarray,
    reach: np.ndarray,
    home_reach: np.ndarray,
    upper: float,
) -> int:
    """Fill ``table[S]`` for every set ``S`` in ``masks`` (all of one size >= 2; smaller sets done).

    table: ``(2^N, V)``; masks: ``(M,)`` int64 bit sets; weights: ``(V, V)`` (s); offsets:
    ``(N + 1,)``; reach: ``(V, N + 1)`` (s; column N: the move home); home_reach: ``(N,)`` (s);
    upper: prune above it (s).
    Returns how many states are finite after pruning.
    """
    n = offsets.shape[0] - 1
    full = (1 << n) - 1
    # Pair by pair, so that one (V_h, V_g) block of weights stays in cache over every set of the layer.
    for g in range(n):
        lo, hi = offsets[g], offsets[g + 1]
        for h in range(n):
            if h == g:
                continue
            block = np.ascontiguousarray(weights[offsets[h] : offsets[h + 1], lo:hi])
            _relax_pair(table, masks, block, offsets[h], lo, h, g)
    alive = 0
    for k in range(masks.shape[0]):
        s = masks[k]
        rest = full ^ s
        for g in range(n):
            if not (s >> g) & 1:
                continue
            for v in range(offsets[g], offsets[g + 1]):
                if table[s, v] == np.inf:
                    continue
                need = reach[v, n]  # the move home, at the least
                for u in range(n):
                    if (rest >> u) & 1:
                        b = reach[v, u] + home_reach[u]
                        need = b if b > need else need
                if table[s, v] + need > upper:
                    table[s, v] = np.inf
                else:
                    alive += 1
    return alive


@njit(cache=True)
def _relax_pair(table: np.ndarray, masks: np.ndarray, block: np.ndarray, lo_h: int, lo_g: int, h: int, g: int) -> None:
    """``table[S, g] = min(itself, table[S - {g}, h] (min,+) block)`` (vertex blocks), each S of masks with h, g."""
    n_h, n_g = block.shape
    for k in range(masks.shape[0]):
        s = masks[k]
        if (s >> g) & 1 and (s >> h) & 1:
            min_plus_into(table[s, lo_g : lo_g + n_g], table[s ^ (1 << g), lo_h : lo_h + n_h], block)


@njit(cache=True)
def through_move(table: np.ndarray, offsets: np.ndarray, h: int, g: int) -> np.ndarray:
    """``(V_h, V_g)``: the cheapest tour through each move ``(h, w) -> (g, v)``, less the move.

    ``min_{S ∋ h, g ∉ S} table[S, w] + table[all - S, v]``: home through ``S`` to w, then v through
    the rest back home (s); inf where no finite pair of states exists.
    """
    n = offsets.shape[0] - 1
    full = (1 << n) - 1
    lo_h, hi_h, lo_g, hi_g = offsets[h], offsets[h + 1], offsets[g], offsets[g + 1]
    out = np.full((hi_h - lo_h, hi_g - lo_g), np.inf)
    for s in range(1 << n):
        if not (s >> h) & 1 or (s >> g) & 1:
            continue
        a = table[s, lo_h:hi_h]
        b = table[full ^ s, lo_g:hi_g]
        for i in range(hi_h - lo_h):
            if a[i] == np.inf:
                continue
            for j in range(hi_g - lo_g):
                x = a[i] + b[j]
                if x < out[i, j]:
                    out[i, j] = x
    return out
