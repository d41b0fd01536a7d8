"""Every method's plans of the paper's objects are free between samples, by python-fcl at 0.1 degree."""

from __future__ import annotations

import numpy as np
import pytest

from armtable.planners.cell.collision import FCLChecker
from armtable.planners.methods import REGISTRY, make_options, solve
from armtable.planners.problem.generator import PAPER_OBJECTS, paper_instance
from armtable.planners.verify import verify_solution

pytestmark = pytest.mark.slow  # 8 methods x 6 objects, each move sampled at 0.1 degree

FINE = float(np.deg2rad(0.1))


def _short(method: str):
    if method == "joint":
        return make_options("joint", max_kicks=3, time_limit=120)
    if method == "gtsp_lkh":
        return make_options("gtsp_lkh", max_lkh_calls=1, start_time_limit=3.0, time_limit=120)
    if REGISTRY[method].takes_method:
        return make_options(method, max_orders=8)
    return make_options(method)


@pytest.mark.parametrize("name", list(PAPER_OBJECTS))
@pytest.mark.parametrize("method", [m for m in REGISTRY if m not in ("gtsp", "exact")])  # exact: N <= 12
def test_plans_are_free_at_a_tenth_of_a_degree(name, method):
    instance = paper_instance(name)
    sol = solve(instance, method, _short(method))
    assert sol.feasible and sol.settings["collision"] == "certified"
    assert verify_solution(instance, sol.to_dict()).valid
    fcl = FCLChecker(instance.cell)
    path = sol.path
    bad = [k for k in range(len(path) - 1) if fcl.move_collides(path[k], path[k + 1], FINE)]
    assert not bad, f"{method} on {name}: moves {bad} collide between 0.1-degree samples"
