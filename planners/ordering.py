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
   path with fixed first and last goal, solved by LKH through ``elkai``
   (:func:`open_path`).

:func:`clustered_order` runs a)-d); :func:`two_opt_neighbours` gives the
cluster orders an outer loop can evaluate with its own (true) cost.
:func:`path_length` and :func:`nearest_neighbour_order` are helpers and a
baseline.

Conventions: positions are Cartesian coordinates in metres, an array of
shape ``(N, 3)``; the home point ``p0`` has shape ``(3,)``; goal indices are
0-based row indices into the position array and are returned as ``int64``
arrays.  Every function is deterministic: equal inputs (and an equal
``seed``) give equal outputs.

Notes on ``elkai`` 2.0.1 (LKH-3), found by reading its source and testing:

* The public API (``elkai.DistanceMatrix(...).solve_tsp(runs=10)``) writes a
  TSPLIB problem and calls ``elkai._elkai.solve_problem(params, problem)``
  with ``params = "RUNS = <runs>\\nPROBLEM_FILE = :stdin:\\n"``.  It does not
  expose LKH's ``SEED`` (so it always uses LKH's default ``SEED = 1``); this
  module calls ``_elkai.solve_problem`` itself with the same parameters plus
  ``SEED = seed + 1``.  ``seed = 0`` therefore reproduces the public API
  exactly; LKH's ``SEED = 0`` would mean "seed from the system clock" and is
  never passed.
* LKH multiplies explicit weights by its internal ``PRECISION`` (100) and
  keeps them in C ``int``: weights above about 1e7 overflow and make LKH
  *abort the whole Python process* (``assert Gain % Precision == 0``).  The
  weights are therefore normalised here (see :func:`open_path`) instead of
  using a fixed metre -> micrometre factor, which would crash for workpieces
  larger than a few metres.
* A malformed problem (e.g. too few weights) silently returns a bogus tour,
  and ``FIXED_EDGES_SECTION`` segfaults, so the problem text is generated
  here in one fixed, checked format and endpoints are fixed with a dummy
  node instead of fixed edges.
* The solver holds the GIL and prints nothing; with a fixed seed its result
  is reproducible across calls (it keeps no state between problems).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
from elkai import _elkai

__all__ = [
    "cluster_by_face",
    "clustered_order",
    "connecting_goals",
    "matrix_tour_order",
    "nearest_neighbour_order",
    "open_path",
    "order_clusters",
    "path_length",
    "tour_order",
    "two_opt_matrix",
    "two_opt_neighbours",
]

#: Number of LKH runs per open-path problem (elkai's own default).
_LKH_RUNS = 10
#: Integer weight that the largest pairwise distance of a problem maps to.
_WEIGHT_UNITS = 1_000_000
#: Weight of the dummy node's edges to goals other than the fixed endpoints.
#: Any value > 2 * _WEIGHT_UNITS makes every optimal tour use the dummy's two
#: zero edges (see :func:`_fixed_endpoints`); 3e6 * PRECISION(100) = 3e8 stays
#: far below LKH's C ``int`` limit.
_DUMMY_FAR = 3 * _WEIGHT_UNITS
#: Largest seed accepted (LKH reads SEED = seed + 1 as a C int).
_MAX_SEED = 2**31 - 2
#: Relative tolerance for accepting a 2-opt improvement (avoids cycling on
#: floating-point noise).
_TWO_OPT_RTOL = 1e-12


# --------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------


