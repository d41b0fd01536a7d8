"""Where episodes' problems come from: instance generators and, for TableAngle-v0, goal orders.

A generator is called with the env's ``np_random`` and returns an :class:`Instance`; it draws
only from that generator, so ``reset(seed=...)`` fixes the instance. Building an instance is
slow-ish (IK reachability of every drawn goal, ~0.1-0.3 s for N = 10..25), so
:class:`RandomInstanceGenerator` can serve a fixed pool of instances, built lazily from its own
``pool_seed`` and cached: the pool's contents never depend on the env's random state, only the
choice of one does. Its objects can come from broader distributions than the paper's (face
weights, a standoff range, random tool spin: see :func:`armtable.planners.problem.generator.random_instance`),
and :class:`MixtureGenerator` draws each episode's instance from one of several generators.
Generators hold no other state and may be shared between envs.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Mapping, Sequence

import numpy as np

from armtable.planners.cell.model import Cell, default_cell
from armtable.planners.ordering import DEFAULT_TSP, check_tsp, paper_first_order
from armtable.planners.problem.generator import DEFAULT_STANDOFF, check_face_weights, check_standoff, random_instance
from armtable.planners.problem.instance import FACES, Instance

__all__ = [
    "ClusteredOrder",
    "FixedInstanceGenerator",
    "InstanceGenerator",
    "MixtureGenerator",
    "OrderFn",
    "RandomInstanceGenerator",
]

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
        n_goals: N, or an inclusive range ``(low, high)`` to draw N from (uniformly).
        cell: the cell (default: the paper's, :func:`armtable.planners.cell.model.default_cell`).
        faces: the faces goals are spread over evenly (without ``face_weights``).
        face_weights: face -> weight: goals per face in proportion to the weights (a
            deterministic apportionment of N; a face of weight 0 or left out gets none).
            Not together with ``faces``.
        random_spin: turn each goal by a random angle about its approach axis.
        standoff: how far outside its face each goal lies (m): a number, or ``(low, high)``
            drawn uniformly per goal (default the paper's fixed 10 mm).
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
        face_weights: Mapping[str, float] | None = None,
        random_spin: bool = False,
        standoff: float | tuple[float, float] = DEFAULT_STANDOFF,
        pool_size: int | None = None,
        pool_seed: int = 0,
    ) -> None:
        low, high = (n_goals, n_goals) if isinstance(n_goals, int) else (int(n_goals[0]), int(n_goals[1]))
        if not 1 <= low <= high:
            raise ValueError(f"n_goals must be >= 1 or a range (low, high) with 1 <= low <= high, got {n_goals!r}")
        if pool_size is not None and pool_size < 1:
            raise ValueError(f"pool_size must be >= 1 or None, got {pool_size}")
        if face_weights is not None and tuple(faces) != FACES:
            raise ValueError("give faces or face_weights, not both")
        self.n_range = (low, high)
        self.max_goals = high
        self.cell = cell or default_cell()
        self.faces = tuple(faces)
        self.face_weights = None if face_weights is None else check_face_weights(face_weights)
        self.random_spin = random_spin
        low_s, high_s = check_standoff(standoff)
        self.standoff: float | tuple[float, float] = low_s if low_s == high_s else (low_s, high_s)
        self.pool_size = pool_size
        self.pool_seed = int(pool_seed)
        self._pool: dict[int, Instance] = {}

    def __repr__(self) -> str:
        pool = f", pool_size={self.pool_size}, pool_seed={self.pool_seed}" if self.pool_size else ""
        more = "".join(
            f", {key}={value!r}"
            for key, value, default in (
                ("faces", self.faces, FACES), ("face_weights", self.face_weights, None),
                ("random_spin", self.random_spin, False), ("standoff", self.standoff, DEFAULT_STANDOFF),
            )
            if value != default
        )  # fmt: skip
        return f"RandomInstanceGenerator(n_goals={self.n_range}{more}{pool})"

    def _make(self, rng: np.random.Generator, name: str) -> Instance:
        n = int(rng.integers(self.n_range[0], self.n_range[1] + 1))
        return random_instance(n, rng, name=name, cell=self.cell, faces=self.faces, face_weights=self.face_weights,
                               random_spin=self.random_spin, standoff=self.standoff)  # fmt: skip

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


class MixtureGenerator(InstanceGenerator):
    """Instances from several generators: each reset picks one, in proportion to ``weights``.

    A draw takes one ``rng.choice`` (the component, probabilities ``weights / sum(weights)``)
    from the env's ``np_random``, then the component's own draws from the same generator, so
    ``reset(seed=...)`` fixes both the component and its instance. Instances keep their
    component's ``distribution`` record (e.g. for the ``distribution`` column of ``armtable evaluate``).

    Args:
        generators: the components, all with the same cell (the env's observation bounds
            come from it); ``max_goals`` is their largest.
        weights: one finite weight ``>= 0`` per component, not all 0 (default: equal).

    >>> from armtable.envs.generator import MixtureGenerator, RandomInstanceGenerator
    >>> top = RandomInstanceGenerator((10, 25), face_weights={"top": 4, "+x": 1, "-x": 1})
    >>> wide = RandomInstanceGenerator(20, standoff=(0.005, 0.03), random_spin=True)
    >>> mix = MixtureGenerator([top, wide], weights=[3, 1])
    >>> mix.max_goals
    25
    """

    def __init__(self, generators: Sequence[InstanceGenerator], weights: Sequence[float] | None = None) -> None:
        self.generators = tuple(generators)
        if not self.generators:
            raise ValueError("MixtureGenerator needs at least one generator")
        if not all(isinstance(g, InstanceGenerator) for g in self.generators):
            raise ValueError("MixtureGenerator's components must be InstanceGenerators")
        w = [1.0] * len(self.generators) if weights is None else list(weights)
        if len(w) != len(self.generators):
            raise ValueError(f"{len(w)} weights for {len(self.generators)} generators")
        if any(isinstance(x, bool) or not isinstance(x, int | float | np.integer | np.floating) for x in w):
            raise ValueError(f"weights must be numbers, got {w!r}")
        if not all(math.isfinite(x) and x >= 0 for x in w) or not sum(w) > 0:
            raise ValueError(f"weights must be finite, >= 0 and not all 0, got {w!r}")
        self.weights = tuple(float(x) for x in w)
        self.probabilities = np.array(self.weights) / sum(self.weights)
        self.cell = self.generators[0].cell
        if any(g.cell != self.cell for g in self.generators[1:]):
            raise ValueError("MixtureGenerator's components must share one cell")
        self.max_goals = max(g.max_goals for g in self.generators)

    def __repr__(self) -> str:
        return f"MixtureGenerator({list(self.generators)!r}, weights={list(self.weights)})"

    def component(self, rng: np.random.Generator) -> int:
        """The index of the component a draw from ``rng`` uses (one ``rng.choice``)."""
        return int(rng.choice(len(self.generators), p=self.probabilities))

    def __call__(self, rng: np.random.Generator) -> Instance:
        return self.generators[self.component(rng)](rng)


class OrderFn(abc.ABC):
    """The goal order TableAngle-v0 places the arm and table along, a function of the instance."""

    @abc.abstractmethod
    def __call__(self, instance: Instance) -> np.ndarray:
        """A permutation ``(N,)`` of the goal indices of ``instance``."""


class ClusteredOrder(OrderFn):
    """The paper's first order (section IV-A), the one its outer loop starts from.

    Goals clustered by face, the clusters ordered by 2-opt on their mean positions, connecting
    goals, LKH inside each cluster (:func:`armtable.planners.ordering.paper_first_order`, LKH seed 0);
    ``tsp="ortools"``: OR-Tools routing inside each cluster instead (LKH-free).
    """

    def __init__(self, tsp: str = DEFAULT_TSP) -> None:
        self.tsp = check_tsp(tsp)

    def __repr__(self) -> str:
        return "ClusteredOrder()" if self.tsp == DEFAULT_TSP else f"ClusteredOrder(tsp={self.tsp!r})"

    def __call__(self, instance: Instance) -> np.ndarray:
        return np.asarray(paper_first_order(instance, tsp=self.tsp), dtype=int)
