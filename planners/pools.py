"""Process pools: stopping one at once, the work in progress included."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

__all__ = ["terminate_pool"]


def terminate_pool(pool: ProcessPoolExecutor) -> None:
    """Stop a pool now, runs in progress included, and wait until its processes are gone."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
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
    # The pool's manager thread also joins its workers; wait for it, so that no worker is left
    # unreaped when this returns (a worker reaped by that thread alone stays listed as a child).
    pool.shutdown(wait=True)
