"""Working time T and calculation time of the six methods of Table II on the paper's objects.

    python benchmarks/methods.py [--objects obj1 obj2 ...] [--methods gm dm ...]
                                 [--time-limit S] [--out benchmarks/results/methods.json]

Prints one row per (object, method): T, calc time, orders tried, and the ratio of each
method's calc time to GM's on the same object, measured in the same run (one search on the
same order, DM against GM, is the ``search`` section of ``benchmarks/run.py``). Every solution
is checked by the shared verifier (python-fcl). Results go to a JSON file
(written atomically) so that a later change can be compared with this one.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

from armtable.planners.fileio import write_json
from armtable.planners.methods.paper import METHODS, Solver, SolverOptions
from armtable.planners.problem.generator import PAPER_OBJECTS, paper_instance
from armtable.planners.verify import verify_solution


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--objects", nargs="+", default=list(PAPER_OBJECTS))
    parser.add_argument("--methods", nargs="+", default=list(METHODS))
    parser.add_argument("--time-limit", type=float, default=1200.0)
    parser.add_argument("--no-verify", action="store_true")
    parser.add_argument("--out", default="benchmarks/results/methods.json")
    args = parser.parse_args()

    rows = []
    print(
        f"{'object':>6} {'N':>3} {'method':>7} {'T [s]':>8} {'calc [s]':>9} {'orders':>6} {'calc/GM':>8} {'valid':>5}"
    )
    for name in args.objects:
        instance = paper_instance(name)
        gm_calc = None
        for method in args.methods:
            options = SolverOptions(method=method, time_limit=args.time_limit)
            start = time.perf_counter()
            solver = Solver(instance, options)
            setup = time.perf_counter() - start
            solution = solver.solve()
            calc = setup + solution.calc_time
            valid = None
            if solution.feasible and not args.no_verify:
                valid = verify_solution(instance, solution.to_dict()).valid
            gm_calc = calc if method == "gm" else gm_calc
            ratio = f"{calc / gm_calc:8.1f}" if gm_calc else f"{'-':>8}"
            row = {
                "object": name,
                "n_goals": instance.n_goals,
                "method": method,
                "working_time_s": solution.working_time if solution.feasible else None,
                "calc_time_s": calc,
                "orders_tried": solution.stats["orders_tried"],
                "orders_infeasible": solution.stats["orders_infeasible"],
                "collision_checks": solution.stats["collision_checks"],
                "valid": valid,
            }
            rows.append(row)
            t = f"{solution.working_time:8.4f}" if solution.feasible else f"{'none':>8}"
            print(
                f"{name:>6} {instance.n_goals:3d} {method:>7} {t} {calc:9.2f} {row['orders_tried']:6d} {ratio} "
                f"{'-' if valid is None else ('yes' if valid else 'NO'):>5}",
                flush=True,
            )
    meta = {"python": sys.version.split()[0], "machine": platform.machine(), "time_limit_s": args.time_limit}
    write_json(Path(args.out), {"meta": meta, "rows": rows})
    print(f"wrote {args.out}", file=sys.stderr)
    return 0 if all(r["valid"] is not False for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
