"""How low ``joint`` goes with far more search than 60 s buys: fixed kick counts, several seeds.

    python benchmarks/joint_ceiling.py [--runs obj1:6000:0,1,2 obj2:6000:1,2 obj3:1500:1,2]
                                       [--out benchmarks/results/joint_ceiling.json]
                                       [--markdown docs/results/beyond/joint_ceiling.md]

Each run is ``joint`` with ``max_kicks`` kicks and no time limit (deterministic: the same T on any
machine), one after the other. Where every seed ends at the T that a 60-s run reaches, the search
has converged there, and a faster ``joint`` (issue 17, item 4) cannot beat it by searching longer.
Progress goes to stderr; Ctrl-C keeps the runs done.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from armtable.planners.fileio import write_atomic, write_json
from armtable.planners.methods.joint import JointOptimizer, JointOptions
from armtable.planners.problem.generator import paper_instance

#: The runs of the published file: object, kicks, seeds (60 s gives obj1/obj2 ~1,600 kicks, obj3 ~300-400).
DEFAULT_RUNS = ("obj1:6000:0,1,2", "obj2:6000:1,2", "obj3:1500:1,2")


def parse_run(text: str) -> tuple[str, int, list[int]]:
    """``OBJECT:KICKS:SEED,SEED,...`` -> (object, kicks, seeds)."""
    try:
        name, kicks, seeds = text.split(":")
        return name, int(kicks), [int(s) for s in seeds.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--runs: expected OBJECT:KICKS:SEED[,SEED...], got {text!r}") from None


def run(name: str, kicks: int, seed: int) -> dict[str, Any]:
    """One deterministic joint run of ``kicks`` kicks on a paper object."""
    start = time.perf_counter()
    sol = JointOptimizer(paper_instance(name), JointOptions(time_limit=1e5, max_kicks=kicks, seed=seed)).solve()
    return {"object": name, "seed": seed, "max_kicks": kicks, "T": sol.working_time,
            "wall_s": time.perf_counter() - start, "improvements": sol.stats["improvements"]}  # fmt: skip


def markdown(rows: list[dict[str, Any]]) -> str:
    """One line per run: its T and when (s into the run, on the machine that ran it) it was last improved."""
    lines = ["`joint` for a fixed number of kicks (no time limit; deterministic), produced by "
             "`python benchmarks/joint_ceiling.py`.", "",
             "| object | seed | kicks | T (s) | last improvement at (s) | wall (s) |",
             "| --- | ---: | ---: | ---: | ---: | ---: |"]  # fmt: skip
    for r in rows:
        last = r["improvements"][-1][0] if r["improvements"] else 0.0
        lines.append(f"| {r['object']} | {r['seed']} | {r['max_kicks']} | {r['T']:.6f} | {last:.1f} | "
                     f"{r['wall_s']:.0f} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", nargs="+", type=parse_run, default=[parse_run(r) for r in DEFAULT_RUNS])
    parser.add_argument("--out", default="benchmarks/results/joint_ceiling.json")
    parser.add_argument("--markdown", default=None)
    args = parser.parse_args()
    rows: list[dict[str, Any]] = []
    try:
        for name, kicks, seeds in args.runs:
            for seed in seeds:
                rows.append(run(name, kicks, seed))
                print(f"{name} seed {seed}, {kicks} kicks: T = {rows[-1]['T']:.6f} s", file=sys.stderr, flush=True)
                write_json(Path(args.out), {"rows": rows})
    except KeyboardInterrupt:
        print("interrupted: keeping the runs done", file=sys.stderr)
    if args.markdown:
        write_atomic(Path(args.markdown), markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
