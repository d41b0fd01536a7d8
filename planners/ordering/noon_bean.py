"""The Noon-Bean transformation of a generalised TSP into an asymmetric TSP (Noon & Bean 1993).

A GTSP (equality generalised TSP, a.k.a. set TSP) has its nodes partitioned into clusters; a
tour visits exactly one node of every cluster. GLKH (Helsgaun 2015) solves it by this
transformation and a plain ATSP solver (LKH). With cluster ``A = (v_1, ..., v_k)`` (its nodes in
a fixed cycle order) the ATSP on the same nodes has:

- inside a cluster, the zero-cost cycle ``v_1 -> v_2 -> ... -> v_k -> v_1``; every other arc inside
  a cluster costs ``forbidden``;
- an arc leaving cluster A from ``v_i`` to a node ``w`` of another cluster costs
  ``c(v_{i+1}, w) + big`` (``v_{k+1} = v_1``): a tour that enters A at ``v_{i+1}`` runs the
  whole cycle and leaves from ``v_{i+1}``'s predecessor ``v_i`` with ``v_{i+1}``'s cost.

So a *proper* ATSP tour (every cluster contiguous, its cycle followed) is a GTSP tour through the
entry node of each cluster, and costs that tour's cost plus ``K * big`` (K clusters, K >= 2). With
non-negative costs, ``big`` above the optimal GTSP tour's cost and ``forbidden >= big``, every
optimal ATSP tour is proper (an improper one either has more than K inter-cluster arcs, or K and
a forbidden one: it costs more than ``K * big + OPT``), so the two optima match.

Pure functions on node indices; the caller scales the costs (e.g. to LKH's integers).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["cluster_successors", "decode_tour", "encode_tour", "noon_bean_matrix"]


def _check_clusters(clusters: Sequence[Sequence[int]], n: int) -> list[np.ndarray]:
    parts = [np.asarray(c, dtype=np.int64) for c in clusters]
    flat = np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)
    if len(parts) < 2 or any(len(p) == 0 for p in parts) or sorted(flat.tolist()) != list(range(n)):
        raise ValueError(f"clusters must be >= 2 non-empty groups partitioning the {n} nodes")
    return parts


def cluster_successors(clusters: Sequence[Sequence[int]], n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(n,)`` cluster index of each node and ``(n,)`` its successor on its cluster's cycle (itself if alone)."""
    parts = _check_clusters(clusters, n)
    cluster_of = np.empty(n, dtype=np.int64)
    successor = np.empty(n, dtype=np.int64)
    for c, members in enumerate(parts):
        cluster_of[members] = c
        successor[members] = np.roll(members, -1)
    return cluster_of, successor


def noon_bean_matrix(
    cost: np.ndarray, clusters: Sequence[Sequence[int]], big: float, forbidden: float | None = None
) -> np.ndarray:
    """The ATSP matrix ``(n, n)`` of the GTSP with move costs ``cost`` ``(n, n)`` (non-negative; any unit).

    ``clusters[c]`` lists cluster c's nodes in its cycle order; ``big`` is added to every
    inter-cluster arc and ``forbidden`` (default ``big``) is the cost of the non-cycle arcs inside
    a cluster (module docstring: ``big`` above the optimal GTSP cost makes every optimal ATSP tour
    proper). The diagonal is 0. Same dtype as ``cost``'s result with ``big``.
    """
    cost = np.asarray(cost)
    n = cost.shape[0]
    if cost.shape != (n, n):
        raise ValueError(f"cost must be square, got shape {cost.shape}")
    cluster_of, successor = cluster_successors(clusters, n)
    forbidden = big if forbidden is None else forbidden
    out = cost[successor, :] + big  # row v: leaving v's cluster with v's successor's cost
    same = cluster_of[:, None] == cluster_of[None, :]
    out = np.where(same, forbidden, out)
    nodes = np.arange(n)
    out[nodes, successor] = 0
    out[nodes, nodes] = 0
    return out


def encode_tour(gtsp_tour: Sequence[int], clusters: Sequence[Sequence[int]]) -> list[int]:
    """The proper ATSP tour of a GTSP tour (one node per cluster, in visiting order): each node, then the
    rest of its cluster's cycle."""
    n = sum(len(c) for c in clusters)
    cluster_of, successor = cluster_successors(clusters, n)
    visited = [int(v) for v in gtsp_tour]
    if sorted(cluster_of[visited].tolist()) != list(range(len(clusters))):
        raise ValueError("gtsp_tour must visit exactly one node of every cluster")
    out: list[int] = []
    for v in visited:
        out.append(v)
        w = int(successor[v])
        while w != v:
            out.append(w)
            w = int(successor[w])
    return out


def decode_tour(atsp_tour: Sequence[int], clusters: Sequence[Sequence[int]], start_cluster: int = 0) -> list[int]:
    """The GTSP tour (one node per cluster) of any ATSP tour, starting with ``start_cluster``'s node.

    Each cluster's node is the one the tour enters it by (the first of its run); for an improper
    tour (a cluster visited in several runs) the first run after ``start_cluster``'s first run
    counts, and the clusters are ordered by it. ``decode_tour(encode_tour(t)) == t`` for a tour ``t``
    that starts in ``start_cluster``.
    """
    tour = [int(v) for v in atsp_tour]
    n = sum(len(c) for c in clusters)
    if sorted(tour) != list(range(n)):
        raise ValueError(f"atsp_tour must be a permutation of the {n} nodes")
    cluster_of, _ = cluster_successors(clusters, n)
    labels = cluster_of[tour]
    # Rotate so that the tour starts at an entry of start_cluster (its predecessor in another cluster).
    entries = [i for i in range(n) if labels[i] == start_cluster and labels[i - 1] != start_cluster]
    k = entries[0] if entries else int(np.flatnonzero(labels == start_cluster)[0])
    tour, labels = tour[k:] + tour[:k], np.concatenate([labels[k:], labels[:k]])
    chosen: dict[int, int] = {}
    for i, (v, c) in enumerate(zip(tour, labels.tolist(), strict=True)):
        if c not in chosen and (i == 0 or labels[i - 1] != c):
            chosen[c] = v
    return list(chosen.values())

