"""Where episodes' problems come from: instance generators and, for TableAngle-v0, goal orders.

A generator is called with the env's ``np_random`` and returns an :class:`Instance`; it draws
only from that generator, so ``reset(seed=...)`` fixes the instance. Building an instance is
slow-ish (IK reachability of every drawn goal, ~0.1-0.3 s for N = 10..25), so
:class:`RandomInstanceGenerator` can serve a fixed pool of instances, built lazily from its own
``pool_seed`` and cached: the pool's contents never depend on the env's random state, only the
choice of one does. Generators hold no other state and may be shared between envs.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence

import numpy as np

from armtable.planners.cell.model import Cell, default_cell
from armtable.planners.ordering import paper_first_order
from armtable.planners.problem.generator import random_instance
from armtable.planners.problem.instance import FACES, Instance

__all__ = ["ClusteredOrder", "FixedInstanceGenerator", "InstanceGenerator", "OrderFn", "RandomInstanceGenerator"]

_SEED_HIGH = 2**63 - 1


class InstanceGenerator(abc.ABC):
    """Makes the instance of an episode from the env's random generator.

    ``cell`` is the cell of its instances (the env's observation bounds and, for
    TableAngle-v0, its table-angle grid come from it) and ``max_goals`` the largest N it makes.
    """

    cell: Cell
    max_goals: int

    @abc.abstractmethod
    def __call__(self, rng: np.random.Generator) -> Instance:
        """An instance, drawing from ``rng`` only."""


class RandomInstanceGenerator(InstanceGenerator):
    """Random workpieces of :func:`armtable.planners.problem.generator.random_instance`, N goals drawn uniformly.

    Args:
        n_goals: N, or an inclusive range ``(low, high)`` to draw N from.
        cell: the cell (default: the paper's, :func:`armtable.planners.cell.model.default_cell`).
        faces: the faces goals are spread over.
        random_spin: turn each goal by a random angle about its approach axis.
        pool_size: None draws a fresh instance at every reset (N, then a seed for a new
            ``np.random.Generator``, from the env's ``np_random``). An int k serves k instances
            instead, instance i made from ``np.random.default_rng([pool_seed, i])`` when first
            needed and kept; each reset draws i from the env's ``np_random``.
        pool_seed: seed of the pool.
    """

    def __init__(
        self,
        n_goals: int | tuple[int, int] = (10, 25),
        *,
        cell: Cell | None = None,
        faces: Sequence[str] = FACES,
        random_spin: bool = False,
        pool_size: int | None = None,
        pool_seed: int = 0,
    ) -> None:
        low, high = (n_goals, n_goals) if isinstance(n_goals, int) else (int(n_goals[0]), int(n_goals[1]))
        if not 1 <= low <= high:
            raise ValueError(f"n_goals must be >= 1 or a range (low, high) with 1 <= low <= high, got {n_goals!r}")
        if pool_size is not None and pool_size < 1:
            raise ValueError(f"pool_size must be >= 1 or None, got {pool_size}")
        self.n_range = (low, high)
        self.max_goals = high
        self.cell = cell or default_cell()
        self.faces = tuple(faces)
        self.random_spin = random_spin
        self.pool_size = pool_size
        self.pool_seed = int(pool_seed)
        self._pool: dict[int, Instance] = {}

    def __repr__(self) -> str:
        pool = f", pool_size={self.pool_size}, pool_seed={self.pool_seed}" if self.pool_size else ""
        return f"RandomInstanceGenerator(n_goals={self.n_range}{pool})"

    def _make(self, rng: np.random.Generator, name: str) -> Instance:
        n = int(rng.integers(self.n_range[0], self.n_range[1] + 1))
        return random_instance(n, rng, name=name, cell=self.cell, faces=self.faces, random_spin=self.random_spin)

    def pool_instance(self, index: int) -> Instance:
        """Instance ``index`` of the pool (built on first use)."""
        if self.pool_size is None or not 0 <= index < self.pool_size:
            raise IndexError(f"no pool instance {index} (pool_size={self.pool_size})")
        if index not in self._pool:
            rng = np.random.default_rng([self.pool_seed, index])
            self._pool[index] = self._make(rng, f"pool{self.pool_seed}-{index}")
        return self._pool[index]

    def build_pool(self) -> list[Instance]:
        """Build every instance of the pool now (e.g. before forking workers)."""
        return [self.pool_instance(i) for i in range(self.pool_size or 0)]

    def __call__(self, rng: np.random.Generator) -> Instance:
        if self.pool_size is not None:
            return self.pool_instance(int(rng.integers(self.pool_size)))
        seed = int(rng.integers(_SEED_HIGH))
        return self._make(np.random.default_rng(seed), f"random-{seed}")


class FixedInstanceGenerator(InstanceGenerator):
    """A uniform draw among given instances (e.g. the paper's objects).

    Observation bounds come from the first instance's cell.
    """

    def __init__(self, instances: Sequence[Instance]) -> None:
        if not instances:
            raise ValueError("FixedInstanceGenerator needs at least one instance")
        self.instances = tuple(instances)
        self.cell = self.instances[0].cell
        self.max_goals = max(inst.n_goals for inst in self.instances)

    def __repr__(self) -> str:
        return f"FixedInstanceGenerator({[inst.name for inst in self.instances]})"

    def __call__(self, rng: np.random.Generator) -> Instance:
        return self.instances[int(rng.integers(len(self.instances)))]


class OrderFn(abc.ABC):
    """The goal order TableAngle-v0 places the arm and table along, a function of the instance."""

    @abc.abstractmethod
    def __call__(self, instance: Instance) -> np.ndarray:
        """A permutation ``(N,)`` of the goal indices of ``instance``."""


class ClusteredOrder(OrderFn):
    """The paper's first order (section IV-A), the one its outer loop starts from.

    Goals clustered by face, the clusters ordered by 2-opt on their mean positions, connecting
    goals, LKH inside each cluster (:func:`armtable.planners.ordering.paper_first_order`, LKH seed 0).
    """

    def __repr__(self) -> str:
        return "ClusteredOrder()"

    def __call__(self, instance: Instance) -> np.ndarray:
        return np.asarray(paper_first_order(instance), dtype=int)