def _as_points(positions: object, name: str = "positions") -> np.ndarray:
    """Return ``positions`` as a finite float64 array of shape (N, 3)."""
    try:
        arr = np.asarray(positions, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array of shape (N, 3)") from exc
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must contain only finite values")
    return arr


def _as_point(point: object, name: str = "home") -> np.ndarray:
    """Return ``point`` as a finite float64 array of shape (3,)."""
    try:
        arr = np.asarray(point, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array of shape (3,)") from exc
    if arr.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must contain only finite values")
    return arr


def _as_index(value: object, size: int, name: str) -> int:
    """Return ``value`` as a Python int in ``[0, size)``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    idx = int(value)
    if not 0 <= idx < size:
        raise ValueError(f"{name} = {idx} is out of range [0, {size})")
    return idx


def _as_index_array(values: object, size: int, name: str) -> np.ndarray:
    """Return ``values`` as a 1-D int64 array with entries in ``[0, size)``."""
    arr = np.asarray(values)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {arr.shape}")
    if arr.size == 0:
        return np.zeros(0, dtype=np.int64)
    if arr.dtype == np.bool_ or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"{name} must contain integers, got dtype {arr.dtype}")
    arr = arr.astype(np.int64)
    if arr.min() < 0 or arr.max() >= size:
        raise ValueError(f"{name} has indices out of range [0, {size})")
    return arr


def _as_permutation(order: object, size: int, name: str) -> list[int]:
    """Return ``order`` as a list that is a permutation of ``range(size)``."""
    arr = np.asarray(order)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {arr.shape}")
    if arr.size and (arr.dtype == np.bool_ or not np.issubdtype(arr.dtype, np.integer)):
        raise ValueError(f"{name} must contain integers, got dtype {arr.dtype}")
    values = [int(v) for v in arr]
    if sorted(values) != list(range(size)):
        raise ValueError(f"{name} must be a permutation of range({size}), got {values}")
    return values


def _as_seed(seed: object) -> int:
    """Return ``seed`` as a Python int in ``[0, _MAX_SEED]``."""
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    if not 0 <= int(seed) <= _MAX_SEED:
        raise ValueError(f"seed must be in [0, {_MAX_SEED}], got {seed}")
    return int(seed)


def _distance_matrix(points: np.ndarray) -> np.ndarray:
    """Symmetric Euclidean distance matrix (metres) of (N, 3) points."""
    diff = points[:, None, :] - points[None, :, :]
    dist = np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
    return np.maximum(dist, dist.T)


# --------------------------------------------------------------------------
# a) clustering
# --------------------------------------------------------------------------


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


# --------------------------------------------------------------------------
# b) + e) cluster order
# --------------------------------------------------------------------------


def _closed_tour_length(order: Sequence[int], dist: np.ndarray) -> float:
    """Length of home -> order -> home; ``dist`` has home at index 0 and
    cluster ``c`` at index ``c + 1``."""
    nodes = [0, *(c + 1 for c in order), 0]
    return float(sum(dist[a, b] for a, b in itertools.pairwise(nodes)))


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
    pts = _as_points(means, "means")
    p0 = _as_point(home)
    k = pts.shape[0]
    order = list(range(k))
    if k < 3:
        return order
    return two_opt_matrix(order, _distance_matrix(np.vstack([p0, pts])))


def two_opt_matrix(order: Sequence[int], dist: np.ndarray) -> list[int]:
    """Best-improvement 2-opt of the closed tour ``home -> order -> home`` on a symmetric matrix.

    ``dist`` is ``(K + 1, K + 1)`` with home at index 0 and item ``c`` at ``c + 1``; home stays
    at both ends, so a move reverses one contiguous segment of ``order``. Applies the best
    improving reversal (ties: the first found, scanning segment start then end ascending) until
    none improves by more than a relative ``1e-12`` of the tour length: a 2-opt local optimum.
    """
    order = [int(c) for c in order]
    k = len(order)
    if k < 3:
        return order
    dist = np.asarray(dist, dtype=float)
    i_idx, j_idx = np.triu_indices(k, 1)  # row-major: segment start, then end, ascending
    while True:
        tol = _TWO_OPT_RTOL * max(_closed_tour_length(order, dist), 1e-300)
        a = np.array([0, *(c + 1 for c in order), 0])  # a[p + 1] is order[p]
        prev, first, last, nxt = a[i_idx], a[i_idx + 1], a[j_idx + 1], a[j_idx + 2]
        delta = dist[prev, last] + dist[first, nxt] - dist[prev, first] - dist[last, nxt]
        m = int(np.argmin(delta))
        if not delta[m] < -tol:
            return order
        i, j = int(i_idx[m]), int(j_idx[m])
        order[i : j + 1] = order[i : j + 1][::-1]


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


# --------------------------------------------------------------------------
# c) connecting goals
# --------------------------------------------------------------------------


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
    pos = _as_points(positions)
    p0 = _as_point(home)
    n = pos.shape[0]
    if isinstance(clusters, np.ndarray) and clusters.ndim != 1 and clusters.size:
        clusters = list(clusters)
    members = []
    for c, cl in enumerate(clusters):
        arr = _as_index_array(cl, n, f"clusters[{c}]")
        if arr.size == 0:
            raise ValueError(f"clusters[{c}] is empty")
        if np.unique(arr).size != arr.size:
            raise ValueError(f"clusters[{c}] contains duplicate goals")
        members.append(arr)
    if members:
        allg = np.concatenate(members)
        if np.unique(allg).size != allg.size:
            raise ValueError("clusters must be disjoint")
    order = _as_permutation(cluster_order, len(members), "cluster_order")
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


# --------------------------------------------------------------------------
# d) open path with fixed endpoints (LKH via elkai)
# --------------------------------------------------------------------------


def _lkh_tour(weights: np.ndarray, seed: int, runs: int = _LKH_RUNS) -> list[int]:
    """Solve a symmetric TSP on an integer weight matrix with LKH (elkai).

    Mirrors ``elkai.DistanceMatrix.solve_tsp`` but also passes LKH's SEED and RUNS.
    Returns the 0-based tour (each node once, no return to start).
    """
    size = weights.shape[0]
    params = f"RUNS = {runs}\nSEED = {seed + 1}\nPROBLEM_FILE = :stdin:\n"
    rows = "\n".join(" ".join(map(str, row)) for row in weights.tolist())
    problem = (
        f"TYPE : TSP\nDIMENSION : {size}\nEDGE_WEIGHT_TYPE : EXPLICIT\n"
        f"EDGE_WEIGHT_FORMAT : FULL_MATRIX\nEDGE_WEIGHT_SECTION\n{rows}\nEOF\n"
    )
    tour = [int(v) - 1 for v in _elkai.solve_problem(params, problem)]
    if sorted(tour) != list(range(size)):
        raise RuntimeError(f"elkai returned an invalid tour of {size} nodes: {tour}")
    return tour


def _fixed_endpoints(path: list[int], first: int, last: int) -> list[int]:
    """Turn a Hamiltonian path into one from ``first`` to ``last``.

    Used only if LKH's tour did not use both zero edges of the dummy node
    (not observed; an optimal tour always does).  With the path
    ``v_0 .. v_{M-1}``, ``first = v_i``, ``last = v_j``, ``i < j``, the result
    ``v_i .. v_0, v_{i+1} .. v_{j-1}, v_{M-1} .. v_{j+1}, v_j`` adds at most
    two edges, so it is at most ``2 * max distance`` longer.  This bound is
    why a dummy weight above twice the largest distance makes every optimal
    tour respect the endpoints.
    """
    i, j = path.index(first), path.index(last)
    if i > j:
        path = path[::-1]
        i, j = len(path) - 1 - i, len(path) - 1 - j
    return path[i::-1] + path[i + 1 : j] + path[j + 1 :][::-1] + [path[j]]


def open_path(positions: np.ndarray, first: int, last: int, *, seed: int = 0) -> np.ndarray:
    """Near-optimal open path through points with fixed first and last point.

    M <= 3 points are solved exactly without LKH.  Otherwise the Euclidean
    distance matrix (metres) is scaled so that its largest entry becomes
    1,000,000 and rounded to integers (resolution 1e-6 of the largest
    distance, e.g. 1 micrometre on a 1 m cluster; unlike a fixed
    metre -> micrometre factor this cannot overflow LKH's integer weights).
    A dummy node is added with weight 0 to ``first`` and ``last`` and
    3,000,000 (> twice any distance) to every other point, so an optimal
    tour enters and leaves the dummy through ``first`` and ``last``; removing
    the dummy gives the path.  LKH runs ``RUNS = 10`` times with
    ``SEED = seed + 1``; the result is deterministic for given inputs and
    seed.  If the points all coincide, the order is ``first``, the other
    indices ascending, ``last``.

    Args:
        positions: point positions in metres, shape (M, 3), M >= 1.
        first: index of the first point, in ``[0, M)``.
        last: index of the last point, in ``[0, M)``; may equal ``first``
            only when M == 1.
        seed: non-negative LKH seed (``seed + 1`` is passed to LKH).

    Returns:
        int64 array, a permutation of ``range(M)`` starting with ``first``
        and ending with ``last``.
    """
    pts = _as_points(positions)
    m = pts.shape[0]
    if m == 0:
        raise ValueError("positions must contain at least one point")
    first = _as_index(first, m, "first")
    last = _as_index(last, m, "last")
    seed = _as_seed(seed)
    if m == 1:
        return np.zeros(1, dtype=np.int64)
    if first == last:
        raise ValueError("first and last must differ when there are >= 2 points")
    middle = [i for i in range(m) if i not in (first, last)]
    if m <= 3:
        return np.asarray([first, *middle, last], dtype=np.int64)

    dist = _distance_matrix(pts)
    dmax = float(dist.max())
    if not dmax > 0.0:
        return np.asarray([first, *middle, last], dtype=np.int64)
    weights = np.zeros((m + 1, m + 1), dtype=np.int64)
    # dist is exactly symmetric with a zero diagonal, so the rounded weights
    # are too (LKH is then given a symmetric TSP).
    weights[:m, :m] = np.rint(dist * (_WEIGHT_UNITS / dmax)).astype(np.int64)
    weights[m, :m] = _DUMMY_FAR
    weights[m, [first, last]] = 0
    weights[:m, m] = weights[m, :m]

    tour = _lkh_tour(weights, seed)
    k = tour.index(m)
    path = tour[k + 1 :] + tour[:k]
    if path[0] == last and path[-1] == first:
        path.reverse()
    if path[0] != first or path[-1] != last:
        path = _fixed_endpoints(path, first, last)
    return np.asarray(path, dtype=np.int64)


# --------------------------------------------------------------------------
# whole pipeline, helpers, baseline
# --------------------------------------------------------------------------


def clustered_order(
    positions: np.ndarray,
    faces: Sequence[str],
    home: np.ndarray,
    *,
    cluster_order: Sequence[int] | None = None,
    seed: int = 0,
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
        seed: LKH seed for :func:`open_path`.

    Returns:
        int64 permutation of ``range(N)``: clusters appear as contiguous
        blocks in ``cluster_order``, each block starting and ending at the
        goals from :func:`connecting_goals` and ordered by :func:`open_path`.
    """
    pos = _as_points(positions)
    p0 = _as_point(home)
    seed = _as_seed(seed)
    if isinstance(faces, (str, bytes)):
        raise ValueError("faces must be a sequence of face names, not one string")
    if len(faces) != pos.shape[0]:
        raise ValueError(f"faces has {len(faces)} entries but positions has {pos.shape[0]} rows")
    clusters = list(cluster_by_face(faces).values())
    if cluster_order is None:
        means = np.asarray([pos[c].mean(axis=0) for c in clusters]).reshape(-1, 3)
        order = order_clusters(means, p0)
    else:
        order = _as_permutation(cluster_order, len(clusters), "cluster_order")
    ends = connecting_goals(order, clusters, pos, p0)
    blocks = []
    for c, (first, last) in zip(order, ends, strict=True):
        goals = clusters[c]
        local_first = int(np.flatnonzero(goals == first)[0])
        local_last = int(np.flatnonzero(goals == last)[0])
        local = open_path(pos[goals], local_first, local_last, seed=seed)
        blocks.append(goals[local])
    if not blocks:
        return np.zeros(0, dtype=np.int64)
    return np.concatenate(blocks).astype(np.int64)


def tour_order(positions: np.ndarray, home: np.ndarray, *, seed: int = 0) -> np.ndarray:
    """A closed LKH tour home -> all goals -> home on Euclidean distances, without clustering.

    The first stage of RoboTSP (Suarez-Ruiz, Pham, Ota 2018): a task-space TSP over every goal.
    Returns the goal order, a permutation of ``range(N)``.
    """
    pts = _as_points(positions)
    h = _as_point(home)
    return matrix_tour_order(_distance_matrix(np.vstack([h[None], pts])), seed=seed)


def matrix_tour_order(dist: np.ndarray, *, seed: int = 0, runs: int = _LKH_RUNS) -> np.ndarray:
    """A closed LKH tour over a symmetric ``(N + 1, N + 1)`` cost matrix whose node 0 is home.

    Costs are scaled to integers as :func:`open_path`; ``runs`` is LKH's RUNS (independent
    restarts, the best kept). Returns the goal order (node ``k`` is goal ``k - 1``), a
    permutation of ``range(N)``.
    """
    dist = np.asarray(dist, dtype=float)
    if dist.ndim != 2 or dist.shape[0] != dist.shape[1] or not np.all(np.isfinite(dist)):
        raise ValueError(f"dist must be a finite square matrix, got shape {dist.shape}")
    seed = _as_seed(seed)
    n = dist.shape[0] - 1
    dmax = float(dist.max()) if n > 0 else 0.0
    if n <= 2 or not dmax > 0.0:
        return np.arange(n, dtype=np.int64)
    tour = _lkh_tour(np.rint(dist * (_WEIGHT_UNITS / dmax)).astype(np.int64), seed, runs)
    k = tour.index(0)
    tour = tour[k + 1 :] + tour[:k]
    return np.asarray([v - 1 for v in tour], dtype=np.int64)


def path_length(positions: np.ndarray, order: Sequence[int], home: np.ndarray | None = None) -> float:
    """Euclidean length (metres) of visiting ``positions[order]`` in turn.

    Args:
        positions: positions in metres, shape (N, 3).
        order: goal indices in visiting order (any 1-D index sequence).
        home: if given (shape (3,)), the path starts and ends there
            (``home -> order -> home``); an empty order then has length 0.

    Returns:
        The path length in metres.
    """
    pos = _as_points(positions)
    idx = _as_index_array(order, pos.shape[0], "order")
    pts = pos[idx]
    if home is not None:
        p0 = _as_point(home)
        if idx.size:
            pts = np.vstack([p0, pts, p0])
    if pts.shape[0] < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


def nearest_neighbour_order(positions: np.ndarray, home: np.ndarray) -> np.ndarray:
    """Greedy nearest-neighbour order starting from ``home`` (baseline).

    Starting at ``home``, repeatedly go to the nearest unvisited goal (ties:
    the lowest index).

    Args:
        positions: goal positions in metres, shape (N, 3).
        home: home point p0 in metres, shape (3,).

    Returns:
        int64 permutation of ``range(N)``.
    """
    pos = _as_points(positions)
    current = _as_point(home)
    n = pos.shape[0]
    visited = np.zeros(n, dtype=bool)
    order = np.empty(n, dtype=np.int64)
    for step in range(n):
        d = np.linalg.norm(pos - current, axis=1)
        d[visited] = math.inf
        nxt = int(np.argmin(d))
        order[step] = nxt
        visited[nxt] = True
        current = pos[nxt]
    return order
