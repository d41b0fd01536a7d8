"""Joint optimisation: incremental screening equals a full first DM round, configuration tours
are optimal for their configurations (brute force), and results verify."""

from __future__ import annotations

import itertools
import re

import numpy as np
import pytest

from armtable.planners.methods.joint import (
    JointOptimizer,
    JointOptions,
    OrderTables,
    _apply,
    _moves,
    cluster_relocation,
    configuration_path,
    configuration_tour,
    double_bridge,
    face_runs,
    run_moves,
)
from armtable.planners.methods.robotsp import solve_robotsp
from armtable.planners.problem.generator import random_instance
from armtable.planners.search import HOME, move_cost
from armtable.planners.verify import verify_solution


@pytest.fixture(scope="module")
def inst():
    return random_instance(8, np.random.default_rng(9), name="eight")


def test_incremental_screen_equals_full_tables_and_bounds_dm(inst):
    opt = JointOptimizer(inst, JointOptions(start_method="gm"))
    g = opt.graph
    order = [int(i) for i in opt.solver.order_for([0, 1, 2, 3, 4])]
    assert OrderTables(g, order).value <= opt.exact(order) + 1e-12
    rng = np.random.default_rng(0)
    moves = _moves(len(order), 6, rng)[:25]
    for move in moves:
        candidate = _apply(order, move)
        assert sorted(candidate) == sorted(order)
        tables = OrderTables(g, order)  # what the search knows now
        screened = tables.screen(candidate)
        assert screened == pytest.approx(OrderTables(g, candidate).value, rel=1e-12, abs=1e-12)
        # A lower bound on the exact DM value of the candidate.
        assert screened <= opt.exact(candidate) + 1e-12


def _tour_time(graph, goals, verts):
    """Working time of visiting fixed configurations in turn, home to home."""
    q = np.array([graph.vertices(g)[v] for g, v in zip([HOME, *goals, HOME], [0, *verts, 0], strict=True)])
    return float(np.sum(move_cost(q[:-1], q[1:], graph.max_speed)))


def test_configuration_tour_is_optimal_for_its_configurations_and_lowers_dm(inst):
    opt = JointOptimizer(inst, JointOptions(start_method="gm"))
    g = opt.graph
    order = [int(i) for i in opt.solver.order_for([0, 1, 2, 3, 4])]
    start = opt._dm(order)
    vertex_of = dict(zip(order, start.vertices, strict=True))
    tour = configuration_tour(g, order, start.vertices, seed=3)
    assert sorted(tour) == sorted(order)
    # Brute force over every order of the 8 fixed configurations (collision-free moves only).
    free = ~g.check_moves([(a, vertex_of.get(a, 0), b, vertex_of.get(b, 0)) for a in [HOME, *order] for b in order])
    assert free.any()
    best = np.inf
    for perm in itertools.permutations(order):
        goals = [HOME, *perm, HOME]
        verts = [vertex_of.get(x, 0) for x in goals]
        if g.check_moves([(goals[k], verts[k], goals[k + 1], verts[k + 1]) for k in range(len(goals) - 1)]).any():
            continue
        best = min(best, _tour_time(g, list(perm), verts[1:-1]))
    found = _tour_time(g, tour, [vertex_of[x] for x in tour])
    assert found == pytest.approx(best, rel=1e-5)
    assert best <= start.working_time + 1e-9  # the given order is one of the tours
    # DM over all configurations of the new order is never above the fixed-configuration tour.
    assert opt.exact(tour) <= found + 1e-9


