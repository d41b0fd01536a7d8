"""Progress of a suite on stderr: runs done and failed, and an estimate of the time left.

With tqdm installed, a tqdm bar; otherwise one line per finished run, like::

    [  7/36] 6 ok, 1 failed | 3m12s elapsed, ~13m left | obj2 dm s0: T = 3.5691 s (8.0 s)

The estimate is the rate of the runs finished in this session (runs skipped because they were
already done do not count), so it starts rough and settles.
"""

from __future__ import annotations

import importlib.util
import sys
import time
from typing import TextIO

from armtable.experiments.records import RunRecord

__all__ = ["Progress", "format_duration"]


def format_duration(seconds: float) -> str:
    """``"42s"``, ``"3m12s"`` or ``"1h05m"``."""
    s = round(seconds)
    if s < 60:
        return f"{s}s"
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600}h{(s % 3600) // 60:02d}m"


def _describe(record: RunRecord) -> str:
    what = f"{record.instance} {record.method} s{record.seed}"
    if record.valid:
        return f"{what}: T = {record.working_time_s:.4f} s ({record.calc_time_s:.1f} s)"
    return f"{what}: FAILED ({record.status}: {record.error[:80]})"


class Progress:
    """Counts finished runs of ``total`` (``skipped`` of them done before); silent if not ``enabled``."""

    def __init__(self, total: int, skipped: int = 0, *, enabled: bool = True, stream: TextIO | None = None) -> None:
        self.total, self.skipped, self.enabled = total, skipped, enabled
        self.stream = stream or sys.stderr
        self.ok = self.failed = 0
        self.start = time.monotonic()
        self._bar = None
        if enabled and importlib.util.find_spec("tqdm") is not None:
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=skipped, unit="run", file=self.stream, dynamic_ncols=True)
        elif enabled:
            self._line(f"{total} runs: {skipped} already done, {total - skipped} to do")

    def _line(self, text: str) -> None:
        try:
            print(f"experiments: {text}", file=self.stream, flush=True)
        except OSError:  # stderr closed (a pipe into `head`): the runs matter more than the display
            self.enabled = False

    def eta(self) -> float | None:
        """Estimated seconds left, or None before the first finished run."""
        done = self.ok + self.failed
        if not done:
            return None
        return (time.monotonic() - self.start) / done * (self.total - self.skipped - done)

    def update(self, record: RunRecord) -> None:
        if record.valid:
            self.ok += 1
        else:
            self.failed += 1
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.set_postfix(ok=self.ok, failed=self.failed, refresh=False)
            self._bar.update(1)
            return
        done = self.skipped + self.ok + self.failed
        eta = self.eta()
        left = f"~{format_duration(eta)} left" if eta is not None else ""
        elapsed = format_duration(time.monotonic() - self.start)
        width = len(str(self.total))
        self._line(
            f"[{done:{width}d}/{self.total}] {self.ok} ok, {self.failed} failed | {elapsed} elapsed, {left}"
            f" | {_describe(record)}"
        )

    def close(self, message: str = "") -> None:
        if self._bar is not None:
            self._bar.close()
        if self.enabled and message:
            self._line(message)
