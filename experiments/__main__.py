"""``python -m experiments run SUITE --out DIR`` / ``python -m experiments report DIR``.

The same subcommands as ``armtable experiments``, for use before (or without) the ``armtable``
command wiring them in; errors and exit codes as there (2: bad input, 130: interrupted).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from experiments.cli import register
from planners.fileio import InputError


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m experiments", description="experiment suites")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["experiments", *(sys.argv[1:] if argv is None else argv)])
    try:
        return args.func(args)
    except InputError as e:
        print(f"experiments: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("experiments: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())
