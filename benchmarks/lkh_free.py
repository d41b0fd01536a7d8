"""What the LKH-free mode costs: T and calc time with ``tsp="ortools"`` against ``tsp="lkh"``, same run.

    python benchmarks/lkh_free.py [--objects obj1 ...] [--methods gm rs_dm1 joint] [--joint-limit 20]
                                  [--repeats 2] [--out docs/results/lkh_free/lkh_free.json]
                                  [--markdown docs/results/lkh_free/table.md]
    python benchmarks/lkh_free.py --report docs/results/lkh_free/lkh_free.json --markdown table.md

For each object and method, the method runs twice, one process, one after the other: first with
every TSP step on LKH (elkai, the default), then on OR-Tools routing (the LKH-free mode). Each
run builds its own candidate graph (so neither inherits the other's collision verdicts) and
its plan is verified (python-fcl). The Table II methods run their outer loop to convergence
(``--time-limit``, default 1200 s, is a cap); ``joint`` runs ``--joint-limit`` s, its start
pipeline included. With ``--repeats R`` each pair runs R times, the backends' order swapped
every repeat (lkh first, then ortools first, ...), and each backend's T and calc time are the
medians of its R runs (every run is kept in the JSON): on a shared machine the calc times of
one run drift with the load. Reported as ratios ortools / lkh of T and of calc time, per object
and as the mean over the objects.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from armtable.planners.fileio import read_json, write_atomic, write_json
from armtable.planners.methods import make_options, solve
from armtable.planners.ordering import TSP_BACKENDS
from armtable.planners.problem.generator import PAPER_OBJECTS, paper_instance
from armtable.planners.verify import verify_solution


def run_one(instance, method: str, tsp: str, args: argparse.Namespace) -> dict:
    """One method on one object with one TSP backend: T (s), calc time (s), counts, verdict."""
    fields = {"time_limit": args.joint_limit} if method == "joint" else {"time_limit": args.time_limit}
    solution = solve(instance, method, make_options(method, tsp=tsp, seed=args.seed, **fields))
    verdict = verify_solution(instance, solution.to_dict()) if solution.feasible else None
    stats = solution.stats
    return {
        "T_s": solution.working_time if solution.feasible else None,
        "calc_s": solution.calc_time,
        "orders_tried": stats.get("orders_tried"),
        "kicks": stats.get("kicks"),
        "configuration_tours": stats.get("configuration_tours"),
        "verified": bool(verdict and verdict.valid),
        "tsp": solution.settings.get("tsp"),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--objects", nargs="*", default=list(PAPER_OBJECTS))
    parser.add_argument("--methods", nargs="*", default=["gm", "rs_dm1", "joint"])
    parser.add_argument("--time-limit", type=float, default=1200.0, help="Table II methods' cap (s)")
    parser.add_argument("--joint-limit", type=float, default=20.0, help="joint's time limit (s)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=1, help="runs per backend, order swapped each time")
    parser.add_argument("--out", default="docs/results/lkh_free/lkh_free.json")
    parser.add_argument("--markdown", default=None, help="also write the table as Markdown")
    parser.add_argument("--report", default=None, metavar="JSON", help="only rewrite the table from a run's JSON")
    args = parser.parse_args()
    if args.report:
        data = read_json(Path(args.report))
        _write_markdown(data, args.markdown)
        print(markdown_table(data))
        return 0
    data = {"joint_limit_s": args.joint_limit, "time_limit_s": args.time_limit, "seed": args.seed,
            "repeats": args.repeats, "rows": []}  # fmt: skip
    try:
        for name in args.objects:
            inst = paper_instance(name)
            for method in args.methods:
                row = {"object": name, "n_goals": inst.n_goals, "method": method}
                runs: dict[str, list[dict]] = {tsp: [] for tsp in TSP_BACKENDS}
                for k in range(args.repeats):
                    for tsp in TSP_BACKENDS if k % 2 == 0 else TSP_BACKENDS[::-1]:
                        r = run_one(inst, method, tsp, args)
                        runs[tsp].append(r)
                        print(f"{name} {method} {tsp}: T = {r['T_s']} s, calc {r['calc_s']:.1f} s,"
                              f" verified {r['verified']}", file=sys.stderr, flush=True)  # fmt: skip
                for tsp, done in runs.items():
                    row[tsp] = _median_run(done)
                data["rows"].append(row)
                write_json(Path(args.out), data)  # after every row: an interrupted run keeps what it has
    except KeyboardInterrupt:
        print("interrupted: keeping the rows so far", file=sys.stderr)
    write_json(Path(args.out), data)
    _write_markdown(data, args.markdown)
    print(markdown_table(data))
    return 0


def _median_run(runs: list[dict]) -> dict:
    """One backend's runs as one: the medians of T and calc time, verified if every run was; ``runs`` kept."""
    times = [r["T_s"] for r in runs]
    return {
        "T_s": None if None in times else float(np.median(times)),
        "calc_s": float(np.median([r["calc_s"] for r in runs])),
        "kicks": None if runs[0]["kicks"] is None else float(np.median([r["kicks"] for r in runs])),
        "verified": all(r["verified"] for r in runs),
        "tsp": runs[0]["tsp"],
        "runs": runs,
    }


def _ratio(row: dict, key: str) -> float | None:
    a, b = row["lkh"][key], row["ortools"][key]
    return b / a if a and b is not None else None


def markdown_table(data: dict) -> str:
    """The per-object table and the mean ratios per method."""
    lines = [
        "| object | N | method | T lkh (s) | T ortools (s) | T ratio | calc lkh (s) | calc ortools (s) | calc ratio"
        " | joint's kicks lkh / ortools |",
        "| --- | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for row in data["rows"]:
        lk, ot = row["lkh"], row["ortools"]
        t_ratio, c_ratio = _ratio(row, "T_s"), _ratio(row, "calc_s")
        kicks = "-" if lk.get("kicks") is None else f"{lk['kicks']:g} / {ot['kicks']:g}"
        lines.append(
            f"| {row['object']} | {row['n_goals']} | {row['method']} | {_num(lk['T_s'], 4)} | {_num(ot['T_s'], 4)}"
            f" | {_num(t_ratio, 3)} | {lk['calc_s']:.1f} | {ot['calc_s']:.1f} | {_num(c_ratio, 2)} | {kicks} |"
        )
    lines += ["", "| method | objects | mean T ratio (min .. max) | mean calc ratio (min .. max) | all verified |",
              "| --- | ---: | ---: | ---: | --- |"]  # fmt: skip
    for method in dict.fromkeys(r["method"] for r in data["rows"]):
        rows = [r for r in data["rows"] if r["method"] == method]
        t = np.array([_ratio(r, "T_s") for r in rows if _ratio(r, "T_s") is not None])
        c = np.array([_ratio(r, "calc_s") for r in rows])
        ok = all(r[b]["verified"] for r in rows for b in TSP_BACKENDS)
        t_text = f"{t.mean():.3f} ({t.min():.3f} .. {t.max():.3f})" if t.size else "-"
        lines.append(f"| {method} | {len(rows)} | {t_text} | {c.mean():.2f} ({c.min():.2f} .. {c.max():.2f}) | {ok} |")
    return "\n".join(lines) + "\n"


def _num(value: float | None, digits: int) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _write_markdown(data: dict, path: str | None) -> None:
    if path:
        write_atomic(Path(path), markdown_table(data))


if __name__ == "__main__":
    sys.exit(main())
