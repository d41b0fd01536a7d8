"""The paper's Figs. 6 and 7 redrawn from a results summary, and calc time against N.

- ``fig6_working_time.png``: working time T per method per object, grouped bars (Fig. 6);
- ``fig7_calc_time.png``: calculation time per method per object, grouped bars (Fig. 7);
- ``scaling_calc_time.png``: calculation time against N, one line per method (mean over the
  instances of each N), log scale.

matplotlib (the ``viz`` extra) is imported inside the functions that draw. They use
``matplotlib.figure.Figure`` with the Agg canvas, not pyplot: no global state, no display
needed. Each PNG is written atomically. A missing value (no valid run) is a missing bar, marked
with an ``x`` on the axis.
"""

from __future__ import annotations

import io
from collections.abc import Callable
from pathlib import Path

import numpy as np

from armtable.experiments.summary import Summary
from armtable.planners.fileio import write_atomic

__all__ = ["FIGURES", "draw_figures", "save_png"]

#: File names of the figures, in the order they appear in the report.
FIGURES = ("fig6_working_time.png", "fig7_calc_time.png", "scaling_calc_time.png")


def _figure(width: float, height: float):  # -> (Figure, Axes)
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    return fig, fig.subplots()


def _colors():
    import matplotlib

    return matplotlib.colormaps["tab10"]


def save_png(fig, path: Path, dpi: int = 130) -> None:
    """Write a matplotlib figure as PNG atomically (temp file, then rename)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    write_atomic(path, buffer.getvalue())


def _log_axis(ax) -> None:
    """A log y axis labelled 1, 2, 3, 5, 10 ... rather than powers of ten."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ax.set_yscale("log")
    ax.yaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 3.0, 5.0)))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.yaxis.set_minor_formatter(NullFormatter())


def _label(s: Summary, instance: str) -> str:
    return f"{instance}\nN={s.n_goals[instance]}"


def _grouped_bars(s: Summary, value: Callable[[str, str], float | None], ylabel: str, title: str, path: Path) -> None:
    methods, instances = s.methods, s.instances
    width = 0.8 / max(1, len(methods))
    fig, ax = _figure(max(6.0, 1.3 * len(instances) + 2.5), 4.2)
    colors = _colors()
    x = np.arange(len(instances))
    values = np.array([[value(i, m) if value(i, m) is not None else np.nan for i in instances] for m in methods])
    finite = values[np.isfinite(values)]
    bottom = 0.0
    if finite.size and "working time" in ylabel:  # T differs by a few %: show the top of the bars
        bottom = float(np.floor(0.9 * finite.min() * 2) / 2)
    for k, m in enumerate(methods):
        offset = (k - (len(methods) - 1) / 2) * width
        v = values[k]
        ax.bar(x + offset, np.where(np.isfinite(v), v - bottom, 0.0), width, bottom=bottom, label=m.upper(),
               color=colors(k % 10), edgecolor="black", linewidth=0.4)  # fmt: skip
        missing = ~np.isfinite(v)
        ax.plot(x[missing] + offset, np.full(missing.sum(), bottom), "x", color="black", markersize=6)
    ax.set_xticks(x, [_label(s, i) for i in instances])
    ax.set_ylabel(ylabel if bottom == 0 else f"{ylabel} (axis from {bottom:g} s)")
    ax.set_title(title)
    if finite.size:
        ax.set_ylim(
            bottom, float(finite.max()) * 1.08 if bottom == 0 else finite.max() + 0.08 * (finite.max() - bottom)
        )
    ax.grid(axis="y", alpha=0.3)
    ax.set_axisbelow(True)
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, title="method", title_fontsize=8)
    save_png(fig, path)


def _scaling(s: Summary, path: Path) -> None:
    sizes = sorted(set(s.n_goals.values()))
    fig, ax = _figure(7.0, 4.2)
    colors = _colors()
    for k, m in enumerate(s.methods):
        means = []
        for n in sizes:
            v = [c for i in s.instances if s.n_goals[i] == n and (c := s.calc(i, m)) is not None and c > 0]
            means.append(float(np.mean(v)) if v else np.nan)
        ax.plot(sizes, means, "o-", label=m.upper(), color=colors(k % 10))
        pts = [(s.n_goals[i], c) for i in s.instances if (c := s.calc(i, m)) is not None and c > 0]
        if pts:
            ax.scatter(*zip(*pts, strict=True), s=12, color=colors(k % 10), alpha=0.45)
    _log_axis(ax)
    ax.set_xticks(sizes)
    ax.set_xlabel("number of goals N")
    ax.set_ylabel("calculation time [s] (log scale)")
    ax.set_title("Calculation time against N (dots: instances, lines: mean)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, title="method", title_fontsize=8)
    save_png(fig, path)


def draw_figures(s: Summary, out_dir: str | Path) -> list[Path]:
    """Write the figures of the module docstring into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    paths = [out / name for name in FIGURES]
    _grouped_bars(s, s.T, "working time T [s]", "Fig. 6: working time of the search methods", paths[0])
    _grouped_bars(s, s.calc, "calculation time [s]", "Fig. 7: calculation time of the search methods", paths[1])
    _scaling(s, paths[2])
    return paths
