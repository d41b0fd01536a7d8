"""The runs of a suite: one per (instance, method entry, seed), each with a deterministic id.

A run id is readable and stable: ``<instance>-<method>-s<seed>-<hash>``, the hash (12 hex
digits of SHA-256) over the canonical JSON of the instance's identity
(:meth:`~armtable.experiments.suite.InstanceRef.key`), the settings and the seed. The method entry's
label is not part of it: renaming a label reuses the finished runs.
"""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass
from typing import Any

from armtable.experiments.suite import InstanceRef, Suite

__all__ = ["RunSpec", "make_run_id", "plan_runs", "settings_json"]


@dataclass(frozen=True)
class RunSpec:
    """One run: solve ``instance`` with ``settings`` (``{"method", "time_limit", ...}``) and ``seed``."""

    run_id: str
    instance: InstanceRef
    label: str
    settings: dict[str, Any]
    seed: int

    @property
    def is_agent(self) -> bool:
        return "agent" in self.settings

    def method_options(self):  # -> the method's options object (armtable.planners.methods.registry.make_options)
        from armtable.planners.methods.registry import make_options

        options = {k: v for k, v in self.settings.items() if k != "method"}
        return make_options(self.settings["method"], seed=self.seed, **options)


def settings_json(settings: dict[str, Any]) -> str:
    """Compact, key-sorted JSON of run settings (the ``settings`` column of results.csv)."""
    return json.dumps(settings, sort_keys=True, separators=(",", ":"))


def make_run_id(instance: InstanceRef, settings: dict[str, Any], seed: int) -> str:
    """The id of a run; the same inputs give the same id on every machine."""
    key = json.dumps({"instance": instance.key(), "settings": settings, "seed": seed}, sort_keys=True)
    digest = hashlib.sha256(key.encode()).hexdigest()[:12]
    what = settings.get("method") or "agent"
    return re.sub(r"[^A-Za-z0-9_.+-]", "_", f"{instance.name}-{what}-s{seed}-{digest}")


def plan_runs(suite: Suite) -> list[RunSpec]:
    """Every run of ``suite``, instance-major, then method entries, then seeds."""
    runs = []
    for instance in suite.instances:
        for method in suite.methods:
            settings = method.settings()
            for seed in suite.seeds:
                run_id = make_run_id(instance, method.key(), seed)
                runs.append(RunSpec(run_id, instance, method.label, settings, seed))
    return runs
