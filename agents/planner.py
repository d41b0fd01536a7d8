"""The interface every agent and baseline shares: an instance in, a :class:`Plan` out (no torch)."""

from __future__ import annotations

import abc
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from armtable.planners.problem.instance import Instance

__all__ = ["DECODES", "Plan", "Planner", "check_decode"]

#: Decoding modes of the agents: the policy's most likely action, or the best of several samples.
DECODES = ("greedy", "sample")


@dataclass
class Plan:
    """An agent's answer: ``order`` (N goal indices); ``path`` ``(N + 2, 7)`` (rad) if it placed the goals too.

    A planner that places but returns no path found no collision-free cycle (``order``: the goals
    it reached; ``stats["failure"]``: why): every placement of it is infeasible.
    """

    order: list[int]
    path: np.ndarray | None = None
    stats: dict[str, Any] = field(default_factory=dict)


class Planner(abc.ABC):
    """Something that plans an instance (see the module docstring)."""

    #: Short name used in tables and file names.
    name: str = "planner"
    #: True if :meth:`plan` returns the path too: its own placement, ``"agent"`` (no planner method).
    places: bool = False
    #: For a planner that places: True if its order may also be placed by a planner method
    #: (``--placement``), each such placement one more result beside its own path.
    replaceable: bool = False
    #: The decodings that mean something for this planner (baselines are deterministic).
    decodes: tuple[str, ...] = ("greedy",)

    @abc.abstractmethod
    def plan(self, instance: Instance, *, decode: str = "greedy", samples: int = 16, seed: int = 0) -> Plan:
        """Plan ``instance``; ``decode`` in :data:`DECODES`, ``samples`` for ``"sample"``, ``seed`` for its draws."""

    def describe(self) -> dict[str, Any]:
        """What the results record about this planner."""
        return {"planner": self.name}


def check_decode(decode: str, samples: int) -> None:
    """ValueError unless ``decode`` is in :data:`DECODES` and ``samples`` >= 1."""
    if decode not in DECODES:
        raise ValueError(f"decode must be one of {DECODES}, got {decode!r}")
    if samples < 1:
        raise ValueError(f"samples must be >= 1, got {samples}")