def test_configuration_path_is_optimal_between_its_fixed_ends(inst):
    """The open-path version of the configuration tour (a window move's repair), against brute force."""
    opt = JointOptimizer(inst, JointOptions(start_method="gm"))
    g = opt.graph
    order = [int(i) for i in opt.solver.order_for([0, 1, 2, 3, 4])]
    start = opt._dm(order)
    verts = [0, *start.vertices, 0]
    goals = [HOME, *order, HOME]
    lo, hi = 2, 7  # window positions 2..6, between the configurations of positions 1 and 7
    ends = ((goals[lo], verts[lo]), (goals[hi + 1], verts[hi + 1]))
    window, wverts = order[lo:hi], start.vertices[lo:hi]
    vertex_of = dict(zip(window, wverts, strict=True))
    found = configuration_path(g, window, wverts, ends, seed=1)
    assert sorted(found) == sorted(window)

    def segment(perm):
        gs = [ends[0][0], *perm, ends[1][0]]
        vs = [ends[0][1], *(vertex_of[x] for x in perm), ends[1][1]]
        moves = [(gs[k], vs[k], gs[k + 1], vs[k + 1]) for k in range(len(gs) - 1)]
        q = g.path_of(gs, vs)
        return float(np.sum(move_cost(q[:-1], q[1:], g.max_speed))), bool(g.check_moves(moves).any())

    best = min(t for t, hit in (segment(p) for p in itertools.permutations(window)) if not hit)
    t_found, hit = segment(found)
    assert not hit
    assert t_found == pytest.approx(best, rel=1e-5)
    assert best <= segment(window)[0] + 1e-12  # the given window is one of the paths


def test_cluster_relocation_moves_one_face_run_whole():
    faces = ["top"] * 4 + ["+x"] * 3 + ["-y"] * 2 + ["top"] * 2
    order = list(range(11))  # runs: 0-3 top, 4-6 +x, 7-8 -y, 9-10 top
    runs = [[0, 1, 2, 3], [4, 5, 6], [7, 8], [9, 10]]
    rng = np.random.default_rng(1)
    seen = set()
    for _ in range(200):
        kicked = cluster_relocation(order, faces, rng)
        assert sorted(kicked) == order and kicked != order
        # One run moved whole (maybe reversed): without it, the order is the old one.
        fits = []
        for r in runs:
            at = sorted(kicked.index(g) for g in r)
            if at[-1] - at[0] == len(r) - 1 and [g for g in kicked if g not in r] == [g for g in order if g not in r]:
                fits.append(r)
                seen.add((r[0], kicked.index(r[0]) > kicked.index(r[-1])))
        assert fits, f"no single run moved whole explains {kicked}"
    assert len(seen) >= 6, "every run moves, forwards and reversed"
    same = np.random.default_rng(7), np.random.default_rng(7)
    assert cluster_relocation(order, faces, same[0]) == cluster_relocation(order, faces, same[1])
    # One face only: the double bridge.
    one = ["top"] * 11
    assert cluster_relocation(order, one, np.random.default_rng(3)) == double_bridge(order, np.random.default_rng(3))


def _one_run_moved(order, faces):
    """Brute force: every distinct order of the runs as blocks, each maybe reversed, in which the
    others keep their relative order and direction, so that it is one run moved whole or reversed."""
    runs = face_runs(order, faces)
    found = set()
    for perm in itertools.permutations(range(len(runs))):
        for flips in itertools.product((False, True), repeat=len(runs)):
            for moved in range(len(runs)):
                others = [r for r in perm if r != moved]
                if others != sorted(others) or any(flips[r] for r in others):
                    continue
                found.add(tuple(g for r in perm for g in (runs[r][::-1] if flips[r] else runs[r])))
    found.discard(tuple(order))
    return found


def test_run_moves_are_every_single_run_move_once():
    faces = ["top"] * 3 + ["+x"] * 2 + ["-y"] * 1 + ["top"] * 2 + ["-x"] * 2
    order = list(range(10))  # runs: 0-2 top, 3-4 +x, 5 -y, 6-7 top, 8-9 -x
    assert face_runs(order, faces) == [[0, 1, 2], [3, 4], [5], [6, 7], [8, 9]]
    moved = run_moves(order, faces)
    assert len(moved) == len({tuple(m) for m in moved}), "each order once"
    assert {tuple(m) for m in moved} == _one_run_moved(order, faces)
    assert len(moved) <= 5 * (2 * 5 - 1)
    # Shuffled goals, one face: reversal is the only run move.
    rng = np.random.default_rng(0)
    shuffled = [int(g) for g in rng.permutation(10)]
    assert run_moves(shuffled, ["top"] * 10) == [shuffled[::-1]]
    assert {tuple(m) for m in run_moves(shuffled, faces)} == _one_run_moved(shuffled, faces)


