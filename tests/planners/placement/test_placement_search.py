"""The placement optimiser: seeded, within its budget, stopped by its evaluator, x0 first."""

from __future__ import annotations

import numpy as np
import pytest

from armtable.planners.placement import StopSearch, search_box


def _recorder(log: list[np.ndarray]):
    def evaluate(points: np.ndarray) -> np.ndarray:
        log.append(points.copy())
        return np.sum((points - [0.3, -0.2]) ** 2, axis=1)

    return evaluate


def test_same_seed_same_points_other_seed_other_points():
    runs = []
    for seed in (4, 4, 5):
        log: list[np.ndarray] = []
        outcome = search_box([(-1.0, 1.0), (-1.0, 1.0)], _recorder(log), budget=43, seed=seed, popsize=3, x0=[0.1, 0.1])
        runs.append(np.concatenate(log))
        assert outcome.asked == 43 == len(runs[-1]) and outcome.stop == "budget"
        assert [len(b) for b in log] == [6] * 7 + [1]  # batches of popsize x D, the last one cut to the budget
        np.testing.assert_allclose(runs[-1][0], [0.1, 0.1], atol=1e-12)  # the start point is asked first
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])
    # It optimises: the best point found beats the best of the first population.
    values = np.sum((runs[0] - [0.3, -0.2]) ** 2, axis=1)
    assert values.min() < values[:6].min()


def test_the_evaluator_stops_it_and_every_point_lies_in_the_box():
    log: list[np.ndarray] = []
    evaluate = _recorder(log)

    def limited(points: np.ndarray) -> np.ndarray:
        if len(log) == 3:
            raise StopSearch("time limit")
        return evaluate(points)

    bounds = [(-0.8, -0.3), (-0.3, 0.3), (-1.0, 0.5)]
    outcome = search_box(bounds, lambda p: limited(p[:, :2]), budget=1000, seed=0)
    assert outcome.stop == "time limit" and outcome.asked == sum(len(b) for b in log) == 3 * 15
    seen = np.concatenate(log)
    assert np.all(seen >= [-0.8, -0.3]) and np.all(seen <= [-0.3, 0.3])
    with pytest.raises(ValueError, match="budget"):
        search_box(bounds, evaluate, budget=0, seed=0)
