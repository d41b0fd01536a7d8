"""The paper's findings (section V-B and the conclusion), checked against a results summary.

Each finding is a set of comparisons between two methods on some objects, e.g. "T of dm <
T of gm on every object". Its verdict counts the comparisons that hold among those the data
allow (both methods valid on the object): ``holds`` (all), ``partly (k of n)``, ``does not
hold`` (none), ``n/a`` (none possible: a method or object is not in the suite). Methods are
matched by label (``gm``, ``dm``, ``rs_gm1``, ...), objects by name (``obj1`` .. ``obj6``); a
finding "on every object" uses every instance of the suite.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from armtable.experiments.summary import Summary

__all__ = ["COMPARABLE", "Finding", "paper_findings"]

#: "Comparable" working times: within this fraction of each other.
COMPARABLE = 0.02
_Metric = Callable[[Summary, str, str], float | None]


@dataclass(frozen=True)
class Finding:
    """A claim of the paper, what the paper reports, what the data show, and the verdict."""

    claim: str
    paper: str
    here: str
    verdict: str


def _T(s: Summary, inst: str, method: str) -> float | None:
    return s.T(inst, method)


def _calc(s: Summary, inst: str, method: str) -> float | None:
    c = s.cell(inst, method)  # calc time counts only where the method found a valid solution
    return c.calc_time if c is not None and c.valid else None


def _verdict(k: int, n: int) -> str:
    if n == 0:
        return "n/a"
    if k == n:
        return "holds"
    return "does not hold" if k == 0 else f"partly ({k} of {n})"


def _compare(
    s: Summary,
    claim: str,
    paper: str,
    pairs: Sequence[tuple[str, str]],
    objects: Sequence[str] | None,
    metric: _Metric,
    holds: Callable[[float, float], bool],
) -> Finding:
    """``holds(metric(a), metric(b))`` for each ``(a, b)`` in ``pairs`` on each object."""
    objects = s.instances if objects is None else [o for o in objects if o in s.instances]
    k, n, misses = 0, 0, []
    for a, b in pairs:
        for o in objects:
            x, y = metric(s, o, a), metric(s, o, b)
            if x is None or y is None:
                continue
            n += 1
            if holds(x, y):
                k += 1
            else:
                misses.append(f"{o} ({a} vs {b})")
    shown = ", ".join(misses[:6]) + (f", ... ({len(misses) - 6} more)" if len(misses) > 6 else "")
    here = f"{k} of {n}" + (f"; not: {shown}" if misses else "")
    return Finding(claim, paper, here if n else "no data", _verdict(k, n))


def _lt(x: float, y: float) -> bool:
    return x < y - 1e-9


def _gt(x: float, y: float) -> bool:
    return x > y + 1e-9


def _comparable_or_better(x: float, y: float) -> bool:
    return x <= y * (1 + COMPARABLE)


def _dm_vs_gm_at_25(s: Summary) -> Finding:
    parts, k, n = [], 0, 0
    for o in ("obj1", "obj2"):
        t_gm, t_dm, c_gm, c_dm = s.T(o, "gm"), s.T(o, "dm"), _calc(s, o, "gm"), _calc(s, o, "dm")
        if None in (t_gm, t_dm, c_gm, c_dm) or not c_gm:
            continue
        n += 1
        k += t_dm < t_gm and c_dm > c_gm
        parts.append(f"{o}: {100 * (t_gm - t_dm) / t_gm:.1f}% better T at {c_dm / c_gm:.1f}x the calc time")
    return Finding(
        "On the N = 25 objects DM improves T over GM and calculates longer (verdict: the direction)",
        "obj1: 10% better T at 30x the calc time; obj2: 16% at 50x",
        "; ".join(parts) or "no data",
        _verdict(k, n),
    )


def _rs_dm_speedup(s: Summary) -> Finding:
    base = _compare(
        s, "RS_DM1 and RS_DM2 calculate faster than DM", "faster by a factor of 4",
        [("rs_dm1", "dm"), ("rs_dm2", "dm")], None, _calc, _lt,
    )  # fmt: skip
    ratios = [
        dm / rs
        for o in s.instances
        for m in ("rs_dm1", "rs_dm2")
        if (dm := _calc(s, o, "dm")) is not None and (rs := _calc(s, o, m))
    ]
    if not ratios:
        return base
    factor = float(np.exp(np.mean(np.log(ratios))))
    return Finding(
        base.claim, base.paper, f"{base.here}; DM/RS_DM calc time: {factor:.1f}x (geometric mean)", base.verdict
    )


def _longest_or_shortest(s: Summary, method: str, metric: _Metric, longest: bool, claim: str, paper: str) -> Finding:
    others = [m for m in ("gm", "dm", "rs_gm1", "rs_dm1", "rs_gm2", "rs_dm2") if m != method and m in s.methods]
    pairs = [(method, m) for m in others]
    return _compare(s, claim, paper, pairs, None, metric, _gt if longest else _lt)


def paper_findings(s: Summary) -> list[Finding]:
    """Every finding of the module docstring, in the paper's order."""
    every = None
    return [
        _compare(s, "DM gives a shorter working time than GM on every object", "holds (Fig. 6)",
                 [("dm", "gm")], every, _T, _lt),
        _compare(s, "GM calculates faster than DM on every object", "holds (Fig. 7)",
                 [("gm", "dm")], every, _calc, _lt),
        _longest_or_shortest(s, "dm", _calc, True, "DM has the longest calculation time of all methods on every object",
                             "holds (Fig. 7)"),
        _dm_vs_gm_at_25(s),
        _compare(s, "RS_GM1 gives a shorter working time than GM on every object", "holds",
                 [("rs_gm1", "gm")], every, _T, _lt),
        _compare(s, "RS_GM2 gives a longer working time than GM on obj5 and obj6", "holds",
                 [("rs_gm2", "gm")], ["obj5", "obj6"], _T, _gt),
        _compare(s, "RS_GM1 and RS_GM2 calculate longer than GM on every object", "holds",
                 [("rs_gm1", "gm"), ("rs_gm2", "gm")], every, _calc, _gt),
        _compare(s, "RS_DM1 and RS_DM2 give a shorter working time than GM on every object", "holds",
                 [("rs_dm1", "gm"), ("rs_dm2", "gm")], every, _T, _lt),
        _rs_dm_speedup(s),
        _compare(s, "RS_DM1 gives a shorter working time than RS_DM2", "holds (smaller k1)",
                 [("rs_dm1", "rs_dm2")], every, _T, _lt),
        _compare(s, f"RS_DM1 and RS_DM2 are comparable to (within {COMPARABLE:.0%}) or better than DM on obj1, "
                 "obj2, obj4, obj5, obj6", "holds", [("rs_dm1", "dm"), ("rs_dm2", "dm")],
                 ["obj1", "obj2", "obj4", "obj5", "obj6"], _T, _comparable_or_better),
        _compare(s, "RS_DM1 and RS_DM2 give a shorter working time than DM on obj1, obj4, obj5", "holds",
                 [("rs_dm1", "dm"), ("rs_dm2", "dm")], ["obj1", "obj4", "obj5"], _T, _lt),
        _longest_or_shortest(s, "gm", _calc, False, "GM has the shortest calculation time of all methods",
                             "conclusion 1"),
    ]  # fmt: skip
