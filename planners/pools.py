"""Process pools: stopping one at once, the work in progress included."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

__all__ = ["terminate_pool"]


def terminate_pool(pool: ProcessPoolExecutor) -> None:
    """Stop a pool now, runs in progress included, and wait until its processes are gone."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    manager = getattr(pool, "_executor_manager_thread", None)
    if hasattr(pool, "terminate_workers"):  # Python >= 3.14 (it signals the workers, but does not wait)
        pool.terminate_workers()
    else:
        pool.shutdown(wait=False, cancel_futures=True)
        for p in processes:
            if p.is_alive():
                p.terminate()
    for p in processes:
        p.join(timeout=10)
        if p.is_alive():  # SIGTERM not acted on within 10 s (a busy machine): SIGKILL, then reap
            p.kill()
            p.join(timeout=10)
    # The pool's manager thread joins the workers too. Where its wait reaps a worker first, ours
    # returns with the worker's exit code not yet recorded (it is the manager thread that records
    # it, once it next holds the GIL), and the worker still counts as a live child. So wait for
    # that thread: when it has ended, every worker is reaped and recorded. (``shutdown(wait=False)``
    # above forgets the thread, so ``shutdown(wait=True)`` alone would not wait for it.)
    if manager is not None:
        manager.join(timeout=10)
    pool.shutdown(wait=True)
