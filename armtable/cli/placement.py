"""``armtable place-base``: the arm base pose that minimises a method's working time T.

::

    armtable place-base INSTANCE --x LO HI --y LO HI [--yaw LO HI] --method M --budget EVALS
        --time-limit S --out DIR [--workers W] [--backend local|ray] [--seed K] [method options]

A thin wrapper over :class:`armtable.experiments.placement.PlacementRun`. Bad input (an empty
range, a region with no reachable base, a budget < 1, a time limit <= 0, a folder of another
run) is one line and exit 2 with nothing written. Exit 0 with a best base, 3 if the search
ended (time limit) before any feasible base, 130 after Ctrl-C (the files of the best so far are
written first).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys

from armtable.cli.args import MAX_SEED, MAX_TIME_LIMIT, integer, real
from armtable.planners.cell.timing import TIME_MODELS
from armtable.planners.fileio import InputError, check_output_dir
from armtable.planners.ordering.tsp import TSP_BACKENDS

__all__ = ["register"]

_WHERE = "<command line>"


def _range(args: argparse.Namespace, name: str) -> tuple[float, float] | None:
    value = getattr(args, name)
    if value is None:
        return None
    lo, hi = value
    if not lo < hi:
        raise InputError(_WHERE, f"--{name}", f"LO {lo:g} must be below HI {hi:g}")
    return (float(lo), float(hi))


def _method_fields(args: argparse.Namespace) -> dict:
    """The method's option fields other than their defaults, through ``solve``'s own checks."""
    from armtable.cli import plan

    flags = argparse.Namespace(**vars(args))
    flags.time_limit, flags.start_order, flags.no_matrix_start = args.eval_time_limit, None, False
    for name in plan._METHOD_FIELDS:  # flags that place-base does not take are left unset
        if not hasattr(flags, name):
            setattr(flags, name, None)
    options = plan._solve_options(flags)
    defaults = type(options)(**({"method": args.method} if hasattr(options, "method") else {}))
    return {f.name: getattr(options, f.name) for f in dataclasses.fields(options)
            if f.name not in ("method", "seed") and getattr(options, f.name) != getattr(defaults, f.name)}  # fmt: skip


def _cmd_place_base(args: argparse.Namespace) -> int:
    from armtable.cli.plan import stderr_progress
    from armtable.experiments.backends import make_backend
    from armtable.experiments.placement import PlacementRun, PlacementSettings
    from armtable.planners.placement import base_pose, region_problem
    from armtable.planners.problem.generator import resolve_instance

    x, y, yaw = _range(args, "x"), _range(args, "y"), _range(args, "yaw")
    options = _method_fields(args)
    out = check_output_dir(args.out, "--out")
    instance = resolve_instance(args.instance)
    try:
        base_pose(instance.cell)
    except ValueError as e:
        raise InputError(args.instance, "cell.arm.base_rotation", str(e)) from None
    problem = region_problem(instance, x, y, args.home)
    if problem is not None:
        raise InputError(_WHERE, "--x/--y", f"no reachable base: {problem}")
    settings = PlacementSettings(instance, x, y, yaw, args.method, options, args.seed, args.popsize, args.home)
    backend = make_backend(args.backend, args.eval_workers)
    run = PlacementRun(settings, out, backend, budget=args.budget, time_limit=args.time_limit,
                       progress=None if args.quiet else stderr_progress)  # fmt: skip
    start = run.settings.start_point()
    stderr_progress(f"placing the base for {instance.name} (N={instance.n_goals}) with {args.method}: x {x}, y {y}"
                    f"{f', yaw {yaw}' if yaw else ''}; budget {args.budget}, limit {args.time_limit:g} s"
                    f"{'; resuming' if run.resumed else ''}; start base "
                    f"{'in the region' if start else 'outside the region'}")  # fmt: skip
    result = run.run()
    if result.stop == "interrupted":
        kept = f"the best base so far is in {out}" if result.files else "no feasible base yet, nothing written"
        print(f"armtable: interrupted after {result.evaluated} evaluations; {kept}", file=sys.stderr)
        return 130
    if result.best is None:
        print(f"armtable: no feasible base in {result.asked} bases ({result.stop})", file=sys.stderr)
        return 3
    b, s = result.best, result.start
    versus = ""
    if s is not None:
        start_t = f"{s.working_time_s:.4f} s" if s.feasible else f"infeasible ({s.status})"
        versus = f"; start base ({s.x_m:.4f}, {s.y_m:.4f}): T = {start_t}"
    print(f"{instance.name} {args.method}: best base ({b.x_m:.4f}, {b.y_m:.4f}) m, yaw {b.yaw_rad:.4f} rad: "
          f"T = {b.working_time_s:.4f} s{versus}; {result.asked} bases asked, {result.evaluated} evaluated now "
          f"({result.stop}) -> {out}", file=sys.stderr)  # fmt: skip
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``place-base`` to ``sub`` (it sets ``func``)."""
    from armtable.planners.cell.moves import MAX_MARGIN
    from armtable.planners.placement import DEFAULT_POPSIZE, HOME_MODES
    from armtable.planners.problem.instance import MAX_LENGTH

    p = sub.add_parser("place-base", help="search the arm base pose (x, y, yaw) that minimises a method's T")
    p.add_argument("instance", help="instance JSON file or paper object name (obj1..obj6)")
    coordinate = real(-MAX_LENGTH, MAX_LENGTH)
    p.add_argument("--x", type=coordinate, nargs=2, metavar=("LO", "HI"), required=True,
                   help="range of the base origin's world x (m)")
    p.add_argument("--y", type=coordinate, nargs=2, metavar=("LO", "HI"), required=True,
                   help="range of the base origin's world y (m)")
    p.add_argument("--yaw", type=real(-2 * math.pi, 2 * math.pi), nargs=2, metavar=("LO", "HI"),
                   help="range of the base's rotation about world z (rad); default: the instance's, fixed")
    p.add_argument("--method", required=True, help="planning method of every evaluation (as solve's --method)")
    p.add_argument("--budget", type=integer(1, 100_000), required=True,
                   help="bases to evaluate in all (recorded ones count; the start base is the first)")
    p.add_argument("--time-limit", type=real(0.0, MAX_TIME_LIMIT, low_open=True), required=True,
                   help="seconds for the whole search (checked between evaluations)")
    p.add_argument("--out", required=True, help="output folder; rerun with the same arguments to resume")
    # dest: not ``workers``, which solve's option builder would read as joint's kick workers
    p.add_argument("--workers", dest="eval_workers", type=integer(1, 1024), default=1,
                   help="parallel evaluations (default 1)")
    p.add_argument("--backend", choices=["local", "ray"], default="local",
                   help="local worker processes (default) or Ray ($ARMTABLE_RAY_ADDRESS, else a local Ray)")
    p.add_argument("--seed", type=integer(0, MAX_SEED), default=0,
                   help="seed of the optimiser and of the method (default 0)")
    p.add_argument("--popsize", type=integer(3, 100), default=DEFAULT_POPSIZE,
                   help=f"differential evolution's population per dimension (default {DEFAULT_POPSIZE})")
    p.add_argument("--home", choices=HOME_MODES, default="joints",
                   help="the home follows the base: keep its joints (default) or its TCP's world pose")
    p.add_argument("--eval-time-limit", type=real(0.0, MAX_TIME_LIMIT, low_open=True), default=1200.0,
                   help="calculation-time limit of each evaluation's method in s (solve's --time-limit; default 1200)")
    p.add_argument("--max-orders", type=integer(1, 10**9), help="each evaluation: stop after this many goal orders")
    p.add_argument("--one-branch", action="store_true", help="one IK branch per table angle (the paper's setting)")
    p.add_argument("--max-kicks", type=integer(0, 10**9), help="joint: stop after this many kicks")
    p.add_argument("--collision", choices=["certified", "sampled"], help="what a collision-free move is (as solve)")
    p.add_argument("--margin", type=real(0.0, MAX_MARGIN), help="certified: clearance (m) of the links")
    p.add_argument("--time-model", choices=list(TIME_MODELS), default="velocity",
                   help="move time each evaluation minimises: velocity (eq. 3; default) or trapezoid (as solve)")
    p.add_argument("--tsp", choices=TSP_BACKENDS, help="the solver of every TSP step (as solve): lkh or ortools")
    p.add_argument("--quiet", action="store_true", help="no per-evaluation progress lines")
    p.set_defaults(func=_cmd_place_base)
