"""Every planning method behind one call: the paper's Table II, ``joint`` and the peers.

The command line (``armtable solve``) and the experiments runner both go through
:func:`make_options` and :func:`solve`, so a method is named, configured and run the same way
everywhere:

- ``gm``, ``dm``, ``rs_gm1``, ``rs_dm1``, ``rs_gm2``, ``rs_dm2`` (:mod:`planners.solver`),
  options :class:`~planners.solver.SolverOptions`;
- ``joint`` (:mod:`planners.joint`), options :class:`~planners.joint.JointOptions`;
- ``robotsp`` (:mod:`planners.peers`), options :class:`RobotspOptions`;
- ``gtsp`` (:mod:`planners.gtsp`), options :class:`GtspOptions`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from planners.instance import Instance
from planners.joint import JointOptimizer, JointOptions
from planners.solver import METHODS, Solution, Solver, SolverOptions

__all__ = ["ALL_METHODS", "GtspOptions", "RobotspOptions", "make_options", "method_fields", "solve"]


@dataclass(frozen=True)
class RobotspOptions:
    """Options of the ``robotsp`` peer: the seed of its LKH tour."""

    seed: int = 0


@dataclass(frozen=True)
class GtspOptions:
    """Options of the ``gtsp`` peer, the keywords of :func:`planners.gtsp.solve_gtsp`.

    time_limit : seconds of OR-Tools routing search (its guided local search never stops by itself).
    angle_step_deg : table-angle grid of the GTSP, a multiple of the fine 5 degrees.
    one_branch : one IK branch per table angle in the GTSP.
    solution_limit : stop the routing search after this many solutions (None: no limit).
    collisions : ``"penalty"`` or ``"remove"``, the encoding of colliding moves.
    """

    time_limit: float = 30.0
    angle_step_deg: float = 30.0
    one_branch: bool = True
    seed: int = 0
    solution_limit: int | None = None
    collisions: str = "penalty"


_OPTIONS: dict[str, type] = {
    **{m: SolverOptions for m in METHODS},
    "joint": JointOptions,
    "robotsp": RobotspOptions,
    "gtsp": GtspOptions,
}

#: Every method name, Table II's first.
ALL_METHODS: tuple[str, ...] = tuple(_OPTIONS)


def _check_method(method: str) -> None:
    if method not in _OPTIONS:
        raise ValueError(f"unknown method {method!r}; known: {', '.join(ALL_METHODS)}")


def method_fields(method: str) -> dict[str, dataclasses.Field]:
    """The option fields a user may set for ``method``: all but ``method`` and ``seed``."""
    _check_method(method)
    return {f.name: f for f in dataclasses.fields(_OPTIONS[method]) if f.name not in ("method", "seed")}


def make_options(method: str, **fields: Any) -> Any:
    """The options object of ``method`` with ``fields`` set; ValueError on a bad method or field."""
    _check_method(method)
    cls = _OPTIONS[method]
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(fields) - known)
    if unknown:
        raise ValueError(f"{method} has no option {unknown[0]!r}; known: {', '.join(sorted(known - {'method'}))}")
    return cls(method=method, **fields) if cls is SolverOptions else cls(**fields)


def solve(
    instance: Instance, method: str, options: Any = None, progress: Callable[[str], None] | None = None
) -> Solution:
    """Plan ``instance`` with ``method`` (options from :func:`make_options`; None: defaults)."""
    options = make_options(method) if options is None else options
    if not isinstance(options, _OPTIONS[method]):
        raise TypeError(f"{method} takes {_OPTIONS[method].__name__}, got {type(options).__name__}")
    if method == "joint":
        return JointOptimizer(instance, options).solve(progress)
    if method == "robotsp":
        from planners.peers import solve_robotsp

        return solve_robotsp(instance, seed=options.seed)
    if method == "gtsp":
        from planners.gtsp import solve_gtsp

        return solve_gtsp(instance, **dataclasses.asdict(options))
    return Solver(instance, options).solve(progress=progress)
