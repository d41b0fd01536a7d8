"""A pruned candidate set: per goal, the configurations that are not far off from every other goal.

Used by ``gtsp_lkh`` (:mod:`armtable.planners.methods.gtsp_lkh`), whose generalised TSP over every
candidate (about 250 per goal) would be far too large for LKH.

Rule ("far-off" configurations removed): a vertex ``v`` of goal g scores the sum of its
``neighbours`` cheapest moves to other goals, each to that goal's nearest configuration
(home counts as a goal; :func:`~armtable.planners.search.matrix.point_group_times`). A vertex
whose nearest goals are all far from it cannot make a short tour at its goal. Each goal keeps its
``per_goal`` best-scoring vertices (ties by index), plus the vertices given in ``keep`` (e.g. a
known plan's, so that plan is in the pruned set). On the paper's obj1, ``neighbours = 4`` put 68 %
of a 30-s ``joint`` plan's configurations among their goal's 40 best (of ~250); 2 put 48 % and 8 fewer.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from armtable.planners.search.graph import SearchGraph
from armtable.planners.search.matrix import point_group_times

__all__ = ["far_off_scores", "prune_vertices"]


def far_off_scores(graph: SearchGraph, neighbours: int = 4) -> list[np.ndarray]:
    """Per goal, ``(V_g,)`` the score of each vertex (s): the sum of its ``neighbours`` cheapest moves to
    other goals (home included), each goal once."""
    if neighbours < 1:
        raise ValueError(f"neighbours must be >= 1, got {neighbours}")
    out = []
    for block in point_group_times(graph):
        k = min(neighbours, block.shape[1] - 1)
        out.append(np.sort(block, axis=1)[:, :k].sum(axis=1))
    return out


def prune_vertices(
    graph: SearchGraph, per_goal: int, neighbours: int = 4, keep: Sequence[Sequence[int]] | None = None
) -> list[np.ndarray]:
    """Per goal, the sorted vertex indices kept: its ``per_goal`` best by :func:`far_off_scores`, and ``keep[g]``."""
    if per_goal < 1:
        raise ValueError(f"per_goal must be >= 1, got {per_goal}")
    out = []
    for g, score in enumerate(far_off_scores(graph, neighbours)):
        best = np.argsort(score, kind="stable")[:per_goal]
        extra = np.asarray(keep[g] if keep is not None else [], dtype=np.int64)
        out.append(np.union1d(best, extra).astype(np.int64))
    return out
