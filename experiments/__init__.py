"""Experiment suites that compare planners (and, later, agents): run, resume, report.

``armtable experiments run SUITE --out DIR`` runs a suite (the paper's Table II comparison,
``paper``; the learning comparison, ``learning``; or a YAML file of your own) in parallel and
resumably, checks every solution with the shared verifier, and writes results.csv, report.md
and the paper's Figs. 6 and 7 redrawn. ``armtable experiments report DIR`` rebuilds the report
from results.csv alone.

Modules, in the order a run goes through them:

- :mod:`armtable.experiments.suite` (with :mod:`armtable.experiments.fields`) - the suite YAML schema;
- :mod:`armtable.experiments.plan` - the runs of a suite and their deterministic ids;
- :mod:`armtable.experiments.worker` - one run: build, solve, verify;
- :mod:`armtable.experiments.backends` - serial, local processes, Ray;
- :mod:`armtable.experiments.records`, :mod:`armtable.experiments.store` - run records, results.csv, the folder;
- :mod:`armtable.experiments.progress` - the progress display;
- :mod:`armtable.experiments.runner` - :func:`run_suite`, the whole run;
- :mod:`armtable.experiments.summary`, :mod:`armtable.experiments.findings`, :mod:`armtable.experiments.figures`,
  :mod:`armtable.experiments.report` - the report;
- :mod:`armtable.cli.experiments` - the ``armtable.experiments`` subcommand (:func:`register`).

Importing the package is cheap (the ``armtable`` parser imports :mod:`armtable.cli.experiments`); the
names below load their module on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["Runner", "RunnerOptions", "Suite", "build_report", "load_suite", "register", "run_suite"]

_WHERE = {
    "Runner": "armtable.experiments.runner",
    "RunnerOptions": "armtable.experiments.runner",
    "run_suite": "armtable.experiments.runner",
    "Suite": "armtable.experiments.suite",
    "load_suite": "armtable.experiments.suite",
    "build_report": "armtable.experiments.report",
    "register": "armtable.cli.experiments",
}


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module 'experiments' has no attribute {name!r}")
    return getattr(importlib.import_module(_WHERE[name]), name)
