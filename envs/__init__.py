"""Gymnasium environments over the armtable planners (to come: issue 4).

This package will adapt the cell model and the coordination solver of :mod:`planners` to
Gymnasium: ``armtable/GoalOrdering-v0`` (the agent picks the next goal) and
``armtable/TableAngle-v0`` (the agent picks the table angle and IK branch of the next goal),
with the solver as the cost oracle. Importing the package will register both ids.
"""

__all__: list[str] = []
