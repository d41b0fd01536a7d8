"""The ``armtable.experiments`` subcommand: ``run`` a suite into a folder, ``report`` a folder again.

::

    armtable experiments run SUITE --out DIR [--workers W] [--backend local|ray] [--time-limit S] [--seeds K]
    armtable experiments report DIR

``SUITE`` is a built-in suite name (``paper``, ``learning``) or a suite YAML file. Handlers
raise :class:`armtable.planners.fileio.InputError` for bad input (the caller prints one line, exits 2)
and let ``KeyboardInterrupt`` through after keeping every finished run. ``run`` returns 0 when
every run gave a valid solution and 1 when some failed (their errors are in results.csv). Both
hold the folder's lock while they write: a second ``run`` or a ``report`` of a folder that a
runner is working in is refused (exit 2; the runner writes the report when it ends).

Wire it into a parser with :func:`register`; ``armtable experiments ...`` is the command.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

from armtable.cli.args import MAX_TIME_LIMIT, integer, real
from armtable.planners.fileio import check_output_dir

__all__ = ["register"]


def _cmd_run(args: argparse.Namespace) -> int:
    from armtable.experiments.records import read_results
    from armtable.experiments.runner import Runner, RunnerOptions

    check_output_dir(args.out, "--out")
    options = RunnerOptions(backend=args.backend, time_limit=args.time_limit, seeds=args.seeds, progress=not args.quiet)
    if args.workers is not None:
        options = dataclasses.replace(options, workers=args.workers)
    csv_path = Runner(args.suite, args.out, options).run()
    rows = read_results(csv_path)
    failed = sum(not r.valid for r in rows)
    print(f"{len(rows)} runs, {failed} failed: {csv_path}, {csv_path.with_name('report.md')}", file=sys.stderr)
    return 1 if failed else 0


def _cmd_report(args: argparse.Namespace) -> int:
    from armtable.experiments.report import build_report
    from armtable.experiments.store import RunStore

    store = RunStore(args.dir)
    if store.root.is_dir():  # a runner working there writes the report itself when it ends
        store.lock(create=False, field="DIR")
    try:
        print(build_report(args.dir), file=sys.stderr)
    finally:
        store.unlock()
    return 0


def _cmd_curve(args: argparse.Namespace) -> int:
    from armtable.experiments.curves import learning_curve_png
    from armtable.planners.fileio import check_output_file

    check_output_file(args.out, "--out")
    path = learning_curve_png(args.run, args.out, title=args.title)
    print(f"learning curve of {args.run} -> {path}", file=sys.stderr)
    return 0


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``experiments run`` and ``experiments report`` to ``subparsers``; returns the new parser.

    Each leaf sets ``func`` (``args.func(args)`` returns the exit code).
    """
    e = subparsers.add_parser("experiments", help="run comparison suites (paper's Table II, learning) and report")
    sub = e.add_subparsers(dest="experiments_command", required=True)

    r = sub.add_parser("run", help="run a suite into a folder; rerun to resume")
    r.add_argument("suite", help="built-in suite (paper, learning) or a suite YAML file")
    r.add_argument("--out", required=True, help="output folder (results.csv, report.md, figures, runs/)")
    r.add_argument("--workers", type=integer(1, 1024), help="parallel runs (default: the CPUs available)")
    backends = "local worker processes (default) or Ray ($ARMTABLE_RAY_ADDRESS, else a local Ray)"
    r.add_argument("--backend", choices=["local", "ray"], default="local", help=backends)
    r.add_argument("--time-limit", type=real(0.0, MAX_TIME_LIMIT, low_open=True),
                   help="calc-time limit per run in s, for every method (overrides suite)")
    r.add_argument("--seeds", type=integer(1, 1000), help="solver seeds 0..K-1 (overrides the suite's seeds)")
    r.add_argument("--quiet", action="store_true", help="no progress display")
    r.set_defaults(func=_cmd_run)

    p = sub.add_parser("report", help="rebuild report.md and the figures from DIR/results.csv")
    p.add_argument("dir", help="output folder of `experiments run`")
    p.set_defaults(func=_cmd_report)

    c = sub.add_parser("curve", help="draw a training run's validation T against steps (PNG)")
    c.add_argument("run", help="run directory of `armtable train` (its learning_curve.json)")
    c.add_argument("--out", required=True, help="PNG file to write")
    c.add_argument("--title", help="figure title (default: the run's name)")
    c.set_defaults(func=_cmd_curve)
    return e
