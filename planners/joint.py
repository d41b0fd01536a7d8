"""Goal order and configurations optimised together (``--method joint``).

The paper fixes the order by Euclidean distance first and then searches configurations; it
calls an algorithm that does both "desired". This one improves the *whole* goal order, across
cluster boundaries too, with the true cost: every candidate order is scored by DM over all
table angles and IK branches. It starts from the paper's pipeline result and, while time is
left after that local optimum, from LKH's tour on the cheapest-move matrix (the lower bound's
matrix: it sees the table's rotation, which Euclidean distances do not) placed by DM; the best
local optimum wins (measured: neither start is better on every paper object).

Moves: segment reversal (2-opt) and segment relocation (or-opt, segments of 1 to 3 goals, kept
or reversed), both within a window of positions, tried in a seeded random order; the first
improving move is taken (local search to a local optimum, or until the time limit).

Incremental evaluation: the current order keeps forward tables ``F_s`` (cheapest cost from home
to each vertex of stage s) and backward tables ``B_s`` (cheapest cost from each vertex of stage s
back home), over the moves not known to collide. A candidate that changes positions lo..hi is
screened by recomputing only that segment: ``min(F_{lo-1} -> new segment -> B_{hi+1})``. This
equals what a full DM's first round would compute, and it is a lower bound on the candidate's
exact DM value (knowing more collisions only raises costs), so a candidate that cannot beat the
best T is dropped without a single collision check. Survivors get an exact lazy DM (with the
best T as its bound); only exact values are ever accepted.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from planners.bound import goal_distance_matrix
from planners.instance import Instance
from planners.ordering import matrix_tour_order
from planners.search import HOME, SearchGraph, dijkstra_search
from planners.solver import Solution, Solver, SolverOptions

__all__ = ["JointOptimizer", "JointOptions", "OrderTables"]


@dataclass(frozen=True)
class JointOptions:
    """Options of :class:`JointOptimizer`.

    time_limit : seconds for the whole method, the starting pipeline included.
    seed : seed of the move order (and of LKH in the starting pipeline).
    start_method : the paper method whose result is the start (``"dm"`` by default).
    start_time_limit : time limit of the starting pipeline (s); None: half of ``time_limit``.
    start_max_orders : order limit of the starting pipeline (None: to convergence).
    window : the largest segment length and relocation distance (positions).
    max_evaluations : stop after this many candidate orders (None: no limit); with it, a run
        is deterministic for a seed whatever the machine's speed.
    matrix_start : also descend from LKH's tour on the cheapest-move matrix
        (:func:`planners.bound.goal_distance_matrix`), placed by DM, when time is left.
    """

    time_limit: float = 60.0
    seed: int = 0
    start_method: str = "dm"
    start_time_limit: float | None = None
    start_max_orders: int | None = None
    window: int = 12
    max_evaluations: int | None = None
    matrix_start: bool = True


class OrderTables:
    """Forward and backward DP tables of one goal order over the moves not known to collide.

    ``forward[s]`` (stage s = 0..N+1, stage 0 and N+1 being home) holds, per vertex of that
    stage's goal, the cheapest cost from home; ``backward[s]`` the cheapest cost back home.
    """

    def __init__(self, graph: SearchGraph, order: Sequence[int]) -> None:
        self.graph = graph
        self.goals = [HOME, *order, HOME]
        n = len(self.goals)
        self.forward: list[np.ndarray] = [np.zeros(1)]
        for s in range(1, n):
            self.forward.append(self.step(self.forward[-1], self.goals[s - 1], self.goals[s]))
        self.backward: list[np.ndarray] = [np.empty(0)] * n
        self.backward[-1] = np.zeros(1)
        for s in range(n - 2, -1, -1):
            w = self.weights(self.goals[s], self.goals[s + 1])
            self.backward[s] = np.min(w + self.backward[s + 1][None, :], axis=1)

    @property
    def value(self) -> float:
        """The optimistic working time of this order (s): DM's first-round value."""
        return float(self.forward[-1][0])

    def weights(self, goal_a: int, goal_b: int) -> np.ndarray:
        """Move times between the vertices of two goals, inf where known to collide."""
        g = self.graph
        return np.where(g.state(goal_a, goal_b) == 2, np.inf, g.cost_matrix(goal_a, goal_b))

    def step(self, dist: np.ndarray, goal_a: int, goal_b: int) -> np.ndarray:
        """One stage of the recursion: cheapest cost to each vertex of ``goal_b``."""
        return np.min(dist[:, None] + self.weights(goal_a, goal_b), axis=0)

    def screen(self, new_order: Sequence[int]) -> float:
        """Optimistic value of ``new_order`` (same goals), recomputing only the changed segment."""
        new_goals = [HOME, *new_order, HOME]
        changed = [s for s in range(len(new_goals)) if new_goals[s] != self.goals[s]]
        if not changed:
            return self.value
        lo, hi = changed[0], changed[-1]
        dist = self.forward[lo - 1]
        for s in range(lo, hi + 1):
            dist = self.step(dist, new_goals[s - 1], new_goals[s])
        into = self.step(dist, new_goals[hi], new_goals[hi + 1])
        return float(np.min(into + self.backward[hi + 1]))


