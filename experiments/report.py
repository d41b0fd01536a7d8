"""report.md and the figures of an output folder, rebuilt from its results.csv alone.

The report has: what was run; T and calc time as method x object tables (the data of Figs. 6
and 7; the best per object in bold); the paper's findings with the verdict the data give
(:mod:`armtable.experiments.findings`); the figures (:mod:`armtable.experiments.figures`); the failed runs. It
holds nothing but what results.csv holds, so rebuilding it gives the same file.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path

from armtable.experiments.figures import draw_figures
from armtable.experiments.findings import paper_findings
from armtable.experiments.records import RunRecord, read_results
from armtable.experiments.summary import Summary, summarize
from armtable.planners.fileio import InputError, write_atomic

__all__ = ["build_report", "render_report"]


def _table(s: Summary, value: Callable[[str, str], float | None], digits: int) -> list[str]:
    head = "| method | " + " | ".join(f"{i} (N={s.n_goals[i]})" for i in s.instances) + " |"
    lines = [head, "|---" * (len(s.instances) + 1) + "|"]
    best = {}
    for i in s.instances:
        vals = [v for m in s.methods if (v := value(i, m)) is not None]
        best[i] = min(vals) if vals else None
    for m in s.methods:
        cells = []
        for i in s.instances:
            v, c = value(i, m), s.cell(i, m)
            text = "-" if v is None else f"{v:.{digits}f}"
            if v is not None and v == best[i] and len(s.methods) > 1:
                text = f"**{text}**"
            if c is not None and c.valid < c.runs:
                text += f" ({c.runs - c.valid} failed)"
            cells.append(text)
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return lines


def _limits(records: list[RunRecord]) -> str:
    limits = sorted({r.settings["time_limit"] for r in records if "time_limit" in r.settings})
    return ", ".join(f"{x:g} s" for x in limits) or "-"


def _md(text: str) -> str:
    return text.replace("|", "\\|")


def render_report(records: list[RunRecord], figures: list[str]) -> str:
    """The Markdown of the report for ``records`` (results.csv rows), linking ``figures``."""
    s = summarize(records)
    valid = sum(r.valid for r in records)
    reached = sum(bool(r.time_limit_reached) for r in records)
    seeds = sorted({r.seed for r in records})
    out = [
        "# Experiment report",
        "",
        f"From `results.csv`: {len(records)} runs, {valid} valid, {len(records) - valid} failed; "
        f"{len(s.instances)} instances x {len(s.methods)} methods x {len(seeds)} seed(s)"
        f" ({', '.join(map(str, seeds))}).",
        f"Calculation-time limit per run: {_limits(records)}; {reached} run(s) reached it"
        + (" (their T may be worse than with more time)." if reached else "."),
        "Every solution was checked by the shared verifier (`armtable.planners.verify.verify_solution`, python-fcl).",
        "Calculation time = candidate set-up (IK and static collision filter) + search, in seconds;"
        " with several seeds the cells are means.",
        "",
        "## Working time T [s] (Fig. 6)",
        "",
        *_table(s, s.T, 4),
        "",
        "## Calculation time [s] (Fig. 7)",
        "",
        *_table(s, s.calc, 1),
        "",
        "## The paper's findings (section V-B), checked on these data",
        "",
        "| # | finding | paper | here | verdict |",
        "|---|---|---|---|---|",
    ]
    for k, f in enumerate(paper_findings(s), start=1):
        out.append(f"| {k} | {_md(f.claim)} | {_md(f.paper)} | {_md(f.here)} | **{f.verdict}** |")
    out += ["", "Verdicts count the (object, method) comparisons the data allow; `n/a`: a method or object is "
            "missing. Methods are matched by label, objects by name.", ""]  # fmt: skip
    if figures:
        out += ["## Figures", "", *[f"![{name}]({name})" for name in figures], ""]
    else:
        out += ["## Figures", "", "Not drawn: matplotlib is not installed (`pip install 'armtable[viz]'`).", ""]
    failed = [r for r in records if not r.valid]
    if failed:
        out += ["## Failed runs", "", "| instance | method | seed | status | error |", "|---|---|---|---|---|"]
        out += [f"| {r.instance} | {r.method} | {r.seed} | {r.status} | {_md(r.error)} |" for r in failed]
        out.append("")
    settings = {r.method: r.settings for r in records}
    out += ["## Method settings", "", "| method | settings |", "|---|---|"]
    out += [f"| {m} | `{json.dumps(v, sort_keys=True)}` |" for m, v in settings.items()]
    return "\n".join(out) + "\n"


def build_report(out_dir: str | os.PathLike[str]) -> Path:
    """Rebuild ``out_dir``/report.md and the figures from ``out_dir``/results.csv; returns report.md."""
    import importlib.util

    out = Path(out_dir)
    records = read_results(out / "results.csv")
    if not records:
        raise InputError(out / "results.csv", "", "no runs yet")
    figures: list[str] = []
    if importlib.util.find_spec("matplotlib") is not None:
        figures = [p.name for p in draw_figures(summarize(records), out)]
    return write_atomic(out / "report.md", render_report(records, figures))
