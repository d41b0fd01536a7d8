"""The output folder of a suite: run records, solutions, instances, results.csv, and a lock.

Layout of ``DIR``::

    runs/<run_id>.json        one record per run (format armtable-run/1), the commit marker
    solutions/<run_id>.json   the solution of a run with one (format armtable-solution/1)
    instances/<name>.json     every instance solved (format armtable-instance/1), for `armtable verify`
    results.csv               rebuilt from the records after every finished run
    report.md, *.png          the report, rebuilt at the end of a run (and by `experiments report`)
    .lock                     held while a runner (or `experiments report`) works in DIR

A run is stored solution first, record last, each file atomically; so a record on disk means
the run is complete, and a kill at any moment loses only runs still in progress. A record that
does not parse, or whose solution file is missing, counts as not done.
"""

from __future__ import annotations

import fcntl
import json
import os
import sys
from pathlib import Path

from armtable.experiments.records import RunRecord, write_results
from armtable.experiments.worker import RunResult
from armtable.planners.fileio import InputError, write_json

__all__ = ["RunStore"]


class RunStore:
    """Reads and writes the files of one output folder (see the module docstring)."""

    def __init__(self, out_dir: str | os.PathLike[str]) -> None:
        self.root = Path(out_dir)
        self.runs = self.root / "runs"
        self.results_csv = self.root / "results.csv"
        self._lock_file = None

    # ------------------------------------------------------------------ lock
    def lock(self, *, create: bool = True, field: str = "--out") -> None:
        """Take the folder's lock; another runner (or ``experiments report``) working in it is an :class:`InputError`.

        ``create`` makes the folder first (a runner); without it the folder must exist. ``field``
        names the folder's argument in the error. The lock is
        an ``flock`` on ``.lock``: the kernel frees it when the holder dies, SIGKILL included. Under
        the lock, the temp files of writes that a kill cut short are removed (every writer of the
        folder holds the lock, so none of them is in use).
        """
        if self.root.exists() and not self.root.is_dir():
            raise InputError(self.root, field, "exists and is not a folder")
        if create:
            self.runs.mkdir(parents=True, exist_ok=True)
        f = (self.root / ".lock").open("a")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.close()
            raise InputError(self.root, field, "another `experiments run` is working in this folder") from None
        self._lock_file = f
        for folder in (self.root, self.runs, self.root / "solutions", self.root / "instances"):
            for tmp in folder.glob(".*.tmp"):
                tmp.unlink(missing_ok=True)  # left by a killed writer: write_atomic's ".<name>.<random>.tmp"

    def unlock(self) -> None:
        """Release the lock taken by :meth:`lock` (nothing if not held)."""
        if self._lock_file is not None:
            fcntl.flock(self._lock_file, fcntl.LOCK_UN)
            self._lock_file.close()
            self._lock_file = None

    # ------------------------------------------------------------------ records
    def load(self, run_id: str) -> RunRecord | None:
        """The stored record of ``run_id`` if it is complete, else None."""
        path = self.runs / f"{run_id}.json"
        if not path.is_file():
            return None
        try:
            record = RunRecord.from_json(json.loads(path.read_text()))
        except (ValueError, UnicodeDecodeError) as e:
            print(f"experiments: ignoring unreadable run record {path} ({e}); the run is redone", file=sys.stderr)
            return None
        if record.run_id != run_id or (record.solution and not (self.root / record.solution).is_file()):
            return None
        return record

    def save(self, result: RunResult) -> RunRecord:
        """Store a worker's result: instance and solution first, the record last (atomically)."""
        record = result.record
        if result.instance is not None:
            path = self.root / "instances" / f"{record.instance}.json"
            if not path.exists():
                write_json(path, result.instance)
        if result.solution is not None and record.solution:
            write_json(self.root / record.solution, result.solution)
        write_json(self.runs / f"{record.run_id}.json", record.to_json())
        return record

    def stray_records(self, run_ids: set[str]) -> int:
        """How many records in ``runs/`` are not among ``run_ids`` (another suite's or settings')."""
        return sum(1 for p in self.runs.glob("*.json") if p.stem not in run_ids)

    def write_csv(self, records: list[RunRecord]) -> Path:
        return write_results(self.results_csv, records)
