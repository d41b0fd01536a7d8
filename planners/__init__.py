"""Planning for a 6-axis arm working with a 1-axis rotary table; no Gymnasium in here.

Modules, from the bottom up:

- :mod:`planners.transforms` - rotations and rigid transforms, vectorised;
- :mod:`planners.cell` - the cell model (arm, table, boxes) and the paper's default cell;
- :mod:`planners.kinematics` - OPW forward and inverse kinematics over a batch axis;
- :mod:`planners.collision` - batched separating-axis test, move checker, python-fcl backend;
- :mod:`planners.candidates` - every configuration of every goal at every table angle;
- :mod:`planners.instance`, :mod:`planners.fileio` - the instance format and safe file I/O;
- :mod:`planners.generator` - the paper's objects and random objects from a seed;
- :mod:`planners.ordering` - face clusters, 2-opt cluster order, LKH inside clusters;
- :mod:`planners.urdf` - the cell as URDF.

Units are SI throughout: metres, radians, seconds.
"""

__all__ = [
    "candidates",
    "cell",
    "collision",
    "fileio",
    "generator",
    "instance",
    "kinematics",
    "ordering",
    "transforms",
    "urdf",
]
