"""Goal ordering for a robot visiting goals on a box-shaped workpiece.

Implements the ordering of Gueta et al., section IV-A:

a) goals are clustered by the workpiece face they lie on
   (:func:`cluster_by_face`);
b) the clusters are ordered by 2-opt on their mean positions, as a closed
   tour ``home -> clusters -> home`` with the home point fixed
   (:func:`order_clusters`);
c) consecutive clusters are connected by choosing each cluster's first and
   last goal (:func:`connecting_goals`);
d) the goals inside each cluster are ordered as an open travelling-salesman
   path with fixed first and last goal (:func:`open_path`), solved by LKH
   through ``elkai`` or, LKH-free, by OR-Tools (``tsp="ortools"``).

:func:`clustered_order` runs a)-d); :func:`two_opt_neighbours` gives the
cluster orders an outer loop can evaluate with its own (true) cost.

Conventions: positions are Cartesian coordinates in metres, an array of
shape ``(N, 3)``; the home point ``p0`` has shape ``(3,)``; goal indices are
0-based row indices into the position array and are returned as ``int64``
arrays.  Every function is deterministic: equal inputs (and an equal
``seed``) give equal outputs.

The TSP backends run through :mod:`armtable.planners.ordering.tsp`; 2-opt on a matrix is
:func:`armtable.planners.ordering.tours.two_opt_matrix`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from armtable.planners.ordering.tours import open_path, two_opt_matrix
from armtable.planners.ordering.tsp import DEFAULT_TSP, check_tsp
from armtable.planners.ordering.validate import (
    as_index_array,
    as_permutation,
    as_point,
    as_points,
    as_seed,
    distance_matrix,
)

__all__ = ["cluster_by_face", "clustered_order", "connecting_goals", "order_clusters", "two_opt_neighbours"]


def cluster_by_face(faces: Sequence[str]) -> dict[str, np.ndarray]:
    """Group goal indices by face name.

    Args:
        faces: face name of each goal, length N (e.g. ``"top"``, ``"+x"``,
            ``"-x"``, ``"+y"``, ``"-y"``; any non-empty strings are accepted).

    Returns:
        Mapping face name -> ascending int64 array of goal indices.  Keys are
        in order of first appearance in ``faces``; every goal is in exactly
        one cluster.  An empty ``faces`` gives an empty dict.

    Raises:
        ValueError: if ``faces`` is a single string or contains a non-string
            or empty name.
    """
    if isinstance(faces, (str, bytes)):
        raise ValueError("faces must be a sequence of face names, not one string")
    members: dict[str, list[int]] = {}
    for i, face in enumerate(faces):
        if not isinstance(face, str) or not face:
            raise ValueError(f"faces[{i}] must be a non-empty string, got {face!r}")
        members.setdefault(str(face), []).append(i)
    return {face: np.asarray(idx, dtype=np.int64) for face, idx in members.items()}


def order_clusters(means: np.ndarray, home: np.ndarray) -> list[int]:
    """Order clusters by 2-opt on their mean positions.

    The tour is closed, ``home -> clusters -> home``, with Euclidean
    distances and the home point fixed at both ends.  Because distances are
    symmetric, every 2-opt move of that closed tour equals reversing one
    contiguous segment of the cluster sequence (a segment containing home is
    equivalent to reversing its complement), i.e. the neighbourhood of
    :func:`two_opt_neighbours`.  The search starts from ``0, 1, ..., K-1``
    and applies the best improving reversal (ties: the first found, scanning
    segment start then end ascending) until none improves by more than a
    relative ``1e-12`` of the tour length, so the result is a 2-opt local
    optimum.  For K <= 3 the neighbourhood contains every tour, so the result
    is then the optimum.

    Args:
        means: cluster mean positions in metres, shape (K, 3).
        home: home point p0 in metres, shape (3,).

    Returns:
        Cluster indices (rows of ``means``) in visiting order, a permutation
        of ``range(K)`` (empty for K == 0).
    """
    pts = as_points(means, "means")
    p0 = as_point(home)
    k = pts.shape[0]
    order = list(range(k))
    if k < 3:
        return order
    return two_opt_matrix(order, distance_matrix(np.vstack([p0, pts])))


def two_opt_neighbours(cluster_order: Sequence[int]) -> list[list[int]]:
    """All orders obtained by reversing one contiguous segment.

    The home point is implicit and fixed at both ends, so these are exactly
    the 2-opt neighbours of the closed tour (see :func:`order_clusters`).
    Segments of length >= 2 are reversed, including the whole sequence
    (which has the same length on symmetric mean distances but may differ
    under a caller's true, possibly direction-dependent, cost).

    Args:
        cluster_order: distinct cluster indices in visiting order, length K.

    Returns:
        ``K * (K - 1) // 2`` new lists, ordered by segment start ``i`` and
        then segment end ``j`` (both ascending, ``i < j``); all distinct and
        all different from ``cluster_order``.

    Raises:
        ValueError: if ``cluster_order`` is not 1-D integer or has duplicates.
    """
    arr = np.asarray(cluster_order)
    if arr.ndim != 1:
        raise ValueError("cluster_order must be one-dimensional")
    if arr.size and (arr.dtype == np.bool_ or not np.issubdtype(arr.dtype, np.integer)):
        raise ValueError(f"cluster_order must contain integers, got dtype {arr.dtype}")
    order = [int(v) for v in arr]
    if len(set(order)) != len(order):
        raise ValueError("cluster_order must not contain duplicates")
    k = len(order)
    return [order[:i] + order[i : j + 1][::-1] + order[j + 1 :] for i in range(k - 1) for j in range(i + 1, k)]


def _nearest(
    candidates: np.ndarray,
    positions: np.ndarray,
    target: np.ndarray,
    exclude: int | None = None,
) -> int:
    """Goal of ``candidates`` nearest to ``target`` (ties: earliest candidate),
    optionally excluding one goal."""
    cand = candidates if exclude is None else candidates[candidates != exclude]
    d = np.linalg.norm(positions[cand] - target, axis=1)
    return int(cand[int(np.argmin(d))])


def _dist(a: np.ndarray, b: np.ndarray) -> float:
    """Euclidean distance of two (3,) points."""
    return float(np.linalg.norm(a - b))


def _exit_cost(goal: int, positions: np.ndarray, next_goals: np.ndarray | None, home: np.ndarray) -> float:
    """Realised cost of leaving a cluster from ``goal``: the distance to the
    nearest goal of the next cluster, or to ``home`` if there is none."""
    if next_goals is None:
        return _dist(positions[goal], home)
    return float(np.min(np.linalg.norm(positions[next_goals] - positions[goal], axis=1)))


def connecting_goals(
    cluster_order: Sequence[int],
    clusters: Sequence[np.ndarray],
    positions: np.ndarray,
    home: np.ndarray,
) -> list[tuple[int, int]]:
    """First and last goal of each cluster, in visiting order.

    Rules (Gueta et al. IV-A c), processed along the visiting order): the
    *entry anchor* of a cluster is ``home`` for the first cluster and the
    previous cluster's last goal otherwise; its first goal is the goal
    nearest the entry anchor.  Its last goal is the goal nearest the next
    cluster's mean (``n_from``; the next cluster's first goal ``n_to`` is then
    its goal nearest ``n_from``), or the goal nearest ``home`` for the last
    cluster.

    Edge cases:

    * a one-goal cluster has first == last == that goal;
    * collision (cluster with >= 2 goals whose nearest-to-entry goal ``g`` is
      also its nearest-to-exit goal): two options are compared, (a) first
      ``g``, last = nearest *other* goal to the exit reference, and (b) last
      ``g``, first = nearest *other* goal to the entry anchor.  The one with
      the smaller realised connection cost ``d(entry, first) + exit(last)``
      is taken, where ``exit(l)`` is ``d(l, home)`` for the last cluster and
      ``d(l, nearest goal of the next cluster)`` otherwise; ties take (a).
      Option (b) never changes an earlier decision (a first goal only
      depends on the previous last goal), so the chain stays consistent;
    * a single cluster overall: entry and exit are both ``home``, so the
      first and last goals are the nearest and second-nearest goals to home
      (the nearest first, by the tie rule).

    Distance ties between goals are broken by the order of the goals in the
    cluster array (ascending indices for :func:`cluster_by_face` output).

    Args:
        cluster_order: permutation of ``range(len(clusters))``.
        clusters: non-empty int arrays of global goal indices, one per
            cluster (disjoint).
        positions: goal positions in metres, shape (N, 3).
        home: home point p0 in metres, shape (3,).

    Returns:
        ``(first_goal, last_goal)`` global indices, one pair per cluster in
        visiting order.
    """
    pos = as_points(positions)
    p0 = as_point(home)
    n = pos.shape[0]
    if isinstance(clusters, np.ndarray) and clusters.ndim != 1 and clusters.size:
        clusters = list(clusters)
    members = []
    for c, cl in enumerate(clusters):
        arr = as_index_array(cl, n, f"clusters[{c}]")
        if arr.size == 0:
            raise ValueError(f"clusters[{c}] is empty")
        if np.unique(arr).size != arr.size:
            raise ValueError(f"clusters[{c}] contains duplicate goals")
        members.append(arr)
    if members:
        allg = np.concatenate(members)
        if np.unique(allg).size != allg.size:
            raise ValueError("clusters must be disjoint")
    order = as_permutation(cluster_order, len(members), "cluster_order")
    k = len(order)
    means = [pos[m].mean(axis=0) for m in members]

    result: list[tuple[int, int]] = []
    entry = p0
    for pos_in_order, c in enumerate(order):
        goals = members[c]
        is_last = pos_in_order == k - 1
        exit_ref = p0 if is_last else means[order[pos_in_order + 1]]
        first = _nearest(goals, pos, entry)
        if goals.size == 1:
            result.append((first, first))
            entry = pos[first]
            continue
        last = _nearest(goals, pos, exit_ref)
        if first == last:
            g = first
            nxt = None if is_last else members[order[pos_in_order + 1]]
            last_a = _nearest(goals, pos, exit_ref, exclude=g)
            first_b = _nearest(goals, pos, entry, exclude=g)
            cost_a = _dist(pos[g], entry) + _exit_cost(last_a, pos, nxt, p0)
            cost_b = _dist(pos[first_b], entry) + _exit_cost(g, pos, nxt, p0)
            if cost_b < cost_a:
                first, last = first_b, g
            else:
                first, last = g, last_a
        result.append((first, last))
        entry = pos[last]
    return result



def clustered_order(
    positions: np.ndarray,
    faces: Sequence[str],
    home: np.ndarray,
    *,
    cluster_order: Sequence[int] | None = None,
    seed: int = 0,
    tsp: str = DEFAULT_TSP,
) -> np.ndarray:
    """Global goal order by the clustered method (steps a-d).

    Args:
        positions: goal positions in metres, shape (N, 3).
        faces: face name of each goal, length N.
        home: home point p0 in metres, shape (3,).
        cluster_order: visiting order of the clusters, as indices into the
            keys of ``cluster_by_face(faces)`` (first-appearance order of
            faces); ``None`` computes it with :func:`order_clusters` on the
            cluster means.
        seed: seed for :func:`open_path` (LKH's is ``seed + 1``).
        tsp: the TSP backend of :func:`open_path`, ``"lkh"`` or ``"ortools"``.

    Returns:
        int64 permutation of ``range(N)``: clusters appear as contiguous
        blocks in ``cluster_order``, each block starting and ending at the
        goals from :func:`connecting_goals` and ordered by :func:`open_path`.
    """
    pos = as_points(positions)
    p0 = as_point(home)
    seed = as_seed(seed)
    tsp = check_tsp(tsp)
    if isinstance(faces, (str, bytes)):
        raise ValueError("faces must be a sequence of face names, not one string")
    if len(faces) != pos.shape[0]:
        raise ValueError(f"faces has {len(faces)} entries but positions has {pos.shape[0]} rows")
    clusters = list(cluster_by_face(faces).values())
    if cluster_order is None:
        means = np.asarray([pos[c].mean(axis=0) for c in clusters]).reshape(-1, 3)
        order = order_clusters(means, p0)
    else:
        order = as_permutation(cluster_order, len(clusters), "cluster_order")
    ends = connecting_goals(order, clusters, pos, p0)
    blocks = []
    for c, (first, last) in zip(order, ends, strict=True):
        goals = clusters[c]
        local_first = int(np.flatnonzero(goals == first)[0])
        local_last = int(np.flatnonzero(goals == last)[0])
        local = open_path(pos[goals], local_first, local_last, seed=seed, tsp=tsp)
        blocks.append(goals[local])
    if not blocks:
        return np.zeros(0, dtype=np.int64)
    return np.concatenate(blocks).astype(np.int64)


