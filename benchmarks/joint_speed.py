"""joint against an earlier revision of itself, at equal and at a third of the time.

    python benchmarks/joint_speed.py --baseline-rev REV [--objects obj1 ...] [--limits 20 60]
                                     [--baseline-limit 60] [--out benchmarks/results/joint_speed.json]
                                     [--markdown docs/results/beyond/joint_speed.md] [--kicks K]
                                     [--new '{"kick": "mixed"}' ...] [--seeds 0 1 2]
                                     [--baseline-from benchmarks/results/joint_speed_seeds.json]

The baseline is the code of git revision ``REV`` (exported with ``git archive`` to a temporary
folder, laid out as the installed ``armtable`` namespace), this checkout the new one. Every run is
one subprocess, one after the other (never two at once): a warm-up solve first (numba compiles
into each tree's own cache), then ``joint`` with its time limit on the object. Issue 17's targets:
the baseline's ``--baseline-limit`` T reached by the new code within the smallest limit, and at
the equal limit at least 2 % below it. ``--new`` runs the new code once per JSON object of
``JointOptions`` fields given (``{}``: its defaults), each at every limit, so that an option can
be measured against the baseline and the defaults in the same run. ``--seeds`` runs every object
once per seed (``JointOptions.seed``, the baseline's too): a 20-s run's T spreads by a few per cent
from seed to seed, more than the targets' margins, so one seed decides little. The table then has a
row per object and seed, and a summary per object: the median T, and on how many seeds the new code
at the smallest limit reaches the baseline's T of the same seed. ``--baseline-from FILE`` takes the
baseline's runs from an earlier report of the same revision, limit, objects and seeds instead of
running them again (a new variant measured against the same baseline runs, on the same machine).

``--kicks K`` adds a second, deterministic comparison first: each revision runs ``joint`` for exactly
``K`` kicks (no time limit) on every object. Where the two give the same T they did the same work
(same orders, same DM values), so the ratio of their calc times is the speed-up per unit of search,
free of the timing noise that a time-limited run turns into different trajectories.

Every run records ``usage`` (:mod:`armtable.experiments.usage`): its process's wall and CPU time
(the warm-up solve included) and the load average it started under, so that a run that had to
share its core shows as a ``cpu_share`` below 1 (above 1 with ``workers``).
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
from typing import Any, NoReturn

import numpy as np

from armtable.experiments.usage import measured_usage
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
kicks = None if sys.argv[3] == "none" else int(sys.argv[3])
fields = json.loads(sys.argv[4])
sol = JointOptimizer(inst, JointOptions(time_limit=float(sys.argv[2]), max_kicks=kicks, **fields)).solve()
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


def run_joint(
    obj: str, limit: float, site: Path | None, max_kicks: int | None = None, fields: dict[str, Any] | None = None
) -> dict[str, Any]:
    """One joint run in a fresh process (``site``: the baseline's import root, None: this checkout).

    ``max_kicks``: stop after that many kicks (with a ``limit`` that is not reached, a deterministic run);
    ``fields``: ``JointOptions`` fields other than the defaults.
    """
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
    argv = [sys.executable, "-c", _RUN, obj, str(limit), "none" if max_kicks is None else str(max_kicks),
            json.dumps(fields or {})]  # fmt: skip
    with measured_usage() as usage:
        done = subprocess.run(argv, env=env, cwd=cwd, capture_output=True, text=True, check=True)
    return {**json.loads(done.stdout.strip().splitlines()[-1]), "usage": usage.as_dict()}


def _seed_summary(report: dict[str, Any], label: str) -> list[str]:
    """Per object over its seeds: median T of each run, and how many seeds reach the baseline's T of the same seed."""
    limits, base = report["limits"], report["baseline_limit"]
    first = str(min(limits))
    lines = [f"Over the seeds, options {label}: median T, and the seeds on which new {min(limits):g} s reaches "
             f"the baseline's {base:g}-s T of the same seed.", "",
             f"| object | seeds | baseline {base:g} s | " + " | ".join(f"new {t:g} s" for t in limits)
             + f" | new {min(limits):g} s reaches |",
             "| --- | ---: | ---: | " + " | ".join("---:" for _ in limits) + " | ---: |"]  # fmt: skip
    for obj in dict.fromkeys(row["object"] for row in report["rows"]):
        rows = [row for row in report["rows"] if row["object"] == obj and label in row["new"]]
        base_t = [row["baseline"]["T"] for row in rows]
        new_t = {t: [row["new"][label][str(t)]["T"] for row in rows] for t in limits}
        reach = sum(row["new"][label][first]["T"] <= row["baseline"]["T"] + 1e-9 for row in rows)
        lines.append(f"| {obj} | {len(rows)} | {np.median(base_t):.4f} | "
                     + " | ".join(f"{np.median(new_t[t]):.4f}" for t in limits) + f" | {reach} of {len(rows)} |")
    return [*lines, ""]


def markdown(report: dict[str, Any]) -> str:
    """The table: the baseline's T, the new code's at each limit, and the two targets."""
    limits = report["limits"]
    base = report["baseline_limit"]
    lines = [f"`joint` against revision `{report['baseline_rev']}` (one process per run, one after the other); "
             "produced by `python benchmarks/joint_speed.py`. T in s, the run's kicks in brackets.", ""]  # fmt: skip
    for label in report["variants"] if limits else []:
        lines += [f"New code, options {label}:", "",
                  f"| object | baseline {base:g} s | " + " | ".join(f"new {t:g} s" for t in limits)
                  + f" | new {min(limits):g} s reaches baseline {base:g} s | new {base:g} s vs baseline |",
                  "| --- | ---: | " + " | ".join("---:" for _ in limits) + " | ---: | ---: |"]  # fmt: skip
        for row in report["rows"]:
            b = row["baseline"]["T"]
            runs = row["new"][label]
            new = [runs[str(t)]["T"] for t in limits]
            equal = runs.get(str(base))
            kicks = [runs[str(t)].get("kicks") for t in limits]
            name = row["object"] if row.get("seed") is None else f"{row['object']} (seed {row['seed']})"
            lines.append(f"| {name} | {b:.4f} ({row['baseline'].get('kicks')}) | "
                         + " | ".join(f"{t:.4f} ({k})" for t, k in zip(new, kicks, strict=True))
                         + f" | {'yes' if new[0] <= b + 1e-9 else 'no'} | "
                         + (f"{100 * (equal['T'] / b - 1):+.1f} %" if equal else "-") + " |")  # fmt: skip
        lines.append("")
        if any(row.get("seed") is not None for row in report["rows"]):
            lines += _seed_summary(report, label)
    fixed = report.get("fixed_kicks")
    if fixed:
        lines += ["", f"The same work, {fixed['kicks']} kicks each (no time limit): calc time (s) of each revision.",
                  "",
                  "| object | T baseline | T new | same T | baseline s | new s | speed-up |",
                  "| --- | ---: | ---: | :---: | ---: | ---: | ---: |"]  # fmt: skip
        for row in fixed["rows"]:
            b, n = row["baseline"], row["new"]
            lines.append(f"| {row['object']} | {b['T']:.4f} | {n['T']:.4f} | {'yes' if b['T'] == n['T'] else 'no'} | "
                         f"{b['calc_s']:.1f} | {n['calc_s']:.1f} | {b['calc_s'] / n['calc_s']:.2f}x |")  # fmt: skip
    return "\n".join(lines) + "\n"


def _earlier_baseline(args: argparse.Namespace, rev: str) -> dict[tuple[str, int | None], dict[str, Any]]:
    """The baseline runs of ``args.baseline_from`` by (object, seed); exit 2 naming the file where they do not fit."""
    path = Path(args.baseline_from)

    def fail(reason: str) -> NoReturn:
        print(f"joint_speed: {path}: {reason}", file=sys.stderr)
        raise SystemExit(2)

    try:
        report = json.loads(path.read_text())
        runs = {(row["object"], row.get("seed")): row["baseline"] for row in report["rows"]}
        held = (report["baseline_rev"], float(report["baseline_limit"]))
    except (OSError, ValueError, KeyError, TypeError) as err:
        fail(f"not a joint_speed report ({type(err).__name__}: {err})")
    if held != (rev, args.baseline_limit):
        fail(f"field baseline_rev/baseline_limit: {held[0]} at {held[1]:g} s, not {rev} at {args.baseline_limit:g} s")
    missing = [f"{obj} seed {seed}" for obj in args.objects for seed in args.seeds if (obj, seed) not in runs]
    if missing:
        fail(f"field rows: no baseline run of {', '.join(missing)}")
    return runs


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--baseline-rev", required=True)
    parser.add_argument("--objects", nargs="+", default=[f"obj{k}" for k in range(1, 7)])
    parser.add_argument("--limits", nargs="*", type=float, default=[20.0, 60.0], help="none: --kicks only")
    parser.add_argument("--baseline-limit", type=float, default=60.0)
    parser.add_argument("--out", default="benchmarks/results/joint_speed.json")
    parser.add_argument("--markdown", default=None)
    parser.add_argument("--kicks", type=int, default=None, help="also compare both at exactly this many kicks")
    parser.add_argument("--new", nargs="+", default=["{}"], help="JointOptions fields (JSON) of each new-code variant")
    parser.add_argument("--baseline-from", metavar="FILE", help="the baseline's runs from this earlier report")
    parser.add_argument("--seeds", nargs="+", type=int, default=[None],
                        help="run every object once per seed (default: once, JointOptions' default seed)")
    args = parser.parse_args()
    variants = {label: json.loads(label) for label in args.new}
    rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", args.baseline_rev], capture_output=True,
                         text=True, check=True).stdout.strip()  # fmt: skip
    report: dict[str, Any] = {"baseline_rev": rev, "baseline_limit": args.baseline_limit, "limits": args.limits,
                              "variants": list(variants), "rows": []}  # fmt: skip
    earlier = _earlier_baseline(args, rev) if args.baseline_from else {}
    with tempfile.TemporaryDirectory() as tmp:
        site = export_revision(rev, Path(tmp))
        try:
            if args.kicks is not None:
                fixed: dict[str, Any] = {"kicks": args.kicks, "rows": []}
                report["fixed_kicks"] = fixed
                for obj in args.objects:
                    pair = {"object": obj, "baseline": run_joint(obj, 1e5, site, args.kicks),
                            "new": run_joint(obj, 1e5, None, args.kicks)}  # fmt: skip
                    fixed["rows"].append(pair)
                    b, n = pair["baseline"], pair["new"]
                    print(f"{obj}: {args.kicks} kicks: baseline {b['calc_s']:.1f} s (T = {b['T']:.4f}), "
                          f"new {n['calc_s']:.1f} s (T = {n['T']:.4f})", file=sys.stderr, flush=True)  # fmt: skip
                    write_json(Path(args.out), report)
            for obj in args.objects if args.limits else []:
                for seed in args.seeds:
                    seeded = {} if seed is None else {"seed": seed}
                    kept = earlier.get((obj, seed))
                    row: dict[str, Any] = {"object": obj, "seed": seed, "new": {}, "baseline": kept or run_joint(
                        obj, args.baseline_limit, site, fields=seeded)}  # fmt: skip
                    tag = obj if seed is None else f"{obj} seed {seed}"
                    print(f"{tag}: baseline {args.baseline_limit:g} s T = {row['baseline']['T']:.4f}", file=sys.stderr)
                    for label, fields in variants.items():
                        runs = row["new"][label] = {}
                        for limit in args.limits:
                            runs[str(limit)] = run_joint(obj, limit, None, fields={**fields, **seeded})
                            print(f"{tag}: new {label} {limit:g} s T = {runs[str(limit)]['T']:.4f}", file=sys.stderr,
                                  flush=True)  # fmt: skip
                    report["rows"].append(row)
                    write_json(Path(args.out), report)  # after every object and seed
        except KeyboardInterrupt:
            print("interrupted: keeping the objects done", file=sys.stderr)
    for label in variants:
        gains = [r["new"][label][str(args.baseline_limit)]["T"] / r["baseline"]["T"] - 1 for r in report["rows"]
                 if str(args.baseline_limit) in r["new"].get(label, {})]  # fmt: skip
        if gains:
            print(f"new {label} at {args.baseline_limit:g} s vs baseline: mean {100 * np.mean(gains):+.2f} %",
                  file=sys.stderr)  # fmt: skip
    if args.markdown:
        write_atomic(Path(args.markdown), markdown(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
