"""The one adapter on elkai's private entry point: LKH-3 with its full parameter and TSPLIB problem text.

elkai's public API (``elkai.DistanceMatrix(...).solve_tsp(runs)``) passes only ``RUNS``; LKH
itself takes many more parameters. elkai 2.0.1 has an undocumented function
``elkai._elkai.solve_problem(params: str, problem: str) -> list[int]``: ``params`` is the text of
an LKH parameter file whose ``PROBLEM_FILE`` is ``:stdin:``, ``problem`` the text of a TSPLIB
problem; it returns the tour as a list of 1-based node ids, each node once, no return to the
first. It holds the GIL, prints nothing and keeps no state between problems. Every call of it in
the project goes through :func:`solve_lkh_problem` (and this module is the only one importing
``elkai._elkai``); ``tests/planners/ordering/test_lkh_problem.py`` fails, naming elkai's version,
if the entry point or what it returns changes.

Found by reading elkai's source (``_elkai.c``: the two strings are handed to LKH's
``ElkaiSolveProblem``) and by testing:

* weights are C ``int`` and LKH multiplies them by its ``PRECISION`` (100); an ATSP is solved as
  a symmetric problem of twice the size whose forbidden edges cost ``INT_MAX / 2 / PRECISION``
  (about 1.07e7). Weights near that overflow and abort the whole Python process (``assert Gain %
  Precision == 0``), so weights are checked against :data:`MAX_WEIGHT` (4e6) here;
* parameters that name files (``INITIAL_TOUR_FILE``, ``PI_FILE``) need real files: they are
  written to, and read back from, a :class:`tempfile.TemporaryDirectory` that lives for one call;
  elkai keeps such a file name for the rest of the process (every later call reads the file
  again, and fails once it is gone; no parameter value clears it), so a call that names a file runs
  in a child process of its own (:func:`_isolated_call`); the others run in this process;
* a ``TOUR_SECTION`` in the problem text (an initial tour without a file) segfaults;
* ``MAX_TRIALS = 0`` with an initial tour returns that tour without LKH's subgradient ascent;
  ``TIME_LIMIT`` (s) bounds the search (and makes the result depend on the machine's speed);
  ``SEED`` seeds LKH's generator (``SEED = 0`` would mean the clock, so ``seed + 1`` is passed);
* the ascent (the candidate sets, O(n^2) per iteration) takes most of a call on a few thousand
  nodes (4 s of 4.2 s for a random 1000-node ATSP); ``INITIAL_PERIOD`` shortens it and a
  ``PI_FILE`` from an earlier call on the same dimension skips it (0.2 s instead of 1.1 s);
* a malformed problem (too few weights) silently returns a bogus tour: the text is generated here
  in one fixed format and the tour is checked to be a permutation.
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["ELKAI_TESTED", "MAX_WEIGHT", "LkhResult", "elkai_version", "solve_lkh_problem"]

#: The elkai version whose private entry point this adapter was written against.
ELKAI_TESTED = "2.0.1"
#: The largest weight passed to LKH (its C ``int`` costs, times PRECISION 100, stay far from overflow).
MAX_WEIGHT = 4_000_000


@dataclass(frozen=True)
class LkhResult:
    """One LKH call's answer: ``tour`` (0-based nodes in visiting order, each once; for an ATSP in the
    direction of travel) and ``pi`` (the text of LKH's PI file, its ascent's node penalties, to pass
    to a later call on a problem of the same dimension; None when not asked for)."""

    tour: list[int]
    pi: str | None


def elkai_version() -> str:
    """The installed elkai's version ("unknown" if its metadata is missing)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("elkai")
    except PackageNotFoundError:
        return "unknown"


