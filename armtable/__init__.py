"""armtable: plan a robot arm working together with a rotary positioning table.

The importable layers are :mod:`armtable.planners` (cell model, kinematics, collision, search),
:mod:`armtable.envs` (Gymnasium), :mod:`armtable.agents` (learning) and :mod:`armtable.experiments` (comparisons);
this package holds only the ``armtable`` command line.
"""

__version__ = "0.1.0"
__all__ = ["__version__"]
