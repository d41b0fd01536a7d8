"""The machine-share record of timed benchmark runs (armtable.experiments.usage)."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from armtable.experiments.usage import measured_usage

_BURN = "import time\nwhile time.process_time() < float(__import__('sys').argv[1]): pass\n"


def test_a_child_process_cpu_time_is_counted_and_cannot_exceed_its_wall_time():
    with measured_usage() as usage:
        subprocess.run([sys.executable, "-c", _BURN, "0.3"], check=True)
    assert usage.cpu_s >= 0.3 - 1e-3  # the child stopped only after 0.3 s of its own CPU time
    assert usage.cpu_s <= usage.wall_s + 0.05  # one thread waits for one single-threaded child
    assert usage.as_dict()["cpu_share"] == pytest.approx(usage.cpu_s / usage.wall_s, abs=2e-3)


def test_sleeping_uses_wall_time_not_cpu_and_an_error_still_fills_the_record():
    with pytest.raises(RuntimeError), measured_usage() as usage:
        time.sleep(0.2)
        raise RuntimeError("stop")
    assert usage.wall_s >= 0.2
    assert usage.cpu_s < 0.5 * usage.wall_s