def _problem_text(weights: np.ndarray) -> str:
    size = weights.shape[0]
    kind = "TSP" if np.array_equal(weights, weights.T) else "ATSP"
    rows = "\n".join(" ".join(map(str, row)) for row in weights.tolist())
    return (f"TYPE : {kind}\nDIMENSION : {size}\nEDGE_WEIGHT_TYPE : EXPLICIT\n"
            f"EDGE_WEIGHT_FORMAT : FULL_MATRIX\nEDGE_WEIGHT_SECTION\n{rows}\nEOF\n")  # fmt: skip


def _check_weights(weights: np.ndarray) -> np.ndarray:
    w = np.asarray(weights)
    if w.ndim != 2 or w.shape[0] != w.shape[1] or w.shape[0] < 3:
        raise ValueError(f"weights must be a square matrix of at least 3 nodes, got shape {w.shape}")
    if not np.issubdtype(w.dtype, np.integer):
        raise ValueError(f"weights must be integers, got {w.dtype}")
    if w.min() < 0 or w.max() > MAX_WEIGHT:
        raise ValueError(f"weights must lie in [0, {MAX_WEIGHT}] (LKH's int costs), got [{w.min()}, {w.max()}]")
    return w.astype(np.int64)


def solve_lkh_problem(
    weights: np.ndarray,
    *,
    seed: int,
    runs: int = 1,
    max_trials: int | None = None,
    time_limit: float | None = None,
    initial_tour: Sequence[int] | None = None,
    initial_period: int | None = None,
    pi: str | None = None,
    keep_pi: bool = False,
) -> LkhResult:
    """A tour through every node of ``weights`` by LKH-3 (elkai's private entry point).

    Args:
        weights: integer weights, shape (M, M), M >= 3, in [0, :data:`MAX_WEIGHT`];
            ``weights[i, j]`` from i to j. Symmetric: ``TYPE : TSP``; else ``TYPE : ATSP``
            (LKH's own transformation to a symmetric problem of 2M nodes). The diagonal is ignored.
        seed: non-negative; LKH's ``SEED`` is ``seed + 1``.
        runs: LKH's ``RUNS`` (restarts, the best kept).
        max_trials: LKH's ``MAX_TRIALS`` per run (None: LKH's default, M); 0 with ``initial_tour``
            returns that tour.
        time_limit: LKH's ``TIME_LIMIT`` in s (None: none). A call that reaches it depends on the
            machine's speed; without it the result is a function of the inputs.
        initial_tour: 0-based nodes of a tour to start from (``INITIAL_TOUR_FILE``).
        initial_period: LKH's ``INITIAL_PERIOD`` (the ascent's first period; None: LKH's M / 2).
        pi: a PI file text from an earlier call (:attr:`LkhResult.pi`) on a problem of the same
            dimension: its node penalties replace the ascent.
        keep_pi: return this call's PI file text (the penalties it used) in the result.

    Returns:
        :class:`LkhResult`. RuntimeError naming elkai's version if elkai returns anything but a
        permutation of the nodes.
    """
    w = _check_weights(weights)
    size = w.shape[0]
    if seed < 0 or runs < 1:
        raise ValueError(f"need seed >= 0 and runs >= 1, got {seed} and {runs}")
    lines = [f"RUNS = {int(runs)}", f"SEED = {int(seed) + 1}", "PROBLEM_FILE = :stdin:"]
    if max_trials is not None:
        lines.append(f"MAX_TRIALS = {int(max_trials)}")
    if time_limit is not None:
        lines.append(f"TIME_LIMIT = {max(float(time_limit), 1e-3):.3f}")
    if initial_period is not None:
        lines.append(f"INITIAL_PERIOD = {max(int(initial_period), 1)}")
    problem = _problem_text(w)
    if initial_tour is None and pi is None and not keep_pi:
        from elkai import _elkai  # here only: the LKH-free backend must run without elkai

        return LkhResult(tour=_checked_tour(_elkai.solve_problem("\n".join(lines) + "\n", problem), size), pi=None)
    with tempfile.TemporaryDirectory(prefix="armtable-lkh-") as folder:
        if initial_tour is not None:
            nodes = [int(v) for v in initial_tour]
            if sorted(nodes) != list(range(size)):
                raise ValueError(f"initial_tour must be a permutation of the {size} nodes")
            path = Path(folder) / "initial.tour"
            body = "\n".join(str(v + 1) for v in nodes)
            path.write_text(f"TYPE : TOUR\nDIMENSION : {size}\nTOUR_SECTION\n{body}\n-1\nEOF\n")
            lines.append(f"INITIAL_TOUR_FILE = {path}")
        pi_path = Path(folder) / "penalties.pi"
        if pi is not None:
            internal = size if np.array_equal(w, w.T) else 2 * size  # LKH's nodes: 2M for an ATSP
            head = pi.split(maxsplit=1)[:1]
            if head != [str(internal)]:
                raise ValueError(f"pi is for {head[0] if head else 'no'} nodes, this problem has {internal} (LKH's)")
            pi_path.write_text(pi)
        lines.append(f"PI_FILE = {pi_path}")
        raw = _isolated_call(Path(folder), "\n".join(lines) + "\n", problem)
        pi_out = pi_path.read_text() if keep_pi and pi_path.exists() else None
    return LkhResult(tour=_checked_tour(raw, size), pi=pi_out)


