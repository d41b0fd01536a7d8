"""Where runs execute: this process, local worker processes, or a Ray cluster.

Each backend's :meth:`run` is a generator of :class:`~armtable.experiments.worker.RunResult` in order
of completion. Closing it (``contextlib.closing``), an exception or Ctrl-C in the consumer
stops the work still in flight: pending runs are cancelled, local workers are terminated and a
Ray instance started here is shut down. Results already yielded are the caller's to keep.

- :class:`SerialBackend`: one run after another in this process (``workers=1``).
- :class:`LocalBackend`: a ``ProcessPoolExecutor`` over the ``spawn`` context (numba's threads
  and a forked parent do not mix; ``spawn`` also behaves the same on every OS). Workers ignore
  SIGINT, so that a Ctrl-C stops the runner and not the solver inside a run, which would
  otherwise return a truncated result; they exit by themselves when the runner is killed.
- :class:`RayBackend`: ``ray.init(address=$ARMTABLE_RAY_ADDRESS or $RAY_ADDRESS)`` if set,
  else a local Ray instance with ``workers`` CPUs; ``ray`` is imported only here. Remote
  workers need armtable installed (or a ``runtime_env``); they send results back, the runner
  writes every file.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing import get_context

from armtable.experiments.plan import RunSpec
from armtable.experiments.worker import RunResult, error_result, execute_run, set_threads
from armtable.planners.fileio import InputError
from armtable.planners.pools import terminate_pool

__all__ = ["RAY_ADDRESS_VARIABLE", "LocalBackend", "RayBackend", "SerialBackend", "make_backend"]

#: Environment variable with the address of a Ray cluster to use (else ``RAY_ADDRESS``).
RAY_ADDRESS_VARIABLE = "ARMTABLE_RAY_ADDRESS"


class SerialBackend:
    """Every run in this process, one after another."""

    def __init__(self, threads: int | None = 1) -> None:
        self.threads = threads

    def run(self, specs: Sequence[RunSpec]) -> Iterator[RunResult]:
        for spec in specs:
            yield execute_run(spec, self.threads)


def _exit_with_parent(parent: int) -> None:
    """Exit this worker once the runner that started it is gone (killed with SIGKILL, say)."""
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(1)


def _init_worker(threads: int | None, parent: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_with_parent, args=(parent,), daemon=True, name="exit-with-parent").start()
    set_threads(threads)


class LocalBackend:
    """``workers`` spawned processes of this machine."""

    def __init__(self, workers: int, threads: int | None = 1) -> None:
        self.workers, self.threads = workers, threads

    def run(self, specs: Sequence[RunSpec]) -> Iterator[RunResult]:
        if not specs:
            return
        pool = ProcessPoolExecutor(
            max_workers=min(self.workers, len(specs)), mp_context=get_context("spawn"),
            initializer=_init_worker, initargs=(self.threads, os.getpid()),
        )  # fmt: skip
        pending = {pool.submit(execute_run, spec, self.threads): spec for spec in specs}
        finished = False
        try:
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    spec = pending.pop(future)
                    error = future.exception()
                    yield future.result() if error is None else error_result(spec, f"worker died: {error!r}")
            finished = True
        finally:
            if finished:
                pool.shutdown(wait=True)
            else:
                terminate_pool(pool)


class RayBackend:
    """The runs as Ray tasks of one CPU each."""

    def __init__(self, workers: int, threads: int | None = 1) -> None:
        self.workers, self.threads = workers, threads

    def run(self, specs: Sequence[RunSpec]) -> Iterator[RunResult]:
        try:
            import ray
        except ImportError:
            raise InputError(
                "<command line>", "--backend", "ray is not installed: pip install 'armtable[ray]'"
            ) from None
        if not specs:
            return
        started_here = not ray.is_initialized()
        if started_here:
            address = os.environ.get(RAY_ADDRESS_VARIABLE) or os.environ.get("RAY_ADDRESS")
            if address:
                ray.init(address=address, log_to_driver=False)
            else:
                ray.init(num_cpus=self.workers, include_dashboard=False, log_to_driver=False)
        task = ray.remote(num_cpus=1, max_retries=0)(execute_run)
        pending = {task.remote(spec, self.threads): spec for spec in specs}
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                spec = pending.pop(done[0])
                try:
                    yield ray.get(done[0])
                except Exception as e:  # a task that died (worker crash, node lost)
                    yield error_result(spec, f"ray task failed: {type(e).__name__}: {e}")
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)
            if started_here:
                ray.shutdown()


def make_backend(name: str, workers: int, threads: int | None = 1) -> SerialBackend | LocalBackend | RayBackend:
    """The backend called ``name`` (``"local"`` or ``"ray"``); local with one worker runs serially."""
    if workers < 1:
        raise InputError("<command line>", "--workers", f"must be >= 1, got {workers}")
    if name == "local":
        return SerialBackend(threads) if workers == 1 else LocalBackend(workers, threads)
    if name == "ray":
        return RayBackend(workers, threads)
    raise InputError("<command line>", "--backend", f"unknown backend {name!r}; known: local, ray")