def test_run_descent_ends_where_no_run_move_beats_it(inst):
    """The descent's result is exact, below its start, and no run move of it is better under DM."""
    opt = JointOptimizer(inst, JointOptions(start_method="gm", run_moves=1000))
    order = [int(i) for i in opt.solver.order_for([0, 1, 2, 3, 4])]
    start = opt._dm(order)
    faces = inst.faces()
    assert any(opt.exact(m) < start.working_time for m in run_moves(order, faces)), "a run move improves this start"
    best_order, best = opt.run_descent(order, start, np.random.default_rng(0))
    assert best.working_time < start.working_time
    assert best.working_time == pytest.approx(opt.exact(best_order))
    assert sorted(best_order) == sorted(order)
    for m in run_moves(best_order, faces):
        assert opt.exact(m) >= best.working_time - 1e-9
    assert opt.counts["run_moves"] >= len(run_moves(order, faces))


@pytest.mark.parametrize("limit", [3, 64])
def test_run_moves_keep_joint_exact_deterministic_and_never_worse(inst, limit):
    opts = JointOptions(start_method="gm", start_max_orders=1, max_kicks=6, run_moves=limit, time_limit=300)
    a = JointOptimizer(inst, opts).solve()
    b = JointOptimizer(inst, opts).solve()
    assert [int(i) for i in a.order] == [int(i) for i in b.order] and a.working_time == b.working_time
    assert a.stats["run_moves"] >= limit and a.settings["run_moves"] == limit
    assert a.working_time == pytest.approx(JointOptimizer(inst, opts).exact([int(i) for i in a.order]))
    assert a.working_time <= min(a.stats["start_working_times_s"].values()) + 1e-12
    assert verify_solution(inst, a.to_dict()).valid
    plain = JointOptimizer(inst, JointOptions(start_method="gm", start_max_orders=1, max_kicks=6)).solve()
    assert plain.stats["run_moves"] == 0


def test_every_start_gets_a_run_descent():
    """With run moves, each start's local optimum is descended, and the best of those is the result.

    On this instance the two starts differ (the gm pipeline's and the matrix tour's), so both are searched.
    """
    inst = random_instance(10, np.random.default_rng(3), name="ten")
    lines: list[str] = []
    opts = JointOptions(start_method="gm", start_max_orders=1, max_kicks=0, run_moves=1000, time_limit=300)
    opt = JointOptimizer(inst, opts)
    sol = opt.solve(progress=lines.append)
    found = {kind: {step: float(value) for step, k, value in
                    re.findall(r"(local optimum|run moves) from (\w+): T = ([\d.]+) s", "\n".join(lines)) if k == kind}
             for kind in ("gm", "matrix_lkh")}  # fmt: skip
    searched = [kind for kind, steps in found.items() if steps]
    assert searched == ["gm", "matrix_lkh"]
    for kind in searched:
        assert found[kind]["run moves"] <= found[kind]["local optimum"] + 1e-4, kind
    assert sol.working_time == pytest.approx(min(found[kind]["run moves"] for kind in searched), abs=1e-4)
    order = [int(i) for i in sol.order]
    for m in run_moves(order, inst.faces()):
        assert opt.exact(m) >= sol.working_time - 1e-9


def test_run_moves_option_is_checked(tmp_path, capsys):
    for bad in (-1, True, 2.5):
        with pytest.raises(ValueError, match="run_moves must be an integer >= 0"):
            JointOptions(run_moves=bad)
    from armtable.cli import main

    out = tmp_path / "x.json"
    assert main(["solve", "obj1", "--method", "dm", "--run-moves", "5", "--out", str(out)]) == 2
    assert "--run-moves" in capsys.readouterr().err
    assert main(["solve", "obj1", "--method", "joint", "--run-moves", "-1", "--out", str(out)]) == 2
    assert "--run-moves" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("kick", ["window", "cluster"])
