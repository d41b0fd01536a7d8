"""``armtable train`` and ``armtable evaluate``: thin wrappers over :mod:`armtable.agents.reinforce`,
:mod:`armtable.agents.ppo` and :func:`armtable.agents.evaluate.evaluate`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from armtable.cli.args import MAX_GOALS, MAX_SEED, integer
from armtable.planners.fileio import InputError, check_output_dir, check_output_file

__all__ = ["register"]


def _cmd_train(args: argparse.Namespace) -> int:
    where = "<command line>"
    if args.resume is not None and not Path(args.resume).is_file():
        raise InputError(args.resume, "--resume", "no such checkpoint file")
    if args.n_goals and args.n_goals[0] > args.n_goals[1]:
        raise InputError(where, "--n-goals", f"LOW must be <= HIGH, got {args.n_goals[0]} {args.n_goals[1]}")
    check_output_dir(args.out, "--out")
    extra = {"n_goals": tuple(args.n_goals)} if args.n_goals else {}
    try:
        if args.algo == "reinforce":
            if args.env != "goal_ordering":
                reason = "reinforce trains the pointer model, which orders goals: use --env goal_ordering"
                raise InputError(where, "--algo", reason)
            from armtable.agents.reinforce import ReinforceConfig, train_reinforce

            config = ReinforceConfig(timesteps=args.timesteps, seed=args.seed, **extra)
            summary = train_reinforce(config, args.out, resume=args.resume, progress=not args.quiet)
        else:
            from armtable.agents.ppo import PPOConfig, train_ppo

            config = PPOConfig(env=args.env, timesteps=args.timesteps, seed=args.seed, **extra)
            summary = train_ppo(config, args.out, resume=args.resume, progress=not args.quiet)
    except ValueError as exc:
        raise InputError(where, "--n-goals" if "n_goals" in str(exc) else "arguments", str(exc)) from None
    print(f"trained {summary['timesteps']} steps in {summary['wall_s']:.0f} s -> {summary['policy']}", file=sys.stderr)
    return 130 if summary["interrupted"] else 0


def _instances(specs: list[str]) -> list:
    from armtable.planners.problem.generator import resolve_instance

    paths: list[str] = []
    for spec in specs:
        p = Path(spec)
        if p.is_dir():
            found = sorted(str(f) for f in p.glob("*.json"))
            if not found:
                raise InputError(p, "--instances", "folder holds no .json instance files")
            paths += found
        else:
            paths.append(spec)
    return [resolve_instance(p) for p in paths]


def _planners(specs: list[str]) -> list:
    from armtable.agents.policies import resolve_planner

    out = []
    for spec in specs:
        try:
            out.append(resolve_planner(spec))
        except ValueError as exc:
            raise InputError(spec, "agent", str(exc).removeprefix(f"{spec}: ")) from None
    return out


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from armtable.agents.evaluate import evaluate
    from armtable.planners.methods.paper import METHODS

    bad = [p for p in args.placement if p not in METHODS]
    if bad:
        raise InputError("<command line>", "--placement", f"unknown method {bad[0]!r}; known: {list(METHODS)}")
    check_output_file(args.out, "--out")
    planners = _planners(args.agents)
    instances = _instances(args.instances)
    rows = evaluate(planners, instances, args.out, placements=args.placement, decodes=args.decode,
                    samples=args.samples, seed=args.seed, improve=args.improve, check_collisions=not args.no_collision,
                    bound=not args.no_bound)  # fmt: skip
    bad_rows = [r for r in rows if not r.verified]
    print(f"{len(rows)} results ({len(bad_rows)} not verified) -> {args.out}", file=sys.stderr)
    return 1 if bad_rows else 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``train`` and ``evaluate`` to ``subparsers`` (each leaf sets ``func``)."""
    t = subparsers.add_parser("train", help="train an agent: MaskablePPO on an env, or the pointer model by REINFORCE")
    t.add_argument("--env", choices=["goal_ordering", "table_angle"], default="goal_ordering")
    t.add_argument("--algo", choices=["ppo", "reinforce"], default="ppo",
                   help="ppo: sb3-contrib MaskablePPO; reinforce: the attention/pointer model (goal_ordering only)")
    t.add_argument("--timesteps", type=integer(1, 10**10), required=True,
                   help="training budget: env steps (ppo) or decoded goals (reinforce)")
    t.add_argument("--seed", type=integer(0, MAX_SEED), default=0)
    t.add_argument("--n-goals", type=integer(1, MAX_GOALS), nargs=2, metavar=("LOW", "HIGH"),
                   help="N range of the training objects (default: ppo 10 25, reinforce 10 50)")
    t.add_argument("--resume", help="checkpoint to continue from (a .pt or .zip of the run's checkpoints)")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.add_argument("--out", required=True, help="run directory (config, checkpoints, TensorBoard logs, best policy)")
    t.set_defaults(func=_cmd_train)

    e = subparsers.add_parser("evaluate", help="run agents and baselines on instances; verified solutions + CSV")
    e.add_argument("agents", nargs="+", help="run directories or checkpoint files of `armtable train`, or baselines:"
                   " nearest_neighbour, clustered_lkh, matrix_lkh")
    e.add_argument("--instances", nargs="+", required=True,
                   help="instance JSON files, folders of them, or paper object names (obj1..obj6)")
    e.add_argument("--decode", nargs="+", choices=["greedy", "sample"], default=["greedy"],
                   help="agents' decoding: greedy, and/or the best of --samples samples")
    e.add_argument("--samples", type=integer(1, 10_000), default=16,
                   help="samples per instance for --decode sample (default 16)")
    e.add_argument("--placement", nargs="+", default=["gm"],
                   help="planner methods that place an agent's order (default gm; e.g. gm dm rs_dm1)")
    e.add_argument("--improve", choices=["2opt"], help="local search on each order before placement: 2-opt on the"
                   " cheapest-move matrix (not for agents that place the goals themselves)")
    e.add_argument("--seed", type=integer(0, MAX_SEED), default=0, help="seed of the sampled decoding and of LKH")
    e.add_argument("--no-collision", action="store_true", help="verify without the (slow) python-fcl collision check")
    e.add_argument("--no-bound", action="store_true", help="do not compute each instance's lower bound and gaps")
    e.add_argument("--out", required=True, help="CSV file to write; solutions go to solutions/ beside it")
    e.set_defaults(func=_cmd_evaluate)
