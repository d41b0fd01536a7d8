"""A lower bound on the working time T of an instance, to say how far from optimal a plan is.

Every plan visits each goal once, starting and ending at home, and each move between goals a and
b costs at least ``m(a, b)``, the cheapest move between *any* candidate configuration of a and
*any* of b (eq. 3, collisions ignored, so it can only be lower). Hence T >= the optimal TSP tour
on the matrix ``m`` over home + goals, and that is >= the Held-Karp bound (the best Lagrangian
1-tree, found by subgradient ascent). Since eq. (3) is symmetric, ``m`` is symmetric too.

The bound holds for every goal order and every choice of configurations within the same
discretisation (the candidate set: table angles x IK branches), so also for the subsets that the
single-branch and rough-to-smooth methods search.

It is weak (plans are 130 to 210 % above it on the paper's objects): each matrix entry picks its
own configurations at both ends, so the two moves at a goal may use different table angles and
branches, while a plan uses one configuration per goal. Penalties per configuration instead of
per goal (``c(u, v) + pi_u + pi_v``, minus twice each goal's largest penalty) do not help. For
fixed largest penalties, the matrix grows with every penalty, so the best choice puts every
configuration of a goal at that largest value. That is this bound again. Closing the gap needs
the one-configuration-per-goal constraint inside the relaxation (a generalised-TSP bound).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from armtable.planners.problem.instance import Instance
from armtable.planners.search import SearchGraph, build_graph
from armtable.planners.search.matrix import goal_distance_matrix

__all__ = [
    "LowerBound",
    "gap_stats",
    "goal_distance_matrix",
    "held_karp_bound",
    "instance_bound",
    "lower_bound",
    "tour_length",
]


def tour_length(m: np.ndarray, tour: np.ndarray) -> float:
    """Length of the closed tour ``tour`` (a permutation of the nodes) on matrix ``m``."""
    tour = np.asarray(tour)
    return float(m[tour, np.roll(tour, -1)].sum())


def _one_tree(w: np.ndarray) -> tuple[float, np.ndarray]:
    """Minimum 1-tree (spanning tree on nodes 1.. plus node 0's two cheapest edges): cost, degrees."""
    n = len(w)
    degree = np.zeros(n, dtype=int)
    cost = 0.0
    if n > 2:
        # Prim on nodes 1..n-1.
        in_tree = np.zeros(n, dtype=bool)
        in_tree[0] = True  # excluded from the spanning tree
        in_tree[1] = True
        best = w[1].copy()
        parent = np.full(n, 1)
        for _ in range(n - 2):
            cand = np.where(in_tree, np.inf, best)
            v = int(np.argmin(cand))
            cost += cand[v]
            degree[v] += 1
            degree[parent[v]] += 1
            in_tree[v] = True
            closer = w[v] < best
            best = np.where(closer, w[v], best)
            parent = np.where(closer, v, parent)
    two = np.argsort(w[0, 1:], kind="stable")[:2] + 1
    cost += w[0, two].sum()
    degree[0] += 2
    degree[two] += 1
    return float(cost), degree


def held_karp_bound(m: np.ndarray, upper: float | None = None, iterations: int = 1000) -> float:
    """Held-Karp lower bound on the optimal closed tour over all nodes of symmetric ``m``.

    Subgradient ascent on the node penalties (Held & Karp 1971; step rule of Held, Wolfe and
    Crowder 1974) with ``upper`` an upper bound on the tour (default: a nearest-neighbour tour).
    Every iterate is a valid bound; the best is returned.
    """
    m = np.asarray(m, dtype=float)
    n = len(m)
    if n <= 3:
        return tour_length(m, np.arange(n)) if n > 1 else 0.0
    if not np.all(np.isfinite(m)):
        return float("inf")
    if upper is None:
        tour, left = [0], set(range(1, n))
        while left:
            nxt = min(left, key=lambda j: (m[tour[-1], j], j))
            tour.append(nxt)
            left.remove(nxt)
        upper = tour_length(m, np.array(tour))
    pi = np.zeros(n)
    best = -np.inf
    lam, stall = 2.0, 0
    for _ in range(iterations):
        w = m + pi[:, None] + pi[None, :]
        np.fill_diagonal(w, np.inf)
        cost, degree = _one_tree(w)
        value = cost - 2.0 * pi.sum()
        if value > best + 1e-12:
            best, stall = value, 0
        else:
            stall += 1
            if stall >= 20:
                lam, stall = lam / 2.0, 0
        g = degree - 2
        norm = float(np.dot(g, g))
        if norm == 0 or lam < 1e-6:
            break  # a tour: the bound is tight, or the steps have vanished
        pi += lam * max(upper - value, 1e-9 * upper) / norm * g
    return float(best)


@dataclass(frozen=True)
class LowerBound:
    """A lower bound on T (s) and the matrix it came from (``(N + 1, N + 1)``, node 0 = home)."""

    value: float
    matrix: np.ndarray

    def gap(self, working_time: float) -> float:
        """Relative gap ``T / bound - 1`` of a plan with working time ``working_time``."""
        return float(working_time / self.value - 1.0) if self.value > 0 else float("inf")


def lower_bound(graph: SearchGraph, upper: float | None = None) -> LowerBound:
    """The Held-Karp bound on :func:`goal_distance_matrix` of ``graph``'s candidate set."""
    m = goal_distance_matrix(graph)
    return LowerBound(held_karp_bound(m, upper=upper), m)


def instance_bound(instance: Instance, upper: float | None = None, time_model: str = "velocity") -> LowerBound:
    """:func:`lower_bound` of ``instance`` over the fine candidate set (5 degrees x every IK branch).

    The Table II methods all search subsets of this set, so it bounds every one of them (moves
    timed under ``time_model``, :mod:`armtable.planners.cell.timing`).
    """
    return lower_bound(build_graph(instance, time_model=time_model), upper)


def gap_stats(bound: LowerBound, working_time: float) -> dict[str, float]:
    """The stats entries every solution reports: the bound (s) and the relative gap ``T / bound - 1``."""
    return {"lower_bound_s": bound.value, "gap_to_lower_bound": bound.gap(working_time)}
