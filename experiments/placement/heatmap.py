"""``heatmap.png`` of a placement run: T over the base's (x, y), from the scattered evaluations.

The feasible bases' T is interpolated linearly between them (scipy's ``griddata`` on their
Delaunay triangulation; blank outside their hull) and shown as filled colour over the region;
every evaluated base is a dot, infeasible ones a grey cross. With a yaw range, each (x, y) shows
its best T over the yaws evaluated there. Marked: the paper's base (Table I), the run's start
base if it differs, and the best base. Drawn with ``matplotlib.figure.Figure`` (no pyplot),
written atomically.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from armtable.experiments.figures import save_png
from armtable.experiments.placement.records import EvalRecord
from armtable.planners.placement import BasePose

__all__ = ["write_heatmap"]

#: Interpolation grid (points per axis).
_GRID = 120


def _best_per_xy(records: Sequence[EvalRecord]) -> tuple[np.ndarray, np.ndarray]:
    """``(P, 2)`` distinct feasible (x, y) (m) and ``(P,)`` the least T (s) at each."""
    best: dict[tuple[float, float], float] = {}
    for r in records:
        if r.feasible:
            key = (r.x_m, r.y_m)
            best[key] = min(best.get(key, np.inf), r.working_time_s)
    xy = np.array(list(best), dtype=float).reshape(-1, 2)
    return xy, np.array(list(best.values()), dtype=float)


def write_heatmap(path: str | Path, records: Sequence[EvalRecord], settings, *, start: BasePose,
                  paper: tuple[float, float], best: EvalRecord) -> Path:  # fmt: skip
    """Draw the heat map of ``records`` over the region of ``settings`` (a PlacementSettings)."""
    from matplotlib.figure import Figure
    from scipy.interpolate import griddata

    (x_lo, x_hi), (y_lo, y_hi) = settings.x, settings.y
    fig = Figure(figsize=(6.4, 5.2), layout="constrained")
    ax = fig.subplots()
    xy, t = _best_per_xy(records)
    centred = xy - xy.mean(axis=0) if len(xy) else xy
    if len(xy) >= 3 and np.linalg.matrix_rank(centred, tol=1e-9) == 2:
        gx, gy = np.meshgrid(np.linspace(x_lo, x_hi, _GRID), np.linspace(y_lo, y_hi, _GRID))
        grid = griddata(xy, t, (gx, gy), method="linear")
        image = ax.pcolormesh(gx, gy, grid, shading="auto", cmap="viridis")
        fig.colorbar(image, ax=ax, label=f"T (s), {settings.method}")
    feasible = [r for r in records if r.feasible]
    failed = [r for r in records if not r.feasible]
    if feasible:
        ax.scatter([r.x_m for r in feasible], [r.y_m for r in feasible], s=8, c="white", edgecolors="black",
                   linewidths=0.4, label=f"evaluated ({len(feasible)})", zorder=3)  # fmt: skip
    if failed:
        ax.scatter([r.x_m for r in failed], [r.y_m for r in failed], s=14, c="grey", marker="x", linewidths=0.8,
                   label=f"infeasible ({len(failed)})", zorder=3)  # fmt: skip
    ax.scatter([paper[0]], [paper[1]], s=120, marker="*", c="red", edgecolors="black", linewidths=0.6,
               label="paper's base (Table I)", zorder=4)  # fmt: skip
    if not np.allclose((start.x, start.y), paper, atol=1e-9):
        ax.scatter([start.x], [start.y], s=70, marker="D", c="orange", edgecolors="black", linewidths=0.6,
                   label="start base", zorder=4)  # fmt: skip
    ax.scatter([best.x_m], [best.y_m], s=110, marker="o", facecolors="none", edgecolors="magenta", linewidths=2.0,
               label=f"best: T = {best.working_time_s:.3f} s", zorder=5)  # fmt: skip
    ax.set_xlim(min(x_lo, paper[0]) - 0.01, max(x_hi, paper[0]) + 0.01)
    ax.set_ylim(min(y_lo, paper[1]) - 0.01, max(y_hi, paper[1]) + 0.01)
    ax.set_aspect("equal")
    ax.set_xlabel("base x (m)")
    ax.set_ylabel("base y (m)")
    yaw = "" if settings.yaw is None else f", best over yaw in [{settings.yaw[0]:.2f}, {settings.yaw[1]:.2f}] rad"
    ax.set_title(f"{settings.instance.name}: T of {settings.method} over the arm base{yaw}", fontsize=10)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.85)
    save_png(fig, Path(path))
    return Path(path)
