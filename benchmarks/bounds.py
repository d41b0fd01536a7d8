"""How far the lower bounds are from the plans: the cheapest-move bound against the free-move bound.

    python benchmarks/bounds.py [--max-moves 20000000] [--out benchmarks/results/bounds.json]
                                [--markdown docs/results/bound/table.md]
    python benchmarks/bounds.py --report benchmarks/results/bounds.json --markdown table.md

Two sets of objects, each with a plan whose T is already published:

- the 30 small objects of ``docs/results/optimality`` (N = 6..12), with the proven optimum
  (``--method exact``) from ``benchmarks/results/optimality.json``: there the gap
  ``optimum / bound - 1`` is the bound's own slack, nothing of it is the plan's;
- the 16 objects of ``docs/results/beyond`` (obj1..obj6 and ten random, N = 25..75), with the best
  paper method's T and joint's 60-s T from ``benchmarks/results/beyond.json``.

For each: the Held-Karp bound on the cheapest-move matrix and on the lazily refined free-move
matrix (:func:`armtable.planners.bound.free_move_bound`, ``--max-moves`` examined moves at most),
with their calc time (one process, the graph built first and not counted), the moves examined
and whether the refinement converged. Objects are rebuilt from their seeds.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from armtable.planners.bound import FREE_MOVE_BUDGET, free_move_bound, lower_bound
from armtable.planners.fileio import read_json, write_atomic, write_json
from armtable.planners.problem.generator import PAPER_OBJECTS, paper_instance, random_instance
from armtable.planners.problem.instance import Instance
from armtable.planners.search import build_graph


def _optimality_objects(path: Path) -> list[tuple[Instance, dict[str, float]]]:
    runs = read_json(path)["runs"]
    out = []
    for k, (name, run) in enumerate(sorted(runs.items())):
        n = int(run["n_goals"])
        inst = random_instance(n, np.random.default_rng(7000 + k), name=f"opt{k:02d}_n{n}")
        assert inst.name == name, (inst.name, name)
        out.append((inst, {"optimum": float(run["exact"]["T"])}))
    return out


def _beyond_objects(path: Path) -> list[tuple[Instance, dict[str, float]]]:
    rows = {r["object"]: r for r in read_json(path)["rows"]}
    instances = [paper_instance(n) for n in PAPER_OBJECTS]
    rng = np.random.default_rng(2026)  # benchmarks/beyond.py's draw of the random objects
    k = 0
    while f"random{k}_n" in " ".join(rows):
        n = int(rng.integers(25, 76))
        instances.append(random_instance(n, np.random.default_rng(5000 + k), name=f"random{k}_n{n}"))
        k += 1
    out = []
    for inst in instances:
        row = rows[inst.name]
        paper = float(row["paper"][row["paper_best_method"]]["T"])
        out.append((inst, {"paper": paper, "joint": float(row["joint"]["T"])}))
    return out


def measure(inst: Instance, plans: dict[str, float], max_moves: int) -> dict[str, Any]:
    """Both bounds of ``inst`` and the gaps of ``plans`` (name -> T, s) to each."""
    graph = build_graph(inst)
    cheapest = lower_bound(graph)
    start = time.perf_counter()
    free = free_move_bound(graph, max_moves=max_moves)
    took = time.perf_counter() - start
    return {
        "object": inst.name,
        "n_goals": inst.n_goals,
        "plans": plans,
        "cheapest": {"bound": cheapest.value, "calc_s": cheapest.calc_time},
        "free": {
            "bound": free.value,
            "calc_s": took,
            "moves_examined": free.moves_examined,
            "exact_entries": free.exact_entries,
            "converged": free.converged,
        },
        "gaps": {name: {"cheapest": cheapest.gap(t), "free": free.gap(t)} for name, t in plans.items()},
    }


def markdown(rows: list[dict[str, Any]]) -> str:
    """Two tables (small objects against the optimum; large ones against the plans) and a summary."""
    small = [r for r in rows if "optimum" in r["plans"]]
    large = [r for r in rows if "joint" in r["plans"]]
    lines = ["Lower bounds against the proven optimum (N = 6..12) and against the published plans (N = 25..75);",
             "produced by `python benchmarks/bounds.py`.", ""]  # fmt: skip
    if small:
        lines += ["| object | N | optimum | cheapest-move bound (gap) | free-move bound (gap) | free: calc, moves |",
                  "| --- | ---: | ---: | ---: | ---: | ---: |"]  # fmt: skip
        for r in small:
            g = r["gaps"]["optimum"]
            lines.append(f"| {r['object']} | {r['n_goals']} | {r['plans']['optimum']:.3f} | "
                         f"{r['cheapest']['bound']:.3f} ({100 * g['cheapest']:.0f} %) | "
                         f"{r['free']['bound']:.3f} ({100 * g['free']:.1f} %) | "
                         f"{r['free']['calc_s']:.1f} s, {r['free']['moves_examined'] / 1e6:.2f} M |")  # fmt: skip
        gaps = np.array([r["gaps"]["optimum"]["free"] for r in small])
        old = np.array([r["gaps"]["optimum"]["cheapest"] for r in small])
        lines += ["", f"Optimum above the free-move bound: mean {100 * gaps.mean():.1f} %, "
                  f"max {100 * gaps.max():.1f} % "
                  f"(cheapest-move bound: mean {100 * old.mean():.0f} %, max {100 * old.max():.0f} %) over "
                  f"{len(small)} objects.", ""]  # fmt: skip
    if large:
        lines += ["| object | N | paper best T | joint T | cheapest-move bound | free-move bound | "
                  "gap paper / joint (cheapest) | gap paper / joint (free) | free: calc, moves, converged |",
                  "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]  # fmt: skip
        for r in large:
            g, p = r["gaps"], r["plans"]
            lines.append(f"| {r['object']} | {r['n_goals']} | {p['paper']:.3f} | {p['joint']:.3f} | "
                         f"{r['cheapest']['bound']:.3f} | {r['free']['bound']:.3f} | "
                         f"{100 * g['paper']['cheapest']:.0f} % / {100 * g['joint']['cheapest']:.0f} % | "
                         f"{100 * g['paper']['free']:.1f} % / {100 * g['joint']['free']:.1f} % | "
                         f"{r['free']['calc_s']:.0f} s, {r['free']['moves_examined'] / 1e6:.1f} M, "
                         f"{'yes' if r['free']['converged'] else 'budget'} |")  # fmt: skip
        joint = np.array([r["gaps"]["joint"]["free"] for r in large])
        old = np.array([r["gaps"]["joint"]["cheapest"] for r in large])
        lines += ["", f"joint's 60-s plans above the free-move bound: mean {100 * joint.mean():.1f} %, "
                  f"{100 * joint.min():.1f} % to {100 * joint.max():.1f} % (cheapest-move bound: "
                  f"{100 * old.min():.0f} % to {100 * old.max():.0f} %) over {len(large)} objects.", ""]  # fmt: skip
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--optimality", default="benchmarks/results/optimality.json")
    parser.add_argument("--beyond", default="benchmarks/results/beyond.json")
    parser.add_argument("--sets", nargs="+", choices=["small", "large"], default=["small", "large"])
    parser.add_argument("--max-moves", type=int, default=FREE_MOVE_BUDGET)
    parser.add_argument("--out", default="benchmarks/results/bounds.json")
    parser.add_argument("--markdown", default=None)
    parser.add_argument("--report", default=None, metavar="JSON", help="only rewrite the table from a run's JSON")
    args = parser.parse_args()
    if args.report:
        rows = read_json(Path(args.report))["rows"]
    else:
        objects = []
        if "small" in args.sets:
            objects += _optimality_objects(Path(args.optimality))
        if "large" in args.sets:
            objects += _beyond_objects(Path(args.beyond))
        rows = []
        try:
            for k, (inst, plans) in enumerate(objects):
                rows.append(measure(inst, plans, args.max_moves))
                r = rows[-1]
                print(f"[{k + 1}/{len(objects)}] {inst.name}: cheapest {r['cheapest']['bound']:.4f}, free "
                      f"{r['free']['bound']:.4f} ({r['free']['calc_s']:.1f} s, {r['free']['moves_examined']:,} moves)"
                      f"; gaps " + ", ".join(f"{n} {100 * g['free']:.1f} %" for n, g in r["gaps"].items()),
                      file=sys.stderr, flush=True)  # fmt: skip
                write_json(Path(args.out), {"max_moves": args.max_moves, "rows": rows})  # after every row
        except KeyboardInterrupt:
            print("interrupted: keeping the rows done", file=sys.stderr)
    if args.markdown:
        write_atomic(Path(args.markdown), markdown(rows))
        print(f"wrote {args.markdown}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
