"""The ``armtable`` command line: one parser, built from four groups of subcommands.

- :mod:`armtable.cli.plan` - ``generate``, ``urdf``, ``info``, ``solve``, ``bound``,
  ``verify``, ``animate`` (the planners);
- :mod:`armtable.cli.learn` - ``train``, ``evaluate``, ``convert-checkpoint`` (the agents);
- :mod:`armtable.cli.experiments` - ``experiments run``, ``experiments report``;
- :mod:`armtable.cli.placement` - ``place-base`` (the arm base pose that minimises T).

Each subcommand is a thin wrapper over a library function; heavy imports happen inside the
handler that needs them. Bad input prints one line ``armtable: error: <file>: <field>: <reason>``
and exits 2; no traceback.

An ``INSTANCE`` argument is a path to an instance JSON file or the name of a built-in paper
object (``obj1`` .. ``obj6``), generated on the fly from its fixed seed.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from typing import NoReturn

from armtable.planners.fileio import InputError

__all__ = ["build_parser", "main"]


class _Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors: ``armtable: error: <command line>: --flag: reason``."""

    def error(self, message: str) -> NoReturn:
        message = message.removeprefix("argument ").replace("\n", " ")
        self.exit(2, f"armtable: error: <command line>: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``armtable`` command."""
    from armtable import __version__
    from armtable.cli import experiments, learn, placement, plan

    parser = _Parser(prog="armtable", description=__doc__.split("\n")[0])
    parser.add_argument("--version", action="version", version=f"armtable {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    plan.register(sub)
    learn.register(sub)
    experiments.register(sub)
    placement.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code.

    0 ok; 1 ``verify`` found the solution invalid; 2 bad input (also a file that cannot be
    read or written); 3 ``solve`` found no collision-free path; 70 an internal error (a bug:
    one line, and the traceback with ``ARMTABLE_DEBUG=1``); 130 interrupted outside the solver
    (the solver itself keeps its best).
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help (0), or a usage error (2, one line)
        return e.code if isinstance(e.code, int) else 2
    try:
        return args.func(args)
    except InputError as e:
        print(f"armtable: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # a file that cannot be read or written
        if isinstance(e, BrokenPipeError):  # output piped into `head` and the like
            sys.stderr.close()
            return 0
        where = e.filename if e.filename is not None else "<file>"
        print(f"armtable: error: {where}: {e.strerror or e}".replace("\n", " "), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("armtable: interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # a bug: say so in one line; the traceback on request
        if os.environ.get("ARMTABLE_DEBUG"):
            raise
        message = f"{type(e).__name__}: {e}".replace("\n", " ")[:300]
        print(f"armtable: internal error: {message} (a bug: please report it; ARMTABLE_DEBUG=1 shows the traceback)",
              file=sys.stderr)  # fmt: skip
        return 70
