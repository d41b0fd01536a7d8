"""Learning curves of ``armtable train`` runs: validation T against training steps, baselines as lines.

A run directory's ``learning_curve.json`` is a list of points, one per validation:
``{"steps", "mean_working_time_s", "finished", "mean_return"}`` for MaskablePPO
(:mod:`armtable.agents.ppo`: every validation object once, the deterministic policy) or
``{"steps", "validation_cost_s", "cost"}`` for the pointer (:mod:`armtable.agents.reinforce`:
greedy decoding; ``cost`` ``"gm"`` is T, ``"matrix"`` the matrix tour). Baselines drawn as
horizontal lines come from the run's ``summary.json`` (PPO: ``validation_teacher``, the
teacher on the same validation objects: greedy_move in GoalOrdering, DM in TableAngle) or are given.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from armtable.experiments.figures import save_png
from armtable.planners.fileio import InputError

__all__ = ["learning_curve_png", "read_curve"]


def read_curve(run: str | Path) -> tuple[list[dict], dict]:
    """The points of ``run/learning_curve.json`` and ``run/summary.json`` (empty if absent).

    :class:`InputError` naming the file if the curve is missing or not a list of points with ``steps``.
    """
    run = Path(run)
    path = run / "learning_curve.json"
    try:
        points = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        reason = f"not readable ({type(exc).__name__}): is {run} a training run?"
        raise InputError(path, "learning_curve", reason) from None
    if not isinstance(points, list) or not all(isinstance(p, dict) and "steps" in p for p in points):
        raise InputError(path, "learning_curve", "expected a list of points with 'steps'")
    summary_path = run / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.is_file() else {}
    return points, summary if isinstance(summary, dict) else {}


def learning_curve_png(run: str | Path, out: str | Path, *, title: str | None = None,
                       baselines: dict[str, float] | None = None) -> Path:  # fmt: skip
    """Draw ``run``'s validation T (s) against steps into ``out`` (PNG, written atomically).

    A point where some validation objects did not finish (``finished`` < 1) is drawn hollow and
    labelled with the share finished (its T is the mean over the finished ones). ``baselines``:
    label -> T (s), drawn as dashed lines beside the run's own (the teacher's on PPO runs).
    """
    from matplotlib.figure import Figure

    points, summary = read_curve(run)
    key = "mean_working_time_s" if points and "mean_working_time_s" in points[0] else "validation_cost_s"
    steps = np.array([p["steps"] for p in points], dtype=float)
    values = np.array([p.get(key, np.nan) for p in points], dtype=float)
    finished = np.array([p.get("finished", 1.0) for p in points], dtype=float)
    lines = dict(baselines or {})
    teacher = summary.get("validation_teacher", {})
    if isinstance(teacher, dict) and "mean_working_time_s" in teacher:
        share = teacher.get("finished", 1.0)
        name = "DM" if summary.get("env") == "table_angle" else "greedy_move"  # the teacher of each env
        label = f"{name} (teacher)" + ("" if share >= 1 else f", {share:.0%} finished")
        lines.setdefault(label, float(teacher["mean_working_time_s"]))
    fig = Figure(figsize=(7.0, 4.2), layout="constrained")
    ax = fig.subplots()
    full = finished >= 1
    ax.plot(steps, values, "-", color="tab:blue", alpha=0.6)
    ax.plot(steps[full], values[full], "o", color="tab:blue", label="validation (all finished)")
    if (~full).any():
        ax.plot(steps[~full], values[~full], "o", mfc="white", color="tab:blue", label="validation (some unfinished)")
    best = summary.get("best")
    if isinstance(best, dict) and key in best:
        ax.plot([best["steps"]], [best[key]], "*", color="tab:red", markersize=12, label="selected (best_model)")
    for k, (label, value) in enumerate(lines.items()):
        ax.axhline(value, linestyle="--", color=f"C{k + 2}", label=f"{label}: {value:.3f} s")
    cost = points[0].get("cost", "gm") if points else "gm"
    ax.set_xlabel("training steps (env steps; pointer: decoded goals)")
    ax.set_ylabel("mean validation T [s]" if cost == "gm" else "mean validation tour on the move-time matrix [s]")
    ax.set_title(title or f"Learning curve: {Path(run).name}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    path = Path(out)
    save_png(fig, path)
    return path
