"""Base placement runs: records in a folder, parallel evaluation through the backends, heat map.

- :mod:`~armtable.experiments.placement.records` - ``evaluations.csv`` and ``placement.json``;
- :mod:`~armtable.experiments.placement.runner` - :class:`PlacementRun`, the search end to end;
- :mod:`~armtable.experiments.placement.heatmap` - ``heatmap.png``.
"""

from armtable.experiments.placement.records import EvalLog, EvalRecord
from armtable.experiments.placement.runner import (
    NoReachableBaseError,
    PlacementResult,
    PlacementRun,
    PlacementSettings,
)

__all__ = ["EvalLog", "EvalRecord", "NoReachableBaseError", "PlacementResult", "PlacementRun", "PlacementSettings"]
