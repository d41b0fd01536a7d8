"""The ``armtable`` command line: one parser, built from three groups of subcommands.

- :mod:`armtable.cli.plan` - ``generate``, ``urdf``, ``info``, ``solve``, ``bound``,
  ``verify``, ``animate`` (the planners);
- :mod:`armtable.cli.learn` - ``train``, ``evaluate`` (the agents);
- :mod:`armtable.cli.experiments` - ``experiments run``, ``experiments report``.

Each subcommand is a thin wrapper over a library function; heavy imports happen inside the
handler that needs them. Bad input prints one line ``armtable: error: <file>: <field>: <reason>``
and exits 2; no traceback.

An ``INSTANCE`` argument is a path to an instance JSON file or the name of a built-in paper
object (``obj1`` .. ``obj6``), generated on the fly from its fixed seed.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from armtable.planners.fileio import InputError

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``armtable`` command."""
    from armtable.cli import experiments, learn, plan

    parser = argparse.ArgumentParser(prog="armtable", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    plan.register(sub)
    learn.register(sub)
    experiments.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code.

    0 ok; 1 ``verify`` found the solution invalid; 2 bad input; 3 ``solve`` found no
    collision-free path; 130 interrupted outside the solver (the solver itself keeps its best).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except InputError as e:
        print(f"armtable: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("armtable: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stderr.close()
        return 0
