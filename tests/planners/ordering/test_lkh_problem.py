"""The adapter on elkai's private entry point: a canary that fails loudly if elkai's API changes."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from armtable.planners.bound import tour_length
from armtable.planners.ordering.lkh_problem import ELKAI_TESTED, MAX_WEIGHT, elkai_version, solve_lkh_problem

pytest.importorskip("elkai")


def _brute(w: np.ndarray) -> float:
    return min(tour_length(w, np.array([0, *p])) for p in itertools.permutations(range(1, len(w))))


def test_the_private_entry_point_is_there_and_returns_one_based_tours():
    from elkai import _elkai

    where = f"elkai {elkai_version()} (the adapter was written against {ELKAI_TESTED})"
    assert hasattr(_elkai, "solve_problem"), f"{where} has no _elkai.solve_problem"
    problem = ("TYPE : ATSP\nDIMENSION : 4\nEDGE_WEIGHT_TYPE : EXPLICIT\nEDGE_WEIGHT_FORMAT : FULL_MATRIX\n"
               "EDGE_WEIGHT_SECTION\n0 1 9 9\n9 0 1 9\n9 9 0 1\n1 9 9 0\nEOF\n")  # fmt: skip
    raw = _elkai.solve_problem("RUNS = 1\nSEED = 1\nPROBLEM_FILE = :stdin:\n", problem)
    assert isinstance(raw, list) and sorted(raw) == [1, 2, 3, 4], f"{where} returned {raw!r}"
    k = raw.index(1)
    assert raw[k:] + raw[:k] == [1, 2, 3, 4], f"{where}: the only cheap ATSP tour is 1-2-3-4, got {raw!r}"


@pytest.mark.parametrize("seed", range(4))
def test_small_atsps_reach_the_brute_force_optimum(seed):
    rng = np.random.default_rng(seed)
    w = rng.integers(0, MAX_WEIGHT + 1, (7, 7))
    result = solve_lkh_problem(w, seed=seed, runs=2)
    assert tour_length(w, np.array(result.tour)) == _brute(w)


def test_initial_tour_pi_and_seed():
    rng = np.random.default_rng(9)
    w = rng.integers(0, 1000, (60, 60))
    start = rng.permutation(60).tolist()
    kept = solve_lkh_problem(w, seed=0, max_trials=0, initial_tour=start)  # no trials: the initial tour back
    k = kept.tour.index(start[0])
    assert kept.tour[k:] + kept.tour[:k] == start
    first = solve_lkh_problem(w, seed=3, max_trials=20, initial_tour=start, keep_pi=True)
    assert first.pi is not None and first.pi.split()[0] == "120"  # an ATSP: LKH's 2M nodes
    again = solve_lkh_problem(w, seed=3, max_trials=20, initial_tour=start, pi=first.pi)
    assert tour_length(w, np.array(again.tour)) <= tour_length(w, np.array(start))
    assert solve_lkh_problem(w, seed=3, max_trials=20, initial_tour=start).tour == first.tour  # same seed, same tour
    with pytest.raises(ValueError, match="pi is for"):
        solve_lkh_problem(w[:50, :50], seed=0, pi=first.pi)


def test_bad_weights_are_refused_before_lkh():
    with pytest.raises(ValueError, match="LKH's int costs"):
        solve_lkh_problem(np.full((4, 4), MAX_WEIGHT + 1), seed=0)
    with pytest.raises(ValueError, match="integers"):
        solve_lkh_problem(np.zeros((4, 4)), seed=0)


def test_a_call_with_files_leaves_later_plain_calls_as_they_were():
    # elkai keeps INITIAL_TOUR_FILE's name for the rest of a process: such calls run in a child process.
    rng = np.random.default_rng(4)
    w = rng.integers(0, 1000, (30, 30))
    before = solve_lkh_problem(w, seed=2).tour
    solve_lkh_problem(w, seed=2, initial_tour=rng.permutation(30).tolist(), keep_pi=True)
    assert solve_lkh_problem(w, seed=2).tour == before
