"""The GTSP peer (OR-Tools routing): valid solutions, DM never worse, optimal on tiny instances."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

pytest.importorskip("ortools")

from armtable.planners.methods.gtsp import COST_SCALE, auto_angle_step, reduced_selections, solve_gtsp
from armtable.planners.problem.generator import random_instance
from armtable.planners.search import HOME, build_graph
from armtable.planners.verify import verify_solution

pytestmark = pytest.mark.slow  # OR-Tools routing searches


@pytest.fixture(scope="module")
def small():
    return random_instance(6, np.random.default_rng(0))


@pytest.fixture(scope="module")
def small_all_branches(small):
    # With every IK branch the 60-degree GTSP of this instance has a collision-free tour.
    return solve_gtsp(small, time_limit=1.0, angle_step_deg=60.0, one_branch=False)


@pytest.fixture(scope="module")
def small_defaults(small):
    # The former defaults (30 degrees, one branch): no collision-free tour in the reduced graph.
    return solve_gtsp(small, time_limit=1.0, angle_step_deg=30.0, one_branch=True)


def check_valid(instance, sol) -> None:
    assert sol.feasible and sol.method == "gtsp"
    assert sorted(sol.order) == list(range(len(instance.goals)))
    verdict = verify_solution(instance, sol.to_dict())
    assert verdict.valid, verdict.errors
    assert verdict.working_time == pytest.approx(sol.working_time, abs=1e-9)
    json.dumps(sol.to_dict())
    st = sol.stats
    assert st["orders_tried"] == 1 and st["orders_infeasible"] == 0 and st["interrupted"] is False
    assert st["gtsp_status"] == "ROUTING_SUCCESS"
    assert st["gtsp_order"] == sol.order
    assert st["gtsp_arcs"] == 2 * st["gtsp_checked_moves"] > 0
    assert st["collision_checks"] >= st["gtsp_checked_moves"]


def test_collision_free_tour_then_dm_not_worse(small, small_all_branches):
    sol = small_all_branches
    check_valid(small, sol)
    st = sol.stats
    assert st["gtsp_colliding_arcs"] == 0
    assert st["gtsp_T_s"] == pytest.approx(st["gtsp_tour_time_s"])
    # DM over the full candidate set, a superset of the GTSP's nodes: never worse.
    assert sol.working_time <= st["gtsp_T_s"] + 1e-9


def test_defaults_repair_a_colliding_tour(small, small_defaults):
    sol = small_defaults
    check_valid(small, sol)
    st = sol.stats
    assert st["gtsp_colliding_arcs"] > 0 and st["gtsp_T_s"] is None
    # The objective is lexicographic: colliding arcs times the penalty, plus the integer time.
    assert st["gtsp_objective"] // st["gtsp_collision_penalty"] == st["gtsp_colliding_arcs"]
    scaled = st["gtsp_objective"] % st["gtsp_collision_penalty"] / COST_SCALE
    assert scaled == pytest.approx(st["gtsp_tour_time_s"], abs=(len(small.goals) + 1) / COST_SCALE)


def brute_force(instance, angle_step_deg: float, one_branch: bool) -> tuple[int, float]:
    """Min (colliding moves, T) over every order x every node choice of the reduced graph."""
    graph = build_graph(instance)
    n = len(instance.goals)
    angle_idx = np.arange(0, len(graph.candidates.angles), round(angle_step_deg / 5.0))
    sel = {HOME: np.zeros(1, dtype=int)} | {g: graph.select(g, angle_idx, one_branch=one_branch) for g in range(n)}
    assert all(len(s) for s in sel.values())
    arc: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
    for a, b in itertools.permutations([HOME, *range(n)], 2):
        ii, jj = np.meshgrid(sel[a], sel[b], indexing="ij")
        hit = graph.collides(a, ii.ravel(), b, jj.ravel()).reshape(ii.shape)
        arc[a, b] = hit.astype(int), graph.cost_matrix(a, b)[np.ix_(sel[a], sel[b])]
    best = (np.inf, np.inf)
    for order in itertools.permutations(range(n)):
        goals = [HOME, *order, HOME]
        for choice in itertools.product(*(range(len(sel[g])) for g in order)):
            local = [0, *choice, 0]
            hits = sum(arc[a, b][0][i, j] for a, b, i, j in zip(goals, goals[1:], local, local[1:], strict=False))
            t = sum(arc[a, b][1][i, j] for a, b, i, j in zip(goals, goals[1:], local, local[1:], strict=False))
            best = min(best, (int(hits), float(t)))
    return best


@pytest.mark.parametrize(
    ("faces", "seed"),
    [(("top", "top", "top"), 5), (("top", "top", "+x", "+x"), 3)],
    ids=["top3", "top2-x2"],
)
def test_tiny_gtsp_is_optimal(faces, seed):
    instance = random_instance(len(faces), np.random.default_rng(seed), faces=faces)
    sol = solve_gtsp(instance, time_limit=0.5, angle_step_deg=90.0, one_branch=True)
    hits, t = brute_force(instance, 90.0, True)
    st = sol.stats
    assert st["gtsp_colliding_arcs"] == hits
    # Integer costs: each of the N + 1 arcs is rounded by at most half a unit.
    assert st["gtsp_tour_time_s"] == pytest.approx(t, abs=(len(faces) + 1) / COST_SCALE)
    if hits == 0:
        assert sol.working_time <= st["gtsp_T_s"] + 1e-9
    check_valid(instance, sol)


def test_removed_collisions_infeasible_and_deterministic():
    instance = random_instance(4, np.random.default_rng(3), faces=("top", "top", "+x", "+x"))
    # The reduced graph has no collision-free tour (see above): removing colliding arcs leaves none.
    sol = solve_gtsp(instance, time_limit=0.5, angle_step_deg=90.0, one_branch=True, collisions="remove")
    assert not sol.feasible and sol.order is None and sol.working_time == np.inf
    assert sol.stats["orders_infeasible"] == 1
    assert sol.stats["gtsp_status"] in ("ROUTING_INFEASIBLE", "ROUTING_FAIL")
    # A solution limit instead of the clock: the same tour every time.
    runs = [solve_gtsp(instance, time_limit=10.0, angle_step_deg=90.0, one_branch=True, solution_limit=50)
            for _ in range(2)]  # fmt: skip
    assert runs[0].stats["gtsp_vertices"] == runs[1].stats["gtsp_vertices"]
    assert runs[0].order == runs[1].order and runs[0].working_time == runs[1].working_time


@pytest.mark.parametrize(
    "kwargs", [{"angle_step_deg": 7.0}, {"angle_step_deg": 0.0}, {"time_limit": 0.0}, {"collisions": "ignore"}]
)
def test_bad_arguments(small, kwargs):
    with pytest.raises(ValueError):
        solve_gtsp(small, **kwargs)


def test_gtsp_options_mirror_the_solver_keywords():
    """GtspOptions restates solve_gtsp's keywords: the same names and defaults."""
    import dataclasses
    import inspect

    from armtable.planners.methods.gtsp import GtspOptions, solve_gtsp

    params = inspect.signature(solve_gtsp).parameters.items()
    keywords = {k: p.default for k, p in params if p.kind is p.KEYWORD_ONLY and k != "graph"}  # graph: not an option
    assert {f.name: f.default for f in dataclasses.fields(GtspOptions)} == keywords


def test_the_default_grid_is_the_finest_within_the_node_budget(small):
    graph = build_graph(small)
    n = small.n_goals

    def nodes(step_deg: float) -> int:
        angle_idx = np.arange(0, len(graph.candidates.angles), round(step_deg / 5.0))
        return 1 + sum(len(s) for s in reduced_selections(graph, n, angle_idx, False)[0])

    every = {d: nodes(d) for d in range(5, 95, 5)}
    for budget in (10, 40, 150, 600, 10**6):
        step = auto_angle_step(graph, n, False, budget)
        if every[step] <= budget:
            assert all(every[d] > budget for d in every if d < step)
        else:
            assert every[step] == min(every.values())
    sol = solve_gtsp(small, time_limit=0.5, solution_limit=10, node_budget=150)
    assert sol.settings["gtsp_step"] == pytest.approx(np.deg2rad(auto_angle_step(graph, n, False, 150)))
    assert sol.stats["gtsp_nodes"] + 1 <= 150 or sol.stats["gtsp_nodes"] + 1 == min(every.values())
