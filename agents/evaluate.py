"""One evaluation for agents and baselines, used by ``armtable evaluate`` and the experiments runner.

:func:`solve_with` turns a :class:`armtable.agents.planner.Planner`'s plan of one instance into a
:class:`armtable.planners.solution.Solution`: the order is placed by a planner method (``gm``: the greedy
search; ``dm``: the exact one; ``rs_dm1``...: Table II, :meth:`armtable.planners.methods.paper.Solver.solve_order`,
via points included) unless the agent placed the goals itself (``placement="agent"``). A planner
that places the goals and is ``replaceable`` (``greedy_move``) has both: its own path as ``"agent"``,
and its order placed by any method.
:func:`evaluate` runs every (planner, decode, placement) on every instance, verifies each
solution (:func:`armtable.planners.verify.verify_solution`, python-fcl collisions), writes it as JSON
under ``solutions/`` beside the CSV and appends a row to the CSV, rewritten atomically after
every row, so a Ctrl-C keeps what is done.
"""

from __future__ import annotations

import csv
import io
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from armtable.agents.features import instance_tensors
from armtable.agents.planner import Planner
from armtable.planners.bound import gap_stats, instance_bound, tour_length
from armtable.planners.fileio import write_atomic, write_json
from armtable.planners.methods.paper import METHODS, Solver, SolverOptions
from armtable.planners.ordering import two_opt_matrix
from armtable.planners.problem.instance import Instance
from armtable.planners.solution import Solution
from armtable.planners.verify import planned_collision, verify_solution

__all__ = [
    "AGENT_PLACEMENT",
    "IMPROVEMENTS",
    "EvalRow",
    "evaluate",
    "improve_order",
    "place",
    "placements_of",
    "resolve_placement",
    "solve_with",
    "write_csv",
]

#: The placement of an agent that chose its own configurations.
AGENT_PLACEMENT = "agent"
#: Local searches that may improve an order before its placement.
IMPROVEMENTS = ("2opt",)


def place(instance: Instance, order: Sequence[int], method: str) -> tuple[Solution, float]:
    """Configurations for ``order`` by planner method ``method`` (one order, no outer loop).

    Returns the solution (``path`` None if no collision-free placement was found) and the
    seconds it took, candidate generation included.
    """
    if method not in METHODS:
        raise ValueError(f"placement must be one of {[*METHODS, AGENT_PLACEMENT]}, got {method!r}")
    start = time.perf_counter()
    solver = Solver(instance, SolverOptions(method=method))
    result = solver.solve_order(list(order))
    took = time.perf_counter() - start
    settings = {**solver.method.to_dict(), **asdict(solver.options)}
    stats = {"collision_checks": solver.graph.checks}
    solution = Solution(instance=instance, method=method, order=list(order), path=result.path,
                        working_time=result.working_time if result.path is not None else float("inf"),
                        calc_time=took, settings=settings, stats=stats, stages=result.stages)  # fmt: skip
    return solution, took


def improve_order(instance: Instance, order: list[int], improve: str | None) -> tuple[list[int], dict[str, float]]:
    """``order`` after the local search ``improve`` (None: unchanged) and what it did.

    ``"2opt"``: best-improvement 2-opt (:func:`armtable.planners.ordering.two_opt_matrix`) on the
    cheapest-move matrix of :mod:`armtable.agents.features`, the matrix the pointer model learns on.
    """
    if improve is None:
        return order, {}
    if improve not in IMPROVEMENTS:
        raise ValueError(f"improve must be one of {IMPROVEMENTS} or None, got {improve!r}")
    distance = instance_tensors(instance).distance.astype(float)

    def length(o: list[int]) -> float:
        return tour_length(distance, np.array([0, *(g + 1 for g in o)]))

    better = two_opt_matrix(order, distance)
    return better, {"matrix_tour_before_s": length(order), "matrix_tour_after_s": length(better)}


