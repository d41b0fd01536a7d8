"""What a timed run got of the machine: its wall time, the CPU time it used, the load it started under.

A wall-clock limit turns a busy machine into less search: on the project's 2-core machine a
60-s ``joint`` run makes 2x to 3x fewer kicks when another CPU job runs beside it, and the same
code made 877 kicks on obj1 in one quiet run and 1,548 in another. The timed benchmarks record
this next to each result, so that a row that did not get its core can be seen and run again::

    with measured_usage() as usage:
        subprocess.run([...])
    row["usage"] = usage.as_dict()

``cpu_s`` counts this process and every child process that ended (and was waited for) inside the
block, with their own children, so a run in a subprocess with a process pool of its own is
counted whole. ``cpu_share = cpu_s / wall_s``: about 1 for a single-threaded run that had a
core to itself, less when it had to share one, more when it ran several threads or processes.
Two blocks open at once (runs in threads) count each other's children: run them one at a time.
"""

from __future__ import annotations

import os
import resource
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

__all__ = ["RunUsage", "measured_usage"]


def _cpu_seconds() -> float:
    """User plus system CPU time (s) of this process and of its ended, waited-for children."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


@dataclass
class RunUsage:
    """The machine's share of one run.

    wall_s : wall-clock time of the block (s).
    cpu_s : CPU time used in it, this process and its ended children (s).
    load_1min : the 1-minute load average when the block began (runnable processes; ``nan`` where
        the platform has none).
    """

    wall_s: float = 0.0
    cpu_s: float = 0.0
    load_1min: float = float("nan")

    @property
    def cpu_share(self) -> float:
        """``cpu_s / wall_s`` (0 for an empty block)."""
        return self.cpu_s / self.wall_s if self.wall_s > 0 else 0.0

    def as_dict(self) -> dict[str, float]:
        """The fields and ``cpu_share``, rounded to ms, for a results file."""
        return {"wall_s": round(self.wall_s, 3), "cpu_s": round(self.cpu_s, 3), "cpu_share": round(self.cpu_share, 3),
                "load_1min": round(self.load_1min, 2)}  # fmt: skip


@contextmanager
def measured_usage() -> Iterator[RunUsage]:
    """Measure the block; the yielded :class:`RunUsage` is filled in when the block ends (also on an error)."""
    usage = RunUsage()
    try:
        usage.load_1min = float(os.getloadavg()[0])
    except (AttributeError, OSError):  # no load average on this platform
        pass
    wall, cpu = time.perf_counter(), _cpu_seconds()
    try:
        yield usage
    finally:
        usage.wall_s = time.perf_counter() - wall
        usage.cpu_s = _cpu_seconds() - cpu