def _moves(n: int, window: int, rng: np.random.Generator) -> list[tuple[str, int, int, int]]:
    """Every windowed 2-opt and or-opt move on positions 0..n-1, in a seeded random order.

    ``("rev", i, j, 0)`` reverses positions i..j; ``("move", i, length, k)`` moves the segment
    ``[i, i + length)`` to sit before position ``k`` of the rest (reversed when k < 0, as ~k).
    """
    moves: list[tuple[str, int, int, int]] = []
    for i in range(n):
        for j in range(i + 1, min(n, i + window)):
            moves.append(("rev", i, j, 0))
        for length in (1, 2, 3):
            if i + length > n:
                continue
            for k in range(max(0, i - window), min(n - length, i + window) + 1):
                if k == i:
                    continue
                moves.append(("move", i, length, k))
                if length > 1:
                    moves.append(("move", i, length, ~k))
    rng.shuffle(moves)
    return moves


def _apply(order: list[int], move: tuple[str, int, int, int]) -> list[int]:
    kind, i, b, k = move
    if kind == "rev":
        return order[:i] + order[i : b + 1][::-1] + order[b + 1 :]
    segment = order[i : i + b]
    rest = order[:i] + order[i + b :]
    if k < 0:
        k, segment = ~k, segment[::-1]
    return rest[:k] + segment + rest[k:]


class JointOptimizer:
    """Local search over the whole goal order with DM as the cost (see the module docstring)."""

    def __init__(self, instance: Instance, options: JointOptions | None = None) -> None:
        self.instance = instance
        self.options = options or JointOptions()
        start_limit = self.options.start_time_limit or 0.5 * self.options.time_limit
        self.solver = Solver(
            instance,
            SolverOptions(
                method=self.options.start_method,
                time_limit=start_limit,
                seed=self.options.seed,
                max_orders=self.options.start_max_orders,
            ),
        )
        self.graph = self.solver.graph

    def exact(self, order: Sequence[int], cutoff: float = np.inf) -> float:
        """Exact DM working time of ``order`` (s), or a value >= ``cutoff`` if it cannot beat it.

        inf when the order has no collision-free path.
        """
        g = self.graph
        sel = [g.select(i) for i in order]
        return dijkstra_search(g, list(order), sel, upper_bound=cutoff, cutoff=cutoff).working_time

    def solve(self, progress: Callable[[str], None] | None = None) -> Solution:
        """Run the starting pipeline, then the local search; returns the best solution found."""
        say = progress or (lambda msg: None)
        opts = self.options
        clock = time.perf_counter()
        start = self.solver.solve(progress=None)
        if not start.feasible:
            return start
        starts = [(start.working_time, [int(i) for i in start.order], opts.start_method)]
        say(f"[{time.perf_counter() - clock:7.1f} s] start ({opts.start_method}): T = {starts[0][0]:.4f} s")
        if opts.matrix_start:
            other = [int(g) for g in matrix_tour_order(goal_distance_matrix(self.graph), seed=opts.seed)]
            value = self.exact(other)
            say(f"[{time.perf_counter() - clock:7.1f} s] start (LKH on the cheapest-move matrix): T = {value:.4f} s")
            if np.isfinite(value):
                starts.append((value, other, "matrix_lkh"))
        rng = np.random.default_rng(opts.seed)
        evaluations = exact_runs = accepted = 0
        interrupted = time_up = False

        def descend(order: list[int], best: float) -> tuple[list[int], float]:
            """First-improvement local search from ``order`` to a local optimum or the limits."""
            nonlocal evaluations, exact_runs, accepted, time_up
            tables = OrderTables(self.graph, order)
            improved = True
            while improved:
                improved = False
                for move in _moves(len(order), opts.window, rng):
                    if time.perf_counter() - clock > opts.time_limit:
                        time_up = True
                        return order, best
                    if opts.max_evaluations is not None and evaluations >= opts.max_evaluations:
                        return order, best
                    candidate = _apply(order, move)
                    evaluations += 1
                    if tables.screen(candidate) >= best - 1e-12:
                        continue
                    exact_runs += 1
                    value = self.exact(candidate, cutoff=best)
                    if value < best - 1e-12:
                        order, best, accepted, improved = candidate, value, accepted + 1, True
                        say(f"[{time.perf_counter() - clock:7.1f} s] {move[0]} move: T = {best:.4f} s")
                    tables = OrderTables(self.graph, order)  # new collision knowledge or new order
                    if improved:
                        break
            return order, best

        best, order, start_kind = min(starts, key=lambda s: s[0])
        try:
            # Each start in turn (the pipeline's first) while time is left; the best local optimum wins.
            for value, first, kind in starts:
                if time_up or (opts.max_evaluations is not None and evaluations >= opts.max_evaluations):
                    break
                found, t = descend(list(first), value)
                if t < best - 1e-12:
                    best, order, start_kind = t, found, kind
        except KeyboardInterrupt:
            interrupted = True
            say("interrupted: keeping the best solution so far")
        g = self.graph
        final = dijkstra_search(g, order, [g.select(i) for i in order])
        stats = {
            **start.stats,
            "start_method": opts.start_method,
            "start_working_time_s": start.working_time,
            "start_used": start_kind,
            "start_working_times_s": {kind: value for value, _, kind in starts},
            "evaluations": evaluations,
            "exact_evaluations": exact_runs,
            "accepted_moves": accepted,
            "collision_checks": g.checks,
            "interrupted": interrupted or start.stats.get("interrupted", False),
            "time_limit_reached": time_up,
        }
        settings = {"name": "joint", **asdict(opts)}
        return Solution(
            self.instance, "joint", order, final.path, final.working_time, time.perf_counter() - clock, settings, stats
        )
