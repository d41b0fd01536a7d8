"""How far from optimal: every method's gap to the proven optimum (``--method exact``) on small objects.

    python benchmarks/optimality.py [--objects 30] [--out benchmarks/results/optimality.json]
                                    [--docs docs/results/optimality] [--exact-limit 900]
    python benchmarks/optimality.py --report benchmarks/results/optimality.json

Objects: ``random_instance(N, default_rng(7000 + k))`` for k = 0..K-1 with N = 6 + k mod 7
(6..12, round robin, so that a run cut short still spans the sizes). On each object, one method
at a time (one process, one worker): ``exact`` (the optimum over straight moves, its proof and
``armtable verify``'s verdict of it), ``gm``, ``dm``, ``rs_dm1``, ``robotsp``, ``gtsp``,
``gtsp_lkh`` at 10 s, the shipped agents through :func:`armtable.agents.evaluate.solve_with` (``pointer_attention.pt``
placed by RS_DM1, ``ppo_goal_ordering.zip`` placed by GM) and ``joint`` at 10 s and 60 s.
The deterministic methods share one search graph per object (its collision verdicts, which
change calc times, never a T); ``joint``, ``gtsp`` and ``gtsp_lkh`` (time-limited) get a fresh graph each.

Every run is stored in ``--out`` as soon as it ends (rewritten atomically), and a rerun skips
what is there, so the benchmark can be stopped and resumed. The gap of a method on an object is
``T / T_exact - 1``; objects whose exact run did not finish its proof, or where some method has
not run yet (a run cut short), are left out of the table.
Methods that use via points (the Table II pipelines, robotsp, gtsp, joint) can in principle be
below exact's optimum, which is over straight moves only: such a gap is negative and counted.
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from armtable.planners.fileio import read_json, write_atomic, write_json
from armtable.planners.methods import make_options, solve
from armtable.planners.methods.registry import graph_for
from armtable.planners.problem.generator import random_instance
from armtable.planners.problem.instance import Instance
from armtable.planners.verify import verify_solution

#: The columns of the table, in order: the runs' names.
METHODS = ("gm", "dm", "rs_dm1", "robotsp", "gtsp", "gtsp_lkh10", "pointer/rs_dm1", "ppo/gm", "joint10", "joint60")
#: The agents: run name -> (checkpoint, placement).
AGENTS = {"pointer/rs_dm1": ("agents/checkpoints/pointer_attention.pt", "rs_dm1"),
          "ppo/gm": ("agents/checkpoints/ppo_goal_ordering.zip", "gm")}  # fmt: skip
#: A gap at most this (relative) counts as optimal.
OPTIMAL_TOLERANCE = 1e-6


def instances(count: int) -> list[Instance]:
    """The benchmark's objects (module docstring)."""
    out = []
    for k in range(count):
        n = 6 + k % 7
        out.append(random_instance(n, np.random.default_rng(7000 + k), name=f"opt{k:02d}_n{n}"))
    return out


def run_one(instance: Instance, name: str, graph: Any, exact_limit: float) -> dict[str, Any]:
    """One method's run on ``instance``: T (s, inf if infeasible), calc time (s) and method stats."""
    start = time.perf_counter()
    if name in AGENTS:
        from armtable.agents.evaluate import solve_with
        from armtable.agents.policies import load_agent

        checkpoint, placement = AGENTS[name]
        sol = solve_with(load_agent(checkpoint), instance, placement=placement)
        return {"T": sol.working_time, "calc_s": time.perf_counter() - start}
    if name.startswith(("joint", "gtsp_lkh")):  # time-limited: the limit (s) is the name's suffix
        method = name.rstrip("0123456789")
        sol = solve(instance, method, make_options(method, time_limit=float(name.removeprefix(method))))
    elif name == "exact":
        sol = solve(instance, "exact", make_options("exact", time_limit=exact_limit), graph=graph,
                    progress=lambda m: print(f"    {m}", file=sys.stderr, flush=True))  # fmt: skip
        keys = ("proven", "dp_rounds", "collision_checks", "upper_start_s", "lower_bound_s", "time_limit_reached")
        row = {"T": sol.working_time, "calc_s": time.perf_counter() - start, **{k: sol.stats[k] for k in keys}}
        row["verified"] = bool(sol.feasible and verify_solution(instance, sol.to_dict()).valid)
        return row
    else:
        sol = solve(instance, name, graph=None if name == "gtsp" else graph)  # gtsp: a graph of its grid
    return {"T": sol.working_time, "calc_s": time.perf_counter() - start, "via_points": sol.stats.get("via_points")}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--objects", type=int, default=30, help="how many objects (default 30)")
    parser.add_argument("--exact-limit", type=float, default=900.0, help="exact's time limit per object (s)")
    parser.add_argument("--out", default="benchmarks/results/optimality.json")
    parser.add_argument("--docs", default="docs/results/optimality", help="folder of the table (md, csv, json)")
    parser.add_argument("--report", default=None, metavar="JSON", help="only write the table from a run's JSON")
    parser.add_argument("--only", nargs="*", default=None, help="run only these methods (and exact)")
    args = parser.parse_args()
    if args.report:
        write_tables(read_json(args.report)["runs"], Path(args.docs))
        return 0
    out = Path(args.out)
    runs: dict[str, dict[str, Any]] = read_json(out)["runs"] if out.is_file() else {}
    wanted = ["exact", *(m for m in METHODS if args.only is None or m in args.only)]
    for inst in instances(args.objects):
        done = runs.setdefault(inst.name, {"n_goals": inst.n_goals})
        graph = None
        for name in wanted:
            if name in done:
                continue
            if graph is None:
                graph = graph_for(inst, make_options("exact"))
            print(f"{inst.name} {name} ...", file=sys.stderr, flush=True)
            try:
                done[name] = run_one(inst, name, graph, args.exact_limit)
            except Exception as exc:  # a failed run is recorded, the benchmark goes on
                done[name] = {"T": float("inf"), "error": f"{type(exc).__name__}: {exc}"[:300]}
            row = done[name]
            print(f"{inst.name} {name}: T = {row['T']:.4f} s, calc {row.get('calc_s', 0):.1f} s", file=sys.stderr,
                  flush=True)  # fmt: skip
            write_json(out, {"runs": runs})
    write_tables(runs, Path(args.docs))
    return 0


