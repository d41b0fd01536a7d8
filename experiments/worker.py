"""One run, end to end, in whatever process executes it: build, solve, verify, report back.

:func:`execute_run` never raises for a failure of the run itself: an exception becomes a
record with status ``error``. It writes no files; the runner stores what comes back, so that a
remote (Ray) worker needs no shared file system. A Ctrl-C that reaches the solver (a run in the
runner's own process) is raised again rather than kept as a truncated result.
"""

from __future__ import annotations

import functools
import json
import platform
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

from armtable.experiments.plan import RunSpec
from armtable.experiments.records import RunRecord
from armtable.experiments.suite import InstanceRef

__all__ = [
    "RunResult",
    "error_result",
    "execute_run",
    "record_solution",
    "set_threads",
    "warm_up",
]


@dataclass
class RunResult:
    """What a worker sends back: the record, the solution JSON (or None), the instance JSON."""

    record: RunRecord
    solution: dict[str, Any] | None = None
    instance: dict[str, Any] | None = None


def set_threads(threads: int | None) -> None:
    """Limit numba's threads in this process (one per worker: its parallel kernels slow down
    badly when several processes share the cores)."""
    if threads is None:
        return
    import numba

    numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))


def _as_json(obj: Any) -> Any:
    """``obj`` through JSON and back (numpy scalars become numbers)."""
    return json.loads(json.dumps(obj, default=lambda x: x.item() if hasattr(x, "item") else str(x)))


@functools.cache
def warm_up() -> None:
    """Load numba's compiled kernels in this process (once) by solving a 5-goal instance, so
    that the first run of a worker is not charged for it."""
    import numpy as np

    from armtable.planners.methods.paper import Solver, SolverOptions
    from armtable.planners.problem.generator import random_instance

    instance = random_instance(5, np.random.default_rng(0), name="warm-up")
    for method in ("gm", "rs_dm1"):
        Solver(instance, SolverOptions(method=method, max_orders=1)).solve()


@functools.lru_cache(maxsize=4)
def _instance(ref: InstanceRef):  # -> Instance; runs of one instance often follow each other
    return ref.build()


def error_result(spec: RunSpec, reason: str, *, status: str = "error") -> RunResult:
    """A failed run that produced nothing but a reason."""
    head = (spec.run_id, spec.instance.name, spec.instance.n_goals, spec.label, spec.settings, spec.seed)
    record = RunRecord(*head, status, False, error=reason, extra=_where())
    return RunResult(record)


def _where() -> dict[str, Any]:
    return {"host": platform.node(), "finished_at": datetime.now(UTC).isoformat(timespec="seconds")}


def record_solution(
    spec: RunSpec, instance, solution: dict[str, Any] | None, stats: dict[str, Any], times: dict[str, float]
) -> RunResult:
    """Verify ``solution`` (JSON form; None if infeasible) and make the run's record.

    ``times`` has ``setup_time_s`` and ``search_time_s``; ``verify_time_s`` is added here.
    """
    from armtable.planners.verify import planned_collision, verify_solution

    common = {
        "calc_time_s": times["setup_time_s"] + times["search_time_s"],
        "orders_tried": stats.get("orders_tried"),
        "orders_infeasible": stats.get("orders_infeasible"),
        "time_limit_reached": stats.get("time_limit_reached"),
    }
    extra = {**times, "collision_checks": stats.get("collision_checks"), **_where()}
    common["distribution"] = instance.distribution
    head = (spec.run_id, instance.name, instance.n_goals, spec.label, spec.settings, spec.seed)
    if solution is None:
        reason = f"no collision-free path in {stats.get('orders_tried')} goal orders"
        return RunResult(RunRecord(*head, "infeasible", False, error=reason, extra=extra, **common))
    start = time.perf_counter()
    verdict = verify_solution(instance, solution, **planned_collision(solution))
    extra["verify_time_s"] = time.perf_counter() - start
    status, error = "ok", ""
    if not verdict.valid:
        shown = "; ".join(verdict.errors[:3]) + (
            f"; ... ({len(verdict.errors)} problems)" if len(verdict.errors) > 3 else ""
        )
        status, error = "invalid", f"verifier: {shown}"
    record = RunRecord(
        *head, status, verdict.valid, working_time_s=float(solution["working_time_s"]), error=error,
        solution=f"solutions/{spec.run_id}.json", extra=extra, **common,
    )  # fmt: skip
    return RunResult(record, solution, instance.to_dict())


@functools.lru_cache(maxsize=8)
def _planner(spec: str, select: str | None = None, tsp: str | None = None):  # -> Planner; loaded once per worker
    from armtable.agents.policies import resolve_planner

    return resolve_planner(spec, select=select, tsp=tsp)


def _execute_agent(spec: RunSpec) -> RunResult:
    """An ``agent:`` run: :func:`armtable.agents.evaluate.solve_with` with the entry's placement and decoding."""
    from armtable.agents.evaluate import solve_with

    try:
        warm_up()
        instance = _instance(spec.instance)
        planner = _planner(spec.settings["agent"], spec.settings.get("select"), spec.settings.get("tsp"))
        solution = solve_with(planner, instance, placement=spec.settings.get("placement"),
                              decode=spec.settings.get("decode", "greedy"),
                              samples=spec.settings.get("samples", 16), seed=spec.seed,
                              improve=spec.settings.get("improve"))  # fmt: skip
        times = {"setup_time_s": 0.0, "search_time_s": solution.calc_time}
        stats = {"orders_tried": 1, "orders_infeasible": 0 if solution.feasible else 1, "time_limit_reached": False,
                 **_as_json(solution.stats)}  # fmt: skip
        data = _as_json(solution.to_dict()) if solution.feasible else None
        return record_solution(spec, instance, data, stats, times)
    except Exception as e:  # a failed run is a result, not a crash of the suite
        return error_result(spec, f"{type(e).__name__}: {e}")


def execute_run(spec: RunSpec, threads: int | None = None) -> RunResult:
    """Run ``spec``: build its instance, solve it, verify the solution; see the module docstring."""
    from armtable.planners.methods.registry import solve

    set_threads(threads)
    if spec.is_agent:
        return _execute_agent(spec)
    try:
        warm_up()
        instance = _instance(spec.instance)
        solution = solve(instance, spec.settings["method"], spec.method_options())
        if solution.stats.get("interrupted"):
            raise KeyboardInterrupt
        # calc_time counts the candidates (armtable.planners.solution); setup is that part of it.
        setup = float(solution.stats.get("candidates_time_s", 0.0))
        times = {"setup_time_s": setup, "search_time_s": solution.calc_time - setup}
        data = _as_json(solution.to_dict()) if solution.feasible else None  # verify exactly what gets written
        return record_solution(spec, instance, data, _as_json(solution.stats), times)
    except Exception as e:  # a failed run is a result, not a crash of the suite
        return error_result(spec, f"{type(e).__name__}: {e}")