def resolve_placement(planner: Planner, placement: str | None) -> str:
    """``placement`` checked for ``planner``; None gives its default (``"agent"`` if it places, else ``"gm"``).

    ``ValueError`` if ``"agent"`` is given for an order-only planner, a planner method for a
    planner that places and is not ``replaceable``, or if it is no planner method.
    """
    if placement is None:
        return AGENT_PLACEMENT if planner.places else "gm"
    if placement == AGENT_PLACEMENT:
        if not planner.places:
            raise ValueError(f"{planner.name}: placement must be one of {list(METHODS)}, got {placement!r}")
        return placement
    if planner.places and not planner.replaceable:
        raise ValueError(f"{planner.name}: placement must be {AGENT_PLACEMENT}, got {placement!r}")
    if placement not in METHODS:
        raise ValueError(f"unknown method {placement!r}; known: {', '.join(METHODS)}")
    return placement


def placements_of(planner: Planner, placements: Sequence[str]) -> list[str]:
    """The placements :func:`evaluate` runs ``planner`` with.

    ``"agent"`` (its own path) if it places the goals, then ``placements``, unless it places and
    is not ``replaceable``.
    """
    own = [AGENT_PLACEMENT] if planner.places else []
    if planner.places and not planner.replaceable:
        return own
    return own + [p for p in placements if p != AGENT_PLACEMENT]


def solve_with(
    planner: Planner, instance: Instance, *, placement: str | None = None, decode: str = "greedy",
    samples: int = 16, seed: int = 0, improve: str | None = None,
) -> Solution:  # fmt: skip
    """``planner``'s plan of ``instance``, placed by ``placement`` (see the module docstring).

    ``improve`` (:data:`IMPROVEMENTS`) runs a local search on the plan's order before the
    placement. ``calc_time`` is the whole: planning, improvement and placement. ``placement``
    (:func:`resolve_placement`; None: the planner's default) is ``"agent"`` for a planner's own
    path (``improve`` then None), and must be for planners that place and are not
    ``replaceable``. A planner that places but found no cycle gives an infeasible solution
    (``path`` None) under every placement, with ``stats["failure"]``.
    """
    placement = resolve_placement(planner, placement)
    if placement == AGENT_PLACEMENT and improve is not None:
        raise ValueError(f"{planner.name} places the goals itself: its order cannot be improved")
    start = time.perf_counter()
    plan = planner.plan(instance, decode=decode, samples=samples, seed=seed)
    order, improved = improve_order(instance, plan.order, improve)
    plan.order, plan.stats = order, {**plan.stats, **improved}
    plan_time = time.perf_counter() - start
    method = f"{planner.name}/{decode}{'+' + improve if improve else ''}/{placement}"
    settings = {**planner.describe(), "decode": decode, "samples": samples if decode == "sample" else 1,
                "placement": placement, "improve": improve, "seed": seed}  # fmt: skip
    if planner.places and plan.path is None:  # no cycle: its partial order has no placement either
        stats = {**plan.stats, "plan_time_s": plan_time, "placement_time_s": 0.0}
        return Solution.infeasible(instance, method, calc_time=plan_time, settings=settings, stats=stats)
    if placement == AGENT_PLACEMENT:
        from armtable.planners.verify import path_working_time

        t = path_working_time(instance, plan.path)
        stats = {**plan.stats, "plan_time_s": plan_time, "placement_time_s": 0.0}
        return Solution(instance=instance, method=method, order=plan.order, path=plan.path, working_time=t,
                        calc_time=plan_time, settings=settings, stats=stats)  # fmt: skip
    solution, took = place(instance, plan.order, placement)
    solution.method, solution.settings = method, {**settings, "placement_settings": solution.settings}
    solution.stats = {**plan.stats, **solution.stats, "plan_time_s": plan_time, "placement_time_s": took}
    solution.calc_time = plan_time + took
    return solution


@dataclass
class EvalRow:
    """One line of the evaluation CSV (times in s).

    ``distribution`` is the instance's :attr:`~armtable.planners.problem.instance.Instance.distribution`
    record (what its goals were drawn from, e.g. ``"faces=top:4,+x:1;spin=fixed;standoff=0.01"``),
    empty for the paper's default distribution or an instance that records none.
    """

    planner: str
    decode: str
    placement: str
    improve: str
    instance: str
    n_goals: int
    feasible: bool
    verified: bool
    working_time_s: float
    calc_time_s: float
    plan_time_s: float
    placement_time_s: float
    solution: str
    lower_bound_s: float = float("nan")
    gap_to_lower_bound: float = float("nan")
    error: str = ""
    distribution: str = ""