#: What the child process of :func:`_isolated_call` runs: elkai only, the tour on stdout.
_CHILD = ("import sys\nfrom elkai import _elkai\nfolder = sys.argv[1]\n"
          "params = open(folder + '/params.txt').read()\nproblem = open(folder + '/problem.txt').read()\n"
          "tour = _elkai.solve_problem(params, problem)\n"
          "print(type(tour).__name__, *tour) if isinstance(tour, list) else print(type(tour).__name__)\n")  # fmt: skip


def _isolated_call(folder: Path, params: str, problem: str) -> list[int]:
    """``_elkai.solve_problem(params, problem)`` in a fresh Python process.

    elkai's LKH keeps the file names of ``INITIAL_TOUR_FILE`` (and ``PI_FILE``) for the rest of the
    process: every later call, with or without them, reads that file again ("Cannot open tour file" once
    it is gone), and no parameter value clears it. A call that names a file therefore runs in a child
    process of its own (about 0.1 s), which also keeps an LKH abort from taking this process down.
    Ctrl-C (or any error) here kills the child.
    """
    import subprocess
    import sys

    (folder / "params.txt").write_text(params)
    (folder / "problem.txt").write_text(problem)
    done = subprocess.run([sys.executable, "-c", _CHILD, str(folder)], capture_output=True, text=True, check=False)
    words = done.stdout.split()
    if done.returncode != 0 or not words:
        reason = (done.stderr.strip().splitlines() or [f"exit status {done.returncode}"])[-1]
        raise RuntimeError(f"LKH (elkai {elkai_version()}) failed: {reason}")
    if words[0] != "list":
        raise RuntimeError(f"elkai {elkai_version()}'s _elkai.solve_problem returned {words[0]}, not a list of node "
                           f"ids (written against elkai {ELKAI_TESTED})")  # fmt: skip
    return [int(v) for v in words[1:]]


def _checked_tour(raw: object, size: int) -> list[int]:
    """The 0-based tour of elkai's answer; RuntimeError naming elkai's version if it is not a permutation."""
    if not isinstance(raw, list) or not all(isinstance(v, int) for v in raw):
        raise RuntimeError(f"elkai {elkai_version()}'s _elkai.solve_problem returned {type(raw).__name__}, not a list "
                           f"of node ids (written against elkai {ELKAI_TESTED})")  # fmt: skip
    tour = [v - 1 for v in raw]
    if sorted(tour) != list(range(size)):
        raise RuntimeError(f"elkai {elkai_version()}'s _elkai.solve_problem returned an invalid tour of {size} nodes "
                           f"(written against elkai {ELKAI_TESTED}): {raw[:20]}")  # fmt: skip
    return tour
