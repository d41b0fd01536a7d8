"""Typed, range-checked argument converters for the ``armtable`` parsers.

A number outside its range is an argparse error (``armtable CMD: error: argument --x: ...``,
exit 2) before any work starts, so a value like ``--step-deg 1e-9`` or ``--goals 10**9``
never sizes an array.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from armtable.planners.problem.generator import MAX_GOALS, MAX_SEED

__all__ = ["MAX_GOALS", "MAX_SEED", "MAX_TIME_LIMIT", "integer", "real"]
#: Largest calculation-time limit (s): about 30 years; above that, no limit is meant, and the
#: value must still be a finite number in the JSON settings.
MAX_TIME_LIMIT = 1e9


def integer(low: int, high: int) -> Callable[[str], int]:
    """An argparse ``type``: an integer in ``[low, high]``."""

    def convert(text: str) -> int:
        if len(text) > 30:
            raise argparse.ArgumentTypeError(f"expected an integer in [{low}, {high}], got {text[:20]}...")
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be in [{low}, {high}], got {value}")
        return value

    convert.__name__ = "integer"  # argparse names the type in its messages
    return convert


def real(low: float, high: float, *, low_open: bool = False) -> Callable[[str], float]:
    """An argparse ``type``: a finite number in ``[low, high]`` (``(low, high]`` if ``low_open``)."""
    bracket = "(" if low_open else "["

    def convert(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text[:30]!r}") from None
        if not math.isfinite(value) or value > high or value < low or (low_open and value == low):
            raise argparse.ArgumentTypeError(f"must be a number in {bracket}{low:g}, {high:g}], got {text[:30]}")
        return value

    convert.__name__ = "number"
    return convert