def write_csv(path: str | Path, rows: Sequence[EvalRow]) -> None:
    """All ``rows`` as CSV (header first), atomically."""
    buf = io.StringIO()
    fields = list(EvalRow.__dataclass_fields__)
    writer = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow(asdict(row))
    write_atomic(path, buf.getvalue())


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)


def evaluate(
    planners: Sequence[Planner],
    instances: Sequence[Instance],
    out_csv: str | Path,
    *,
    placements: Sequence[str] = ("gm",),
    decodes: Sequence[str] = ("greedy",),
    samples: int = 16,
    seed: int = 0,
    improve: str | None = None,
    check_collisions: bool = True,
    bound: bool = True,
    progress: Callable[[str], None] | None = None,
) -> list[EvalRow]:
    """Every planner x decode x placement on every instance (see the module docstring).

    With ``bound``, each instance's lower bound (:func:`armtable.planners.bound.instance_bound`) is
    computed once and every row and solution file reports its gap to it.

    Planners that place the goals themselves run once per decode with placement ``"agent"``
    (and no ``improve``), and, if ``replaceable``, with each of ``placements`` too
    (:func:`placements_of`).
    Baselines (planners without decoding choices) run with ``"greedy"`` only.
    """
    say = progress or (lambda msg: print(msg, file=sys.stderr, flush=True))
    out_csv = Path(out_csv)
    folder = out_csv.parent / "solutions"
    rows: list[EvalRow] = []
    jobs = []
    for planner in planners:
        for decode in [d for d in decodes if d in planner.decodes] or ["greedy"]:
            for placement in placements_of(planner, placements):
                jobs.append((planner, decode, placement))
    total, done = len(jobs) * len(instances), 0
    try:
        for instance in instances:
            lower = instance_bound(instance) if bound else None
            for planner, decode, placement in jobs:
                done += 1
                better = None if placement == AGENT_PLACEMENT else improve
                label = f"{planner.name}/{decode}{'+' + better if better else ''}/{placement}"
                try:
                    solution = solve_with(planner, instance, placement=placement, decode=decode, samples=samples,
                                          seed=seed, improve=better)  # fmt: skip
                    error = ""
                except RuntimeError as exc:  # an agent that reached no complete cycle
                    solution, error = None, str(exc)
                nan = float("nan")
                row = EvalRow(planner.name, decode, placement, better or "", instance.name, instance.n_goals,
                              feasible=False, verified=False, working_time_s=float("inf"), calc_time_s=nan,
                              plan_time_s=nan, placement_time_s=nan, solution="", error=error,
                              distribution=instance.distribution or "")  # fmt: skip
                if solution is not None:
                    row.calc_time_s = solution.calc_time
                    row.plan_time_s = solution.stats["plan_time_s"]
                    row.placement_time_s = solution.stats["placement_time_s"]
                    if solution.feasible:
                        if lower is not None:
                            solution.stats.update(gap_stats(lower, solution.working_time))
                            row.lower_bound_s = lower.value
                            row.gap_to_lower_bound = solution.stats["gap_to_lower_bound"]
                        data = solution.to_dict()
                        mode = planned_collision(data)
                        verdict = verify_solution(instance, data, check_collisions=check_collisions, **mode)
                        what = f"{decode}_{better}" if better else decode
                        name = f"{_safe(instance.name)}__{_safe(planner.name)}_{what}_{placement}.json"
                        write_json(folder / name, data)
                        row.feasible, row.verified = True, verdict.valid
                        row.working_time_s, row.solution = solution.working_time, f"solutions/{name}"
                        row.error = "; ".join(verdict.errors[:3])
                    else:
                        row.error = solution.stats.get("failure") or "no collision-free placement of this order"
                rows.append(row)
                write_csv(out_csv, rows)
                say(f"[{done}/{total}] {instance.name} (N={instance.n_goals}) {label}: "
                    f"T = {row.working_time_s:.4f} s, calc {row.calc_time_s:.2f} s"
                    f"{'' if row.verified else ' NOT VERIFIED: ' + (row.error or 'infeasible')}")  # fmt: skip
    except KeyboardInterrupt:
        say(f"interrupted: {len(rows)} of {total} results are in {out_csv}")
        raise
    return rows
