"""``armtable generate``, ``urdf``, ``info``, ``solve``, ``bound``, ``verify``, ``trajectory`` and ``animate``.

Each handler is a thin wrapper over a library function of :mod:`armtable.planners` (and, for
``animate``, :mod:`armtable.envs.viewer`); heavy imports happen inside the handler that needs
them. Handlers raise :class:`~armtable.planners.fileio.InputError` for bad input.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

from armtable.cli.args import MAX_GOALS, MAX_SEED, MAX_TIME_LIMIT, integer, real
from armtable.planners.bound import BOUND_KINDS, FREE_MOVE_BUDGET
from armtable.planners.cell.model import POSITIONERS
from armtable.planners.cell.moves import MAX_MARGIN
from armtable.planners.cell.timing import TIME_MODELS
from armtable.planners.fileio import InputError, check_output_dir, check_output_file
from armtable.planners.ordering.tsp import TSP_BACKENDS
from armtable.planners.problem.generator import DEFAULT_STANDOFF, STANDOFF_RANGE, resolve_instance
from armtable.planners.problem.instance import FACES

__all__ = ["register", "stderr_progress"]


def stderr_progress(message: str) -> None:
    """Progress printer: one line per message on stderr."""
    print(message, file=sys.stderr, flush=True)


def _cmd_generate(args: argparse.Namespace) -> int:
    import numpy as np

    from armtable.planners.problem.generator import (
        PAPER_OBJECTS,
        on_positioner,
        paper_instance,
        parse_face_weights,
        random_instance,
    )
    from armtable.planners.problem.instance import save_instance

    where = "<command line>"
    if args.kind == "paper":
        for flag, value in (("--face-weights", args.face_weights), ("--standoff", args.standoff)):
            if value is not None:
                raise InputError(where, flag, "only for 'generate random' (the paper's objects are fixed)")
        out = Path(args.out)
        if out.suffix == ".json":
            raise InputError(out, "--out", "for 'generate paper' give a folder, not a .json file")
        check_output_dir(out, "--out")
        for name in PAPER_OBJECTS:
            instance = paper_instance(name, random_spin=args.random_spin, free_spin=args.free_spin,
                                      positioner=args.positioner)  # fmt: skip
            path = save_instance(instance, out / f"{name}.json")
            print(f"{path}  N={instance.n_goals}", file=sys.stderr)
        return 0
    goals = args.goals or []
    if len(goals) not in (1, 2) or min(goals) < 1 or goals[0] > goals[-1]:
        reason = "'generate random' needs --goals N or --goals LOW HIGH with 1 <= LOW <= HIGH"
        raise InputError(where, "--goals", reason)
    if args.count > 1 and args.name:
        raise InputError(where, "--name", "give no --name with --count > 1 (names carry N and seed)")
    distribution = {"random_spin": args.random_spin, "free_spin": args.free_spin}
    if args.face_weights is not None:
        try:
            distribution["face_weights"] = parse_face_weights(args.face_weights)
        except ValueError as exc:
            raise InputError(where, "--face-weights", str(exc)) from None
    if args.standoff is not None:
        if args.standoff[0] > args.standoff[1]:
            raise InputError(where, "--standoff", f"LOW {args.standoff[0]:g} m exceeds HIGH {args.standoff[1]:g} m")
        distribution["standoff"] = tuple(args.standoff)
    out = Path(args.out)
    if args.count > 1 and out.suffix == ".json":
        raise InputError(out, "--out", "with --count > 1 give a folder, not a .json file")
    if args.count > 1 or out.is_dir() or not out.suffix:
        check_output_dir(out, "--out")
    else:
        check_output_file(out, "--out")
    low, high = goals[0], goals[-1]
    for k in range(args.count):
        n = low if args.count == 1 else round(low + (high - low) * k / (args.count - 1))
        seed = args.seed + k
        name = args.name or f"random_n{n}_s{seed}"
        rng = np.random.default_rng(seed)
        try:
            instance = on_positioner(random_instance(n, rng, name=name, **distribution), args.positioner)
        except ValueError as exc:  # goals the arm cannot reach on a face
            given = [key for key in ("face_weights", "standoff") if key in distribution]
            flags = ["--goals", *(f"--{key.replace('_', '-')}" for key in given)]
            raise InputError(where, "/".join(flags), str(exc)) from None
        path = save_instance(instance, out / f"{name}.json" if out.is_dir() or not out.suffix else out)
        print(f"{path}  N={instance.n_goals}", file=sys.stderr)
    return 0


def _cmd_urdf(args: argparse.Namespace) -> int:
    from armtable.planners.cell.urdf import write_urdf

    check_output_file(args.out, "--out")
    instance = resolve_instance(args.instance)
    path = write_urdf(instance.cell, args.out, name=instance.cell.name)
    print(path, file=sys.stderr)
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    import numpy as np

    from armtable.planners.problem.candidates import goal_candidates, positioner_grid

    instance = resolve_instance(args.instance)
    cell = instance.cell
    angles = positioner_grid(cell, np.deg2rad(args.step_deg))  # (A, P) poses: table angles on a rotary cell
    start = time.perf_counter()
    ik_only = goal_candidates(cell, instance.goal_poses(), angles, check_collision=False)
    ik_time = time.perf_counter() - start
    cand = goal_candidates(cell, instance.goal_poses(), angles)
    total_time = time.perf_counter() - start - ik_time
    unit = "table angles" if cell.tilt is None else f"positioner poses ({len(np.unique(angles[:, 0]))} tilts)"
    print(f"instance {instance.name}: N={instance.n_goals}, arm {cell.arm.name}, {cell.positioner} positioner, "
          f"{len(angles)} {unit}")  # fmt: skip
    print(f"IK for {instance.n_goals} goals x {len(angles)} poses: {ik_time * 1e3:.1f} ms")
    print(f"IK + static collision filter: {total_time * 1e3:.1f} ms")
    print(f"{'goal':>6} {'face':>4} {'IK sols':>8} {'collision-free':>15} {'valid angles':>13}")
    ik_counts, counts, n_angles = ik_only.counts_per_goal(), cand.counts_per_goal(), cand.valid_angles_per_goal()
    for i, goal in enumerate(instance.goals):
        print(f"{goal.id:>6} {goal.face:>4} {ik_counts[i]:8d} {counts[i]:15d} {n_angles[i]:13d}")
    faces = instance.faces()
    print("valid table angles per face (min / mean / max over its goals):")
    for face in dict.fromkeys(faces):
        sel = np.array([f == face for f in faces])
        v = n_angles[sel]
        print(f"  {face:>4}: {v.min()} / {v.mean():.1f} / {v.max()}  ({sel.sum()} goals)")
    return 0


#: Flags of ``solve`` every method gets when its options have the field (they have defaults).
_COMMON_FIELDS = ("time_limit", "seed", "time_model")
#: Flags of ``solve`` for some methods only: giving one to a method without it is an error.
_METHOD_FIELDS = ("one_branch", "max_orders", "max_kicks", "kick", "workers", "tour_trials", "run_moves",
                  "collision", "margin", "start_method", "start_time_limit", "start_max_orders",
                  "tsp", "tilt_step", "tilt_range")  # fmt: skip


def _solve_options(args: argparse.Namespace) -> object:
    """The method's options, built by the method registry from the flags given."""
    from armtable.planners.methods import make_options
    from armtable.planners.methods.registry import check_method

    where = "<command line>"
    try:
        spec = check_method(args.method)
    except ValueError as exc:
        raise InputError(where, "--method", str(exc)) from None
    known = {f.name for f in dataclasses.fields(spec.options)}
    if args.start_order is not None and "start_order" not in known:
        raise InputError(where, "--start-order", f"only for --method joint ({args.method} builds its own orders)")
    if args.no_matrix_start and "matrix_start" not in known:
        raise InputError(where, "--no-matrix-start", f"only for --method joint, not {args.method}")
    if args.start_method == "none" and args.no_matrix_start and args.start_order is None:
        reason = "none with --no-matrix-start leaves no start: give --start-order FILE"
        raise InputError(where, "--start-method", reason)
    # A command without one of these flags (place-base has no --time-model) leaves the default.
    fields = {name: getattr(args, name) for name in _COMMON_FIELDS if name in known and hasattr(args, name)}
    if args.no_matrix_start:
        fields["matrix_start"] = False
    if args.start_order is not None:
        fields["start_order"] = (0,)  # a placeholder for the checks; _cmd_solve reads the file with the instance
    for name in _METHOD_FIELDS:
        value, flag = getattr(args, name), "--" + name.replace("_", "-")
        if value in (None, False):
            continue
        if name not in known:
            raise InputError(where, flag, f"{args.method} has no such option")
        if isinstance(value, int | float) and not isinstance(value, bool) and value < 0:
            raise InputError(where, flag, f"must be >= 0, got {value}")
        fields[name] = tuple(value) if isinstance(value, list) else value
    try:
        options = make_options(args.method, from_cli=True, **fields)
    except ValueError as exc:
        raise InputError(where, "options", str(exc)) from None
    if hasattr(options, "tsp"):
        from armtable.planners.ordering.tsp import require_tsp

        try:
            require_tsp(options.tsp)
        except ImportError as exc:
            raise InputError(where, "--tsp", str(exc)) from None
    return options