def test_window_and_cluster_kicks_keep_joint_exact_deterministic_and_never_worse(inst, kick):
    opts = JointOptions(start_method="gm", start_max_orders=1, max_kicks=8, kick=kick, kick_span=5,
                        time_limit=300)  # fmt: skip
    opt = JointOptimizer(inst, opts)
    a = opt.solve()
    b = JointOptimizer(inst, opts).solve()
    assert [int(i) for i in a.order] == [int(i) for i in b.order] and a.working_time == b.working_time
    assert a.stats["kicks"] == 8
    assert (a.stats["window_evaluations"] > 0) == (kick == "window")
    assert a.working_time == pytest.approx(JointOptimizer(inst, opts).exact([int(i) for i in a.order]))
    assert a.working_time <= min(a.stats["start_working_times_s"].values()) + 1e-12
    assert verify_solution(inst, a.to_dict()).valid


def test_a_window_move_beats_its_incumbent_or_returns_nothing(inst):
    """What a window move returns is a whole order whose exact T is below the incumbent's; the order
    differs from the incumbent inside one window of ``kick_span`` positions before its local search."""
    opts = JointOptions(start_method="gm", start_max_orders=1, kick="window", kick_span=5)
    opt = JointOptimizer(inst, opts)
    order = [int(i) for i in opt.solver.order_for([0, 1, 2, 3, 4])]
    result = opt._dm(order)
    rng = np.random.default_rng(0)
    found = 0
    for _ in range(30):
        out = opt._window_move(order, result, rng)
        if out is None:
            continue
        found += 1
        new_order, new = out
        assert sorted(new_order) == sorted(order)
        assert new.working_time < result.working_time
        assert new.working_time == pytest.approx(opt.exact(new_order))
        order, result = new_order, new
    assert found, "some window move of a plain DM plan improves it"


def test_double_bridge_is_a_seeded_permutation():
    order = list(range(20))
    a = double_bridge(order, np.random.default_rng(5))
    assert sorted(a) == order and a != order
    assert a == double_bridge(order, np.random.default_rng(5))
    # Global: the three cuts are drawn as they always were (a kick="global" run is unchanged).
    x, y, z = np.sort(np.random.default_rng(5).choice(np.arange(1, 20), size=3, replace=False))
    assert a == order[:x] + order[y:z] + order[x:y] + order[z:]


def test_local_double_bridge_stays_in_its_window():
    order = list(range(60))
    rng = np.random.default_rng(2)
    firsts = set()
    for _ in range(300):
        kicked = double_bridge(order, rng, span=10)
        assert sorted(kicked) == order and kicked != order
        moved = [i for i in range(60) if kicked[i] != order[i]]
        assert moved[-1] - moved[0] < 10, "every changed position lies in one window of 10"
        firsts.add(moved[0])
    assert len(firsts) > 30, "windows are spread along the order"
    same = np.random.default_rng(4), np.random.default_rng(4)
    assert double_bridge(order, same[0], span=10) == double_bridge(order, same[1], span=10)
    # A window as long as the order is the global kick.
    assert double_bridge(order, np.random.default_rng(4), span=59) == double_bridge(order, np.random.default_rng(4))


def test_kick_options_are_checked():
    with pytest.raises(ValueError, match="kick must be one of"):
        JointOptions(kick="random")
    with pytest.raises(ValueError, match="kick_span"):
        JointOptions(kick="mixed", kick_span=3)


