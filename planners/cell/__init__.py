"""The cell: rigid transforms, the arm/table/workpiece model, kinematics, collision, URDF.

- :mod:`armtable.planners.cell.transforms` - rotations and rigid transforms, vectorised;
- :mod:`armtable.planners.cell.model` - :class:`Cell` (arm, table, boxes) and the paper's default cell;
- :mod:`armtable.planners.cell.kinematics` - OPW forward and inverse kinematics over a batch axis;
- :mod:`armtable.planners.cell.collision` (+ ``collision_kernel``) - batched separating-axis
  test, the move check, the python-fcl backend;
- :mod:`armtable.planners.cell.urdf` - the cell as URDF.
"""

from armtable.planners.cell.model import ArmModel, Box, Cell, TableModel, default_cell

__all__ = ["ArmModel", "Box", "Cell", "TableModel", "default_cell"]
