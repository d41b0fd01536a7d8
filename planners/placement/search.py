"""The optimiser of base placement: scipy's differential evolution over a box, batch by batch.

Every generation's population is handed to one ``evaluate`` call (``(S, D)`` points in, ``(S,)``
objectives out), so the caller can evaluate a batch in parallel; the optimiser itself draws only
from a ``numpy`` Generator seeded by ``seed`` (same seed and same objectives, same points asked).
The search stops when ``budget`` points have been asked (the last batch is cut to fit), when
differential evolution converges, or when ``evaluate`` raises :class:`StopSearch` (a time
limit); a ``KeyboardInterrupt`` or an error of ``evaluate`` passes through to the caller, who
keeps what was evaluated.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["DEFAULT_POPSIZE", "SearchOutcome", "StopSearch", "search_box"]

#: Population per dimension (scipy's ``popsize``): 5 x 2 = 10 bases a generation for (x, y).
DEFAULT_POPSIZE = 5


class StopSearch(Exception):  # noqa: N818 - a signal, not an error
    """Raised by an ``evaluate`` callable (or the budget) to end the search; ``reason`` says why."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


@dataclass(frozen=True)
class SearchOutcome:
    """How the search ended: ``asked`` points in all, ``stop`` one of ``"budget"``, ``"converged"``,
    ``"maxiter"`` or the reason of a :class:`StopSearch`."""

    asked: int
    stop: str


class _Passthrough(Exception):  # noqa: N818
    """Carries an evaluator's TypeError or ValueError past scipy, which would turn it into a RuntimeError."""

    def __init__(self, error: Exception) -> None:
        super().__init__(str(error))
        self.error = error


def _never_called(x: np.ndarray) -> float:
    raise AssertionError("differential evolution evaluates through its map callable")


def search_box(
    bounds: Sequence[tuple[float, float]],
    evaluate: Callable[[np.ndarray], np.ndarray],
    *,
    budget: int,
    seed: int,
    popsize: int = DEFAULT_POPSIZE,
    x0: Sequence[float] | None = None,
    maxiter: int = 10_000,
) -> SearchOutcome:
    """Minimise over the box ``bounds`` (D pairs ``(low, high)``) with at most ``budget`` points.

    ``x0`` (inside the box) is the first point of the first population, evaluated first.
    ``popsize * D`` points a generation (at least 5); the first one is a Latin hypercube.
    """
    from scipy.optimize import differential_evolution

    if budget < 1:
        raise ValueError(f"budget must be >= 1, got {budget}")
    asked = 0

    def batch_map(func: Callable, points) -> list[float]:  # scipy's map-like ``workers``
        nonlocal asked
        points = np.asarray(list(points), dtype=float).reshape(-1, len(bounds))
        take = points[: budget - asked]
        if not len(take):
            raise StopSearch("budget")
        try:
            values = np.asarray(evaluate(take), dtype=float).reshape(-1)
        except (TypeError, ValueError) as e:
            raise _Passthrough(e) from e
        asked += len(take)
        if len(take) < len(points):
            raise StopSearch("budget")
        return values.tolist()

    try:
        result = differential_evolution(
            _never_called, list(bounds), popsize=max(popsize, -(-5 // len(bounds))), rng=np.random.default_rng(seed),
            x0=None if x0 is None else np.asarray(x0, dtype=float), polish=False, updating="deferred",
            workers=batch_map, maxiter=maxiter, init="latinhypercube",
        )  # fmt: skip
    except StopSearch as stop:
        return SearchOutcome(asked, stop.reason)
    except _Passthrough as p:
        raise p.error from None
    return SearchOutcome(asked, "converged" if result.success else "maxiter")
