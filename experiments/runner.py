"""Run a suite into an output folder, in parallel and resumably, then write its report.

:class:`Runner` plans the suite's runs (:mod:`armtable.experiments.plan`), skips those whose final
record is already in the folder (:mod:`armtable.experiments.store`), sends the rest to a backend
(:mod:`armtable.experiments.backends`), stores each result the moment it arrives and rebuilds
results.csv, then writes report.md and the figures (:mod:`armtable.experiments.report`).

Stopping: Ctrl-C (or SIGTERM) cancels the runs in flight, keeps every finished one and
raises ``KeyboardInterrupt``; a hard kill loses only the runs in flight. Running the same
command again completes the rest. Agent entries run like methods, through
:func:`armtable.agents.evaluate.solve_with` (the worker loads each checkpoint once).

Example::

    from armtable.experiments import run_suite
    run_suite("paper", "results/paper", workers=2, time_limit=60)
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from armtable.experiments.backends import make_backend
from armtable.experiments.plan import RunSpec, plan_runs
from armtable.experiments.progress import Progress
from armtable.experiments.records import RunRecord
from armtable.experiments.store import RunStore
from armtable.experiments.suite import Suite, load_suite
from armtable.planners.fileio import write_json

__all__ = ["Runner", "RunnerOptions", "run_suite"]

_COST = {"dm": 4.0, "rs_dm1": 3.0, "rs_dm2": 3.0}


def _default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


@dataclass(frozen=True)
class RunnerOptions:
    """Options of :class:`Runner`.

    workers : parallel runs (default: the CPUs this process may use); 1 runs in this process.
    backend : ``"local"`` (worker processes) or ``"ray"``.
    time_limit : if set, every method's calculation-time limit (s), overriding the suite.
    seeds : if set, solver seeds ``0..seeds-1``, overriding the suite.
    progress : progress display on stderr.
    threads_per_worker : numba threads per run (1: the parallelism is across runs).
    report : write report.md and the figures at the end.
    """

    workers: int = dataclasses.field(default_factory=_default_workers)
    backend: str = "local"
    time_limit: float | None = None
    seeds: int | None = None
    progress: bool = True
    threads_per_worker: int | None = 1
    report: bool = True


class Runner:
    """Runs ``suite`` (a :class:`Suite`, a built-in suite name or a YAML path) into ``out_dir``.

    ``on_record`` is called with each record stored in this session (tests use it to count
    work done or to simulate a crash).
    """

    def __init__(
        self,
        suite: Suite | str,
        out_dir: str | os.PathLike[str],
        options: RunnerOptions | None = None,
        *,
        on_record: Callable[[RunRecord], None] | None = None,
    ) -> None:
        self.options = options or RunnerOptions()
        base = load_suite(suite) if isinstance(suite, str) else suite
        self.suite = base.with_overrides(time_limit=self.options.time_limit, seeds=self.options.seeds)
        self.store = RunStore(out_dir)
        self.on_record = on_record
        self.specs = plan_runs(self.suite)
        self.backend = make_backend(self.options.backend, self.options.workers, self.options.threads_per_worker)

    def _rows(self, records: dict[str, RunRecord]) -> list[RunRecord]:
        """results.csv in plan order: every run with a record, labelled as the suite labels it now."""
        rows = []
        for spec in self.specs:
            record = records.get(spec.run_id)
            if record is not None:
                rows.append(dataclasses.replace(record, method=spec.label))
        return rows

    def _stored(self) -> dict[str, RunRecord]:
        return {s.run_id: r for s in self.specs if (r := self.store.load(s.run_id)) is not None}

    def _todo(self, records: dict[str, RunRecord]) -> list[RunSpec]:
        return [s for s in self.specs if not (s.run_id in records and records[s.run_id].final)]

    def todo(self) -> list[RunSpec]:
        """The runs a :meth:`run` now would do (in plan order): no complete final record yet."""
        return self._todo(self._stored())

    def run(self) -> Path:
        """Run what is left of the suite; returns the path of results.csv."""
        store, specs = self.store, self.specs
        planned = len(specs)
        store.lock()
        try:
            records = self._stored()
            todo = self._todo(records)
            self._write_plan()
            stray = store.stray_records({s.run_id for s in specs})
            if stray and self.options.progress:
                print(f"experiments: {stray} run records in {store.runs} belong to other settings; not in results.csv",
                      file=sys.stderr)  # fmt: skip
            store.write_csv(self._rows(records))
            progress = Progress(planned, planned - len(todo), enabled=self.options.progress)
            try:
                self._execute(todo, records, progress)
            except KeyboardInterrupt:
                done = sum(1 for s in specs if s.run_id in records and records[s.run_id].final)
                progress.close(f"stopped: {done} of {planned} runs done and kept in {store.root}; "
                               "rerun the same command to finish")  # fmt: skip
                raise
            failed = sum(1 for r in self._rows(records) if not r.valid)
            progress.close(f"{planned} runs done ({failed} failed) -> {store.results_csv}")
            if self.options.report:  # under the lock: a later runner's report is never overwritten by this one
                from armtable.experiments.report import build_report

                build_report(store.root)
        finally:
            store.unlock()
        return store.results_csv

    def _execute(self, todo: list[RunSpec], records: dict[str, RunRecord], progress: Progress) -> None:
        """Send ``todo`` to the backend; store each result as it arrives, then rebuild results.csv."""
        with _sigterm_as_interrupt(), contextlib.closing(self.backend.run(_costly_first(todo))) as results:
            for result in results:
                record = self.store.save(result)
                records[record.run_id] = record
                self.store.write_csv(self._rows(records))
                progress.update(record)
                if self.on_record is not None:
                    self.on_record(record)

    def _write_plan(self) -> None:
        s = self.suite
        write_json(self.store.root / "suite.json", {
            "name": s.name, "source": s.source, "description": s.description, "seeds": list(s.seeds),
            "runs": [{"run_id": r.run_id, "instance": r.instance.name, "method": r.label, "settings": r.settings,
                      "seed": r.seed} for r in self.specs],
        })  # fmt: skip


def _costly_first(specs: list[RunSpec]) -> list[RunSpec]:
    """Largest estimated cost first, so that the last runs to finish are short ones."""
    return sorted(specs, key=lambda s: -s.instance.n_goals * _COST.get(str(s.settings.get("method")), 1.0))


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM stops the runner like Ctrl-C (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run_suite(
    suite: Suite | str,
    out_dir: str | os.PathLike[str],
    *,
    workers: int | None = None,
    backend: str = "local",
    time_limit: float | None = None,
    seeds: int | None = None,
    progress: bool = True,
) -> Path:
    """Run ``suite`` into ``out_dir`` (see :class:`Runner`); returns the path of results.csv."""
    options = RunnerOptions(backend=backend, time_limit=time_limit, seeds=seeds, progress=progress)
    if workers is not None:
        options = dataclasses.replace(options, workers=workers)
    return Runner(suite, out_dir, options).run()