def _cmd_solve(args: argparse.Namespace) -> int:
    from armtable.planners.fileio import write_json
    from armtable.planners.methods import solve
    from armtable.planners.methods.registry import check_method, graph_for

    options = _solve_options(args)
    check_output_file(args.out, "--out")  # before the work: a result that cannot be saved is lost
    instance = resolve_instance(args.instance)
    check_method(args.method).check(instance)  # one the method cannot take: before the graph is built
    if args.start_order is not None:
        from armtable.planners.solution import read_order

        order = tuple(read_order(args.start_order, instance))
        options = dataclasses.replace(options, start_order=order)
    progress = None if args.quiet else stderr_progress
    stderr_progress(f"solving {instance.name} (N={instance.n_goals}) with {args.method}, limit {args.time_limit:g} s")
    graph = graph_for(instance, options)  # one graph for the method and the bound
    solution = solve(instance, args.method, options, progress, graph=graph)
    if not solution.feasible:
        failed = solution.stats.get("failed_moves", {})
        listing = ", ".join(f"{k} ({v}x)" for k, v in failed.items()) or "none recorded"
        print(
            f"armtable: no collision-free path in {solution.stats['orders_tried']} orders; "
            f"moves with no collision-free option: {listing}",
            file=sys.stderr,
        )
        return 3
    if not args.no_bound and "lower_bound_s" not in solution.stats:  # the method's own bound (exact's) stands
        from armtable.planners.bound import SOLVE_BOUND_BUDGET, free_move_bound, gap_stats

        bound = free_move_bound(graph, upper=solution.working_time, max_moves=SOLVE_BOUND_BUDGET)
        solution.stats.update(gap_stats(bound, solution.working_time))
    write_json(args.out, solution.to_dict())
    stats = solution.stats
    gap = f", {100 * stats['gap_to_lower_bound']:.1f} % above the bound" if "gap_to_lower_bound" in stats else ""
    print(
        f"{instance.name} {args.method}: T = {solution.working_time:.4f} s, calc {solution.calc_time:.1f} s, "
        f"{stats['orders_tried']} orders ({stats['orders_infeasible']} infeasible)"
        f"{', interrupted' if stats['interrupted'] else ''}{gap} -> {args.out}",
        file=sys.stderr,
    )
    return 0


