"""The proven optimum of a small instance (``--method exact``): every order, every configuration.

The search space is the one every other method searches: the vertices of the instance's
:class:`~armtable.planners.search.SearchGraph` (every candidate configuration on the fine table
grid, times every tilt of a tilt-rotate cell's tilt grid, every IK branch, free-spin samples)
and its collision rule (the graph's mode and margin, certified by default). Over it, Held-Karp
dynamic programming over (visited set, last goal, configuration)
(:mod:`armtable.planners.search.held_karp`) finds the cheapest closed tour from home through
every goal once, each at one of its configurations.

**Collisions, lazily** (as DM does): every move from home is checked first; the DP then treats the
moves not checked yet as free. The optimal tour's moves are checked; if one collides, it is
removed, and so are those of the same goal pair that would be tried next (ranked by the cheapest
tour through them, :func:`~armtable.planners.search.held_karp.through_move`, ``expand`` of them,
doubling each time the pair collides again up to ``max_expand``); then the DP runs again. Each
round's optimum is a lower bound (only real collisions are removed), so the first round whose
tour is collision-free has found the optimum: that is the proof (``stats.proven``).

**Upper bound.** The ``upper_start`` pipeline (GM by default, without via points) gives a feasible
plan first, and each round's DP order placed by DM may improve it; DP states that cannot beat the
best plan known are pruned (their cost plus a triangle-inequality bound on the rest exceeds it).
If no state survives, nothing beats that plan and it is the optimum.

**Direct moves only.** Via points (a home-pose intermediate for a move with no collision-free
straight line, :class:`~armtable.planners.methods.paper.SolverOptions`) are not part of this
search: the optimum is over the plans whose every move is a straight joint-space move. An
instance that only has plans with via points is reported infeasible, with a note saying so.

**Limits.** N <= :data:`MAX_GOALS`, and the DP table (``2^N`` x every vertex, float64) plus the move
matrix must fit in :data:`MAX_MEMORY` bytes: otherwise an :class:`~armtable.planners.fileio.InputError`
before any work. The time limit (checked between DP layers) and Ctrl-C stop the proof and return
the best plan known (the upper start's or a round's DM placement) with ``stats.optimal = stats.proven = False``
and the best lower bound proven so far (the last finished round's value).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from armtable.planners.fileio import InputError
from armtable.planners.methods.checks import check_search_options
from armtable.planners.methods.paper import METHODS, Solver, SolverOptions
from armtable.planners.ordering import DEFAULT_TSP
from armtable.planners.problem.candidates import TILT_STEP
from armtable.planners.problem.instance import Instance
from armtable.planners.search import HOME, SPIN_STEP, SearchGraph, build_graph, dijkstra_search
from armtable.planners.search.graph import finish_path
from armtable.planners.search.held_karp import held_karp_layer, through_move
from armtable.planners.solution import Solution, SolveStats

__all__ = ["MAX_GOALS", "MAX_MEMORY", "ExactOptions", "ExactSolver", "check_size"]

#: The most goals the exact method takes (``2^N`` DP layers; N = 12 takes minutes here).
MAX_GOALS = 12
#: The most bytes of the DP table and move matrix together.
MAX_MEMORY = 2 * 1024**3
#: What ``ExactOptions.upper_start`` takes: a Table II method, or ``"none"``.
UPPER_STARTS: tuple[str, ...] = (*METHODS, "none")
#: Relative slack of the pruning bound: states equal to the upper bound (up to rounding) survive.
_SLACK = 1e-9


@dataclass(frozen=True)
class ExactOptions:
    """Options of :class:`ExactSolver`.

    time_limit : seconds for the whole method (s), candidates and upper start included; when it
        is reached the answer is the best known tour, not proven optimal.
    seed : seed of the upper start's LKH runs.
    upper_start : the Table II pipeline (without via points) whose tour bounds the DP from above
        (``"gm"``), or ``"none"``.
    upper_time_limit : time limit of the upper start (s); None: a quarter of ``time_limit``, at
        most 60 s.
    expand : moves of a goal pair checked with the first colliding move of that pair (doubled
        each time the pair collides again, up to ``max_expand``).
    spin_step, collision, margin, time_model : the graph's, as in
        :class:`~armtable.planners.methods.paper.SolverOptions` (any time model: its move times are
        symmetric and obey the triangle inequality, which the pruning needs).
    tsp : the TSP backend of the upper start (``"lkh"`` or ``"ortools"``; with ``upper_start="none"``
        exact runs no TSP at all).
    tilt_step, tilt_range : the tilt grid of a tilt-rotate cell (rad; ignored on a rotary one), as in
        :class:`~armtable.planners.methods.paper.SolverOptions`.
    """

    time_limit: float = 1200.0
    seed: int = 0
    upper_start: str = "gm"
    upper_time_limit: float | None = None
    expand: int = 256
    max_expand: int = 16384
    spin_step: float = SPIN_STEP
    collision: str = "certified"
    margin: float = 0.0
    time_model: str = "velocity"
    tsp: str = DEFAULT_TSP
    tilt_step: float = TILT_STEP
    tilt_range: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        check_search_options(self)
        if self.upper_start not in UPPER_STARTS:
            raise ValueError(f"upper_start must be one of {list(UPPER_STARTS)}, got {self.upper_start!r}")
        if self.upper_time_limit is not None and not self.upper_time_limit > 0:
            raise ValueError(f"upper_time_limit must be > 0 s, got {self.upper_time_limit}")
        if not 1 <= self.expand <= self.max_expand:
            raise ValueError(f"need 1 <= expand <= max_expand, got {self.expand} and {self.max_expand}")
        if not 0 < self.spin_step <= 2 * np.pi:
            raise ValueError(f"spin_step must be in (0, 2 pi] rad, got {self.spin_step}")


def check_size(instance: Instance) -> None:
    """An :class:`InputError` (the instance, ``goals``) if ``instance`` has more than :data:`MAX_GOALS` goals."""
    if instance.n_goals > MAX_GOALS:
        reason = f"--method exact handles N <= {MAX_GOALS} goals, this instance has N = {instance.n_goals}"
        raise InputError(instance.name, "goals", reason)


class _TimeUpError(Exception):
    """The time limit ended the proof."""


class ExactSolver:
    """The method of the module docstring for one instance."""

    def __init__(
        self, instance: Instance, options: ExactOptions | None = None, graph: SearchGraph | None = None
    ) -> None:
        """``graph``: a prebuilt :func:`~armtable.planners.search.build_graph` of ``instance`` with the
        options' spin step and collision mode (None: built here). InputError above the size limits."""
        check_size(instance)
        self.instance = instance
        self.options = opts = options or ExactOptions()
        if graph is None:
            graph = build_graph(instance, spin_step=opts.spin_step, collision=opts.collision, margin=opts.margin,
                                time_model=opts.time_model, tilt_step=opts.tilt_step,
                                tilt_range=opts.tilt_range)  # fmt: skip
        elif (graph.collision, graph.margin, graph.spin_step, graph.time_model) != (
            opts.collision, opts.margin, opts.spin_step, opts.time_model
        ):  # fmt: skip
            raise ValueError("the graph was built with another collision mode, margin, spin step or time model than "
                             "the options'")  # fmt: skip
        self.graph = graph
        n = instance.n_goals
        self.offsets = np.concatenate([[0], np.cumsum([len(graph.vertices(g)) for g in range(n)])]).astype(np.int64)
        n_vertices = int(self.offsets[-1])
        need = 8 * ((1 << n) * n_vertices + n_vertices**2)
        if need > MAX_MEMORY:
            reason = (f"--method exact needs {need / 2**30:.1f} GiB for N = {n} and {n_vertices} configurations "
                      f"(limit {MAX_MEMORY / 2**30:.0f} GiB); fewer goals or a coarser spin step")  # fmt: skip
            raise InputError(instance.name, "goals", reason)
        sets = np.arange(1 << n, dtype=np.int64)
        sizes = np.array([bin(int(s)).count("1") for s in sets])
        self._masks = [sets[sizes == k] for k in range(n + 1)]  # the visited sets of each size

    # ------------------------------------------------------------------ the pieces
    def _weights(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Move times (s) with the known collisions as inf: ``(V, V)`` between goals and ``(V,)`` from
        home (every home move checked here), and the pure ``reach (V, N + 1)`` and ``home_reach (N,)``
        of :func:`held_karp_layer`."""
        g_, off, n = self.graph, self.offsets, self.instance.n_goals
        size = int(off[-1])
        weights = np.full((size, size), np.inf)
        reach = np.zeros((size, n + 1))
        for a in range(n):
            for b in range(a + 1, n):
                cost = g_.cost_matrix(a, b)
                block = g_.weight_matrix(a, b)
                weights[off[a] : off[a + 1], off[b] : off[b + 1]] = block
                weights[off[b] : off[b + 1], off[a] : off[a + 1]] = block.T
                reach[off[a] : off[a + 1], b] = cost.min(axis=1)
                reach[off[b] : off[b + 1], a] = cost.min(axis=0)
        home_cost = np.concatenate([g_.cost_matrix(HOME, a)[0] for a in range(n)])
        hits = g_.check([(HOME, a, np.zeros(off[a + 1] - off[a], dtype=int), np.arange(off[a + 1] - off[a]))
                         for a in range(n)])  # fmt: skip
        home = np.where(np.concatenate(hits), np.inf, home_cost)
        reach[:, n] = home_cost
        home_reach = np.array([home_cost[off[a] : off[a + 1]].min() for a in range(n)])
        return weights, home, reach, home_reach

    def _upper(self, deadline: float) -> Solution | None:
        """The upper start's solution (None if none is asked for or it found no direct plan)."""
        opts = self.options
        if opts.upper_start == "none":
            return None
        limit = opts.upper_time_limit or min(opts.time_limit / 4, 60.0)
        limit = max(min(limit, deadline - time.perf_counter()), 1e-3)
        start_opts = SolverOptions(method=opts.upper_start, time_limit=limit, seed=opts.seed, spin_step=opts.spin_step,
                                   via_points=False, collision=opts.collision, margin=opts.margin,
                                   time_model=opts.time_model, tsp=opts.tsp, tilt_step=opts.tilt_step,
                                   tilt_range=opts.tilt_range)  # fmt: skip
        solution = Solver(self.instance, start_opts, self.graph).solve()
        return solution if solution.feasible else None

    def _table(self, weights: np.ndarray, home: np.ndarray, reach: np.ndarray, home_reach: np.ndarray,
               upper: float, deadline: float, say: Callable[[str], None], stamp: Callable[[], str]) -> np.ndarray:
        """One DP over every visited set (:func:`held_karp_layer`, layer by layer, the time checked between)."""
        n, off = self.instance.n_goals, self.offsets
        table = np.full((1 << n, int(off[-1])), np.inf)
        for a in range(n):
            table[1 << a, off[a] : off[a + 1]] = home[off[a] : off[a + 1]]
        last = time.perf_counter()
        for size, masks in enumerate(self._masks[2:], start=2):
            if time.perf_counter() > deadline:
                raise _TimeUpError
            alive = held_karp_layer(table, masks, weights, off, reach, home_reach, upper)
            if time.perf_counter() - last > 5.0:
                say(f"{stamp()} layer {size}/{n}: {alive} states left")
                last = time.perf_counter()
        return table

    def _backtrack(self, table: np.ndarray, weights: np.ndarray, final: np.ndarray) -> list[int]:
        """The flat vertices, in visiting order, of the tour whose last vertex minimises ``final``."""
        goal_of = np.repeat(np.arange(self.instance.n_goals), np.diff(self.offsets))
        v = int(np.argmin(final))
        s = (1 << self.instance.n_goals) - 1
        tour = [v]
        while s & (s - 1):
            s ^= 1 << int(goal_of[v])
            v = int(np.argmin(table[s] + weights[:, v]))
            tour.append(v)
        return tour[::-1]

    def _expand(self, table: np.ndarray, h: int, g: int, upper: float, budget: int) -> tuple[np.ndarray, np.ndarray]:
        """Local vertex indices of the unchecked moves of pair ``(h, g)`` most likely next (at most ``budget``)."""
        off = self.offsets
        f = through_move(table, off, h, g) + self.graph.cost_matrix(h, g)
        f[self.graph.state(h, g) != 0] = np.inf
        f[f > upper] = np.inf
        k = min(budget, f.size)
        flat = np.argpartition(f.ravel(), k - 1)[:k] if k < f.size else np.arange(f.size)
        flat = flat[np.isfinite(f.ravel()[flat])]
        return np.unravel_index(flat, f.shape)

    # ------------------------------------------------------------------ the method
    def solve(self, progress: Callable[[str], None] | None = None) -> Solution:
        """The optimum (module docstring); the best known tour, unproven, if stopped first."""
        say = progress or (lambda msg: None)
        opts, inst, graph, off = self.options, self.instance, self.graph, self.offsets
        n = inst.n_goals
        start = time.perf_counter() - graph.build_time
        deadline = start + opts.time_limit

        def stamp() -> str:
            return f"[{time.perf_counter() - start:7.1f} s] exact"

        goal_of = np.repeat(np.arange(n), np.diff(off))
        upper_sol: Solution | None = None
        incumbent: tuple[float, list[int], np.ndarray] | None = None  # (T, order, path) of the best plan known
        best: tuple[float, list[int]] | None = None  # (T, flat vertices) of the proven optimum
        lower, rounds, interrupted, time_up, alive = 0.0, 0, False, False, 0
        budget: dict[tuple[int, int], int] = {}
        if np.any(np.diff(off) == 0):  # a goal without configurations: no plan at all
            say(f"{stamp()}: a goal has no collision-free configuration")
            return self._solution(start, None, None, None, 0.0, 0, 0, False, False)
        try:
            upper_sol = self._upper(deadline)
            if upper_sol is not None and upper_sol.stats["interrupted"]:  # Ctrl-C in the upper start stops it all
                incumbent = (upper_sol.working_time, list(upper_sol.order), upper_sol.path)
                raise KeyboardInterrupt
            if upper_sol is not None:
                incumbent = (upper_sol.working_time, list(upper_sol.order), upper_sol.path)
            say(f"{stamp()} upper start {opts.upper_start}: T = {incumbent[0] if incumbent else np.inf:.4f} s")
            weights, home, reach, home_reach = self._weights()
            while True:
                rounds += 1
                upper = incumbent[0] if incumbent else np.inf
                cut = upper * (1 + _SLACK) + _SLACK
                table = self._table(weights, home, reach, home_reach, cut, deadline, say, stamp)
                final = table[(1 << n) - 1] + home
                value = float(final.min())
                alive = int(np.isfinite(table).sum())
                if not np.isfinite(value):  # nothing below the incumbent: it is the optimum
                    lower = upper
                    say(f"{stamp()} round {rounds}: no tour below the best plan known; it is optimal")
                    break
                lower = max(lower, min(value, upper))
                tour = self._backtrack(table, weights, final)
                goals = [int(goal_of[v]) for v in tour]
                local = [int(v - off[g]) for v, g in zip(tour, goals, strict=True)]
                moves = [(goals[i], local[i], goals[i + 1], local[i + 1]) for i in range(n - 1)]
                hit = graph.check_moves(moves) if moves else np.zeros(0, dtype=bool)
                if not hit.any():
                    say(f"{stamp()} round {rounds}: DP value {value:.4f} s, collision-free: optimal")
                    best = (value, tour)
                    break
                # The DP's order placed by DM: a plan, often better than the incumbent (a tighter pruning).
                placed = dijkstra_search(graph, goals, [graph.select(g) for g in goals], cutoff=upper)
                if placed.path is not None and placed.working_time < upper:
                    incumbent = (placed.working_time, goals, placed.path)
                say(f"{stamp()} round {rounds}: DP value {value:.4f} s (a lower bound), {int(hit.sum())} of its "
                    f"moves collide; best plan {incumbent[0] if incumbent else np.inf:.4f} s; "
                    f"{graph.checks} moves checked")  # fmt: skip
                requests = []
                for m in np.flatnonzero(hit):
                    h, g = goals[m], goals[m + 1]
                    key = (min(h, g), max(h, g))
                    budget[key] = min(2 * budget.get(key, opts.expand // 2), opts.max_expand)
                    ii, jj = self._expand(table, h, g, cut, budget[key])
                    requests.append((h, g, np.append(ii, local[m]), np.append(jj, local[m + 1])))
                del table
                graph.check(requests)
                self._sync(weights)
        except _TimeUpError:
            time_up = True
            say(f"{stamp()}: time limit reached before the proof; keeping the best plan known (not proven optimal)")
        except KeyboardInterrupt:
            interrupted = True
            say(f"{stamp()}: interrupted; keeping the best plan known (not proven optimal)")
        return self._solution(start, upper_sol, incumbent, best, lower, rounds, alive, interrupted, time_up)

    def _sync(self, weights: np.ndarray) -> None:
        """Every move the graph knows to collide (its checks and DM's) made inf in ``weights``."""
        off, n = self.offsets, self.instance.n_goals
        for a in range(n):
            for b in range(a + 1, n):
                rows, cols = np.nonzero(self.graph.state(a, b) == 2)
                weights[off[a] + rows, off[b] + cols] = weights[off[b] + cols, off[a] + rows] = np.inf

    def _solution(self, start: float, upper_sol: Solution | None, incumbent: tuple[float, list[int], np.ndarray] | None,
                  best: tuple[float, list[int]] | None, lower: float, rounds: int, alive: int, interrupted: bool,
                  time_up: bool) -> Solution:  # fmt: skip
        """The answer: the DP's tour or the best plan known, with the proof in the stats."""
        inst, graph, off, n = self.instance, self.graph, self.offsets, self.instance.n_goals
        proven = not (interrupted or time_up)
        calc_time = time.perf_counter() - start
        upper_orders = upper_sol.stats["orders_tried"] if upper_sol is not None else 0
        common = SolveStats(orders_tried=upper_orders + rounds, orders_infeasible=0, collision_checks=graph.checks,
                            interrupted=interrupted, time_limit_reached=time_up,
                            candidates_time_s=graph.build_time)  # fmt: skip
        settings = {"method": "exact", **asdict(self.options)}
        extra = {
            "optimal": False, "proven": False, "dp_rounds": rounds, "dp_states_last_round": alive,
            "direct_moves_only": True, "via_points": 0,
            "upper_start_s": upper_sol.working_time if upper_sol is not None else None,
            "vertices_per_goal_mean": float(np.diff(off).mean()) if n else 0.0,
        }  # fmt: skip
        if best is not None:
            tour = best[1]
            goals = [HOME, *(int(np.searchsorted(off, v, side="right") - 1) for v in tour), HOME]
            chosen = [0, *(int(v - off[g]) for v, g in zip(tour, goals[1:-1], strict=True)), 0]
            result = finish_path(graph, goals, chosen, rounds)
            order, path, t = goals[1:-1], result.path, result.working_time
        elif incumbent is not None:
            t, order, path = incumbent
        else:
            note = ("no plan of straight moves exists (exact does not use via points; dm or joint may find one "
                    "with them)" if proven else "stopped before any plan was found")  # fmt: skip
            stats = common.to_dict(**extra, note=note, orders_covered=math.factorial(n) if proven else 0)
            return Solution.infeasible(inst, "exact", calc_time=calc_time, settings=settings, stats=stats)
        if proven:
            extra.update(optimal=True, proven=True, orders_covered=math.factorial(n))
            lower = t
        if lower > 0:  # a round finished (or the proof): the solver's own bound; else solve adds the Held-Karp one
            extra.update(lower_bound_s=lower, gap_to_lower_bound=t / lower - 1.0, bound_method="exact_held_karp")
        stats = common.to_dict(**extra)
        return Solution(instance=inst, method="exact", order=order, path=path, working_time=t, calc_time=calc_time,
                        settings=settings, stats=stats)  # fmt: skip
