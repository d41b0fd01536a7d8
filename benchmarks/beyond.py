"""Beyond the paper: joint optimisation and peers against the best paper method, with the bound.

    python benchmarks/beyond.py [--objects obj1 ...] [--random K] [--time-limit 60]
                                [--out benchmarks/results/beyond.json] [--figure anytime.png]
                                [--markdown table.md]
    python benchmarks/beyond.py --report benchmarks/results/beyond.json --markdown table.md

For each object: T and calc time of the best of the paper's methods (dm and rs_dm1 pipelines),
of ``joint`` (order and configurations together, within ``--time-limit``), of the peers RoboTSP
(LKH over all goals, then DM) and GTSP (OR-Tools routing, ``--gtsp-limit`` s, then DM), the
free-move lower bound (``armtable bound``'s) and every gap to it. ``--random K`` adds K random objects (N = 25..75).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from armtable.planners.bound import instance_bound
from armtable.planners.fileio import read_json, write_atomic, write_json
from armtable.planners.methods.gtsp import solve_gtsp
from armtable.planners.methods.joint import JointOptimizer, JointOptions
from armtable.planners.methods.paper import Solver, SolverOptions
from armtable.planners.methods.robotsp import solve_robotsp
from armtable.planners.problem.generator import PAPER_OBJECTS, paper_instance, random_instance
from armtable.planners.verify import verify_solution


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--objects", nargs="*", default=list(PAPER_OBJECTS))
    parser.add_argument("--random", type=int, default=0)
    parser.add_argument("--time-limit", type=float, default=60.0)
    parser.add_argument("--gtsp-limit", type=float, default=20.0)
    parser.add_argument("--out", default="benchmarks/results/beyond.json")
    parser.add_argument("--figure", default=None, help="also draw joint's anytime curves (PNG)")
    parser.add_argument("--markdown", default=None, help="also write the table as Markdown")
    parser.add_argument("--report", default=None, metavar="JSON", help="only redraw table and figure from a run's JSON")
    args = parser.parse_args()
    if args.report:
        rows = read_json(Path(args.report))["rows"]
        _outputs(rows, args)
        return 0
    instances = [paper_instance(n) for n in args.objects]
    rng = np.random.default_rng(2026)
    for k in range(args.random):
        n = int(rng.integers(25, 76))
        instances.append(random_instance(n, np.random.default_rng(5000 + k), name=f"random{k}_n{n}"))
    rows = []
    header = (f"{'object':>14} {'N':>3} {'paper':>16} {'joint':>16} {'robotsp':>16} {'gtsp':>16} {'bound':>7}"
              f" {'joint vs paper':>14}")  # fmt: skip
    print(header)
    for inst in instances:
        paper = {}
        for method in ("dm", "rs_dm1"):
            start = time.perf_counter()
            sol = Solver(inst, SolverOptions(method=method)).solve()
            paper[method] = (sol.working_time, time.perf_counter() - start)
        best_method = min(paper, key=lambda m: paper[m][0])
        start = time.perf_counter()
        joint = JointOptimizer(inst, JointOptions(time_limit=args.time_limit)).solve()
        joint_calc = time.perf_counter() - start
        start = time.perf_counter()
        peer = solve_robotsp(inst)
        peer_calc = time.perf_counter() - start
        start = time.perf_counter()
        gtsp = solve_gtsp(inst, time_limit=args.gtsp_limit)
        gtsp_calc = time.perf_counter() - start
        bound = instance_bound(inst, upper=joint.working_time, kind="free")
        valid = verify_solution(inst, joint.to_dict()).valid
        gain = 1.0 - joint.working_time / paper[best_method][0]
        row = {
            "object": inst.name,
            "n_goals": inst.n_goals,
            "paper_best_method": best_method,
            "paper": {m: {"T": t, "calc_s": c} for m, (t, c) in paper.items()},
            "joint": {
                "T": joint.working_time,
                "calc_s": joint_calc,
                "valid": valid,
                "kicks": joint.stats["kicks"],
                "improvements": joint.stats["improvements"],  # [calc time (s), T (s)] of each new best
            },
            "robotsp": {"T": peer.working_time, "calc_s": peer_calc},
            "gtsp": {"T": gtsp.working_time, "calc_s": gtsp_calc},
            "bound": bound.value,
            "gaps": {
                "paper": bound.gap(paper[best_method][0]),
                "joint": bound.gap(joint.working_time),
                "robotsp": bound.gap(peer.working_time),
                "gtsp": bound.gap(gtsp.working_time),
            },
            "joint_gain_vs_paper": gain,
        }
        rows.append(row)
        t_p, c_p = paper[best_method]
        print(
            f"{inst.name:>14} {inst.n_goals:3d} {t_p:7.4f} ({c_p:5.1f}s) {joint.working_time:7.4f} ({joint_calc:5.1f}s)"
            f" {peer.working_time:7.4f} ({peer_calc:5.1f}s) {gtsp.working_time:7.4f} ({gtsp_calc:5.1f}s)"
            f" {bound.value:7.4f} {100 * gain:13.1f}%"
            f"{'' if valid else '  INVALID'}",
            flush=True,
        )
        write_json(Path(args.out), {"time_limit_s": args.time_limit, "rows": rows})  # after every row
    print(f"wrote {args.out}", file=sys.stderr)
    _outputs(rows, args)
    return 0


def _outputs(rows: list[dict], args: argparse.Namespace) -> None:
    gains = [r["joint_gain_vs_paper"] for r in rows]
    if gains:
        print(f"joint vs the best paper method: min {100 * min(gains):.1f}%, mean {100 * np.mean(gains):.1f}%")
    if args.markdown:
        write_atomic(Path(args.markdown), markdown_table(rows))
        print(f"wrote {args.markdown}", file=sys.stderr)
    if args.figure:
        anytime_figure(rows, Path(args.figure))
        print(f"wrote {args.figure}", file=sys.stderr)


def markdown_table(rows: list[dict]) -> str:
    """One line per object: T (s) and calc time (s) of each method, the bound, gaps and joint's gain."""
    lines = [
        "| object | N | paper best: T (calc) | joint: T (calc) | robotsp: T (calc) | gtsp: T (calc) | bound |"
        " gap paper / joint / robotsp / gtsp | joint vs paper |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        p = r["paper"][r["paper_best_method"]]
        cells = [f"{r[m]['T']:.3f} ({r[m]['calc_s']:.0f} s)" for m in ("joint", "robotsp", "gtsp")]
        gaps = " / ".join(f"{100 * r['gaps'][m]:.0f}%" for m in ("paper", "joint", "robotsp", "gtsp"))
        lines.append(
            f"| {r['object']} | {r['n_goals']} | {p['T']:.3f} ({p['calc_s']:.0f} s, {r['paper_best_method']}) |"
            f" {' | '.join(cells)} | {r['bound']:.3f} | {gaps} | {-100 * r['joint_gain_vs_paper']:+.1f}% |"
        )
    gains = np.array([r["joint_gain_vs_paper"] for r in rows])
    lines += ["", f"joint against the best paper method: {-100 * gains.max():+.1f}% to {-100 * gains.min():+.1f}%"
              f" (mean {-100 * gains.mean():+.1f}%) over {len(rows)} objects.", ""]  # fmt: skip
    return "\n".join(lines)


def anytime_figure(rows: list[dict], out: Path) -> None:
    """T of ``joint``'s best so far against calc time, relative to the best paper method (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from armtable.experiments.figures import save_png

    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    for r in rows:
        if r["n_goals"] and not r["object"].startswith("obj"):
            continue  # the paper objects only: one line each stays readable
        paper = r["paper"][r["paper_best_method"]]["T"]
        pts = np.array(r["joint"]["improvements"] + [[r["joint"]["calc_s"], r["joint"]["T"]]])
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
