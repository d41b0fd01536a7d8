"""What accelerations cost, and what planning for them buys: T under the trapezoid time model.

    python benchmarks/timing.py [--objects obj1 ...] [--methods dm rs_dm1 joint] [--time-limit 60]
                                [--joint-limit 30] [--ramp-time S] [--out docs/results/timing]
    python benchmarks/timing.py --report docs/results/timing/timing.json --out docs/results/timing

For each object and method: (a) the plan optimised for the velocity model (eq. 3, the paper's),
its T under that model and re-timed under the trapezoid model (the same path, every move
accelerating and braking at the cell's joint accelerations); (b) the plan optimised for the
trapezoid model directly (``time_model="trapezoid"``), its trapezoid T; and, between the two, (c)
the velocity plan's goal order with its configurations re-chosen by DM under the trapezoid model
(what re-placing alone buys; never above (a) re-timed). The accelerations are the
cell's defaults (``a_j = v_j / RAMP_TIME``, 0.2 s), or ``v_j / S`` with ``--ramp-time S``. Every solution is checked
by :func:`armtable.planners.verify.verify_solution` (FK, limits, T under its model; collisions
skipped: both plans come from the same certified searches). Writes ``timing.json`` (every row),
``timing.csv`` and ``table.md`` into ``--out``; the JSON is rewritten after every run, so Ctrl-C
keeps the rows so far.
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from armtable.planners.fileio import read_json, write_atomic, write_json
from armtable.planners.methods import make_options, solve
from armtable.planners.methods.paper import Solver, SolverOptions
from armtable.planners.problem.generator import PAPER_OBJECTS, paper_instance
from armtable.planners.verify import path_working_time, verify_solution

COLUMNS = (
    "object", "N", "method", "time_limit_s", "velocity_T", "velocity_plan_trapezoid_T", "velocity_order_dm_T",
    "trapezoid_T",
    "accel_cost", "gain", "velocity_calc_s", "trapezoid_calc_s", "velocity_limit_hit", "trapezoid_limit_hit",
)  # fmt: skip


def _run(instance: Any, method: str, limit: float, model: str) -> tuple[Any, float]:
    options = make_options(method, time_limit=limit, time_model=model)
    start = time.perf_counter()
    solution = solve(instance, method, options)
    took = time.perf_counter() - start
    verdict = verify_solution(instance, solution.to_dict(), check_collisions=False)
    if not verdict.valid:
        raise RuntimeError(f"{instance.name} {method} {model}: {verdict.errors[0]}")
    return solution, took


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--objects", nargs="*", default=list(PAPER_OBJECTS))
    parser.add_argument("--methods", nargs="*", default=["dm", "rs_dm1", "joint"])
    parser.add_argument("--time-limit", type=float, default=60.0, help="limit of dm and rs_dm1 (s)")
    parser.add_argument("--joint-limit", type=float, default=30.0, help="limit of joint (s)")
    parser.add_argument("--ramp-time", type=float, default=None,
                        help="accelerations v_j / S (s to top speed); default: the cell's (RAMP_TIME)")
    parser.add_argument("--out", default="docs/results/timing")
    parser.add_argument("--report", default=None, metavar="JSON", help="only rewrite the tables from a run's JSON")
    args = parser.parse_args()
    out = Path(args.out)
    if args.report:
        _outputs(read_json(args.report)["rows"], out)
        return 0
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    try:
        for name in args.objects:
            instance = paper_instance(name)
            if args.ramp_time is not None:
                instance = _with_ramp(instance, args.ramp_time)
            replacer = Solver(instance, SolverOptions(method="dm", time_model="trapezoid"))
            for method in args.methods:
                limit = args.joint_limit if method == "joint" else args.time_limit
                fast, fast_took = _run(instance, method, limit, "velocity")
                slow, slow_took = _run(instance, method, limit, "trapezoid")
                retimed = path_working_time(instance, fast.path, "trapezoid")
                replaced = replacer.solve_order(fast.order).working_time
                row = {
                    "object": name, "N": instance.n_goals, "method": method, "time_limit_s": limit,
                    "accelerations": [float(a) for a in instance.cell.max_acceleration],
                    "velocity_T": fast.working_time, "velocity_plan_trapezoid_T": retimed,
                    "velocity_order_dm_T": replaced, "trapezoid_T": slow.working_time,
                    "accel_cost": retimed / fast.working_time - 1.0, "gain": 1.0 - slow.working_time / retimed,
                    "velocity_calc_s": fast_took, "trapezoid_calc_s": slow_took,
                    "velocity_limit_hit": bool(fast.stats.get("time_limit_reached")),
                    "trapezoid_limit_hit": bool(slow.stats.get("time_limit_reached")),
                }  # fmt: skip
                rows.append(row)
                print(f"{name} {method}: velocity T {fast.working_time:.4f} s, re-timed {retimed:.4f} s "
                      f"(+{100 * row['accel_cost']:.1f} %), re-placed {replaced:.4f} s, "
                      f"trapezoid-optimal {slow.working_time:.4f} s "
                      f"({100 * row['gain']:.2f} % less)", file=sys.stderr, flush=True)  # fmt: skip
                write_json(out / "timing.json", {"format": "armtable-timing/1", "rows": rows})
    except KeyboardInterrupt:
        print(f"interrupted: {len(rows)} rows kept", file=sys.stderr)
    _outputs(rows, out)
    return 0


def _with_ramp(instance: Any, ramp: float) -> Any:
    """``instance`` with every joint's acceleration ``v_j / ramp`` (rad/s^2)."""
    cell = instance.cell
    arm = replace(cell.arm, max_acceleration=tuple(v / ramp for v in cell.arm.max_speed))
    table = replace(cell.table, max_acceleration=cell.table.max_speed / ramp)
    return replace(instance, cell=replace(cell, arm=arm, table=table))


def _outputs(rows: list[dict[str, Any]], out: Path) -> None:
    """``timing.csv`` and ``table.md`` of ``rows`` into ``out``."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows({k: r[k] for k in COLUMNS} for r in rows)
    write_atomic(out / "timing.csv", buffer.getvalue())
    lines = [
        "| object | N | method | T velocity (s) | same plan, trapezoid (s) | accelerations cost | "
        "same order, DM trapezoid (s) | trapezoid-optimal (s) | gain of planning for it |",
        "|---|---:|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(f"| {r['object']} | {r['N']} | {r['method']} | {r['velocity_T']:.4f} | "
                     f"{r['velocity_plan_trapezoid_T']:.4f} | +{100 * r['accel_cost']:.1f} % | "
                     f"{r['velocity_order_dm_T']:.4f} | {r['trapezoid_T']:.4f} | "
                     f"{100 * r['gain']:.2f} % |")  # fmt: skip
    write_atomic(out / "table.md", "\n".join(lines) + "\n")


if __name__ == "__main__":
    raise SystemExit(main())