def test_mixed_kicks_keep_joint_exact_and_deterministic(inst):
    opts = JointOptions(start_method="gm", start_max_orders=1, max_kicks=6, kick="mixed", kick_span=4, time_limit=300)
    a = JointOptimizer(inst, opts).solve()
    b = JointOptimizer(inst, opts).solve()
    assert [int(i) for i in a.order] == [int(i) for i in b.order] and a.working_time == b.working_time
    assert a.stats["kicks"] == 6
    # Its T is DM's exact value of its order, and no worse than its starts.
    assert a.working_time == pytest.approx(JointOptimizer(inst, opts).exact([int(i) for i in a.order]))
    assert a.working_time <= min(a.stats["start_working_times_s"].values()) + 1e-12


@pytest.mark.slow
def test_joint_improves_or_keeps_the_start_and_verifies(inst):
    sol = JointOptimizer(
        inst,
        JointOptions(start_method="gm", start_max_orders=2, max_kicks=4, segment_evaluations=40, time_limit=120),
    ).solve()
    assert sol.feasible
    assert sol.working_time <= sol.stats["start_working_time_s"] + 1e-12
    # The second start: LKH on the cheapest-move matrix, placed by DM; joint never ends above it.
    from armtable.planners.ordering import matrix_tour_order
    from armtable.planners.search.matrix import goal_distance_matrix

    opt = JointOptimizer(inst, JointOptions(start_method="gm"))
    matrix_order = [int(g) for g in matrix_tour_order(goal_distance_matrix(opt.graph))]
    assert sol.working_time <= opt.exact(matrix_order) + 1e-12
    assert sol.stats["start_used"] in ("gm", "matrix_lkh")
    assert sol.stats["kicks"] <= 4
    assert not sol.stats["time_limit_reached"]
    verdict = verify_solution(inst, sol.to_dict())
    assert verdict.valid, verdict.errors


@pytest.mark.slow
def test_joint_is_deterministic_for_a_seed(inst):
    options = JointOptions(start_method="gm", start_max_orders=2, max_kicks=3, segment_evaluations=20, seed=4)
    a = JointOptimizer(inst, options).solve()
    b = JointOptimizer(inst, options).solve()
    assert a.order == b.order and a.working_time == b.working_time


def test_robotsp_peer_verifies(inst):
    sol = solve_robotsp(inst)
    assert sol.feasible
    assert verify_solution(inst, sol.to_dict()).valid


@pytest.mark.slow
def test_cli_joint_is_reproducible_with_max_kicks(inst, tmp_path):
    import json

    from armtable.cli import main
    from armtable.planners.problem.instance import save_instance

    path = save_instance(inst, tmp_path / "eight.json")
    runs = []
    for k in range(2):
        out = tmp_path / f"joint{k}.json"
        args = ["solve", str(path), "--method", "joint", "--max-kicks", "2", "--seed", "3", "--quiet", "--no-bound"]
        assert main([*args, "--out", str(out)]) == 0
        assert main(["verify", str(path), str(out)]) == 0
        runs.append(json.loads(out.read_text()))
    assert runs[0]["order"] == runs[1]["order"] and runs[0]["working_time_s"] == runs[1]["working_time_s"]
    assert runs[0]["stats"]["kicks"] == 2
    bad = ["solve", str(path), "--method", "joint", "--max-kicks", "-1", "--out", str(tmp_path / "x.json")]
    assert main(bad) == 2
    assert not (tmp_path / "x.json").exists()


