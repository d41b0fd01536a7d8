"""joint's kick variants side by side at one time limit, over several seeds.

    python benchmarks/joint_kicks.py [--objects obj2 ...] [--seeds 1 2] [--limit 60]
                                     [--kicks global mixed] [--workers 2]
                                     [--out benchmarks/results/joint_kicks.json]
                                     [--markdown docs/results/beyond/joint_kicks.md]

Every run is one process (``JointOptions(time_limit=limit, seed=seed, kick=kick)``). With
``--workers 2`` two run at once, so each variant gets the same share of the machine; the T of a
time-limited run depends on the machine's speed, so compare variants within one file only.
Progress goes to stderr; Ctrl-C keeps the runs done.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from armtable.planners.fileio import write_atomic, write_json

ROOT = Path(__file__).resolve().parents[1]

_RUN = """
import json, sys
import numpy as np
from armtable.planners.methods.joint import JointOptimizer, JointOptions
from armtable.planners.problem.generator import paper_instance, random_instance
JointOptimizer(random_instance(6, np.random.default_rng(1)), JointOptions(time_limit=5, max_kicks=2)).solve()
name, limit, seed, kick = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
sol = JointOptimizer(paper_instance(name), JointOptions(time_limit=limit, seed=seed, kick=kick)).solve()
print(json.dumps({"T": sol.working_time, "kicks": sol.stats["kicks"]}))
"""


def run(name: str, limit: float, seed: int, kick: str) -> dict[str, Any]:
    """One time-limited joint run in a fresh process of this checkout."""
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    done = subprocess.run([sys.executable, "-c", _RUN, name, str(limit), str(seed), kick], env=env, cwd=ROOT,
                          capture_output=True, text=True, check=True)  # fmt: skip
    return {"object": name, "seed": seed, "kick": kick, "limit": limit,
            **json.loads(done.stdout.strip().splitlines()[-1])}  # fmt: skip


def markdown(report: dict[str, Any]) -> str:
    """Per object, each variant's T per seed and its mean; and the mean gap of each variant to the first."""
    kicks, rows = report["kicks"], report["rows"]
    table: dict[tuple[str, str], dict[int, float]] = {}
    for r in rows:
        table.setdefault((r["object"], r["kick"]), {})[r["seed"]] = r["T"]
    objects = list(dict.fromkeys(r["object"] for r in rows))
    lines = [f"`joint` at {report['limit']:g} s, kick variants side by side ({report['workers']} runs at a time); "
             "produced by `python benchmarks/joint_kicks.py`.", "",
             "| object | " + " | ".join(f"{k}: T per seed (s)" for k in kicks) + " | "
             + " | ".join(f"{k} vs {kicks[0]}" for k in kicks[1:]) + " |",
             "| --- | " + " | ".join("---:" for _ in kicks) + " | " + " | ".join("---:" for _ in kicks[1:]) + " |"]
    gaps: dict[str, list[float]] = {k: [] for k in kicks[1:]}
    for obj in objects:
        cells, means = [], {}
        for k in kicks:
            got = table.get((obj, k), {})
            cells.append(", ".join(f"{got[s]:.4f}" for s in sorted(got)) or "-")
            means[k] = float(np.mean(list(got.values()))) if got else np.nan
        diffs = []
        for k in kicks[1:]:
            gap = 100 * (means[k] / means[kicks[0]] - 1)
            gaps[k].append(gap)
            diffs.append(f"{gap:+.2f} %")
        lines.append(f"| {obj} | " + " | ".join(cells) + " | " + " | ".join(diffs) + " |")
    lines.append("")
    for k, values in gaps.items():
        mean = np.nanmean(values)
        lines.append(f"Mean over objects of the per-object mean T, {k} against {kicks[0]}: {mean:+.2f} %.")
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--objects", nargs="+", default=[f"obj{k}" for k in range(2, 7)])
    parser.add_argument("--seeds", nargs="+", type=int, default=[1, 2])
    parser.add_argument("--limit", type=float, default=60.0)
    parser.add_argument("--kicks", nargs="+", default=["global", "mixed"])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default="benchmarks/results/joint_kicks.json")
    parser.add_argument("--markdown", default=None)
    args = parser.parse_args()
    report: dict[str, Any] = {"limit": args.limit, "kicks": args.kicks, "workers": args.workers, "rows": []}
    jobs = list(itertools.product(args.objects, args.seeds, args.kicks))  # a pair of variants side by side
    try:
        with ThreadPoolExecutor(args.workers) as pool:
            for row in pool.map(lambda job: run(job[0], args.limit, job[1], job[2]), jobs):
                report["rows"].append(row)
                print(f"{row['object']} seed {row['seed']} {row['kick']}: T = {row['T']:.4f} s ({row['kicks']} kicks)",
                      file=sys.stderr, flush=True)  # fmt: skip
                write_json(Path(args.out), report)
    except KeyboardInterrupt:
        print("interrupted: keeping the runs done", file=sys.stderr)
    if args.markdown and report["rows"]:
        write_atomic(Path(args.markdown), markdown(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
