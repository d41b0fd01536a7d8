"""Experiment suites that compare planners (and, later, agents): run, resume, report.

``armtable experiments run SUITE --out DIR`` runs a suite (the paper's Table II comparison,
``paper``; the learning comparison, ``learning``; or a YAML file of your own) in parallel and
resumably, checks every solution with the shared verifier, and writes results.csv, report.md
and the paper's Figs. 6 and 7 redrawn. ``armtable experiments report DIR`` rebuilds the report
from results.csv alone.

Modules, in the order a run goes through them:

- :mod:`experiments.suite` (with :mod:`experiments.fields`) - the suite YAML schema;
- :mod:`experiments.plan` - the runs of a suite and their deterministic ids;
- :mod:`experiments.worker` - one run: build, solve, verify;
- :mod:`experiments.backends` - serial, local processes, Ray;
- :mod:`experiments.records`, :mod:`experiments.store` - run records, results.csv, the folder;
- :mod:`experiments.progress` - the progress display;
- :mod:`experiments.runner` - :func:`run_suite`, the whole run;
- :mod:`experiments.summary`, :mod:`experiments.findings`, :mod:`experiments.figures`,
  :mod:`experiments.report` - the report;
- :mod:`experiments.cli` - the ``experiments`` subcommand (:func:`register`).

Importing the package is cheap (the ``armtable`` parser imports :mod:`experiments.cli`); the
names below load their module on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["Runner", "RunnerOptions", "Suite", "build_report", "load_suite", "register", "run_suite"]

_WHERE = {
    "Runner": "experiments.runner",
    "RunnerOptions": "experiments.runner",
    "run_suite": "experiments.runner",
    "Suite": "experiments.suite",
    "load_suite": "experiments.suite",
    "build_report": "experiments.report",
    "register": "experiments.cli",
}


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module 'experiments' has no attribute {name!r}")
    return getattr(importlib.import_module(_WHERE[name]), name)
