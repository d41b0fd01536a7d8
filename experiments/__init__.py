"""Experiment suites that compare planners and agents (to come: issue 6).

``armtable experiments run SUITE`` will run the paper's Table II comparison and the learning
comparison in parallel, resumably, and redraw the paper's figures.
"""

__all__: list[str] = []
