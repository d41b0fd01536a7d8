"""Beyond the paper: joint and the peers at equal time, beside the best paper method and the bound.

    python benchmarks/beyond.py [--objects obj1 ...] [--random K] [--limits 10 60]
                                [--out benchmarks/results/beyond.json] [--figure anytime.png]
                                [--markdown table.md]
    python benchmarks/beyond.py --report benchmarks/results/beyond.json --markdown table.md

For each object, one method at a time (one process): the best of the paper's ``dm`` and
``rs_dm1`` pipelines (outer loop to convergence), the peer ``robotsp`` (LKH over all goals, then
DM; not time-limited), and at every limit of ``--limits`` (s) the time-limited methods ``joint``,
``gtsp_lkh`` (the GLKH-class peer) and ``gtsp`` (OR-Tools; its limit is its routing time, its
up-front move checks come on top); then the free-move lower bound (``armtable bound``'s) and every
gap to it. ``joint``'s and ``gtsp_lkh``'s plans are verified. ``--random K`` adds K random objects
(N = 25..75, seeds 5000..). The run writes ``--out`` after every object and skips the objects
already there, so it can be stopped (Ctrl-C) and resumed. Every run records ``usage``
(:mod:`armtable.experiments.usage`: wall and CPU time, the load average it started under), so a
timed row that shared its core with another job can be seen in the results file.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from armtable.experiments.usage import measured_usage
from armtable.planners.bound import instance_bound
from armtable.planners.fileio import read_json, write_atomic, write_json
from armtable.planners.methods import make_options, solve
from armtable.planners.problem.generator import PAPER_OBJECTS, paper_instance, random_instance
from armtable.planners.problem.instance import Instance
from armtable.planners.verify import verify_solution

#: The time-limited methods, run at every limit.
TIMED = ("joint", "gtsp_lkh", "gtsp")


def _run(inst: Instance, method: str, verify: bool = False, **fields: Any) -> dict[str, Any]:
    with measured_usage() as usage:
        sol = solve(inst, method, make_options(method, **fields))
    row: dict[str, Any] = {"T": sol.working_time, "calc_s": usage.wall_s, "usage": usage.as_dict()}
    if "improvements" in sol.stats:
        row["improvements"] = sol.stats["improvements"]  # [calc time (s), T (s)] of each new best
    if verify:
        row["valid"] = bool(sol.feasible and verify_solution(inst, sol.to_dict()).valid)
    return row


def measure(inst: Instance, limits: list[float]) -> dict[str, Any]:
    """Every method on ``inst``, one at a time, and the bound; see the module docstring."""
    paper = {m: _run(inst, m) for m in ("dm", "rs_dm1")}
    best_method = min(paper, key=lambda m: paper[m]["T"])
    row: dict[str, Any] = {"object": inst.name, "n_goals": inst.n_goals, "paper": paper,
                           "paper_best_method": best_method, "robotsp": _run(inst, "robotsp"), "timed": {}}  # fmt: skip
    for limit in limits:
        row["timed"][f"{limit:g}"] = {m: _run(inst, m, verify=m != "gtsp", time_limit=limit) for m in TIMED}
    best_known = min([paper[best_method]["T"], *(r["T"] for t in row["timed"].values() for r in t.values())])
    start = time.perf_counter()
    bound = instance_bound(inst, upper=best_known, kind="free")
    row["bound"] = {"value": bound.value, "calc_s": time.perf_counter() - start, "converged": bound.converged,
                    "moves_examined": bound.moves_examined}  # fmt: skip
    return row


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--objects", nargs="*", default=list(PAPER_OBJECTS))
    parser.add_argument("--random", type=int, default=0)
    parser.add_argument("--limits", nargs="+", type=float, default=[10.0, 60.0])
    parser.add_argument("--out", default="benchmarks/results/beyond.json")
    parser.add_argument("--figure", default=None, help="also draw joint's anytime curves (PNG)")
    parser.add_argument("--markdown", default=None, help="also write the table as Markdown")
    parser.add_argument("--report", default=None, metavar="JSON", help="only redraw table and figure from a run's JSON")
    args = parser.parse_args()
    if args.report:
        report = read_json(Path(args.report))
        _outputs(report["rows"], report["limits"], args)
        return 0
    instances = [paper_instance(n) for n in args.objects]
    rng = np.random.default_rng(2026)
    for k in range(args.random):
        n = int(rng.integers(25, 76))
        instances.append(random_instance(n, np.random.default_rng(5000 + k), name=f"random{k}_n{n}"))
    out = Path(args.out)
    previous = read_json(out) if out.is_file() else {}
    rows = previous.get("rows", []) if previous.get("limits") == args.limits else []
    done = {r["object"] for r in rows}
    try:
        for inst in instances:
            if inst.name in done:
                continue
            print(f"{inst.name} (N={inst.n_goals}) ...", file=sys.stderr, flush=True)
            rows.append(measure(inst, args.limits))
            print(_line(rows[-1], args.limits), file=sys.stderr, flush=True)
            write_json(out, {"limits": args.limits, "rows": rows})  # after every object
    except KeyboardInterrupt:
        print("interrupted: keeping the objects done", file=sys.stderr)
    print(f"wrote {args.out}", file=sys.stderr)
    _outputs(rows, args.limits, args)
    return 0


def _line(row: dict[str, Any], limits: list[float]) -> str:
    paper = row["paper"][row["paper_best_method"]]["T"]
    parts = [f"{row['object']}: paper {paper:.4f}", f"robotsp {row['robotsp']['T']:.4f}"]
    for limit in limits:
        timed = row["timed"][f"{limit:g}"]
        parts.append(f"{limit:g} s: " + ", ".join(f"{m} {timed[m]['T']:.4f}" for m in TIMED))
    return "; ".join(parts) + f"; bound {row['bound']['value']:.4f}"


def _outputs(rows: list[dict], limits: list[float], args: argparse.Namespace) -> None:
    if args.markdown:
        write_atomic(Path(args.markdown), markdown_table(rows, limits))
        print(f"wrote {args.markdown}", file=sys.stderr)
    if args.figure:
        anytime_figure(rows, limits, Path(args.figure))
        print(f"wrote {args.figure}", file=sys.stderr)


def markdown_table(rows: list[dict], limits: list[float]) -> str:
    """T (s) of every method per object, the bound, the gaps to it, and who is best at each limit."""
    head = "| object | N | paper best | robotsp | " + " | ".join(
        f"{m} {t:g} s" for t in limits for m in TIMED) + " | bound | gaps to the bound (paper / " + " / ".join(
        f"{m} {t:g}" for t in limits for m in TIMED) + ") |"  # fmt: skip
    rule = "| --- | ---: | ---: | ---: | " + " | ".join("---:" for _ in limits for _ in TIMED) + " | ---: | ---: |"
    lines = [head, rule]
    wins = {f"{t:g}": {m: 0 for m in TIMED} for t in limits}
    for r in rows:
        p = r["paper"][r["paper_best_method"]]
        bound = r["bound"]["value"]
        cells, gaps = [], [f"{100 * (p['T'] / bound - 1):.0f}"]
        for t in limits:
            timed = r["timed"][f"{t:g}"]
            best = min(TIMED, key=lambda m: timed[m]["T"])
            wins[f"{t:g}"][best] += 1
            for m in TIMED:
                mark = "**" if m == best else ""
                cells.append(f"{mark}{timed[m]['T']:.3f}{mark}" + ("" if timed[m].get("valid", True) else " (invalid)"))
                gaps.append(f"{100 * (timed[m]['T'] / bound - 1):.0f}")
        lines.append(f"| {r['object']} | {r['n_goals']} | {p['T']:.3f} ({r['paper_best_method']}) | "
                     f"{r['robotsp']['T']:.3f} | " + " | ".join(cells) + f" | {bound:.3f} | " + " / ".join(gaps)
                     + " % |")  # fmt: skip
    lines.append("")
    for t in limits:
        w = wins[f"{t:g}"]
        lines.append(f"Best at {t:g} s: " + ", ".join(f"{m} on {w[m]}" for m in TIMED) + f" of {len(rows)} objects.")
    return "\n".join(lines) + "\n"


def anytime_figure(rows: list[dict], limits: list[float], out: Path) -> None:
    """T of ``joint``'s best so far (its longest limit) against calc time, relative to the best paper method (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from armtable.experiments.figures import save_png

    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    for r in rows:
        if r["n_goals"] and not r["object"].startswith("obj"):
            continue  # the paper objects only: one line each stays readable
        paper = r["paper"][r["paper_best_method"]]["T"]
        joint = r["timed"][f"{max(limits):g}"]["joint"]
        pts = np.array(joint["improvements"] + [[joint["calc_s"], joint["T"]]])
        ax.step(pts[:, 0], pts[:, 1] / paper, where="post", label=f"{r['object']} (N={r['n_goals']})")
    ax.axhline(0.95, color="grey", linestyle="--", linewidth=1.0, label="5 % below the paper's best")
    ax.axhline(1.0, color="black", linewidth=0.8)
    ax.set_xlabel("calculation time (s)")
    ax.set_ylabel("T / T of the best paper method")
    ax.set_title("joint: best working time so far")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_png(fig, out, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
