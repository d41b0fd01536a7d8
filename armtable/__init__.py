"""armtable: plan a robot arm working together with a rotary positioning table.

The importable layers are :mod:`planners` (cell model, kinematics, collision, search),
:mod:`envs` (Gymnasium), :mod:`agents` (learning) and :mod:`experiments` (comparisons);
this package holds only the ``armtable`` command line.
"""

__version__ = "0.1.0"
__all__ = ["__version__"]
