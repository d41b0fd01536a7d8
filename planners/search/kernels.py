"""Numba kernels of the layered-graph recursion (the hot loop of DM, :mod:`armtable.planners.search`).

All are a min-plus product of a vector with a ``(V_a, V_b)`` weight matrix, without the
``(V_a, V_b)`` temporaries that NumPy's broadcasting would allocate; ``inf`` marks an unusable
move. Ties go to the lowest index, as ``np.argmin``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["column_argmin", "min_plus", "min_plus_backward", "min_plus_forward", "min_plus_into"]


@njit(cache=True)
def min_plus_forward(dist: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``out[j] = min_i dist[i] + weights[i, j]`` and its argmin ``pred[j]`` (0 where all inf).

    dist: ``(V_a,)`` costs (s); weights: ``(V_a, V_b)`` move times (s). Returns ``(V_b,)`` each.
    """
    n_a, n_b = weights.shape
    out = np.full(n_b, np.inf)
    pred = np.zeros(n_b, dtype=np.int64)
    for i in range(n_a):
        d = dist[i]
        if d == np.inf:
            continue
        row = weights[i]
        for j in range(n_b):
            v = d + row[j]
            if v < out[j]:
                out[j] = v
                pred[j] = i
    return out, pred


@njit(cache=True)
def min_plus(dist: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``out[j] = min_i dist[i] + weights[i, j]``, ``(V_b,)`` (s): :func:`min_plus_forward` without the argmin.

    The same values bit for bit (a minimum of the same sums); about twice as fast, since the
    inner loop vectorises. DM's forward recursion: the argmin is needed only along the one path
    it backtracks, :func:`column_argmin`.
    """
    out = np.full(weights.shape[1], np.inf)
    min_plus_into(out, dist, weights)
    return out


@njit(cache=True)
def column_argmin(dist: np.ndarray, weights: np.ndarray, j: int) -> int:
    """``argmin_i dist[i] + weights[i, j]``: the predecessor :func:`min_plus_forward` gives ``j`` (0 if all inf)."""
    best = np.inf
    arg = 0
    for i in range(weights.shape[0]):
        v = dist[i] + weights[i, j]
        if v < best:
            best = v
            arg = i
    return arg


@njit(cache=True)
def min_plus_backward(weights: np.ndarray, back: np.ndarray) -> np.ndarray:
    """``out[i] = min_j weights[i, j] + back[j]``: costs-to-go one stage earlier, ``(V_a,)`` (s)."""
    n_a, n_b = weights.shape
    out = np.full(n_a, np.inf)
    for i in range(n_a):
        row = weights[i]
        best = np.inf
        for j in range(n_b):
            v = row[j] + back[j]
            if v < best:
                best = v
        out[i] = best
    return out


@njit(cache=True, fastmath={"nnan", "nsz"})  # vectorised min; no "ninf": inf marks an unusable move
def min_plus_into(out: np.ndarray, dist: np.ndarray, weights: np.ndarray) -> None:
    """``out[j] = min(out[j], min_i dist[i] + weights[i, j])`` in place, no argmin (the exact method's DP).

    out: ``(V_b,)`` (s); dist: ``(V_a,)`` costs (s); weights: ``(V_a, V_b)`` move times (s).
    """
    n_a, n_b = weights.shape
    for i in range(n_a):
        d = dist[i]
        if d == np.inf:
            continue
        row = weights[i]
        for j in range(n_b):
            out[j] = min(out[j], d + row[j])
