"""The issue-5 table from a learning-suite run: mean T, calc time and gap per entry.

    python benchmarks/learning_table.py results/learning [--bounds benchmarks/results/learning_bounds.json]

Reads ``results.csv`` of ``armtable experiments run learning``; with ``--bounds`` (written by
``--compute-bounds``, which computes the bounds the file does not hold yet) adds each entry's
mean gap to the instance's lower bound. Prints one Markdown table per instance distribution
(the ``distribution`` column; the default objects first), entries in suite order, and how often
each entry beats ``--reference``.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run_dir")
    parser.add_argument("--bounds", help="JSON {instance: bound (s)}")
    parser.add_argument("--compute-bounds", action="store_true", help="compute the bounds and write --bounds")
    parser.add_argument("--reference", default="nn_gm")
    parser.add_argument("--figure", help="also draw mean T per entry (PNG), with the mean lower bound")
    args = parser.parse_args()
    rows = list(csv.DictReader((Path(args.run_dir) / "results.csv").open()))
    bounds: dict[str, float] = {}
    if args.bounds and Path(args.bounds).is_file():
        bounds = json.loads(Path(args.bounds).read_text())
    if args.compute_bounds:
        from armtable.experiments.suite import load_suite
        from armtable.planners.bound import instance_bound
        from armtable.planners.fileio import write_json

        for ref in load_suite("learning").instances:
            if ref.name in bounds:
                continue
            bounds[ref.name] = instance_bound(ref.build()).value
            print(f"bound {ref.name}: {bounds[ref.name]:.4f} s", file=sys.stderr)
        if args.bounds:
            write_json(args.bounds, bounds)
    # A failed run's row may lack its distribution: take the instance's from its other rows.
    known = {r["instance"]: r["distribution"] for r in rows if r.get("distribution")}
    for r in rows:
        r["distribution"] = r.get("distribution") or known.get(r["instance"], "")
    groups = sorted({r.get("distribution", "") for r in rows})
    for group in groups:
        subset = [r for r in rows if r.get("distribution", "") == group]
        title = f"objects of distribution `{group}`" if group else "the default objects (the paper's kind)"
        print(f"\n### {len({r['instance'] for r in subset})} held-out {title}\n")
        _table(subset, args.reference, bounds, args.figure if group == groups[0] else None)
    return 0


def _table(rows: list[dict], reference: str, bounds: dict[str, float], figure: str | None) -> None:
    """Print the Markdown table of ``rows`` (one distribution); draw ``figure`` if given."""
    by = defaultdict(dict)
    order: list[str] = []
    for r in rows:
        if r["method"] not in order:
            order.append(r["method"])
        ok = r["valid"].lower() == "true"
        t = float(r["working_time_s"]) if ok else np.inf
        by[r["method"]][r["instance"]] = (t, float(r["calc_time_s"] or "nan"))
    instances = sorted({r["instance"] for r in rows})
    ref = by.get(reference, {})
    if figure:
        _figure(figure, order, by, instances, bounds)
    print("| entry | solved | mean T (s) | mean calc (s) | mean gap to bound | T below " + reference + " |")
    print("| --- | --- | --- | --- | --- | --- |")
    for m in order:
        cells = by[m]
        t = np.array([cells.get(i, (np.inf, np.nan))[0] for i in instances])
        c = np.array([cells.get(i, (np.inf, np.nan))[1] for i in instances])
        ok = np.isfinite(t)
        gap = [t[k] / bounds[i] - 1 for k, i in enumerate(instances) if ok[k] and i in bounds]
        wins = sum(1 for k, i in enumerate(instances) if ok[k] and i in ref and t[k] < ref[i][0] - 1e-9)
        mean_t = f"{t[ok].mean():.4f}" if ok.all() else f"{t[ok].mean():.4f} (solved only)" if ok.any() else "-"
        gap_s = f"{100 * np.mean(gap):.0f} %" if gap else "-"
        n = len(instances)
        print(f"| {m} | {ok.sum()}/{n} | {mean_t} | {np.nanmean(c):.2f} | {gap_s} | {wins}/{n} |")


def _figure(path: str, order: list[str], by: dict, instances: list[str], bounds: dict[str, float]) -> None:
    """Horizontal bars: mean T (s) per entry over the instances it solved, min-max whiskers."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from armtable.experiments.figures import save_png

    fig, ax = plt.subplots(figsize=(8, 0.45 * len(order) + 1.2))
    for k, m in enumerate(order):
        t = np.array([by[m][i][0] for i in instances if i in by[m] and np.isfinite(by[m][i][0])])
        ax.barh(k, t.mean(), color="tab:blue" if "pointer" in m or "ppo" in m else "tab:gray")
        ax.errorbar(t.mean(), k, xerr=[[t.mean() - t.min()], [t.max() - t.mean()]], color="k", capsize=3)
        ax.text(t.max() + 0.2, k, f"{t.mean():.2f}", va="center", fontsize=8)
    if bounds:
        ax.axvline(np.mean([bounds[i] for i in instances if i in bounds]), color="tab:red", ls="--",
                   label="mean lower bound")  # fmt: skip
        ax.legend(loc="lower right")
    ax.set_yticks(range(len(order)), order)
    ax.invert_yaxis()
    ax.set_xlabel("working time T [s], mean over the held-out objects (whiskers: min..max)")
    ax.set_title(f"Agents (blue) and baselines on {len(instances)} held-out objects")
    fig.tight_layout()
    save_png(fig, path, dpi=120)


if __name__ == "__main__":
    sys.exit(main())
