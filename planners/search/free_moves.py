"""The cheapest collision-free move between every two goals, found lazily: the free-move matrix.

Entry ``(a, b)`` of the matrix (node 0 is home, node ``g + 1`` goal ``g``) is the time of the
cheapest *collision-free* move between any configuration of a and any of b, or, when cheaper,
of the cheapest detour through a via point (:data:`~armtable.planners.search.graph.VIA`, the arm's
home pose at any table angle, as the paper pipelines route a move that has no free straight line):
``hv[a] + hv[b]``, each ``hv`` the cheapest free move from that node to any via point (and
never below the cheapest straight move between the two, by the triangle inequality). Every
transition of every plan the searches can return costs at least this entry, so a tour bound on
the matrix bounds T.

Finding every entry exactly takes millions of checks (on obj1, 3.3 M moves: most cheap moves
between two goals collide), so :class:`FreeMoveMatrix` holds a *lower bound* of each entry and
refines only the entries a caller asks for. The bound of a pair is the cheapest move not known to
collide (the graph's shared verdict cache, :meth:`SearchGraph.state`, so the moves a search has
checked come for free); refining checks the ``chunk`` cheapest of the moves not known to collide,
in one batched call over all the pairs asked for, and doubles that pair's chunk for next time.
An entry is *settled* when its cheapest move not known to collide is known to be free (or the
via detour is no dearer): then it is exact.

Units: seconds (move times under the graph's time model).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from armtable.planners.search.graph import HOME, VIA, SearchGraph
from armtable.planners.search.matrix import goal_distance_matrix, pair_move_times

__all__ = ["FIRST_CHUNK", "SORTED_BYTES", "FreeMoveMatrix"]

#: Moves checked the first time a pair is refined; doubled at each later refinement of the pair.
FIRST_CHUNK: int = 32
#: Memory for the sorted move lists of pairs refined more than once (bytes); past it, pairs are partitioned.
SORTED_BYTES: int = 512 * 1024**2


class FreeMoveMatrix:
    """Lower bounds on the cheapest collision-free move between every two nodes (home + goals).

    ``matrix()`` is ``(N + 1, N + 1)`` (s), symmetric, and never above the true cheapest free
    move (or via detour) of any pair; :meth:`refine` raises entries towards their true value.
    ``examined`` counts the moves looked at by refinements (cached verdicts included), so a
    budget on it is deterministic whatever the cache held.
    """

    def __init__(self, graph: SearchGraph) -> None:
        self.graph = graph
        self.nodes: list[int] = [HOME, *range(len(graph.q))]
        n = len(self.nodes)
        self.direct = goal_distance_matrix(graph)
        self.cheapest = self.direct.copy()  # a via detour costs at least the straight move (triangle inequality)
        self.direct_settled = np.eye(n, dtype=bool)
        self.chunk = np.full((n, n), FIRST_CHUNK, dtype=np.int64)
        # The via detour's legs: the cheapest move from each node to any via point, refined the same way.
        has_via = len(graph.via_q) > 0
        self.via = np.array([pair_move_times(graph, g, VIA).min() if has_via else np.inf for g in self.nodes])
        self.via_settled = np.full(n, not has_via)
        self.via_chunk = np.full(n, FIRST_CHUNK, dtype=np.int64)
        self.examined = 0
        self._refined: dict[tuple[int, int], int] = {}
        self._sorted: dict[tuple[int, int], list] = {}  # pair -> [sorted flat move indices, cursor]
        self._sorted_bytes = 0

    def _goal(self, i: int) -> int:
        return VIA if i < 0 else self.nodes[i]

    def _open_moves(self, i: int, j: int, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The ``k + 1`` cheapest moves of pair ``(i, j)`` not known to collide, cheapest first: flat indices, costs.

        A pair refined for the first time is partitioned; from its second refinement on, its moves
        are sorted once and kept (int32, under :data:`SORTED_BYTES` in all) with a cursor before
        which every move is known to collide.
        """
        ga, gb = self._goal(i), self._goal(j)
        qa, qb = self.graph.vertices(ga), self.graph.vertices(gb)
        state = self.graph.state(ga, gb).ravel()
        key = (i, j)
        if key not in self._sorted and self._refined.get(key, 0) >= 1 and self._sorted_bytes < SORTED_BYTES:
            cost = self.graph.pairwise_move_time(qa, qb).ravel()
            self._sorted[key] = [np.argsort(cost, kind="stable").astype(np.int32), 0]
            self._sorted_bytes += 4 * len(cost)
        self._refined[key] = self._refined.get(key, 0) + 1
        if key in self._sorted:
            order, cursor = self._sorted[key]
            window = max(4 * (k + 1), 1024)
            while True:  # a window of the sorted moves from the cursor, grown until it holds k + 1 open ones
                rest = order[cursor : cursor + window]
                is_open = state[rest] != 2
                if is_open.sum() > k or cursor + window >= len(order):
                    break
                window *= 2
            open_ = rest[is_open]
            self._sorted[key][1] = cursor + int(np.argmax(is_open)) if len(open_) else cursor + len(rest)
            open_ = open_[: k + 1].astype(np.int64)
            ia, ib = np.unravel_index(open_, (len(qa), len(qb)))
            return open_, self.graph.move_time(qa[ia], qb[ib])
        cost = self.graph.pairwise_move_time(qa, qb).ravel()
        open_ = np.flatnonzero(state != 2)
        if len(open_) > k + 1:
            open_ = open_[np.argpartition(cost[open_], k)[: k + 1]]
        open_ = open_[np.argsort(cost[open_], kind="stable")]
        return open_, cost[open_]

    def _refine_pairs(self, pairs: Sequence[tuple[int, int]], chunks: np.ndarray) -> list[tuple[float, bool]]:
        """Check the ``chunks[k]`` cheapest moves not known to collide of each pair, in one batch.

        Returns, per pair, its new lower bound (s) and whether it is settled (exact): the cheapest
        free move of the chunk if it has one (every cheaper open move is in the chunk and collides),
        else the cheapest open move after the chunk.
        """
        requests, chunks_of, nexts = [], [], []
        for (i, j), k in zip(pairs, chunks, strict=True):
            open_, cost = self._open_moves(i, j, int(k))
            chunk, after = open_[:k], (float(cost[k]) if len(open_) > k else np.inf)
            shape = (len(self.graph.vertices(self._goal(i))), len(self.graph.vertices(self._goal(j))))
            ia, ib = np.unravel_index(chunk, shape)
            requests.append((self._goal(i), self._goal(j), ia, ib))
            chunks_of.append(cost[:k])
            nexts.append(after)
            self.examined += len(chunk)
        out = []
        for hit, cost, after in zip(self.graph.check(requests, distinct=True), chunks_of, nexts, strict=True):
            free = np.flatnonzero(~hit)
            out.append((float(cost[free[0]]), True) if len(free) else (after, not np.isfinite(after)))
        return out

    def _detour(self) -> np.ndarray:
        """``(N + 1, N + 1)`` lower bounds (s) on a via detour: its two legs, and never below the straight move."""
        return np.maximum(self.via[:, None] + self.via[None, :], self.cheapest)

    def matrix(self) -> np.ndarray:
        """``(N + 1, N + 1)`` lower bounds (s): the direct bound or the via detour, whichever is lower."""
        m = np.minimum(self.direct, self._detour())
        np.fill_diagonal(m, 0.0)
        return m

    def settled(self) -> np.ndarray:
        """``(N + 1, N + 1)`` bool: entries of :meth:`matrix` that are exact."""
        via = self._detour()
        via_exact = self.via_settled[:, None] & self.via_settled[None, :] & (via <= self.direct)
        return (self.direct_settled & (self.direct <= via)) | via_exact

    def refine(self, pairs: Sequence[tuple[int, int]]) -> int:
        """Refine the unsettled entries among ``pairs`` (node indices, either order); returns how many.

        An entry whose via detour is below its direct bound has the detour's legs refined (those not
        exact yet), else its direct moves; all in one batched check.
        """
        done = self.settled()
        todo = sorted({(min(i, j), max(i, j)) for i, j in pairs if i != j and not done[i, j]})
        if not todo:
            return 0
        direct, legs = [], set()
        detour = self._detour()
        for i, j in todo:
            if detour[i, j] < self.direct[i, j]:
                legs.update(k for k in (i, j) if not self.via_settled[k])
            else:
                direct.append((i, j))
        legs_ = sorted(legs)
        work = direct + [(k, -1) for k in legs_]
        chunks = np.array([self.chunk[i, j] for i, j in direct] + [self.via_chunk[k] for k in legs_], dtype=np.int64)
        results = self._refine_pairs(work, chunks)
        for (i, j), (value, settled) in zip(direct, results[: len(direct)], strict=True):
            self.direct[i, j] = self.direct[j, i] = max(value, self.direct[i, j])
            self.direct_settled[i, j] = self.direct_settled[j, i] = settled
            self.chunk[i, j] = self.chunk[j, i] = 2 * self.chunk[i, j]
        for k, (value, settled) in zip(legs_, results[len(direct) :], strict=True):
            self.via[k], self.via_settled[k] = max(value, self.via[k]), settled
            self.via_chunk[k] *= 2
        return len(todo)
