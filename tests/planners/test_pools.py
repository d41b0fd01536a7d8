"""Stopping a process pool with its work in progress (armtable.planners.pools.terminate_pool)."""

from __future__ import annotations

import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor

import pytest
from pool_tasks import ignore_interrupts_then_wait, sleep_for

from armtable.planners.pools import terminate_pool


@pytest.mark.parametrize("workers", [1, 2])
def test_no_worker_is_left_alive_or_unreaped_when_terminate_pool_returns(workers):
    # Before terminate_pool waited for the pool's manager thread, about half of these stops left a
    # worker listed as a live child: the manager thread had reaped it, but not yet recorded its exit.
    earlier = {child.pid for child in multiprocessing.active_children()}
    for _ in range(4):
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=ignore_interrupts_then_wait, initargs=(0.2,))  # fmt: skip
        futures = [pool.submit(sleep_for, 5.0) for _ in range(2 * workers)]
        time.sleep(0.5)  # the workers have started their first tasks
        processes = list(pool._processes.values())
        assert len(processes) == workers
        start = time.perf_counter()
        terminate_pool(pool)
        assert time.perf_counter() - start < 5.0  # it did not wait for the 5-s tasks
        assert all(p.exitcode is not None for p in processes)
        assert [c for c in multiprocessing.active_children() if c.pid not in earlier] == []
        assert all(f.done() for f in futures)
