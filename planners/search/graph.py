"""The layered search graph of one instance (paper section IV-B, Fig. 5).

Stage 0 and stage N+1 hold the home configuration; stage s (1..N) holds the candidate
configurations of the s-th goal of the order (table angle + IK branch). An edge is a straight
joint-space move; its weight is the move's time under the graph's ``time_model``
(:mod:`armtable.planners.cell.timing`): eq. (3) with the table as joint 0 for ``"velocity"``::

    c(a, b) = max_j |a_j - b_j| / v_max_j          (seconds)

or the straight-line trapezoid time for ``"trapezoid"``,
and it is usable only if the move is collision-free (:mod:`armtable.planners.cell.collision`).
A :class:`SearchGraph` holds what does not depend on the order: the candidate vertices, cost
matrices per goal pair and a cache of collision verdicts per move; every search method,
bound and env shares one per instance (:func:`armtable.planners.search.build_graph`).
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from armtable.planners.cell.collision import CellBoxes, configurations_collide
from armtable.planners.cell.model import Cell
from armtable.planners.cell.moves import check_collision_mode, moves_collide_in_mode
from armtable.planners.cell.timing import check_time_model, move_time, pairwise_move_time
from armtable.planners.problem.candidates import FINE_STEP, TILT_STEP, CandidateSet, goal_candidates, positioner_grid
from armtable.planners.problem.instance import Instance

__all__ = [
    "HOME",
    "SPIN_STEP",
    "TILT_COST_CACHE_BYTES",
    "VIA",
    "SearchGraph",
    "SearchResult",
    "build_graph",
    "finish_path",
    "layer_stages",
    "move_cost",
]

#: Goal index used for the home configuration in a :class:`SearchGraph`.
HOME = -1
#: Goal index of a via stage: the arm in its home pose (above the workpiece) at any table angle,
#: an intermediate configuration for a move that has no collision-free straight line.
VIA = -2
#: Default sampling step (rad) of the tool spin of goals marked ``free_spin``.
SPIN_STEP: float = float(np.deg2rad(90.0))
#: The cost-matrix cache of a tilt-rotate cell's graph (bytes): its goals have three times the
#: vertices of a rotary cell's on the default grids, so each matrix is nine times larger and a
#: search over many orders (joint on obj6) would hold tens of GB (a rotary graph's is unbounded).
TILT_COST_CACHE_BYTES: int = 3 * 2**30


def move_cost(
    q_a: np.ndarray, q_b: np.ndarray, max_speed: np.ndarray, max_acceleration: np.ndarray | None = None,
    time_model: str = "velocity",
) -> np.ndarray:
    """Time (s) of the straight moves ``q_a -> q_b`` (``(..., P + 6)``, shapes broadcast) under ``time_model``.

    ``"velocity"``: eq. (3), ``max_j |q_a - q_b| / v_max``; ``"trapezoid"`` needs ``max_acceleration``
    (rad/s^2, ``(P + 6,)``). :func:`armtable.planners.cell.timing.move_time` does the work.
    """
    return move_time(np.asarray(q_a) - np.asarray(q_b), max_speed, max_acceleration, time_model)


@dataclass
class SearchResult:
    """Outcome of one search over a fixed order.

    ``path`` is ``(N + 2, P + 6)``: home, each goal's configuration, home (rad). ``vertices[s]`` is
    the vertex index (into :meth:`SearchGraph.vertices` of the s-th goal). ``failed_stage`` is the
    first stage (1..N+1) that no collision-free move could reach, when ``path`` is None.
    ``lazy_rounds`` counts DM's rounds of lazy collision checking, or GM's backtracks.
    ``cut_off`` is True when DM stopped because the order cannot beat its ``cutoff``; then
    ``working_time`` is a lower bound on the order's T, not its T. ``stages`` is the goal index
    of every path row when the solver inserted via stages (``VIA``), else None.
    """

    path: np.ndarray | None
    vertices: list[int] | None
    working_time: float
    failed_stage: int | None = None
    lazy_rounds: int = 0
    cut_off: bool = False
    stages: list[int] | None = None


class _MatrixCache:
    """Matrices by goal pair, least recently used dropped first once they hold more than a limit (bytes)."""

    def __init__(self) -> None:
        self.items: OrderedDict[tuple[int, int], np.ndarray] = OrderedDict()
        self.nbytes = 0

    def get(self, key: tuple[int, int]) -> np.ndarray | None:
        """The matrix of ``key`` (now the most recently used), or None."""
        found = self.items.get(key)
        if found is not None:
            self.items.move_to_end(key)
        return found

    def peek(self, key: tuple[int, int]) -> np.ndarray | None:
        """The matrix of ``key`` without touching the order of use, or None."""
        return self.items.get(key)

    def put(self, key: tuple[int, int], matrix: np.ndarray, limit: int | None) -> None:
        """Keep ``matrix`` (a new key); then drop the least recently used while above ``limit`` bytes.

        None: no limit. The matrix just kept is never dropped.
        """
        self.items[key] = matrix
        self.nbytes += matrix.nbytes
        if limit is not None:
            while self.nbytes > limit and len(self.items) > 1:
                self.nbytes -= self.items.popitem(last=False)[1].nbytes


@dataclass
class SearchGraph:
    """Vertices, edge weights and collision verdicts of one instance, shared across orders.

    Vertices of goal g are its valid candidate configurations, ordered by positioner pose index
    then IK slot (on a rotary cell a pose is a table angle); ``angle_index[g]`` and
    ``branch_rank[g]`` say, for each, which pose (index into ``candidates.poses``) it is at
    and how it ranks among the branches of that pose (0 = the branch closest to home in move
    time, the one a single-branch search keeps). Goals flagged in ``free_spin`` also get their
    configurations turned about the approach axis in steps of ``spin_step`` (rad), as extra
    redundancy. A move's verdict follows ``collision`` (``"sampled"`` or ``"certified"``) and
    ``margin`` (m, certified only): :mod:`armtable.planners.cell.moves`. ``cost_cache_bytes``
    bounds the cost-matrix cache (None: unbounded; :meth:`cost_matrix`). A move's time (the edge
    weights, the branch ranks) follows ``time_model`` (:mod:`armtable.planners.cell.timing`), so a
    graph serves one time model only.
    """

    cell: Cell
    home: np.ndarray
    candidates: CandidateSet
    free_spin: np.ndarray | None = None
    spin_step: float = SPIN_STEP
    collision: str = "certified"
    margin: float = 0.0
    time_model: str = "velocity"
    cost_cache_bytes: int | None = None
    q: list[np.ndarray] = field(init=False)
    via_q: np.ndarray = field(init=False)
    angle_index: list[np.ndarray] = field(init=False)
    branch_rank: list[np.ndarray] = field(init=False)
    checks: int = field(init=False, default=0)
    build_time: float = field(init=False, default=0.0)
    _boxes: CellBoxes = field(init=False)
    _state: dict[tuple[int, int], np.ndarray] = field(init=False, default_factory=dict)
    _costs: _MatrixCache = field(init=False, default_factory=_MatrixCache)
    _weights: _MatrixCache = field(init=False, default_factory=_MatrixCache)

    def __post_init__(self) -> None:
        check_collision_mode(self.collision, self.margin)
        check_time_model(self.time_model)
        self.home = np.asarray(self.home, dtype=float)
        self._boxes = CellBoxes.of(self.cell)
        self.q, self.angle_index, self.branch_rank = [], [], []
        cand = self.candidates
        free = np.zeros(cand.n_goals, dtype=bool) if self.free_spin is None else np.asarray(self.free_spin, bool)
        for g in range(cand.n_goals):
            a_idx, slot = np.nonzero(cand.valid[g])
            q = cand.q[g, a_idx, slot]
            if free[g]:
                q, a_idx = self._spin_variants(q, a_idx)
            cost_home = self.move_time(q, self.home)
            rank = np.empty(len(q), dtype=int)
            for a in np.unique(a_idx):
                members = np.flatnonzero(a_idx == a)
                rank[members[np.argsort(cost_home[members], kind="stable")]] = np.arange(len(members))
            self.q.append(q)
            self.angle_index.append(a_idx)
            self.branch_rank.append(rank)
        p = self.cell.n_positioner
        via = np.column_stack([cand.poses, np.tile(self.home[p:], (len(cand.poses), 1))])
        self.via_q = via[~configurations_collide(self.cell, via, self._boxes)]

    def _spin_variants(self, q: np.ndarray, a_idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every configuration of a free-spin goal turned about its approach axis.

        The tool is mounted along the flange z axis, so turning the TCP frame about its approach
        axis by phi is J6 + phi alone. Spins ``k * spin_step`` (k >= 0, below 2 pi) are added, each
        with every 2 pi copy that J6's limits allow; copies already present and configurations
        that collide (the tool box turns) are dropped.
        """
        lo, hi = self.cell.arm.lower[5], self.cell.arm.upper[5]
        spins = np.arange(0.0, 2.0 * np.pi - 1e-9, self.spin_step)
        shifts = np.unique(np.concatenate([spins + 2.0 * np.pi * m for m in range(-2, 3)]))
        j6_col = self.cell.n_positioner + 5
        j6 = q[:, j6_col : j6_col + 1] + shifts[None, :]
        ok = (j6 >= lo - 1e-12) & (j6 <= hi + 1e-12)
        rows, cols = np.nonzero(ok)
        out = np.repeat(q, ok.sum(axis=1), axis=0)
        out[:, j6_col] = j6[rows, cols]
        angle = a_idx[rows]
        # Drop duplicates (the same J6 reached from two solutions' copies).
        key = np.round(out, 9)
        _, first = np.unique(key, axis=0, return_index=True)
        first = np.sort(first)
        out, angle = out[first], angle[first]
        free = ~configurations_collide(self.cell, out, self._boxes)
        order = np.lexsort((np.arange(len(angle)), angle))
        keep = order[free[order]]
        return out[keep], angle[keep]

    @property
    def max_speed(self) -> np.ndarray:
        """``(P + 6,)`` joint speed limits (rad/s), positioner first."""
        return self.cell.max_speed

    @property
    def max_acceleration(self) -> np.ndarray:
        """``(P + 6,)`` joint acceleration limits (rad/s^2), positioner first."""
        return self.cell.max_acceleration

    def move_time(self, q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
        """Time (s) of the straight moves ``q_a -> q_b`` (``(..., P + 6)``, broadcast) under the graph's time model."""
        return move_cost(q_a, q_b, self.cell.max_speed, self.cell.max_acceleration, self.time_model)

    def pairwise_move_time(self, q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
        """``(A, B)`` times (s) of the moves between every row of ``q_a`` ``(A, P + 6)`` and of ``q_b`` ``(B, P + 6)``.

        Bit for bit ``move_time(q_a[:, None], q_b[None])``, compiled
        (:func:`~armtable.planners.cell.timing.pairwise_move_time`).
        """
        return pairwise_move_time(q_a, q_b, self.cell.max_speed, self.cell.max_acceleration, self.time_model)

    def vertices(self, goal: int) -> np.ndarray:
        """``(V, P + 6)`` configurations of ``goal`` (``HOME``: the home configuration; ``VIA``: via points)."""
        if goal == HOME:
            return self.home[None]
        return self.via_q if goal == VIA else self.q[goal]

    def select(self, goal: int, angle_indices: np.ndarray | None = None, one_branch: bool = False) -> np.ndarray:
        """Vertex indices of ``goal`` at the given pose indices (all if None)."""
        if goal == HOME:
            return np.zeros(1, dtype=int)
        if goal == VIA:
            return np.arange(len(self.via_q))
        keep = np.ones(len(self.q[goal]), dtype=bool)
        if angle_indices is not None:
            keep &= np.isin(self.angle_index[goal], angle_indices)
        if one_branch:
            keep &= self.branch_rank[goal] == 0
        return np.flatnonzero(keep)

    def cost_matrix(self, goal_a: int, goal_b: int) -> np.ndarray:
        """``(V_a, V_b)`` move times between all vertices of two goals (cached).

        With ``cost_cache_bytes`` the cache keeps at most that many bytes, the least recently
        used matrices dropped first (they are recomputed, bit for bit, when asked again).
        """
        key = (goal_a, goal_b)
        found = self._costs.get(key)
        if found is None:
            found = self.pairwise_move_time(self.vertices(goal_a), self.vertices(goal_b))
            self._costs.put(key, found, self.cost_cache_bytes)
        return found

    def weight_matrix(self, goal_a: int, goal_b: int) -> np.ndarray:
        """``(V_a, V_b)`` edge weights: :meth:`cost_matrix` with ``inf`` where the move is known to collide (cached).

        Kept current: every verdict the graph records (:meth:`record_verdicts`) updates it, so a
        search reads it instead of masking the cost matrix each time. The cache is bounded by
        ``cost_cache_bytes`` as the cost matrices' is (least recently used first; rebuilt, bit
        for bit, from the costs and the verdicts when asked again). Callers may write ``inf``
        into it only where a move really collides.
        """
        key = (goal_a, goal_b)
        found = self._weights.get(key)
        if found is None:
            found = np.where(self.state(goal_a, goal_b) == 2, np.inf, self.cost_matrix(goal_a, goal_b))
            self._weights.put(key, found, self.cost_cache_bytes)
        return found

    def record_verdicts(self, goal_a: int, goal_b: int, rows: np.ndarray, cols: np.ndarray, values: np.ndarray) -> None:
        """Record verdicts (1 = free, 2 = colliding) of moves ``vertex(goal_a, rows[m]) -> vertex(goal_b, cols[m])``.

        Verdicts are written here (or, one move at a time, by :meth:`check_moves`), so that the
        verdict matrices (:meth:`state`, both directions) and the cached weight matrices
        (:meth:`weight_matrix`) stay consistent.
        """
        self.state(goal_a, goal_b)[rows, cols] = values
        hit = values == 2
        if hit.any():
            self._weights_collide(goal_a, goal_b, rows[hit], cols[hit])

    def _weights_collide(self, goal_a: int, goal_b: int, rows: np.ndarray | int, cols: np.ndarray | int) -> None:
        """Set the cached weights of colliding moves (rows, columns of ``goal_a -> goal_b``) to inf, both ways."""
        w = self._weights.peek((goal_a, goal_b))
        if w is not None:
            w[rows, cols] = np.inf
        w = self._weights.peek((goal_b, goal_a))
        if w is not None and (goal_a, goal_b) != (goal_b, goal_a):
            w[cols, rows] = np.inf

    def state(self, goal_a: int, goal_b: int) -> np.ndarray:
        """``(V_a, V_b)`` int8 verdicts of the moves between two goals' vertices.

        0 = not checked yet, 1 = collision-free, 2 = colliding. Shared by every search on this
        graph, so no move is ever checked twice.
        """
        key = (goal_a, goal_b)
        if key not in self._state:
            m = np.zeros((len(self.vertices(goal_a)), len(self.vertices(goal_b))), dtype=np.int8)
            self._state[key] = m
            self._state[(goal_b, goal_a)] = m.T  # a straight move is the same both ways: one buffer
        return self._state[key]

    def verdict_matrices(self) -> dict[tuple[int, int], np.ndarray]:
        """The verdict matrices made so far (:meth:`state`), one per unordered pair ``goal_a <= goal_b``."""
        return {key: m for key, m in self._state.items() if key[0] <= key[1]}

    def _collide(self, q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
        """``(M,)`` verdicts of moves ``q_a -> q_b`` in the graph's collision mode (True = collides)."""
        return moves_collide_in_mode(self.cell, q_a, q_b, collision=self.collision, margin=self.margin,
                                     boxes=self._boxes)  # fmt: skip

    def check(
        self, requests: Sequence[tuple[int, int, np.ndarray, np.ndarray]], distinct: bool = False
    ) -> list[np.ndarray]:
        """Collision verdicts for batches of moves ``(goal_a, goal_b, idx_a, idx_b)``.

        Returns, per request, a bool array (True = collides). Moves not checked before are
        checked together in one call of the graph's move check (:mod:`armtable.planners.cell.moves`).
        ``distinct``: the caller promises that no request repeats a move, so none is deduplicated.
        """
        pending_a, pending_b, where = [], [], []
        for r, (ga, gb, ia, ib) in enumerate(requests):
            ia, ib = np.atleast_1d(ia), np.atleast_1d(ib)
            st = self.state(ga, gb)[ia, ib]
            todo = np.flatnonzero(st == 0)
            if len(todo):
                pairs = np.stack([ia[todo], ib[todo]], axis=1)
                if len(todo) > 1 and not distinct:  # each unknown pair once, even if a request repeats it
                    pairs = np.unique(pairs, axis=0)
                pending_a.append(self.vertices(ga)[pairs[:, 0]])
                pending_b.append(self.vertices(gb)[pairs[:, 1]])
                where.append((r, pairs))
        if pending_a:
            hit = self._collide(np.concatenate(pending_a), np.concatenate(pending_b))
            self.checks += len(hit)
            lo = 0
            for r, pairs in where:
                ga, gb = requests[r][0], requests[r][1]
                self.record_verdicts(ga, gb, pairs[:, 0], pairs[:, 1], np.where(hit[lo : lo + len(pairs)], 2, 1))
                lo += len(pairs)
        return [self.state(ga, gb)[np.atleast_1d(ia), np.atleast_1d(ib)] == 2 for ga, gb, ia, ib in requests]

    def check_moves(self, moves: Sequence[tuple[int, int, int, int]]) -> np.ndarray:
        """Collision verdicts (True = collides) of single moves ``(goal_a, vertex_a, goal_b, vertex_b)``.

        The same cache as :meth:`check`, for many moves between different goal pairs (a tour
        through fixed configurations): one scalar lookup per move, one batch for the unknown.
        """
        verdict = np.array([self.state(ga, gb)[va, vb] for ga, va, gb, vb in moves], dtype=np.int8)
        todo = np.flatnonzero(verdict == 0)
        if len(todo):
            q_a = np.array([self.vertices(moves[m][0])[moves[m][1]] for m in todo])
            q_b = np.array([self.vertices(moves[m][2])[moves[m][3]] for m in todo])
            hit = self._collide(q_a, q_b)
            self.checks += len(hit)
            for m, h in zip(todo.tolist(), hit.tolist(), strict=True):
                ga, va, gb, vb = moves[m]
                self.state(ga, gb)[va, vb] = verdict[m] = 2 if h else 1
                if h:
                    self._weights_collide(ga, gb, va, vb)
        return verdict == 2

    def collides(self, goal_a: int, idx_a: np.ndarray, goal_b: int, idx_b: np.ndarray) -> np.ndarray:
        """Collision verdicts of moves ``vertex(goal_a, idx_a[m]) -> vertex(goal_b, idx_b[m])``."""
        return self.check([(goal_a, goal_b, idx_a, idx_b)])[0]

    def path_of(self, goals: Sequence[int], vertices: Sequence[int]) -> np.ndarray:
        """``(len, P + 6)`` configurations of a vertex sequence."""
        return np.array([self.vertices(g)[v] for g, v in zip(goals, vertices, strict=True)])


def layer_stages(order: Sequence[int], selections: Sequence[np.ndarray]) -> tuple[list[int], list[np.ndarray]]:
    """The stages of an order: ``[HOME, *order, HOME]`` and each stage's selected vertices."""
    goals = [HOME, *order, HOME]
    sel = [np.zeros(1, dtype=int), *selections, np.zeros(1, dtype=int)]
    return goals, sel


def finish_path(graph: SearchGraph, goals: list[int], chosen: list[int], rounds: int) -> SearchResult:
    """The result of a search that chose vertex ``chosen[s]`` at every stage ``goals[s]``."""
    path = graph.path_of(goals, chosen)
    working_time = float(np.sum(graph.move_time(path[:-1], path[1:])))
    return SearchResult(path=path, vertices=chosen[1:-1], working_time=working_time, lazy_rounds=rounds)


def build_graph(
    instance: Instance, step: float = FINE_STEP, spin_step: float = SPIN_STEP, *, collision: str = "certified",
    margin: float = 0.0, time_model: str = "velocity", tilt_step: float = TILT_STEP,
    tilt_range: tuple[float, float] | None = None,
) -> SearchGraph:
    """The search graph of ``instance``: every candidate on the table grid ``step`` (rad).

    On a tilt-rotate cell, times every tilt on ``tilt_step`` over ``tilt_range`` (rad;
    :func:`~armtable.planners.problem.candidates.positioner_grid`).

    IK of every goal at every positioner pose, the static collision filter, and the vertex layout;
    the one builder that methods, bounds, envs and agents use. ``build_time`` (s) records what it
    cost, so a method given a prebuilt graph still counts it in its calc time. ``collision`` and
    ``margin`` (m) define a collision-free move (:mod:`armtable.planners.cell.moves`);
    ``time_model`` a move's time (:mod:`armtable.planners.cell.timing`).
    """
    clock = time.perf_counter()
    cell = instance.cell
    poses = positioner_grid(cell, step, tilt_step, tilt_range)
    candidates = goal_candidates(cell, instance.goal_poses(), poses)
    cap = None if cell.tilt is None else TILT_COST_CACHE_BYTES
    graph = SearchGraph(cell, np.asarray(instance.home), candidates, instance.free_spin(), spin_step, collision, margin,
                        time_model, cap)  # fmt: skip
    graph.build_time = time.perf_counter() - clock
    return graph
