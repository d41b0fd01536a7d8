"""Planning for a 6-axis arm working with a 1-axis rotary table; no Gymnasium, torch or argparse.

The layers, from the bottom up (each imports only those before it):

- :mod:`armtable.planners.cell` - transforms, the cell model, kinematics, collision, URDF;
- :mod:`armtable.planners.problem` - instances, generators, candidate configurations;
- :mod:`armtable.planners.ordering` - the paper's face clusters, the TSP backends (LKH through elkai,
  OR-Tools), tours, baselines;
- :mod:`armtable.planners.search` - the layered graph (one builder), GM, DM, their kernels;
- :mod:`armtable.planners.solution` - :class:`Solution`, the solution format, shared stats;
- :mod:`armtable.planners.methods` - the method registry: Table II, ``joint``, the peers;
- :mod:`armtable.planners.bound`, :mod:`armtable.planners.verify` - analysis: a lower bound on
  T, and the one verifier of a solution;
- :mod:`armtable.planners.fileio` - safe, atomic file I/O and the one-line input error.

Units are SI throughout: metres, radians, seconds.
"""

from armtable.planners.methods import make_options, solve
from armtable.planners.problem import Instance
from armtable.planners.solution import Solution
from armtable.planners.verify import verify_solution

__all__ = ["Instance", "Solution", "make_options", "solve", "verify_solution"]
