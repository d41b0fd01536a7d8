"""Kicks of ``--method joint`` worked in other processes (``JointOptions.workers`` > 1).

A round of :data:`ROUND_KICKS` x ``workers`` kicks starts every kick from the same incumbent; the
``workers - 1`` worker processes (:class:`KickPool`) take kicks from its front, two queued each so
that none waits for the next, and the calling process works kicks from its back until none is
left, so that a round ends when its last kick does, not when its slowest share does. The best
result of the round (the first of equals, in kick order) becomes the incumbent if it beats it.
Each kick draws from its own seed, drawn by the caller, and DM and the configuration tours give the
same answer whatever collision verdicts a process has cached (they only decide how much is
checked), so with ``max_kicks`` a run is the same on any machine for a given number of workers.

The workers are started with ``spawn`` (GNU OpenMP, numba's threading layer here, cannot survive
a ``fork``), so each builds its own copy of the search graph (under a second on the paper's
objects) while the caller runs the starting pipeline; each runs numba's kernels on one thread,
and ignores Ctrl-C, which the caller handles (it stops the pool and keeps its incumbent). As with
any ``spawn`` pool, a script that solves with workers must guard its entry point with
``if __name__ == "__main__":``.
"""

from __future__ import annotations

import multiprocessing
import signal
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

from armtable.planners.pools import terminate_pool

if TYPE_CHECKING:
    from armtable.planners.methods.joint import JointOptimizer, JointOptions
    from armtable.planners.problem.instance import Instance
    from armtable.planners.search import SearchResult

__all__ = ["ROUND_KICKS", "KickOutcome", "KickPool"]

#: Kicks of a round per process: more balance the processes' loads, fewer let an improvement be
#: used sooner (each kick of a round starts from the incumbent the round started with).
ROUND_KICKS: int = 4
#: Kicks queued at a worker process at a time.
QUEUED: int = 2


@dataclass
class KickOutcome:
    """What one kick reached: its local optimum (``order``, ``result``), or None where the kicked
    order had no collision-free path or the time ran out before any improvement.

    ``counts``: the work it did, by the keys of ``JointOptimizer.counts``; ``checks``: the move
    checks it ran; ``time_up``: the time limit stopped it (then ``order`` is the best its local
    search had reached); ``in_pool``: a worker process worked it.
    """

    order: list[int] | None
    result: SearchResult | None
    counts: dict[str, int] = field(default_factory=dict)
    checks: int = 0
    time_up: bool = False
    in_pool: bool = False


#: The worker process's optimiser, built by :func:`_start_worker`.
_WORKER: JointOptimizer | None = None


def _start_worker(instance: Instance, options: JointOptions) -> None:
    """Initialise a worker process: one numba thread, Ctrl-C left to the caller, its own optimiser."""
    global _WORKER
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import numba

    numba.set_num_threads(1)
    from armtable.planners.methods.joint import JointOptimizer

    _WORKER = JointOptimizer(instance, options)


def _work(order: list[int], seed: int, seconds: float) -> KickOutcome:
    """One kick of ``order`` from ``seed`` in a worker process, within ``seconds`` from now."""
    assert _WORKER is not None, "the worker was not initialised"
    outcome = _WORKER.run_kick(order, seed, seconds)
    outcome.in_pool = True
    return outcome


class KickPool:
    """``n`` worker processes that each work one kick at a time (module docstring).

    The processes start (and build their search graphs) as soon as the pool is made; a failure
    there shows as an exception from :meth:`KickPool.kick`'s future.
    """

    def __init__(self, instance: Instance, options: JointOptions, n: int) -> None:
        if n < 1:
            raise ValueError(f"a kick pool needs at least 1 worker, got {n}")
        worker_options = replace(options, workers=1, start_order=None)
        self.size = n
        self._caller_threads: int | None = None
        self._executor = ProcessPoolExecutor(
            max_workers=n,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_start_worker,
            initargs=(instance, worker_options),
        )
        # Start every process now, so that graph building overlaps the caller's starting pipeline.
        for _ in range(n):
            self._executor.submit(int, 0)

    def begin_rounds(self) -> None:
        """Run the caller's numba kernels on one thread from now until :meth:`close`: each kick gets a core."""
        import numba

        if self._caller_threads is None:
            self._caller_threads = numba.get_num_threads()
            numba.set_num_threads(1)

    def kick(self, order: list[int], seed: int, seconds: float) -> Future[KickOutcome]:
        """Submit one kick of ``order`` (goal indices) from ``seed``, to end within ``seconds``."""
        return self._executor.submit(_work, list(order), int(seed), float(seconds))

    def round(
        self, order: list[int], seeds: list[int], seconds: float, local: Callable[[int, float], KickOutcome]
    ) -> list[KickOutcome]:
        """One kick of ``order`` per seed, all ended within ``seconds``; returns the outcomes in seed order.

        ``local(seed, seconds)`` works a kick in the calling process (module docstring).
        """
        deadline = time.perf_counter() + seconds
        outcomes: list[KickOutcome | None] = [None] * len(seeds)
        waiting = deque(range(len(seeds)))
        flying: dict[Future[KickOutcome], int] = {}

        def collect(block: bool) -> None:
            for future in [f for f in flying if block or f.done()]:
                outcomes[flying.pop(future)] = future.result()

        def refill() -> None:
            while waiting and len(flying) < QUEUED * self.size:
                k = waiting.popleft()
                flying[self.kick(order, seeds[k], deadline - time.perf_counter())] = k

        refill()
        while waiting:
            k = waiting.pop()
            outcomes[k] = local(seeds[k], deadline - time.perf_counter())
            collect(block=False)
            refill()
        collect(block=True)
        return outcomes  # type: ignore[return-value]

    def close(self) -> None:
        """Stop the workers now (a kick in progress is abandoned); the caller's numba threads as they were."""
        if self._caller_threads is not None:
            import numba

            numba.set_num_threads(self._caller_threads)
            self._caller_threads = None
        terminate_pool(self._executor)
