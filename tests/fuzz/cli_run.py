"""Run ``armtable`` in-process and check the command-line contract on its result.

The contract (:func:`armtable.cli.main`): exit 0 ok, 1 ``verify`` found the solution invalid,
2 bad input, 3 ``solve`` found no collision-free path; bad input ends stderr with one line
``armtable: error: <file>: <field>: <reason>`` (``<command line>`` for a flag); never a traceback.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Sequence
from dataclasses import dataclass

from armtable.cli import main

__all__ = ["CliResult", "run_cli"]


@dataclass
class CliResult:
    """Exit code, stdout and stderr of one in-process ``armtable`` call."""

    code: int
    out: str
    err: str

    def check(self, allowed: Sequence[int], *, source: str | None = None) -> None:
        """Assert the contract: ``code`` in ``allowed``, no traceback, a one-line error on code 2.

        ``source``: the file whose damage caused the error, when the error must name it.
        """
        assert self.code in allowed, f"exit {self.code} not in {list(allowed)}; stderr:\n{self.err}"
        assert "Traceback" not in self.err, self.err
        if self.code == 2:
            lines = self.err.strip().splitlines()
            assert lines, "exit 2 without a message"
            last = lines[-1]
            assert last.startswith("armtable: error: "), f"not an error line: {last!r}"
            assert not self.err.startswith("usage:"), "argparse's usage dump instead of one line"
            if source is not None:
                assert last.startswith(f"armtable: error: {source}"), f"error does not name {source}: {last!r}"


def run_cli(argv: Sequence[str]) -> CliResult:
    """``armtable.cli.main(argv)`` with stdout and stderr captured."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return CliResult(code, out.getvalue(), err.getvalue())
