"""Where joint's gains come from: one traced run, and the run moves of the plan before its largest gain.

    python benchmarks/joint_trace.py [--object obj4] [--seed 0] [--kicks 150] [--min-gain 0.015]
                                     [--out benchmarks/results/joint_trace.json]

Runs ``joint`` with its default options for exactly ``--kicks`` kicks (no time limit, so the run is
the same on any machine) and records every kick's local optimum. For each kick that beats the
incumbent by more than ``--min-gain`` (a fraction of T), it reports the face sequence (the faces of
the order's runs, :func:`armtable.planners.methods.joint.face_runs`) before and after, and how many
goals changed table angle and IK branch. Then, for the incumbent just before the largest gain, every
run move (:func:`armtable.planners.methods.joint.run_moves`) is placed by exact DM beside its DM
screen value (:meth:`armtable.planners.methods.joint.OrderTables.screen`, the lower bound the
segment moves use, computed for all of them before their DMs learn any collision), and the best
three by DM are taken to a local optimum, to compare with what the kick found. This is the
measurement behind the run descent (``--run-moves``).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from armtable.planners.fileio import write_json
from armtable.planners.methods.joint import JointOptimizer, JointOptions, OrderTables, face_runs, run_moves
from armtable.planners.problem.generator import PAPER_OBJECTS, paper_instance
from armtable.planners.search import SearchResult


class _TracedJoint(JointOptimizer):
    """joint, recording each kick's (order, result) in ``trace``."""

    trace: list[tuple[list[int], list[int], SearchResult]]

    def _kick(
        self, order: list[int], rng: np.random.Generator, result: SearchResult | None = None
    ) -> tuple[list[int], SearchResult] | None:
        found = super()._kick(order, rng, result)
        if found is not None:
            self.trace.append((list(order), found[0], found[1]))
        return found


def _sequence(order: list[int], faces: list[str]) -> list[str]:
    return [faces[run[0]] for run in face_runs(order, faces)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--object", default="obj4", choices=list(PAPER_OBJECTS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--kicks", type=int, default=150)
    ap.add_argument("--min-gain", type=float, default=0.015)
    ap.add_argument("--out", default="benchmarks/results/joint_trace.json")
    args = ap.parse_args(argv)
    if args.kicks < 1 or not 0.0 < args.min_gain < 1.0:
        print("joint_trace: --kicks must be >= 1 and --min-gain in (0, 1)", file=sys.stderr)
        return 2
    instance = paper_instance(args.object)
    faces = instance.faces()
    opt = _TracedJoint(instance, JointOptions(time_limit=1e9, max_kicks=args.kicks, seed=args.seed))
    opt.trace = []
    print(f"{args.object}: joint, {args.kicks} kicks, seed {args.seed}", file=sys.stderr)
    solution = opt.solve(progress=lambda line: print(line, file=sys.stderr))
    graph = opt.graph

    def placement(order: list[int], result: SearchResult) -> dict[int, tuple[int, int]]:
        return {g: (int(graph.angle_index[g][v]), int(graph.branch_rank[g][v]))
                for g, v in zip(order, result.vertices, strict=True)}  # fmt: skip

    gains: list[dict[str, Any]] = []
    best_order: list[int] | None = None
    best: SearchResult | None = None
    largest: tuple[float, list[int], SearchResult, float] | None = None
    for k, (kicked_from, order, result) in enumerate(opt.trace, start=1):
        if best is None:  # the first kick starts from the incumbent the starts left
            best_order, best = kicked_from, opt._dm(kicked_from)
        if result.working_time < best.working_time - 1e-12:
            gain = 1.0 - result.working_time / best.working_time
            if gain > args.min_gain:
                before, after = placement(best_order, best), placement(order, result)
                gains.append({
                    "kick": k, "T_before_s": best.working_time, "T_after_s": result.working_time, "gain": gain,
                    "faces_before": _sequence(best_order, faces), "faces_after": _sequence(order, faces),
                    "angle_changes": sum(before[g][0] != after[g][0] for g in order),
                    "branch_changes": sum(before[g][1] != after[g][1] for g in order),
                })  # fmt: skip
                print(f"kick {k}: {best.working_time:.4f} -> {result.working_time:.4f} s", file=sys.stderr)
                if largest is None or gain > largest[0]:
                    largest = (gain, best_order, best, result.working_time)
            best_order, best = order, result
    moves: list[dict[str, Any]] = []
    if largest is not None:
        _, order, result, kicked = largest
        tables = OrderTables(graph, order)
        candidates = run_moves(order, faces)
        screens = [tables.screen(m) for m in candidates]  # first: before any DM learns their collisions
        placed = [(opt._dm(m), screen, m) for m, screen in zip(candidates, screens, strict=True)]
        placed.sort(key=lambda item: item[0].working_time)
        rng = np.random.default_rng(args.seed)
        for rank, (found, screen, m) in enumerate(placed):
            row = {"faces": _sequence(m, faces), "dm_s": found.working_time, "screen_s": screen}
            if rank < 3 and found.path is not None:
                row["local_optimum_s"] = opt.local_search(m, found, rng)[1].working_time
            moves.append(row)
        print(f"run moves of the plan before the largest gain ({result.working_time:.4f} s, the kick found "
              f"{kicked:.4f} s): best by DM {moves[0]['dm_s']:.4f} s", file=sys.stderr)  # fmt: skip
    report = {"object": args.object, "seed": args.seed, "kicks": args.kicks, "min_gain": args.min_gain,
              "T_s": solution.working_time, "gains": gains, "run_moves_before_largest_gain": moves}  # fmt: skip
    write_json(args.out, report)
    print(f"-> {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
