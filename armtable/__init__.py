"""armtable: plan a robot arm working together with a rotary positioning table.

The importable layers are :mod:`armtable.planners` (cell model, kinematics, collision, search),
:mod:`armtable.envs` (Gymnasium), :mod:`armtable.agents` (learning) and :mod:`armtable.experiments` (comparisons);
this package holds only the ``armtable`` command line.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("armtable")  # the one version: pyproject.toml's
except PackageNotFoundError:  # a source tree that is not installed
    __version__ = "0+unknown"
__all__ = ["__version__"]
