"""Collision verdicts of a search graph, persisted per instance so later runs skip the checks.

A :class:`VerdictStore` keeps one file per graph in a folder, ``<key>.npz``, where the key
(:func:`verdict_key`) is a hash of everything that can change a verdict or the vertex layout:
the instance's content (its JSON form: cell, home, goals), the collision mode and margin, the
table grid (and a tilt-rotate cell's tilt grid) and spin steps of the graph, the number of
vertices of every goal and :data:`armtable.planners.cell.moves.VERDICT_VERSION`. A stored
verdict is therefore the one the kernel would compute: a store only changes what a query costs, never its answer.

Only known verdicts are stored (sparse: per goal pair, flat indices and 1 = free / 2 = colliding).
:meth:`VerdictStore.save` merges with what the file holds (another process may have added
verdicts) and writes atomically; two processes saving at once lose at most each other's
newest verdicts, never correctness.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
from pathlib import Path

import numpy as np

from armtable.planners.cell.moves import VERDICT_VERSION
from armtable.planners.fileio import check_zip_sizes, write_atomic
from armtable.planners.problem.instance import Instance
from armtable.planners.search.graph import HOME, VIA, SearchGraph

__all__ = ["VerdictStore", "verdict_key"]


def verdict_key(instance: Instance, graph: SearchGraph) -> str:
    """The hex digest that names ``graph``'s verdict file (see the module docstring)."""
    poses = graph.candidates.poses
    angles = np.unique(poses[:, -1])
    content = {
        "instance": instance.to_dict(),
        "collision": graph.collision,
        "margin": graph.margin,
        "angles": [len(angles), float(angles[0]), float(angles[-1])],
        "spin_step": graph.spin_step,
        "vertices": [len(q) for q in graph.q] + [len(graph.via_q)],
        "verdict_version": VERDICT_VERSION,
    }
    if graph.candidates.n_positioner == 2:  # a rotary cell's key stays what it was
        tilts = np.unique(poses[:, 0])
        content["tilts"] = [len(tilts), float(tilts[0]), float(tilts[-1])]
    return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()[:32]


class VerdictStore:
    """Verdict files in ``folder`` (created on first save); see the module docstring."""

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.folder = Path(folder)

    def path(self, key: str) -> Path:
        return self.folder / f"{key}.npz"

    def _read(self, key: str) -> dict[tuple[int, int], tuple[np.ndarray, np.ndarray]]:
        path = self.path(key)
        if not path.is_file():
            return {}
        try:
            check_zip_sizes(path, "verdicts")  # a damaged size must not be allocated (npz is a zip)
            with np.load(path) as data:
                out = {}
                for name in data.files:
                    if name.startswith("i_"):
                        ga, gb = (int(x) for x in name[2:].split("_"))
                        out[(ga, gb)] = (data[name], data[f"v_{name[2:]}"])
                return out
        except Exception:  # a damaged cache file can fail in any way; it costs only a recomputation
            return {}

    def load(self, graph: SearchGraph, key: str) -> int:
        """Put the stored verdicts of ``key`` into ``graph``; returns how many were loaded."""
        loaded = 0
        valid_goals = {HOME, VIA, *range(len(graph.q))}
        for (ga, gb), (flat, value) in self._read(key).items():
            if ga not in valid_goals or gb not in valid_goals:
                continue
            m = graph.state(ga, gb)  # may be a transposed view: index it by (row, column)
            if len(flat) != len(value) or (len(flat) and (flat.max() >= m.size or flat.min() < 0)):
                continue  # not this layout's: ignore (the key makes this a damaged file)
            if not np.isin(value, (1, 2)).all():
                continue
            rows, cols = np.divmod(flat.astype(np.int64), m.shape[1])
            unknown = m[rows, cols] == 0
            graph.record_verdicts(ga, gb, rows[unknown], cols[unknown], value[unknown])
            loaded += int(unknown.sum())
        return loaded

    def save(self, graph: SearchGraph, key: str) -> int:
        """Merge ``graph``'s known verdicts into the file of ``key`` (atomically); returns the file's count."""
        stored = self._read(key)
        arrays: dict[str, np.ndarray] = {}
        count = 0
        pairs = graph.verdict_matrices()
        for pair in set(pairs) | set(stored):
            flat = np.zeros(0, dtype=np.int64)
            value = np.zeros(0, dtype=np.int8)
            if pair in pairs:
                m = np.ascontiguousarray(pairs[pair]).reshape(-1)
                flat = np.flatnonzero(m)
                value = m[flat]
            if pair in stored:
                old_flat, old_value = stored[pair]
                extra = ~np.isin(old_flat, flat)
                flat = np.concatenate([flat, old_flat[extra]])
                value = np.concatenate([value, old_value[extra]])
            if len(flat):
                name = f"{pair[0]}_{pair[1]}"
                arrays[f"i_{name}"], arrays[f"v_{name}"] = flat.astype(np.int32), value.astype(np.int8)
                count += len(flat)
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        write_atomic(self.path(key), buf.getvalue())
        return count