def test_ctrl_c_keeps_the_best_so_far(inst, monkeypatch):
    import armtable.planners.methods.joint as joint

    real, calls = joint.configuration_tour, []

    def interrupt_on_third(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(joint, "configuration_tour", interrupt_on_third)
    sol = JointOptimizer(inst, JointOptions(start_method="gm", start_max_orders=2, max_kicks=50)).solve()
    assert sol.stats["interrupted"] and len(calls) == 3
    assert sol.feasible and sol.working_time <= sol.stats["start_working_time_s"] + 1e-12
    assert verify_solution(inst, sol.to_dict()).valid


def test_ctrl_c_in_a_round_of_kicks_stops_the_workers(inst, monkeypatch):
    import multiprocessing

    import armtable.planners.methods.joint as joint
    from armtable.planners.methods.joint_pool import KickPool

    real_tour, real_begin, calls = joint.configuration_tour, KickPool.begin_rounds, []

    def begin(pool):
        calls.append("rounds")
        real_begin(pool)

    def interrupt_in_second_round_tour(*args, **kwargs):
        if calls:  # the rounds have begun: this is the calling process's kick
            calls.append("tour")
            if len(calls) == 3:
                raise KeyboardInterrupt
        return real_tour(*args, **kwargs)

    monkeypatch.setattr(KickPool, "begin_rounds", begin)
    monkeypatch.setattr(joint, "configuration_tour", interrupt_in_second_round_tour)
    earlier = {child.pid for child in multiprocessing.active_children()}  # other tests' processes, if any linger
    sol = JointOptimizer(inst, JointOptions(start_method="gm", start_max_orders=1, max_kicks=50, workers=2)).solve()
    assert sol.stats["interrupted"] and calls == ["rounds", "tour", "tour"]
    assert sol.stats["kicks"] < 50
    left = [child for child in multiprocessing.active_children() if child.pid not in earlier]
    assert not left, f"the pool's processes are still there when solve returns: {left}"
    assert sol.feasible and sol.working_time <= min(sol.stats["start_working_times_s"].values()) + 1e-12
    assert verify_solution(inst, sol.to_dict()).valid


def test_workers_option_is_checked():
    for bad in (0, -1, True, 1.5):
        with pytest.raises(ValueError, match="workers must be an integer >= 1"):
            JointOptions(workers=bad)


def test_a_kick_gives_the_same_answer_whatever_verdicts_are_cached(inst):
    """What a round's kick returns depends on its order and seed only, not on what its process
    has checked before: the property that makes ``workers`` > 1 reproducible."""
    opts = JointOptions(start_method="gm", start_max_orders=1, kick="mixed", kick_span=4)
    warm, cold = JointOptimizer(inst, opts), JointOptimizer(inst, opts)
    order = [int(i) for i in warm.solver.solve().order]
    for seed in (11, 12, 13):  # knowledge the cold optimiser does not have
        warm.run_kick(order, seed, 1e9)
    assert warm.graph.checks > cold.graph.checks
    found = 0
    for seed in (5, 6, 7, 8):
        a, b = warm.run_kick(order, seed, 1e9), cold.run_kick(order, seed, 1e9)
        assert not a.time_up and not b.time_up
        assert a.order == b.order
        if a.order is not None:
            found += 1
            assert a.result.working_time == b.result.working_time
            assert a.result.vertices == b.result.vertices
            assert a.result.working_time == pytest.approx(cold.exact(a.order))
        assert a.counts["kicks"] == 1
    assert found


@pytest.mark.parametrize("limit", [0, 64])
def test_workers_are_exact_reproducible_and_verify(inst, limit):
    opts = JointOptions(start_method="gm", start_max_orders=1, max_kicks=5, workers=2, run_moves=limit, time_limit=300)
    a = JointOptimizer(inst, opts).solve()
    b = JointOptimizer(inst, opts).solve()
    assert a.feasible and [int(i) for i in a.order] == [int(i) for i in b.order]
    assert a.working_time == b.working_time
    assert a.stats["kicks"] == 5 and a.stats["workers"] == 2 and a.settings["workers"] == 2
    assert a.working_time == pytest.approx(JointOptimizer(inst, opts).exact([int(i) for i in a.order]))
    assert a.working_time <= min(a.stats["start_working_times_s"].values()) + 1e-12
    assert verify_solution(inst, a.to_dict()).valid


def test_cli_workers_flag_is_checked(tmp_path, capsys):
    from armtable.cli import main

    out = tmp_path / "x.json"
    assert main(["solve", "obj1", "--method", "dm", "--workers", "2", "--out", str(out)]) == 2
    assert "--workers" in capsys.readouterr().err
    assert main(["solve", "obj1", "--method", "joint", "--workers", "0", "--out", str(out)]) == 2  # below its range
    assert "--workers" in capsys.readouterr().err
    assert main(["solve", "obj1", "--method", "gm", "--tour-trials", "5", "--out", str(out)]) == 2
    assert "--tour-trials" in capsys.readouterr().err
    ortools = ["--tsp", "ortools"]
    assert main(["solve", "obj1", "--method", "joint", "--tour-trials", "5", *ortools, "--out", str(out)]) == 2
    assert "tour_trials" in capsys.readouterr().err
    assert not out.exists()


def test_tour_trials_option_is_checked():
    for bad in (0, -2, True, 2.5):
        with pytest.raises(ValueError, match="tour_trials must be None or an integer >= 1"):
            JointOptions(tour_trials=bad)
    with pytest.raises(ValueError, match="needs tsp 'lkh'"):
        JointOptions(tour_trials=10, tsp="ortools")
    from armtable.planners.ordering import solve_tsp

    with pytest.raises(ValueError, match="MAX_TRIALS"):
        solve_tsp(np.ones((5, 5)), backend="ortools", max_trials=3)


def test_tour_trials_reach_lkh_in_the_configuration_tours_only(inst, monkeypatch):
    import armtable.planners.ordering.lkh_problem as lkh_problem

    real, seen = lkh_problem.solve_lkh_problem, []

    def spy(weights, **kwargs):
        seen.append((len(weights), kwargs.get("max_trials")))
        return real(weights, **kwargs)

    monkeypatch.setattr(lkh_problem, "solve_lkh_problem", spy)
    opts = JointOptions(start_method="gm", start_max_orders=1, max_kicks=3, tour_trials=2)
    sol = JointOptimizer(inst, opts).solve()
    tours = [trials for n, trials in seen if n == inst.n_goals + 1]  # home and every goal
    assert tours[0] is None  # the matrix start's tour, on the cheapest-move matrix: LKH's default
    assert len(tours) > 1 and set(tours[1:]) == {2}  # the configuration tours
    assert {trials for n, trials in seen if n != inst.n_goals + 1} <= {None}  # cluster paths: LKH's default
    assert sol.settings["tour_trials"] == 2
    assert sol.working_time == pytest.approx(JointOptimizer(inst, opts).exact([int(i) for i in sol.order]))
    assert verify_solution(inst, sol.to_dict()).valid


def test_accept_within_option_is_checked():
    for bad in (-0.1, 1.0, "0.1", None):
        with pytest.raises(ValueError, match="accept_within must be a fraction"):
            JointOptions(accept_within=bad)
    with pytest.raises(ValueError, match="accept_within needs workers 1"):
        JointOptions(accept_within=0.01, workers=2)


def test_kicks_from_near_the_best_keep_the_best_exact_and_deterministic(inst):
    """``accept_within``: kicks may start from a plan a little above the best; the result is still the best found."""
    from dataclasses import replace

    opts = JointOptions(start_method="gm", start_max_orders=1, max_kicks=12, accept_within=0.5, time_limit=300)
    a = JointOptimizer(inst, opts).solve()
    b = JointOptimizer(inst, opts).solve()
    assert [int(i) for i in a.order] == [int(i) for i in b.order] and a.working_time == b.working_time
    assert a.stats["kicks"] == 12
    history = [t for _, t in a.stats["improvements"]]
    assert all(later < earlier for earlier, later in itertools.pairwise(history))
    assert a.working_time == history[-1]  # the best, not the plan the last kick started from
    assert a.working_time == pytest.approx(JointOptimizer(inst, opts).exact([int(i) for i in a.order]))
    assert a.working_time <= min(a.stats["start_working_times_s"].values()) + 1e-12
    assert verify_solution(inst, a.to_dict()).valid
    # The kicks did start elsewhere: the same seed without the band searches other orders.
    plain = JointOptimizer(inst, replace(opts, accept_within=0.0)).solve()
    assert [t for _, t in plain.stats["improvements"]] != history or list(plain.order) != list(a.order)
