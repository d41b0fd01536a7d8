"""Goal order and configurations optimised together (``--method joint``).

The paper fixes the order by Euclidean distance first and then searches configurations; it
calls an algorithm that does both "desired". This one is an iterated local search over the
*whole* goal order (across cluster boundaries too) whose every accepted value is the true cost:
DM over all positioner poses (table angles; tilts too on a tilt-rotate cell) and IK branches of the order.

1. **Starts.** The paper's pipeline result (``start_method``, DM by default) and LKH's tour on
   the cheapest-move matrix (the lower bound's matrix, which sees the table's rotation) placed
   by DM; and a warm start, ``start_order`` (e.g. an agent's order, ``armtable solve
   --start-order FILE``), placed by DM before the others and searched first. Each start is taken
   to a local optimum; the best is the incumbent. ``start_method="none"`` skips the pipeline and
   ``matrix_start=False`` the matrix tour, so that a warm-started run spends its whole time limit
   on local search from the given order (the pipeline takes half the limit by default).
2. **Local search, configuration tours.** With every goal's configuration fixed to the one DM
   chose, the best order is a plain symmetric TSP over N + 1 fixed configurations: move times
   by eq. (3), colliding straight moves penalised. LKH (elkai) solves it (``tsp="ortools"``:
   OR-Tools routing, LKH-free, as every TSP of the method); DM then re-chooses the
   configurations for that order, and the two alternate while T falls. The current order is a
   tour of those same configurations, so a tour LKH finds shorter without colliding moves can
   only lower T, and DM is exact: each step is a descent in the joint space of order and
   configuration. This is what makes moves across the whole tour cheap: one LKH call (tens of
   ms) replaces thousands of segment moves.
3. **Local search, segment moves** (``segment_evaluations`` per local search, 0 to skip):
   2-opt reversals and or-opt relocations of 1 to 3 goals within a window of positions, in a
   seeded random order, first improvement. Screened incrementally (below), exact DM for the
   survivors.
4. **Kicks.** A double bridge (three random cuts, the segments swapped) of the incumbent, placed
   by DM and taken to a local optimum; kept if it beats the incumbent. Until the time limit or
   ``max_kicks``; Ctrl-C keeps the incumbent. ``kick="global"`` (the default) cuts anywhere in
   the order; ``kick="mixed"`` makes every other kick, at random, a *local* double bridge, its
   three cuts within ``kick_span`` consecutive positions (the segment double bridge of chained
   Lin-Kernighan, Applegate, Cook and Rohe 2003): short segments swapped between neighbours,
   cheaper to take to a local optimum (a 60-s run makes about 1.3x the kicks), but no better on
   average (``benchmarks/joint_kicks.py``). ``kick="window"`` makes every other kick, at random,
   a *window move* instead: a double bridge of the goals at ``kick_span`` consecutive positions,
   placed by DM between the fixed configurations just before and after the window
   (:func:`~armtable.planners.search.dijkstra_search` with ``ends``) and taken to a local optimum
   inside it (configuration paths with fixed end points, :func:`configuration_path`, and that
   segment's DM alternate), the rest of the plan kept. DM runs on the changed segment only, so a
   window move costs a fraction of a kick; one that beats the old window is spliced in (the
   spliced plan is collision-free, so the whole order's DM is at most the old T minus the gain)
   and taken to a local optimum as a whole, like a kick's. ``kick="cluster"`` makes every other kick,
   at random, a *cluster relocation* instead of a double bridge (:func:`cluster_relocation`: a run of
   consecutive goals on one face moved whole, maybe reversed, between two other runs; the issue's
   "cluster or-opt"). Over five seeds at 20 s on obj4..obj6 neither ends below the default on all
   three (``docs/results/beyond/joint_speed_seeds.md``). ``accept_within`` lets the kicks start from
   the latest kick's local optimum when it lies that little above the best (1 % or 2 %: no better
   over those seeds either). The time limit or Ctrl-C inside a local search
   keeps the best order that search had reached. ``workers=K`` (K > 1) works the kicks in rounds
   of ``ROUND_KICKS * K`` from the same incumbent, in this process and K - 1 worker processes
   (:mod:`armtable.planners.methods.joint_pool`), keeping the round's best: more kicks where
   cores are spare (with K = 2 on this project's 2 cores, 1.0x to 2.5x the kicks and no better
   T, ``docs/results/beyond/joint_workers.md``).

5. **Run descent** (``run_moves`` > 0; off by default). A *run* is a maximal stretch of
   consecutive goals on one face; the face sequence fixes which way the table turns, and with it
   most goals' table angles and IK branches. Configuration tours keep every configuration and so
   every face sequence; a double bridge changes it only when its cuts fall on run boundaries. So
   every start's local optimum, and every kick that beats the best, gets a
   best-improvement descent over run moves (:func:`run_moves`: one run moved whole to another
   boundary, forward or reversed, or reversed in place; at most R (2R - 1) for R runs): each is
   placed by exact DM, cut off at the best value so far, and the best that beats the plan is taken
   to a local optimum, until none does. On obj4 (five faces of 10 goals) the descent takes the
   starts' local optimum from 3.893 s to 3.784 s in 1 s, to a face sequence the default search
   finds only by chance (at kick 21 in ``benchmarks/joint_trace.py``'s trace). Over five seeds on
   obj4, obj5 and obj6, mean T against 0.5.0's 60-s T (``docs/results/beyond/joint_speed_seeds_run*.md``,
   ``joint_speed_seeds_default*.md``):
   at 10 s +1.5 %, +1.6 %, +1.5 % (the default: +5.3 %, +3.9 %, +2.7 %); at 20 s +0.4 %, +0.5 %,
   +0.7 % (+0.3 %, +1.5 %, +0.4 %); at 60 s -0.7 %, -0.8 %, -1.2 % (-0.2 %, -1.1 %, -0.4 %)
   (0.10.0, when only the best start was descended). Every start is descended since 0.11.0:
   the best start's basin can be the wrong one (with ``start_method="none"`` the matrix start's
   descent ends at 3.8045 s on obj4 on three seeds of five and no kick leaves it in 20 s, while
   on obj5 and obj6 it is the better basin). With ``start_max_orders=1`` as well (the pipeline's
   first order only: 0.3 s instead of about 3 s on obj6), 20 s end, on the same five seeds, at
   +0.06 %, 0.00 %, +0.23 %, -0.01 %, -1.67 % and -1.61 % from 0.5.0's 60-s T on obj1..obj6 (the
   default of the same session: +1.00 %, +0.33 %, +0.26 %, +0.88 %, +1.76 %, +0.92 %), 60 s at
   -0.66 %, -2.63 % and -1.90 % on obj4..obj6, and 10 s at +0.06 %, +0.06 %, +4.28 %, +0.65 %,
   -1.05 % and -0.92 % (the default: +2.30 % to +6.75 %; obj3 is its weak object)
   (``docs/results/beyond/joint_speed_seeds_fast*.md``).

Incremental evaluation of a segment move: the current order keeps forward tables ``F_s``
(cheapest cost from home to each vertex of stage s) and backward tables ``B_s`` (cheapest cost
from each vertex of stage s back home), over the moves not known to collide. A candidate that
changes positions lo..hi is screened by recomputing only that segment:
``min(F_{lo-1} -> new segment -> B_{hi+1})``. This equals what a full DM's first round would
compute, and it is a lower bound on the candidate's exact DM value (knowing more collisions
only raises costs), so a candidate that cannot beat the incumbent is dropped without a single
collision check. Survivors get an exact lazy DM with the incumbent as its cutoff.

Stats: ``start_working_times_s`` holds each start's DM value by kind (``"start_order"``, the
pipeline's name, ``"matrix_lkh"``, so named whatever the ``tsp`` backend); ``start_used`` the
kind the result descends from;
``start_working_time_s`` the pipeline's T (with ``start_method="none"``: the best start's), and
``orders_tried`` the pipeline's orders (with ``"none"``: the starts placed).

Determinism: the kicks, the segment-move order and LKH all draw from ``seed`` (OR-Tools is
deterministic by itself); with ``max_kicks`` (and a time limit that is not reached) a run is the
same on any machine, for a given ``workers`` (with more than one, each kick draws from its own
seed, so the search differs from the sequential one).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from armtable.planners.methods.checks import check_search_options
from armtable.planners.methods.joint_pool import ROUND_KICKS, KickOutcome, KickPool
from armtable.planners.methods.paper import METHODS, Solver, SolverOptions
from armtable.planners.ordering import DEFAULT_TSP, matrix_tour_order, solve_tsp
from armtable.planners.problem.candidates import TILT_STEP
from armtable.planners.problem.instance import Instance
from armtable.planners.search import HOME, SearchGraph, SearchResult, dijkstra_search
from armtable.planners.search.matrix import goal_distance_matrix
from armtable.planners.solution import Solution, SolveStats

__all__ = ["KICKS", "START_METHODS", "JointOptimizer", "JointOptions", "OrderTables", "cluster_relocation",
           "configuration_path", "configuration_tour", "double_bridge", "face_runs", "run_moves"]  # fmt: skip

#: What ``JointOptions.start_method`` takes: a Table II method, or ``"none"`` (no pipeline start).
START_METHODS: tuple[str, ...] = (*METHODS, "none")
#: What ``JointOptions.kick`` takes: double bridges cut anywhere; half of them local, window moves or cluster
#: relocations (module docstring).
KICKS: tuple[str, ...] = ("global", "mixed", "window", "cluster")


@dataclass(frozen=True)
class JointOptions:
    """Options of :class:`JointOptimizer`.

    time_limit : seconds for the whole method, the starting pipeline included.
    seed : seed of the kicks, the segment-move order and LKH (the starting pipeline's too).
    start_method : the paper method whose result is a start (``"dm"`` by default); ``"none"``: no
        pipeline (then ``start_order`` or ``matrix_start`` must give a start).
    start_time_limit : time limit of the starting pipeline (s); None: half of ``time_limit``.
    start_order : a warm start: goal indices (a permutation of 0..N-1), placed by DM and taken
        to a local optimum first; None: none. The result is never above its DM value.
    start_max_orders : order limit of the starting pipeline (None: to convergence). 1 (the pipeline's
        first order only) leaves the local search the time the pipeline would take (about 3 s on
        obj6); with ``run_moves`` 64 it is the fastest setting measured (module docstring, 5.).
    matrix_start : also start from LKH's tour on the cheapest-move matrix
        (:func:`armtable.planners.search.matrix.goal_distance_matrix`), placed by DM.
    segment_evaluations : segment moves screened each time the configuration tours converge,
        before giving up on improving by segment moves (0: none).
    window : the largest segment length and relocation distance of a segment move (positions).
    max_kicks : stop after this many kicks (None: until the time limit).
    kick : ``"global"`` (double bridges cut anywhere), ``"mixed"`` (each kick, with probability
        1/2, a local double bridge within ``kick_span`` consecutive positions instead),
        ``"window"`` (each kick, with probability 1/2, a window move instead: a local double bridge
        repaired inside its window, the rest of the plan kept) or ``"cluster"`` (each kick, with
        probability 1/2, one face's run of goals moved whole instead; module docstring).
    kick_span : the window of a local double bridge or a window move (positions, >= 4).
    workers : kicks worked at a time, each in its own process but one (1: one process, the
        sequential search; more: rounds of kicks from the same incumbent, the best kept,
        :mod:`armtable.planners.methods.joint_pool`; each kick then draws from its own seed, so
        the result differs from the sequential search's, and is the same for the same workers).
    tour_trials : LKH's MAX_TRIALS in each configuration tour (None: LKH's default, the tour's node
        count, N + 1; ``tsp="lkh"`` only). Fewer trials make a tour cheaper and its proposal rougher.
        10 is a candidate default: at 60 s on obj4..obj6 (seed 0,
        ``docs/results/beyond/joint_tour_trials.md``) it made 1.01x to 1.11x the kicks and ended
        -0.2 % to +0.1 % from the default; it needs runs over seeds before it can become one.
    run_moves : run moves evaluated per round of the run descent (0: no run descent). A *run* is a
        maximal stretch of consecutive goals on one face; a run move takes one run out whole and puts
        it back at another boundary between the others (or reverses it in place), forward or
        reversed (:func:`run_moves`; R runs give at most R (2R - 1) of them, all evaluated when
        there are at most this many, else this many drawn at random). Every start's local optimum,
        and every kick that beats the best, gets a best-improvement descent: every
        run move placed by exact DM, the best one that beats the plan taken to a local optimum,
        until none does (module docstring).
    accept_within : kicks start from the current plan, which moves to any kick's local optimum
        whose T is below the best T times ``1 + accept_within`` (and back to the best whenever a
        kick beats it); 0: the current plan is always the best (the plain iterated local search).
        One process only (``workers`` 1).
    collision, margin : what a collision-free move is, as in
        :class:`~armtable.planners.methods.paper.SolverOptions`.
    time_model : the move time minimised, as in :class:`~armtable.planners.methods.paper.SolverOptions`.
    tsp : the backend of every TSP of the method (configuration tours, the matrix start, the
        starting pipeline's cluster paths): ``"lkh"`` or ``"ortools"`` (LKH-free).
    tilt_step, tilt_range : the tilt grid of a tilt-rotate cell (rad; ignored on a rotary one), as in
        :class:`~armtable.planners.methods.paper.SolverOptions`.
    """

    time_limit: float = 60.0
    seed: int = 0
    start_method: str = "dm"
    start_time_limit: float | None = None
    start_max_orders: int | None = None
    start_order: tuple[int, ...] | None = None
    matrix_start: bool = True
    segment_evaluations: int = 0
    window: int = 12
    max_kicks: int | None = None
    kick: str = "global"
    kick_span: int = 24
    workers: int = 1
    tour_trials: int | None = None
    run_moves: int = 0
    accept_within: float = 0.0
    collision: str = "certified"
    margin: float = 0.0
    time_model: str = "velocity"
    tsp: str = DEFAULT_TSP
    tilt_step: float = TILT_STEP
    tilt_range: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        check_search_options(self)
        if self.start_method not in START_METHODS:
            raise ValueError(f"start_method must be one of {list(START_METHODS)}, got {self.start_method!r}")
        if self.start_time_limit is not None and not self.start_time_limit > 0:
            raise ValueError(f"start_time_limit must be > 0 s, got {self.start_time_limit}")
        if self.start_order is not None:
            order = tuple(self.start_order)
            if not all(_is_integer(i) for i in order):
                raise ValueError("start_order must hold goal indices (integers)")
            if sorted(order) != list(range(len(order))):
                raise ValueError("start_order must be a permutation of the goal indices 0..N-1")
            object.__setattr__(self, "start_order", tuple(int(i) for i in order))
        if self.start_method == "none" and self.start_order is None and not self.matrix_start:
            raise ValueError("start_method 'none' without matrix_start needs a start_order")
        if not (_is_integer(self.run_moves) and self.run_moves >= 0):
            raise ValueError(f"run_moves must be an integer >= 0, got {self.run_moves!r}")
        for name in ("segment_evaluations", "max_kicks", "start_max_orders"):
            value = getattr(self, name)
            if value is not None and value < 0:
                raise ValueError(f"{name} must be >= 0, got {value}")
        if self.window < 2:
            raise ValueError(f"window must be >= 2 positions, got {self.window}")
        if self.kick not in KICKS:
            raise ValueError(f"kick must be one of {list(KICKS)}, got {self.kick!r}")
        if not (isinstance(self.kick_span, int | np.integer) and self.kick_span >= 4):
            raise ValueError(f"kick_span must be an integer >= 4 positions, got {self.kick_span!r}")
        if not (_is_integer(self.workers) and self.workers >= 1):
            raise ValueError(f"workers must be an integer >= 1, got {self.workers!r}")
        if not (isinstance(self.accept_within, int | float) and 0.0 <= self.accept_within < 1.0):
            raise ValueError(f"accept_within must be a fraction in [0, 1), got {self.accept_within!r}")
        if self.accept_within > 0 and self.workers > 1:
            raise ValueError("accept_within needs workers 1: a round's kicks all start from the best plan")
        if self.tour_trials is not None:
            if not (_is_integer(self.tour_trials) and self.tour_trials >= 1):
                raise ValueError(f"tour_trials must be None or an integer >= 1, got {self.tour_trials!r}")
            if self.tsp != "lkh":
                raise ValueError(f"tour_trials is LKH's MAX_TRIALS: it needs tsp 'lkh', not {self.tsp!r}")


def _is_integer(value: object) -> bool:
    """An int or numpy integer, not a bool (``True`` is not a count of anything)."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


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
        return self.graph.weight_matrix(goal_a, goal_b)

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


def _fixed_configuration_costs(
    graph: SearchGraph, goals: Sequence[int], verts: Sequence[int], closed: bool
) -> np.ndarray:
    """Move times between fixed configurations (goal ``goals[k]`` at vertex ``verts[k]``), colliding moves penalised.

    The given sequence (closed: back to node 0) is a collision-free route through these
    configurations; a penalty above its length makes every route through a colliding move longer,
    and keeps LKH's integer scaling fine (costs are scaled by the largest entry). Verdicts are
    checked through ``graph``, so they are cached and shared with DM.
    """
    q = np.array([graph.vertices(g)[v] for g, v in zip(goals, verts, strict=True)])
    cost = graph.pairwise_move_time(q, q)
    a, b = np.triu_indices(len(goals), 1)
    hit = graph.check_moves(
        [(goals[i], verts[i], goals[j], verts[j]) for i, j in zip(a.tolist(), b.tolist(), strict=True)]
    )
    given = [*range(len(goals)), 0] if closed else list(range(len(goals)))
    penalty = 1.01 * float(cost[given[:-1], given[1:]].sum()) + 1e-9
    cost[a[hit], b[hit]] += penalty
    cost[b[hit], a[hit]] += penalty
    return cost


def configuration_tour(
    graph: SearchGraph,
    order: Sequence[int],
    vertices: Sequence[int],
    *,
    seed: int = 0,
    runs: int = 1,
    tsp: str = DEFAULT_TSP,
    max_trials: int | None = None,
) -> list[int]:
    """The best order (by the ``tsp`` backend) through fixed configurations: goal ``order[s]`` at ``vertices[s]``.

    The tour starts and ends at home; a move's cost is its time (the graph's time model), plus a large penalty where the
    straight move collides (checked through ``graph``, so verdicts are cached and shared with
    DM). ``runs`` is LKH's number of restarts (OR-Tools has none), ``max_trials`` its MAX_TRIALS per
    run (None: LKH's default, the node count). Returns a permutation of ``order``.
    """
    order = [int(g) for g in order]
    cost = _fixed_configuration_costs(graph, [HOME, *order], [0, *(int(v) for v in vertices)], closed=True)
    tour = matrix_tour_order(cost, seed=seed, runs=runs, tsp=tsp, max_trials=max_trials)  # node k is goals[k]
    return [order[k] for k in tour]


def configuration_path(
    graph: SearchGraph,
    order: Sequence[int],
    vertices: Sequence[int],
    ends: tuple[tuple[int, int], tuple[int, int]],
    *,
    seed: int = 0,
    tsp: str = DEFAULT_TSP,
    max_trials: int | None = None,
) -> list[int]:
    """:func:`configuration_tour` for a segment: the best open path from ``ends[0]`` to ``ends[1]``, ``(goal, vertex)``.

    Through the fixed configurations of goals ``order[s]`` at ``vertices[s]``, by the ``tsp``
    backend with fixed end points (LKH with one run). Returns a permutation of ``order``.
    """
    order = [int(g) for g in order]
    (first, v_first), (last, v_last) = ends
    goals = [first, *order, last]
    cost = _fixed_configuration_costs(graph, goals, [v_first, *(int(v) for v in vertices), v_last], closed=False)
    path = solve_tsp(cost, fixed_ends=(0, len(goals) - 1), backend=tsp, seed=seed, runs=1, max_trials=max_trials)
    return [order[k - 1] for k in path[1:-1].tolist()]


def double_bridge(order: Sequence[int], rng: np.random.Generator, span: int | None = None) -> list[int]:
    """The double-bridge kick: cut the order at three random points and swap the middle segments.

    ``span``: the three cuts lie inside one window of ``span`` consecutive positions (at random
    along the order), so the two segments swapped are neighbours and short; None (or a window
    as long as the order): anywhere. Orders of fewer than 4 goals are reversed.
    """
    order = list(order)
    n = len(order)
    if n < 4:
        return order[::-1]
    if span is None or span >= n - 1:
        a, b, c = np.sort(rng.choice(np.arange(1, n), size=3, replace=False))
    else:
        span = max(int(span), 4)
        first = int(rng.integers(0, n - span + 1))
        a, b, c = np.sort(rng.choice(np.arange(first + 1, first + span), size=3, replace=False))
    return order[:a] + order[b:c] + order[a:b] + order[c:]


def cluster_relocation(order: Sequence[int], faces: Sequence[str], rng: np.random.Generator) -> list[int]:
    """The cluster or-opt kick: one run of consecutive goals on the same face moved, whole, between two other runs.

    The order is cut into its maximal runs of goals on one face (``faces[g]`` of goal g); one run,
    at random, is taken out and put back at a random boundary between the other runs (or at
    either end), reversed with probability 1/2. Orders of one run get a double bridge instead.
    """
    order = [int(g) for g in order]
    runs = face_runs(order, faces)
    if len(runs) < 2:
        return double_bridge(order, rng)
    r = int(rng.integers(len(runs)))
    moved = runs.pop(r)
    if rng.random() < 0.5:
        moved = moved[::-1]
    places = [k for k in range(len(runs) + 1) if k != r]
    k = places[int(rng.integers(len(places)))]
    runs.insert(k, moved)
    return [g for run in runs for g in run]


def face_runs(order: Sequence[int], faces: Sequence[str]) -> list[list[int]]:
    """``order`` cut into its runs: maximal stretches of consecutive goals on the same face (``faces[g]``)."""
    runs: list[list[int]] = []
    for g in order:
        g = int(g)
        if runs and faces[runs[-1][-1]] == faces[g]:
            runs[-1].append(g)
        else:
            runs.append([g])
    return runs


def run_moves(order: Sequence[int], faces: Sequence[str]) -> list[list[int]]:
    """Every run move of ``order``: one run (:func:`face_runs`) moved whole, or reversed in place.

    The run is taken out and put back at any of the R boundaries between the other R - 1 runs
    (either end included), forward or reversed; put back where it was, only reversed. R runs give
    at most R (2R - 1) distinct orders (two neighbours swapped arise twice; kept once), in a fixed
    order (run, boundary, direction), each a permutation of ``order`` and none ``order`` itself.
    """
    runs = face_runs(order, faces)
    seen = {tuple(int(g) for g in order)}
    moved: list[list[int]] = []
    for r, run in enumerate(runs):
        rest = runs[:r] + runs[r + 1 :]
        for k in range(len(runs)):
            for piece in (run, run[::-1]):
                candidate = [g for part in (*rest[:k], piece, *rest[k:]) for g in part]
                if tuple(candidate) not in seen:  # the order itself, or one found before
                    seen.add(tuple(candidate))
                    moved.append(candidate)
    return moved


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


class _TimeUpError(Exception):
    """The time limit was reached inside a local search."""


class JointOptimizer:
    """Iterated local search over order and configurations with DM as the cost (module docstring)."""

    def __init__(
        self, instance: Instance, options: JointOptions | None = None, graph: SearchGraph | None = None
    ) -> None:
        """``graph``: a prebuilt :func:`~armtable.planners.search.build_graph` of ``instance`` (None: built here)."""
        self.instance = instance
        self.options = options or JointOptions()
        given = self.options.start_order
        if given is not None and len(given) != instance.n_goals:
            raise ValueError(f"start_order has {len(given)} goals, the instance {instance.n_goals}")
        start_limit = self.options.start_time_limit or 0.5 * self.options.time_limit
        pipeline = self.options.start_method
        self.solver = Solver(  # with start_method "none" never run: it builds (or checks) the DM graph
            instance,
            SolverOptions(
                method="dm" if pipeline == "none" else pipeline,
                time_limit=start_limit,
                seed=self.options.seed,
                max_orders=self.options.start_max_orders,
                collision=self.options.collision,
                margin=self.options.margin,
                time_model=self.options.time_model,
                tsp=self.options.tsp,
                tilt_step=self.options.tilt_step,
                tilt_range=self.options.tilt_range,
            ),
            graph,
        )
        self.graph = self.solver.graph
        self._faces = instance.faces()
        self.counts = {"exact_evaluations": 0, "configuration_tours": 0, "segment_evaluations": 0, "kicks": 0,
                       "window_evaluations": 0, "configuration_paths": 0, "run_moves": 0}  # fmt: skip
        self._deadline = np.inf
        #: The best (start kind, order, result) any local search accepted: what a time-out or
        #: Ctrl-C inside one keeps; ``_searching``: the kind of start the current search came from.
        self._reached: tuple[str, list[int], SearchResult] | None = None
        self._searching = ""

    def _accept(self, order: list[int], result: SearchResult) -> None:
        """Note an order a local search moved to (its exact DM ``result``)."""
        if self._reached is None or result.working_time < self._reached[2].working_time - 1e-12:
            self._reached = (self._searching, order, result)

    def exact(self, order: Sequence[int], cutoff: float = np.inf) -> float:
        """Exact DM working time of ``order`` (s), or a value >= ``cutoff`` if it cannot beat it.

        inf when the order has no collision-free path.
        """
        return self._dm(order, cutoff).working_time

    def _dm(
        self, order: Sequence[int], cutoff: float = np.inf, ends: tuple[tuple[int, int], tuple[int, int]] | None = None
    ) -> SearchResult:
        """Exact DM of ``order``, home to home, or between two fixed configurations ``ends`` (``(goal, vertex)``)."""
        g = self.graph
        self.counts["exact_evaluations" if ends is None else "window_evaluations"] += 1
        sel = [g.select(i) for i in order]
        return dijkstra_search(g, list(order), sel, upper_bound=cutoff, cutoff=cutoff, ends=ends)

    def _check_time(self) -> None:
        if time.perf_counter() > self._deadline:
            raise _TimeUpError

    def local_search(
        self, order: list[int], result: SearchResult, rng: np.random.Generator
    ) -> tuple[list[int], SearchResult]:
        """Configuration tours, then segment moves, until neither improves (or time is up)."""
        opts = self.options
        while True:
            improved = False
            while True:  # configuration tours
                self._check_time()
                self.counts["configuration_tours"] += 1
                seed = int(rng.integers(2**31 - 1))
                candidate = configuration_tour(self.graph, order, result.vertices, seed=seed, tsp=opts.tsp,
                                               max_trials=opts.tour_trials)  # fmt: skip
                if candidate == order:
                    break  # result is already DM's optimum for this order
                found = self._dm(candidate, cutoff=result.working_time - 1e-12)
                if found.path is None:
                    break
                order, result = candidate, found
                self._accept(order, result)
            if opts.segment_evaluations > 0:
                tables = OrderTables(self.graph, order)
                for n_tried, move in enumerate(_moves(len(order), opts.window, rng)):
                    if n_tried >= opts.segment_evaluations:
                        break
                    self._check_time()
                    self.counts["segment_evaluations"] += 1
                    candidate = _apply(order, move)
                    if tables.screen(candidate) >= result.working_time - 1e-12:
                        continue
                    found = self._dm(candidate, cutoff=result.working_time - 1e-12)
                    if found.path is not None:
                        order, result, improved = candidate, found, True
                        self._accept(order, result)
                        break
                    tables = OrderTables(self.graph, order)  # new collision knowledge
            if not improved:
                return order, result

    def run_descent(
        self, order: list[int], result: SearchResult, rng: np.random.Generator
    ) -> tuple[list[int], SearchResult]:
        """Best-improvement descent over run moves (``run_moves``), each winner taken to a local optimum.

        Every run move of ``order`` (or ``run_moves`` of them at random) is placed by exact DM, cut
        off at the best value seen so far; the best that beats ``result`` is taken to a local
        optimum (:meth:`local_search`), and the descent goes on from there until no run move beats
        the plan. A run move changes the face sequence, which the configuration tours and kicks
        rarely do: the table turns the other way, most goals change table angle and IK branch.
        """
        limit = self.options.run_moves
        while True:
            candidates = run_moves(order, self._faces)
            if len(candidates) > limit:
                picked = np.sort(rng.choice(len(candidates), size=limit, replace=False))
                candidates = [candidates[i] for i in picked]
            winner: tuple[list[int], SearchResult] | None = None
            cutoff = result.working_time - 1e-12
            for candidate in candidates:
                self._check_time()
                self.counts["run_moves"] += 1
                found = self._dm(candidate, cutoff=cutoff)
                if found.path is not None and found.working_time < cutoff:
                    winner, cutoff = (candidate, found), found.working_time
            if winner is None:
                return order, result
            order, result = winner
            self._accept(order, result)
            order, result = self.local_search(order, result, rng)

    def _window_move(
        self, order: list[int], result: SearchResult, rng: np.random.Generator
    ) -> tuple[list[int], SearchResult] | None:
        """A window move of ``order`` (placed as ``result``); None when it does not beat ``result``.

        A double bridge of the goals at ``kick_span`` consecutive positions, placed by DM between
        the configurations before and after the window, then taken to a local optimum *inside* the
        window (configuration paths and DM alternate, the rest of the plan kept). Only a window
        that beats the old one costs a full DM (the spliced plan is collision-free, so its value is
        at most ``result``'s minus the gain) and a local search of the whole order.
        """
        n = len(order)
        span = min(self.options.kick_span, n)
        lo = int(rng.integers(0, n - span + 1))
        hi = lo + span  # the window: positions lo .. hi - 1; path rows lo + 1 .. hi (row 0 is home)
        goals, verts, path = [HOME, *order, HOME], [0, *result.vertices, 0], result.path
        ends = ((goals[lo], verts[lo]), (goals[hi + 1], verts[hi + 1]))
        old = float(np.sum(self.graph.move_time(path[lo : hi + 1], path[lo + 1 : hi + 2])))
        window = double_bridge(order[lo:hi], rng)
        sub = self._dm(window, ends=ends)
        while sub.path is not None:
            self._check_time()
            self.counts["configuration_paths"] += 1
            seed = int(rng.integers(2**31 - 1))
            candidate = configuration_path(self.graph, window, sub.vertices, ends, seed=seed, tsp=self.options.tsp,
                                           max_trials=self.options.tour_trials)  # fmt: skip
            if candidate == window:
                break
            found = self._dm(candidate, cutoff=sub.working_time - 1e-12, ends=ends)
            if found.path is None:
                break
            window, sub = candidate, found
        if sub.path is None or not sub.working_time < old - 1e-12:
            return None
        moved = order[:lo] + window + order[hi:]
        found = self._dm(moved, cutoff=result.working_time - 1e-12)
        if found.path is None:
            return None  # not expected: the spliced plan beats the cutoff (rounding only)
        self._accept(moved, found)
        return self.local_search(moved, found, rng)

    def _kick(
        self, order: list[int], rng: np.random.Generator, result: SearchResult | None = None
    ) -> tuple[list[int], SearchResult] | None:
        """One kick of ``order``: a double bridge placed by DM and taken to a local optimum (None: no path).

        With ``kick="window"``, every other kick at random is a window move (:meth:`_window_move`) of
        ``order`` as placed by ``result`` (None: by DM here); with ``"cluster"``, a cluster
        relocation (:func:`cluster_relocation`) in place of the double bridge.
        """
        self.counts["kicks"] += 1
        if self.options.kick == "window" and len(order) >= 4 and rng.random() < 0.5:
            return self._window_move(order, result if result is not None else self._dm(order), rng)
        if self.options.kick == "cluster" and rng.random() < 0.5:
            kicked = cluster_relocation(order, self._faces, rng)
        else:
            local = self.options.kick == "mixed" and rng.random() < 0.5
            kicked = double_bridge(order, rng, self.options.kick_span if local else None)
        result = self._dm(kicked)
        if result.path is None:
            return None
        return self.local_search(kicked, result, rng)

    def run_kick(self, order: Sequence[int], seed: int, seconds: float) -> KickOutcome:
        """One kick of ``order`` from ``seed``, stopped ``seconds`` from now (a round's kick, ``workers`` > 1)."""
        self._deadline = time.perf_counter() + seconds
        self._reached = None
        before, checks = dict(self.counts), self.graph.checks
        outcome = KickOutcome(None, None)
        try:
            found = self._kick([int(i) for i in order], np.random.default_rng(seed))
            if found is not None:
                outcome.order, outcome.result = found
        except _TimeUpError:
            outcome.time_up = True
            if self._reached is not None:
                outcome.order, outcome.result = self._reached[1], self._reached[2]
        outcome.counts = {k: v - before[k] for k, v in self.counts.items()}
        outcome.checks = self.graph.checks - checks
        return outcome

    def _pipeline_start(self) -> Solution:
        """The starting pipeline's solution, or with ``start_method="none"`` an empty stand-in."""
        if self.options.start_method != "none":
            return self.solver.solve(progress=None)
        g = self.graph
        stats = SolveStats(orders_tried=0, orders_infeasible=0, collision_checks=g.checks,
                           candidates_time_s=g.build_time).to_dict()  # fmt: skip
        return Solution.infeasible(self.instance, "none", calc_time=0.0, settings={}, stats=stats)

    def solve(self, progress: Callable[[str], None] | None = None) -> Solution:
        """Run the starting pipeline, then the iterated local search; returns the best solution."""
        clock = time.perf_counter() - self.graph.build_time  # calc time and the limit count the candidates
        workers = self.options.workers
        pool = KickPool(self.instance, self.options, workers - 1) if workers > 1 else None
        try:
            return self._solve(progress, clock, pool)
        finally:
            if pool is not None:
                pool.close()

    def _solve(self, progress: Callable[[str], None] | None, clock: float, pool: KickPool | None) -> Solution:
        say = progress or (lambda msg: None)
        opts = self.options
        self._deadline = clock + opts.time_limit
        rng = np.random.default_rng(opts.seed)
        self._reached = None

        def stamp() -> str:
            return f"[{time.perf_counter() - clock:7.1f} s]"

        g = self.graph
        starts: list[tuple[str, list[int], SearchResult]] = []
        start_values: dict[str, float] = {}
        tried = infeasible = 0

        def add_start(kind: str, order: list[int], result: SearchResult, label: str) -> None:
            nonlocal tried, infeasible
            tried += 1
            start_values[kind] = result.working_time
            if result.path is None:
                infeasible += 1
                say(f"{stamp()} start ({label}): no collision-free path")
            else:
                say(f"{stamp()} start ({label}): T = {result.working_time:.4f} s")
                starts.append((kind, order, result))

        if opts.start_order is not None:  # first: the result is never above it, whatever stops the run
            given = list(opts.start_order)
            add_start("start_order", given, self._dm(given), "the given order")
        start = self._pipeline_start()
        if start.feasible:
            start_order = [int(i) for i in start.order]
            add_start(opts.start_method, start_order, self._dm(start_order), opts.start_method)
        elif opts.start_method != "none":
            say(f"{stamp()} start ({opts.start_method}): no collision-free path")
            if opts.start_order is None:
                return start
        interrupted = time_up = False
        pool_checks = 0  # move checks of the pool's processes
        history: list[tuple[float, float]] = []
        best_kind, best_order, best = "", [], None

        def consider(kind: str, order: list[int], result: SearchResult) -> bool:
            nonlocal best_kind, best_order, best
            if best is not None and not result.working_time < best.working_time - 1e-12:
                return False
            best_kind, best_order, best = kind, order, result
            history.append((round(time.perf_counter() - clock, 3), result.working_time))
            return True

        def descend() -> None:
            """The run descent (``run_moves`` > 0) from the best plan, which it replaces if it beats it."""
            if opts.run_moves > 0 and consider(best_kind, *self.run_descent(best_order, best, rng)):
                say(f"{stamp()} run moves: T = {best.working_time:.4f} s")

        for kind, order, result in starts:
            consider(kind, order, result)
        try:
            if start.stats.get("interrupted"):
                raise KeyboardInterrupt  # Ctrl-C reached the starting pipeline: stop with its result
            if opts.matrix_start:
                other = [int(i) for i in matrix_tour_order(goal_distance_matrix(g), seed=opts.seed, tsp=opts.tsp)]
                found = self._dm(other)
                add_start("matrix_lkh", other, found, f"{opts.tsp} tour on the cheapest-move matrix")
                if found.path is not None:
                    consider("matrix_lkh", other, found)
            searched: list[list[int]] = []
            for kind, order, result in starts:
                if order in searched:
                    continue  # the same order as an earlier start: its local optimum is known
                searched.append(order)
                self._searching = kind
                order, result = self.local_search(order, result, rng)
                say(f"{stamp()} local optimum from {kind}: T = {result.working_time:.4f} s")
                if opts.run_moves > 0:  # every start's: the best start's local optimum may be a trap
                    order, result = self.run_descent(order, result, rng)
                    say(f"{stamp()} run moves from {kind}: T = {result.working_time:.4f} s")
                consider(kind, order, result)
            if pool is not None:
                pool.begin_rounds()
            current_order, current = best_order, best  # where kicks start: the best, or near it
            near = 1.0 + opts.accept_within
            while best is not None and (opts.max_kicks is None or self.counts["kicks"] < opts.max_kicks):
                self._check_time()
                self._searching = best_kind
                if pool is None:
                    found = self._kick(current_order, rng, current)
                    if found is None:
                        continue
                    if consider(best_kind, *found):
                        say(f"{stamp()} kick {self.counts['kicks']}: T = {best.working_time:.4f} s")
                        descend()
                        current_order, current = best_order, best
                    elif opts.accept_within > 0 and found[1].working_time < near * best.working_time:
                        current_order, current = found  # near the best: the next kicks start there
                    continue
                # A round: kicks from the incumbent, some here, the others in the pool.
                n = ROUND_KICKS * opts.workers
                if opts.max_kicks is not None:
                    n = min(n, opts.max_kicks - self.counts["kicks"])
                seeds = [int(rng.integers(2**63 - 1)) for _ in range(n)]
                here = functools.partial(self.run_kick, best_order)
                outcomes = pool.round(best_order, seeds, self._deadline - time.perf_counter(), here)
                for outcome in outcomes:
                    if not outcome.in_pool:
                        continue  # its counts are already this process's own
                    for key, value in outcome.counts.items():
                        self.counts[key] += value
                    pool_checks += outcome.checks
                improved = False
                for outcome in outcomes:
                    if outcome.order is not None and consider(best_kind, outcome.order, outcome.result):
                        say(f"{stamp()} kick {self.counts['kicks']}: T = {best.working_time:.4f} s")
                        improved = True
                if any(outcome.time_up for outcome in outcomes):
                    raise _TimeUpError
                if improved:
                    descend()
        except _TimeUpError:
            time_up = True
        except KeyboardInterrupt:
            interrupted = True
            say("interrupted: keeping the best solution so far")
        if self._reached is not None:  # a local search stopped by the time limit or Ctrl-C
            consider(*self._reached)
        interrupted = interrupted or bool(start.stats.get("interrupted", False))
        settings = {"name": "joint", **asdict(opts)}
        calc = time.perf_counter() - clock
        if opts.start_method == "none":
            start_t = min(start_values.values(), default=np.inf)
            common = {"orders_tried": tried, "orders_infeasible": infeasible, "candidates_time_s": g.build_time}
        else:
            start_t = start.working_time
            common = start.stats
        stats = {
            **common,
            "start_method": opts.start_method,
            "start_working_time_s": start_t,
            "start_used": best_kind,
            "start_working_times_s": start_values,
            **self.counts,
            "improvements": history,
            "collision_checks": g.checks + pool_checks,
            "workers": opts.workers,
            "interrupted": interrupted,
            "time_limit_reached": time_up,
        }
        if best is None:
            return Solution.infeasible(self.instance, "joint", calc_time=calc, settings=settings, stats=stats)
        return Solution(instance=self.instance, method="joint", order=best_order, path=best.path,
                        working_time=best.working_time, calc_time=calc, settings=settings, stats=stats)  # fmt: skip