def gaps(runs: dict[str, dict[str, Any]]) -> dict[str, list[float]]:
    """Per method, its gap ``T / T_exact - 1`` on every :func:`complete` object."""
    out: dict[str, list[float]] = {m: [] for m in METHODS}
    for row in complete(runs).values():
        for m in METHODS:
            out[m].append(row[m]["T"] / row["exact"]["T"] - 1.0)
    return out


def complete(runs: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """The objects with every method run and exact's proof finished (the table's objects)."""
    return {name: row for name, row in runs.items()
            if row.get("exact", {}).get("proven") and np.isfinite(row["exact"]["T"]) and all(m in row for m in METHODS)}



def write_tables(runs: dict[str, dict[str, Any]], folder: Path) -> None:
    """``table.md`` (per method: objects, gaps, how many optimal, mean calc), ``runs.csv``, ``optimality.json``."""
    per = gaps(runs)
    proven = list(complete(runs).values())
    lines = [
        f"Gap to the proven optimum (`--method exact`, straight moves) on {len(proven)} random objects "
        f"(N = {min((r['n_goals'] for r in proven), default=0)}..{max((r['n_goals'] for r in proven), default=0)}); "
        "produced by `python benchmarks/optimality.py`.",
        "",
        "| method | objects | mean gap | max gap | optimal | below exact | mean calc (s) |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    summary = {}
    for m in METHODS:
        g = np.array(per[m])
        finite = g[np.isfinite(g)]
        summary[m] = {
            "objects": len(g), "infeasible": int(len(g) - len(finite)),
            "mean_gap": float(finite.mean()) if len(finite) else None,
            "max_gap": float(finite.max()) if len(finite) else None,
            "optimal": int((np.abs(finite) <= OPTIMAL_TOLERANCE).sum()),
            "below_exact": int((finite < -OPTIMAL_TOLERANCE).sum()),
        }  # fmt: skip
        s = summary[m]
        mean = f"{100 * s['mean_gap']:.2f} %" if s["mean_gap"] is not None else "-"
        worst = f"{100 * s['max_gap']:.2f} %" if s["max_gap"] is not None else "-"
        extra = f" ({s['infeasible']} infeasible)" if s["infeasible"] else ""
        calc = np.mean([r[m]["calc_s"] for r in proven if "calc_s" in r.get(m, {})] or [np.nan])
        lines.append(f"| {m} | {s['objects']}{extra} | {mean} | {worst} | {s['optimal']} | {s['below_exact']} | "
                     f"{calc:.1f} |")  # fmt: skip
    times = {n: [r["exact"]["calc_s"] for r in proven if r["n_goals"] == n] for n in range(6, 13)}
    lines += ["", "Exact's calc time (s, candidates included) by N: " + ", ".join(
        f"N = {n}: {np.mean(t):.0f} (max {np.max(t):.0f}, {len(t)} objects)" for n, t in times.items() if t) + "."]
    unproven = [name for name, r in runs.items() if "exact" in r and not r["exact"].get("proven")]
    if unproven:
        lines.append(f"Left out (exact stopped before its proof): {', '.join(unproven)}.")
    partial = [name for name, r in runs.items() if name not in complete(runs) and name not in unproven]
    if partial:
        lines.append(f"Left out (not every method run): {', '.join(partial)}.")
    folder.mkdir(parents=True, exist_ok=True)
    write_atomic(folder / "table.md", "\n".join(lines) + "\n")
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(["object", "n_goals", "method", "T_s", "calc_s", "gap_to_optimum"])
    for name, r in runs.items():
        opt = r.get("exact", {}).get("T") if r.get("exact", {}).get("proven") else None
        for m in ("exact", *METHODS):
            if m in r:
                gap = "" if opt is None else f"{r[m]['T'] / opt - 1.0:.6g}"
                writer.writerow([name, r["n_goals"], m, f"{r[m]['T']:.6f}", f"{r[m].get('calc_s', float('nan')):.2f}",
                                 gap])  # fmt: skip
    write_atomic(folder / "runs.csv", buf.getvalue())
    write_json(folder / "optimality.json", {"summary": summary, "runs": runs})
    print("\n".join(lines))


if __name__ == "__main__":
    sys.exit(main())
