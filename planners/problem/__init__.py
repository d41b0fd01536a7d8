"""The problem: instances (goals on a workpiece in a cell), their generators and candidates.

- :mod:`armtable.planners.problem.instance` - :class:`Instance`, the ``armtable-instance/1`` format;
- :mod:`armtable.planners.problem.generator` - the paper's objects, random objects from a seed,
  :func:`resolve_instance` (a file or a paper object name);
- :mod:`armtable.planners.problem.candidates` - every configuration of every goal at every table
  angle (IK x static collision filter) and the fine table grid :data:`FINE_STEP`.
"""

from armtable.planners.problem.candidates import FINE_STEP
from armtable.planners.problem.generator import paper_instance, random_instance, resolve_instance
from armtable.planners.problem.instance import Goal, Instance, load_instance, save_instance

__all__ = ["FINE_STEP", "Goal", "Instance", "load_instance", "paper_instance", "random_instance", "resolve_instance",
           "save_instance"]  # fmt: skip
