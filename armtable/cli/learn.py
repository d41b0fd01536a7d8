"""``armtable train``, ``armtable evaluate`` and ``armtable convert-checkpoint``: thin wrappers over
:mod:`armtable.agents.reinforce`, :mod:`armtable.agents.ppo`, :mod:`armtable.agents.policy_file` and
:func:`armtable.agents.evaluate.evaluate`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from armtable.cli.args import MAX_GOALS, MAX_SEED, integer
from armtable.planners.fileio import InputError, check_output_dir, check_output_file
from armtable.planners.ordering.tsp import TSP_BACKENDS

__all__ = ["register"]


def _setting(source: str, key: str, value: Any, default: Any) -> Any:
    """``value`` of a ``--config`` setting, checked against the type of its default."""
    import dataclasses

    if dataclasses.is_dataclass(default):
        if not isinstance(value, dict):
            raise InputError(source, key, f"expected an object of settings, got {value!r}")
        return type(default)(**_settings(source, value, default, prefix=f"{key}."))
    if isinstance(default, tuple) and not default:  # a list of paths
        if not (isinstance(value, list) and all(isinstance(v, str) and v for v in value)):
            raise InputError(source, key, f"expected a list of file or folder paths, got {value!r}")
        return tuple(value)
    if isinstance(default, tuple):
        if not (isinstance(value, list) and len(value) == len(default) and all(type(v) is int for v in value)):
            raise InputError(source, key, f"expected a list of {len(default)} integers, got {value!r}")
        return tuple(value)
    if isinstance(default, float):
        if type(value) not in (int, float):
            raise InputError(source, key, f"expected a number, got {value!r}")
        return float(value)
    if type(value) is not type(default):
        raise InputError(source, key, f"expected {type(default).__name__}, got {value!r}")
    return value


def _settings(source: str, data: dict[str, Any], defaults: Any, prefix: str = "") -> dict[str, Any]:
    """The settings of a ``--config`` object, each a field of the dataclass instance ``defaults``."""
    import dataclasses

    known = [f.name for f in dataclasses.fields(defaults)]
    out = {}
    for key, value in data.items():
        if key not in known:
            raise InputError(source, prefix + key, f"unknown setting; known: {', '.join(known)}")
        out[key] = _setting(source, prefix + key, value, getattr(defaults, key))
    return out


def _train_config(args: argparse.Namespace) -> Any:
    """The ``PPOConfig`` or ``ReinforceConfig`` of ``train``: defaults, then ``--config``, then the flags."""
    if args.algo == "reinforce":
        from armtable.agents.reinforce import ReinforceConfig as Config
    else:
        from armtable.agents.ppo import PPOConfig as Config
    data: dict[str, Any] = {}
    if args.config is not None:
        from armtable.planners.fileio import read_json

        raw = read_json(args.config)
        if not isinstance(raw, dict):
            raise InputError(args.config, "settings", "expected a JSON object (the keys of a run's config.json)")
        raw = dict(raw)
        algo = raw.pop("algo", args.algo)
        if algo != args.algo:
            raise InputError(args.config, "algo", f"is {algo!r}, but the command line says --algo {args.algo}")
        data = _settings(args.config, raw, Config())
    flags = {"timesteps": args.timesteps, "seed": args.seed, "n_goals": tuple(args.n_goals) if args.n_goals else None}
    if args.algo == "ppo":
        flags["env"] = args.env
    data.update({k: v for k, v in flags.items() if v is not None})
    if args.algo == "reinforce" and data.get("env", args.env or "goal_ordering") != "goal_ordering":
        reason = "reinforce trains the pointer model, which orders goals: use --env goal_ordering"
        raise InputError("<command line>", "--algo", reason)
    try:
        return Config(**data)
    except ValueError as exc:
        key = str(exc).split(" ", 1)[0]
        from_flag = key in flags and flags[key] is not None
        source = "<command line>" if from_flag or args.config is None else args.config
        field = f"--{key.replace('_', '-')}" if from_flag else key
        raise InputError(source, field, str(exc).removeprefix(f"{key} ")) from None


def _cmd_train(args: argparse.Namespace) -> int:
    where = "<command line>"
    if args.n_goals and args.n_goals[0] > args.n_goals[1]:
        raise InputError(where, "--n-goals", f"LOW must be <= HIGH, got {args.n_goals[0]} {args.n_goals[1]}")
    if args.resume is not None:
        resume = Path(args.resume)
        if resume.is_dir():
            raise InputError(resume, "--resume", "is a directory; give a checkpoint file of the run (checkpoints/...)")
        if not resume.is_file():
            raise InputError(resume, "--resume", "no such checkpoint file")
        expected = {"reinforce": ".pt", "ppo": ".zip"}[args.algo]
        if resume.suffix != expected:
            raise InputError(resume, "--resume", f"--algo {args.algo} resumes from a {expected} checkpoint")
    config = _train_config(args)
    check_output_dir(args.out, "--out")
    if args.algo == "reinforce":
        from armtable.agents.reinforce import train_reinforce

        summary = train_reinforce(config, args.out, resume=args.resume, progress=not args.quiet,
                                  trust_checkpoint=args.trust_checkpoint)  # fmt: skip
    else:
        from armtable.agents.ppo import train_ppo

        summary = train_ppo(config, args.out, resume=args.resume, progress=not args.quiet)
    print(f"trained {summary['timesteps']} steps in {summary['wall_s']:.0f} s -> {summary['policy']}", file=sys.stderr)
    return 130 if summary["interrupted"] else 0


def _planners(specs: list[str], trust_checkpoint: bool = False, select: str | None = None,
              tsp: str | None = None) -> list:  # fmt: skip
    """The planners of ``specs``; ``select`` sets the pointer agents' choice among samples, ``tsp``
    the TSP backend of the baselines that solve a TSP (others keep theirs)."""
    from armtable.agents.policies import PointerAgent, resolve_planner

    out = []
    for spec in specs:
        try:
            planner = resolve_planner(spec, trust_checkpoint=trust_checkpoint)
            if select is not None and isinstance(planner, PointerAgent):
                planner.select = select
            if tsp is not None and hasattr(planner, "tsp"):
                planner.tsp = tsp
            out.append(planner)
        except InputError:  # a damaged or foreign checkpoint file: it names the file and the field
            raise
        except ValueError as exc:
            raise InputError(spec, "agent", str(exc).removeprefix(f"{spec}: ")) from None
    return out


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from armtable.agents.evaluate import evaluate
    from armtable.planners.methods.paper import METHODS
    from armtable.planners.problem.generator import resolve_instances

    bad = [p for p in args.placement if p not in METHODS]
    if bad:
        raise InputError("<command line>", "--placement", f"unknown method {bad[0]!r}; known: {list(METHODS)}")
    check_output_file(args.out, "--out")
    if args.tsp is not None:
        from armtable.planners.ordering.tsp import require_tsp

        try:
            require_tsp(args.tsp)
        except ImportError as exc:
            raise InputError("<command line>", "--tsp", str(exc)) from None
    planners = _planners(args.agents, args.trust_checkpoint, args.select, args.tsp)
    instances = resolve_instances(args.instances, "--instances")
    rows = evaluate(planners, instances, args.out, placements=args.placement, decodes=args.decode,
                    samples=args.samples, seed=args.seed, improve=args.improve, check_collisions=not args.no_collision,
                    bound=not args.no_bound)  # fmt: skip
    bad_rows = [r for r in rows if not r.verified]
    print(f"{len(rows)} results ({len(bad_rows)} not verified) -> {args.out}", file=sys.stderr)
    return 1 if bad_rows else 0


def _cmd_convert(args: argparse.Namespace) -> int:
    """Rewrite a pointer ``.pt`` in the current format, or write the policy file beside a MaskablePPO zip."""
    path = Path(args.checkpoint)
    if path.is_dir():
        raise InputError(path, "checkpoint", "is a directory; give a .pt or .zip checkpoint file")
    if not path.is_file():
        raise InputError(path, "checkpoint", "no such checkpoint file")
    if path.suffix == ".pt" and not path.name.endswith(".policy.pt"):
        from armtable.agents.reinforce import convert_checkpoint

        out = convert_checkpoint(path, check_output_file(args.out, "--out") if args.out else None)
    elif path.suffix == ".zip":
        if args.out:
            raise InputError("<command line>", "--out", "a zip's policy file is always written beside it")
        from armtable.agents.policy_file import policy_path, save_policy_file
        from armtable.agents.ppo import load_model

        check_output_file(policy_path(path), "policy file")
        out = save_policy_file(load_model(path), path)
    else:
        raise InputError(path, "checkpoint", "expected a .pt of --algo reinforce or a .zip of --algo ppo")
    print(f"converted {path} -> {out}", file=sys.stderr)
    return 0


#: What ``--trust-checkpoint`` means, for the help texts.
_TRUST_HELP = ("unpickle checkpoints that cannot be read weights-only: a MaskablePPO .zip without its .policy.pt"
               " beside it, or a pointer .pt of an old format. Unpickling runs code from the file: only for files"
               " of your own")  # fmt: skip


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``train``, ``evaluate`` and ``convert-checkpoint`` to ``subparsers`` (each leaf sets ``func``)."""
    from armtable.planners.methods.paper import METHODS  # already imported by plan's register (its --method help)

    t = subparsers.add_parser("train", help="train an agent: MaskablePPO on an env, or the pointer model by REINFORCE")
    t.add_argument("--env", choices=["goal_ordering", "table_angle"], help="the env (default goal_ordering)")
    t.add_argument("--algo", choices=["ppo", "reinforce"], default="ppo",
                   help="ppo: sb3-contrib MaskablePPO; reinforce: the attention/pointer model (goal_ordering only)")
    t.add_argument("--timesteps", type=integer(1, 10**10), required=True,
                   help="training budget: env steps (ppo) or decoded goals (reinforce)")
    t.add_argument("--seed", type=integer(0, MAX_SEED), help="seed of the run (default 0)")
    t.add_argument("--n-goals", type=integer(1, MAX_GOALS), nargs=2, metavar=("LOW", "HIGH"),
                   help="N range of the training objects (default: ppo 10 75, reinforce 10 50)")
    t.add_argument("--config", metavar="FILE",
                   help="JSON object of the algorithm's settings: the keys of a run's config.json (PPOConfig or"
                   " ReinforceConfig fields, e.g. pool_size, checkpoint_freq, epoch_batches); --timesteps, --seed,"
                   " --n-goals and --env override it. Resuming needs the settings the checkpoint was made with")
    t.add_argument("--resume", help="checkpoint to continue from (a .pt or .zip of the run's checkpoints). A .zip is"
                   " loaded whole by MaskablePPO.load, which unpickles it (runs code from the file): resume only your"
                   " own runs; a .pt is read weights-only (see --trust-checkpoint)")
    t.add_argument("--trust-checkpoint", action="store_true", help=_TRUST_HELP.replace("a MaskablePPO .zip without"
                   " its .policy.pt beside it, or ", "") + " (--resume of a .pt)")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.add_argument("--out", required=True, help="run directory (config, checkpoints, TensorBoard logs, best policy)")
    t.set_defaults(func=_cmd_train)

    e = subparsers.add_parser("evaluate", help="run agents and baselines on instances; verified solutions + CSV")
    e.add_argument("agents", nargs="+", help="run directories or checkpoint files of `armtable train`, or baselines:"
                   " nearest_neighbour, clustered_lkh, matrix_lkh, greedy_move")
    e.add_argument("--instances", nargs="+", required=True,
                   help="instance JSON files, folders of them, or paper object names (obj1..obj6)")
    e.add_argument("--decode", nargs="+", choices=["greedy", "sample"], default=["greedy"],
                   help="agents' decoding: greedy, and/or the best of --samples samples")
    e.add_argument("--samples", type=integer(1, 10_000), default=16,
                   help="samples per instance for --decode sample (default 16)")
    e.add_argument("--select", choices=["matrix", *METHODS],
                   help="how the pointer's --decode sample picks its order: the T of this method's placement of"
                   " each sample (default gm) or matrix (its tour on the cheapest-move matrix)")
    e.add_argument("--placement", nargs="+", default=["gm"],
                   help="planner methods that place an agent's order (default gm; e.g. gm dm rs_dm1); an agent that"
                   " places the goals itself has a row of its own path (placement agent), and greedy_move's order"
                   " is placed by these too")
    e.add_argument("--improve", choices=["2opt"], help="local search on each order before placement: 2-opt on the"
                   " cheapest-move matrix (not for agents that place the goals themselves)")
    e.add_argument("--seed", type=integer(0, MAX_SEED), default=0, help="seed of the sampled decoding and of LKH")
    e.add_argument("--tsp", choices=TSP_BACKENDS,
                   help="the TSP solver of the baselines clustered_lkh and matrix_lkh: lkh (default) or ortools"
                   " (OR-Tools routing, LKH-free; agents and placements solve no TSP)")  # fmt: skip
    e.add_argument("--no-collision", action="store_true", help="verify without the (slow) python-fcl collision check")
    e.add_argument("--no-bound", action="store_true", help="do not compute each instance's lower bound and gaps")
    e.add_argument("--trust-checkpoint", action="store_true", help=_TRUST_HELP + ". Checkpoints are otherwise read"
                   " weights-only: a .pt with torch.load(weights_only=True), an X.zip through X.policy.pt beside it")
    e.add_argument("--out", required=True, help="CSV file to write; solutions go to solutions/ beside it")
    e.set_defaults(func=_cmd_evaluate)

    c = subparsers.add_parser("convert-checkpoint", help="make a checkpoint of your own loadable weights-only: rewrite"
                              " a pointer .pt in the current format, or write X.policy.pt beside a MaskablePPO X.zip")
    c.add_argument("checkpoint", help="a .pt of --algo reinforce or a .zip of --algo ppo. It is unpickled (runs code"
                   " from the file): only for files of your own")
    c.add_argument("--out", help="where to write the converted .pt (default: in place); a zip's X.policy.pt is"
                   " always written beside it")
    c.set_defaults(func=_cmd_convert)
