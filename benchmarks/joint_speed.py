"""joint against an earlier revision of itself, at equal and at a third of the time.

    python benchmarks/joint_speed.py --baseline-rev REV [--objects obj1 ...] [--limits 20 60]
                                     [--baseline-limit 60] [--out benchmarks/results/joint_speed.json]
                                     [--markdown docs/results/beyond/joint_speed.md]

The baseline is the code of git revision ``REV`` (exported with ``git archive`` to a temporary
folder, laid out as the installed ``armtable`` namespace), this checkout the new one. Every run is
one subprocess, one after the other (never two at once): a warm-up solve first (numba compiles
into each tree's own cache), then ``joint`` with its time limit on the object. Issue 17's targets:
the baseline's ``--baseline-limit`` T reached by the new code within the smallest limit, and at
the equal limit at least 2 % below it.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from armtable.planners.fileio import write_atomic, write_json

ROOT = Path(__file__).resolve().parents[1]
#: The repository folders that install as ``armtable.<name>`` (pyproject's package-dir).
SUBPACKAGES = ("planners", "envs", "agents", "experiments")

_RUN = """
import json, sys, time
import numpy as np
from armtable.planners.methods.joint import JointOptimizer, JointOptions
from armtable.planners.problem.generator import paper_instance, random_instance
JointOptimizer(random_instance(6, np.random.default_rng(1)), JointOptions(time_limit=5, max_kicks=2)).solve()
inst = paper_instance(sys.argv[1])
sol = JointOptimizer(inst, JointOptions(time_limit=float(sys.argv[2]))).solve()
print(json.dumps({"T": sol.working_time, "calc_s": sol.calc_time, "kicks": sol.stats.get("kicks"),
                  "improvements": sol.stats.get("improvements")}))
"""


def export_revision(rev: str, folder: Path) -> Path:
    """The tree of ``rev`` under ``folder``, plus ``folder/site`` importable as the ``armtable`` namespace."""
    archive = folder / "rev.tar"
    with archive.open("wb") as out:
        subprocess.run(["git", "-C", str(ROOT), "archive", rev], stdout=out, check=True)
    tree = folder / "tree"
    with tarfile.open(archive) as tar:
        tar.extractall(tree, filter="data")
    site = folder / "site"
    (site / "armtable").mkdir(parents=True)
    for item in (tree / "armtable").iterdir():
        (site / "armtable" / item.name).symlink_to(item)
    for name in SUBPACKAGES:
        (site / "armtable" / name).symlink_to(tree / name)
    return site


def run_joint(obj: str, limit: float, site: Path | None) -> dict[str, Any]:
    """One joint run in a fresh process (``site``: the baseline's import root, None: this checkout)."""
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    if site is not None:
        env["PYTHONPATH"] = str(site)
    cwd = site if site is not None else ROOT  # the working folder comes first on sys.path
    check = "import armtable.planners, sys; print(armtable.planners.__file__)"
    where = subprocess.run([sys.executable, "-c", check], env=env, cwd=cwd, capture_output=True, text=True,
                           check=True)  # fmt: skip
    expected = str(site) if site is not None else str(ROOT)
    if not where.stdout.strip().startswith(expected):
        raise RuntimeError(f"the run would import {where.stdout.strip()}, not the code under {expected}")
    done = subprocess.run([sys.executable, "-c", _RUN, obj, str(limit)], env=env, cwd=cwd, capture_output=True,
                          text=True, check=True)  # fmt: skip
    return json.loads(done.stdout.strip().splitlines()[-1])


def markdown(report: dict[str, Any]) -> str:
    """The table: the baseline's T, the new code's at each limit, and the two targets."""
    limits = report["limits"]
    base = report["baseline_limit"]
    lines = [f"`joint` against revision `{report['baseline_rev']}` (one process per run, one after the other); "
             "produced by `python benchmarks/joint_speed.py`.", "",
             f"| object | baseline {base:g} s | " + " | ".join(f"new {t:g} s" for t in limits)
             + f" | new {min(limits):g} s reaches baseline {base:g} s | new {base:g} s vs baseline |",
             "| --- | ---: | " + " | ".join("---:" for _ in limits) + " | ---: | ---: |"]  # fmt: skip
    for row in report["rows"]:
        b = row["baseline"]["T"]
        new = [row["new"][str(t)]["T"] for t in limits]
        equal = row["new"].get(str(base))
        lines.append(f"| {row['object']} | {b:.4f} | " + " | ".join(f"{t:.4f}" for t in new)
                     + f" | {'yes' if new[0] <= b + 1e-9 else 'no'} | "
                     + (f"{100 * (equal['T'] / b - 1):+.1f} %" if equal else "-") + " |")  # fmt: skip
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--baseline-rev", required=True)
    parser.add_argument("--objects", nargs="+", default=[f"obj{k}" for k in range(1, 7)])
    parser.add_argument("--limits", nargs="+", type=float, default=[20.0, 60.0])
    parser.add_argument("--baseline-limit", type=float, default=60.0)
    parser.add_argument("--out", default="benchmarks/results/joint_speed.json")
    parser.add_argument("--markdown", default=None)
    args = parser.parse_args()
    rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", args.baseline_rev], capture_output=True,
                         text=True, check=True).stdout.strip()  # fmt: skip
    report: dict[str, Any] = {"baseline_rev": rev, "baseline_limit": args.baseline_limit, "limits": args.limits,
                              "rows": []}  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        site = export_revision(rev, Path(tmp))
        try:
            for obj in args.objects:
                row: dict[str, Any] = {"object": obj, "baseline": run_joint(obj, args.baseline_limit, site), "new": {}}
                print(f"{obj}: baseline {args.baseline_limit:g} s T = {row['baseline']['T']:.4f}", file=sys.stderr)
                for limit in args.limits:
                    row["new"][str(limit)] = run_joint(obj, limit, None)
                    print(f"{obj}: new {limit:g} s T = {row['new'][str(limit)]['T']:.4f}", file=sys.stderr, flush=True)
                report["rows"].append(row)
                write_json(Path(args.out), report)  # after every object
        except KeyboardInterrupt:
            print("interrupted: keeping the objects done", file=sys.stderr)
    gains = [r["new"][str(args.baseline_limit)]["T"] / r["baseline"]["T"] - 1 for r in report["rows"]
             if str(args.baseline_limit) in r["new"]]  # fmt: skip
    if gains:
        print(f"new at {args.baseline_limit:g} s vs baseline: mean {100 * np.mean(gains):+.2f} %", file=sys.stderr)
    if args.markdown:
        write_atomic(Path(args.markdown), markdown(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