def _collision_margin(args: argparse.Namespace) -> float:
    """``--margin`` (m, 0 when absent), checked against ``--collision``: an InputError naming ``--margin``."""
    from armtable.planners.cell.moves import check_collision_mode

    margin = 0.0 if args.margin is None else args.margin
    try:
        check_collision_mode(args.collision, margin)
    except ValueError as exc:
        raise InputError("<command line>", "--margin", str(exc)) from None
    return margin


def _cmd_bound(args: argparse.Namespace) -> int:
    from armtable.planners.bound import instance_bound

    margin = _collision_margin(args)
    if args.out:
        check_output_file(args.out, "--out")
    instance = resolve_instance(args.instance)
    tilt = {} if args.tilt_step is None else {"tilt_step": args.tilt_step}
    if args.tilt_range is not None:
        if args.tilt_range[0] > args.tilt_range[1]:
            raise InputError("<command line>", "--tilt-range", f"LOW {args.tilt_range[0]:g} exceeds HIGH")
        tilt["tilt_range"] = tuple(args.tilt_range)
    bound = instance_bound(instance, time_model=args.time_model, kind=args.kind, collision=args.collision,
                           margin=margin, max_moves=args.max_moves, progress=stderr_progress, **tilt)  # fmt: skip
    what = ("Held-Karp bound on the cheapest-move matrix" if args.kind == "cheapest" else
            f"Held-Karp bound on the cheapest-free-move matrix, {args.collision} moves, "
            f"{bound.moves_examined:,} moves examined, {'converged' if bound.converged else 'budget or Ctrl-C'}")
    print(f"{instance.name} (N={instance.n_goals}): T >= {bound.value:.4f} s "
          f"({what}; {args.time_model} model; {bound.calc_time:.1f} s)")  # fmt: skip
    if args.out:
        from armtable.planners.fileio import write_json

        write_json(args.out, {"format": "armtable-bound/1", "instance": instance.name, "lower_bound_s": bound.value,
                              "method": bound.method, "time_model": args.time_model, "calc_time_s": bound.calc_time,
                              "collision": args.collision if args.kind == "free" else None,
                              "margin_m": margin if args.kind == "free" else None,
                              "moves_examined": bound.moves_examined, "exact_entries": bound.exact_entries,
                              "converged": bound.converged})  # fmt: skip
    return 0


