"""Picklable tasks for the process-pool tests (importable anywhere: ``from pool_tasks import``; a spawned
worker imports them by module name)."""

from __future__ import annotations

import signal
import time


def ignore_interrupts_then_wait(seconds: float) -> None:
    """A pool initializer like joint's and the experiments runner's: SIGINT ignored, a slow start."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    time.sleep(seconds)


def sleep_for(seconds: float) -> float:
    """A task still in progress when the pool is stopped."""
    time.sleep(seconds)
    return seconds