def _cmd_verify(args: argparse.Namespace) -> int:
    from armtable.planners.fileio import read_json
    from armtable.planners.solution import check_columns
    from armtable.planners.verify import solution_time_model, verify_solution

    margin = _collision_margin(args)
    instance = resolve_instance(args.instance)
    solution = read_json(args.solution)
    check_columns(solution, instance, args.solution)
    verdict = verify_solution(instance, solution, check_collisions=not args.no_collision,
                              collision=args.collision, margin=margin)  # fmt: skip
    if args.json:
        import json

        try:
            model = solution_time_model(solution)
        except ValueError:
            model = None
        print(json.dumps({"valid": verdict.valid, "instance": instance.name, "working_time_s": verdict.working_time,
                          "time_model": model,
                          "collision": None if args.no_collision else args.collision, "margin_m": margin,
                          "clearance_m": [c if c == c else None for c in verdict.clearances],  # NaN: not checked
                          "errors": verdict.errors}))  # fmt: skip
        return 0 if verdict.valid else 1
    if verdict.valid:
        print(f"valid: {instance.name}, T = {verdict.working_time:.4f} s ({solution_time_model(solution)} model)")
        return 0
    print(f"invalid: {len(verdict.errors)} problem(s)")
    for e in verdict.errors:
        print(f"  {e}")
    return 1


def _cmd_trajectory(args: argparse.Namespace) -> int:
    from armtable.planners.fileio import read_json, write_atomic
    from armtable.planners.solution import check_columns
    from armtable.planners.trajectory import sample_trajectory, trajectory_csv
    from armtable.planners.verify import planned_collision, solution_time_model, verify_solution

    if not args.period > 0:  # argparse's range check; kept for library-style calls
        raise InputError("<command line>", "--period", f"must be > 0 s, got {args.period:g}")
    check_output_file(args.out, "--out")
    instance = resolve_instance(args.instance)
    solution = read_json(args.solution)
    check_columns(solution, instance, args.solution)
    collision = planned_collision(solution)
    verdict = verify_solution(instance, solution, check_collisions=not args.no_collision, **collision)
    if not verdict.valid:
        raise InputError(args.solution, "", f"not a valid solution of {instance.name}: {verdict.errors[0]}")
    model = solution_time_model(solution)
    if model == "velocity":
        stderr_progress("armtable: note: velocity time model (eq. 3): constant speed per move, the velocity jumps "
                        "at every path row (infinite accelerations); plan with --time-model trapezoid for "
                        "acceleration limits")  # fmt: skip
    trajectory = sample_trajectory(instance, solution, args.period)
    write_atomic(args.out, trajectory_csv(trajectory))
    stderr_progress(f"{instance.name}: {len(trajectory.time)} samples over T = {trajectory.arrival[-1]:.4f} s "
                    f"({model} model) -> {args.out}")  # fmt: skip
    return 0


def _cmd_animate(args: argparse.Namespace) -> int:
    from armtable.envs.viewer import animate_solution
    from armtable.planners.fileio import read_json
    from armtable.planners.solution import check_columns
    from armtable.planners.verify import verify_solution

    check_output_file(args.out, "--out")
    instance = resolve_instance(args.instance)
    solution = read_json(args.solution)
    check_columns(solution, instance, args.solution)
    verdict = verify_solution(instance, solution, check_collisions=False)
    if not verdict.valid:
        raise InputError(args.solution, "", f"not a solution of {instance.name}: {verdict.errors[0]}")
    path = animate_solution(instance, solution, args.out, fps=args.fps, step=args.step)
    print(path, file=sys.stderr)
    return 0


def _method_help() -> str:
    from armtable.planners.methods import REGISTRY

    paper = [n for n, s in REGISTRY.items() if s.summary == "Table II"]
    rest = [f"{n} ({s.summary})" for n, s in REGISTRY.items() if s.summary != "Table II"]
    return f"{', '.join(paper)} (Table II), {', '.join(rest)}; default rs_dm1"


def register(sub: argparse._SubParsersAction) -> None:
    """Add the planning subcommands to ``sub`` (each leaf sets ``func``)."""
    from armtable.planners.methods.joint import KICKS
    from armtable.planners.methods.paper import METHODS

    g = sub.add_parser("generate", help="write instances: the paper's obj1..obj6, or a random object")
    g.add_argument("kind", choices=["paper", "random"])
    g.add_argument("--out", required=True, help="folder (paper) or file/folder (random)")
    g.add_argument("--goals", type=integer(1, MAX_GOALS), nargs="+", metavar="N",
                   help="number of goals (random); LOW HIGH with --count: N spread evenly over the range")
    g.add_argument("--count", type=integer(1, 10_000), default=1,
                   help="objects to write (random; seeds SEED..SEED+COUNT-1)")
    g.add_argument("--seed", type=integer(0, MAX_SEED), default=0, help="seed of the (first) random object (default 0)")
    g.add_argument("--name", help="instance name (random; default random_n<N>_s<seed>)")
    g.add_argument("--face-weights", metavar="FACE=W,...",
                   help="random: goals per face in proportion to weights, e.g. top=4,+x=1,-x=1 (faces "
                        f"{', '.join(FACES)}; left out: 0); one argument: write --face-weights=-x=2,... when it "
                        "starts with a dash")  # fmt: skip
    g.add_argument("--standoff", type=real(*STANDOFF_RANGE), nargs=2, metavar=("LOW", "HIGH"),
                   help=f"random: each goal this far outside its face, drawn uniformly in [LOW, HIGH] m "
                        f"(each in [{STANDOFF_RANGE[0]:g}, {STANDOFF_RANGE[1]:g}]; default fixed "
                        f"{DEFAULT_STANDOFF:g})")  # fmt: skip
    g.add_argument("--random-spin", action="store_true", help="random tool spin about each approach axis")
    g.add_argument("--free-spin", action="store_true", help="mark every goal free to turn about its approach axis")
    g.add_argument("--positioner", choices=list(POSITIONERS), default="rotary",
                   help="the cell's positioner: rotary (the paper's table; default) or tilt-rotate (a tilt axis"
                   " carrying that table); the goals are the same on both")  # fmt: skip
    g.set_defaults(func=_cmd_generate)

    u = sub.add_parser("urdf", help="write the instance's cell as URDF (boxes as collision geometry)")
    u.add_argument("instance", help="instance JSON file or paper object name (obj1..obj6)")
    u.add_argument("--out", required=True, help="URDF file to write")
    u.set_defaults(func=_cmd_urdf)

    i = sub.add_parser("info", help="IK solutions and valid table angles of every goal")
    i.add_argument("instance", help="instance JSON file or paper object name (obj1..obj6)")
    i.add_argument("--step-deg", type=real(0.01, 180.0), default=5.0, help="table angle step in degrees (default 5)")
    i.set_defaults(func=_cmd_info)

    so = sub.add_parser("solve", help="order the goals and plan table angles and arm configurations")
    so.add_argument("instance", help="instance JSON file or paper object name (obj1..obj6)")
    so.add_argument(
        "--method",
        default="rs_dm1",
        help=_method_help(),
    )
    so.add_argument("--time-limit", type=real(0.0, MAX_TIME_LIMIT, low_open=True), default=1200.0,
                    help="calculation-time limit in s (default 1200)")
    so.add_argument("--seed", type=integer(0, MAX_SEED), default=0, help="seed of the LKH runs (default 0)")
    so.add_argument("--one-branch", action="store_true", help="one IK branch per table angle (the paper's setting)")
    so.add_argument("--max-orders", type=integer(1, 10**9), help="stop after this many goal orders")
    so.add_argument(
        "--max-kicks",
        type=integer(0, 10**9),
        help="joint: stop after this many kicks (with a time limit that is not reached, the same on any machine)",
    )
    so.add_argument("--kick", choices=list(KICKS),
                    help="joint: its kicks, double bridges cut anywhere (global, the default) or, every other one at"
                    " random: one within 24 consecutive positions (mixed); that one repaired inside its window, the"
                    " rest of the plan kept (window); one face's run of goals moved whole (cluster)")  # fmt: skip
    so.add_argument("--workers", type=integer(1, 256),
                    help="joint: kicks worked at a time, each in its own process but one (default 1: the sequential"
                    " search); with more, rounds of kicks from the same incumbent, reproducible for the same"
                    " number")  # fmt: skip
    so.add_argument("--tour-trials", type=integer(1, 10**6),
                    help="joint: LKH's MAX_TRIALS in each configuration tour (default: LKH's, the tour's node count)")
    so.add_argument("--run-moves", type=integer(0, 10**6),
                    help="joint: run moves (one face's run of goals moved whole, or reversed) placed by DM per round"
                    " of a descent of every new best plan (default 0: none; R runs have at most R (2R - 1))")
    so.add_argument("--start-order", metavar="FILE",
                    help="joint: a warm start, the goal order of FILE: a solution JSON of this instance (as solve"
                    " and evaluate write) or a JSON list of its goal ids; searched first, and the result is never"
                    " above its T (with --start-method none --no-matrix-start the whole time goes to it)")  # fmt: skip
    so.add_argument("--start-method", choices=[*METHODS, "none"],
                    help="joint and gtsp_lkh: the Table II pipeline whose result is a start (default dm), or none")
    so.add_argument("--start-time-limit", type=real(0.0, MAX_TIME_LIMIT, low_open=True),
                    help="joint and gtsp_lkh: time limit of the starting pipeline in s (default half of --time-limit;"
                    " gtsp_lkh: a quarter)")  # fmt: skip
    so.add_argument("--start-max-orders", type=integer(1, 10**9),
                    help="joint: order limit of the starting pipeline (default: until it converges or its time"
                    " limit; 1: one order, the rest of the time to the local search)")  # fmt: skip
    so.add_argument("--no-matrix-start", action="store_true",
                    help="joint: no start from LKH's tour on the cheapest-move matrix")
    so.add_argument("--collision", choices=["certified", "sampled"],
                    help="what a collision-free move is: certified (every configuration of the move; the default)"
                    " or sampled (every 1 degree, the paper's setting; Table II methods, joint and exact)")  # fmt: skip
    so.add_argument("--margin", type=real(0.0, MAX_MARGIN),
                    help="certified: clearance (m) every arm link but the tool keeps")
    so.add_argument("--time-model", choices=list(TIME_MODELS), default="velocity",
                    help="move time to minimise: velocity (eq. 3, the paper's; default) or trapezoid "
                         "(the cell's joint accelerations too)")  # fmt: skip
    so.add_argument("--tsp", choices=TSP_BACKENDS,
                    help="the solver of every TSP step: lkh (LKH-3 through elkai; free for non-commercial research"
                    " use only; the default) or ortools (OR-Tools routing, Apache-2.0: LKH-free, elkai is not"
                    " imported; gtsp is ortools always)")  # fmt: skip
    so.add_argument("--tilt-step", type=real(0.0, 2 * math.pi, low_open=True),
                    help="tilt-rotate cells: step (rad) of the tilt grid of the candidates (default 0.5236, 30 deg)")
    so.add_argument("--tilt-range", type=real(-math.pi, math.pi), nargs=2, metavar=("LOW", "HIGH"),
                    help="tilt-rotate cells: tilts (rad) of the candidates, within the tilt axis' limits (default"
                    " -0.5236 0.5236, +-30 deg)")  # fmt: skip
    so.add_argument("--quiet", action="store_true", help="no per-order progress lines")
    so.add_argument("--no-bound", action="store_true", help="do not compute the lower bound and gap (stats)")
    so.add_argument("--out", required=True, help="solution JSON file to write")
    so.set_defaults(func=_cmd_solve)

    b = sub.add_parser("bound", help="a lower bound on the working time T of any plan of the instance")
    b.add_argument("instance", help="instance JSON file or paper object name (obj1..obj6)")
    b.add_argument("--out", help="also write the bound as JSON")
    b.add_argument("--time-model", choices=list(TIME_MODELS), default="velocity",
                   help="move time of the bound: velocity (eq. 3; default) or trapezoid")  # fmt: skip
    b.add_argument("--kind", choices=list(BOUND_KINDS), default="free",
                   help="free (Held-Karp on the cheapest collision-free move between two goals, refined lazily;"
                   " the default) or cheapest (on the cheapest move, collisions ignored: instant, weak)")  # fmt: skip
    b.add_argument("--max-moves", type=integer(1, 10**10), default=FREE_MOVE_BUDGET,
                   help=f"free: budget of moves examined (deterministic; default {FREE_MOVE_BUDGET:,}); Ctrl-C"
                   " also stops it, keeping the bound reached")  # fmt: skip
    b.add_argument("--collision", choices=["certified", "sampled"], default="certified",
                   help="free: what a collision-free move is (as solve's; default certified)")
    b.add_argument("--margin", type=real(0.0, MAX_MARGIN), help="free, certified: clearance (m), as solve's")
    b.add_argument("--tilt-step", type=real(0.0, 2 * math.pi, low_open=True),
                   help="tilt-rotate cells: the tilt grid step (rad), as solve's")
    b.add_argument("--tilt-range", type=real(-math.pi, math.pi), nargs=2, metavar=("LOW", "HIGH"),
                   help="tilt-rotate cells: the tilts (rad) of the grid, as solve's")
    b.set_defaults(func=_cmd_bound)

    v = sub.add_parser("verify", help="check a solution independently (python-fcl collisions, FK, limits, T)")
    v.add_argument("instance", help="instance JSON file or paper object name (obj1..obj6)")
    v.add_argument("solution", help="solution JSON file")
    v.add_argument("--no-collision", action="store_true", help="skip the collision check (fast)")
    v.add_argument("--collision", choices=["certified", "sampled"], default="certified",
                   help="certified (every configuration of each move, python-fcl distances; the default) or"
                   " sampled (python-fcl at 1-degree samples, the paper's definition)")  # fmt: skip
    v.add_argument("--margin", type=real(0.0, MAX_MARGIN),
                   help="certified: clearance (m) every arm link but the tool must keep")
    v.add_argument("--json", action="store_true", help="print the verdict as JSON, with every move's clearance (m)")
    v.set_defaults(func=_cmd_verify)

    t = sub.add_parser("trajectory", help="the solution's time-parameterised path as CSV (positions, velocities)")
    t.add_argument("instance", help="instance JSON file or paper object name (obj1..obj6)")
    t.add_argument("solution", help="solution JSON file")
    t.add_argument("--period", type=real(0.0, 10.0, low_open=True), default=0.004,
                   help="control period in seconds (default 0.004)")  # fmt: skip
    t.add_argument("--no-collision", action="store_true", help="skip the collision part of the solution's check")
    t.add_argument("--out", required=True, help="CSV file to write")
    t.set_defaults(func=_cmd_trajectory)

    a = sub.add_parser("animate", help="draw the whole cycle of a solution as a GIF (arm and table moving)")
    a.add_argument("instance", help="instance JSON file or paper object name (obj1..obj6)")
    a.add_argument("solution", help="solution JSON file")
    a.add_argument("--out", required=True, help="GIF file to write")
    a.add_argument("--fps", type=integer(1, 100), default=20, help="frames per second of the GIF (default 20)")
    a.add_argument("--step", type=real(0.001, 10.0), default=0.05,
                   help="working time between frames in s (default 0.05)")
    a.set_defaults(func=_cmd_animate)

