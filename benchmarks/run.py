"""All benchmarks in one command: every figure is a ratio against a baseline of the same run.

    python benchmarks/run.py [--sections collision ik search scaling pipelines envs moves modes verify warm_start]
                             [--repeats 5] [--quick] [--workers 1] [--orders DIR]
                             [--out benchmarks/results/latest.json]

Sections (median of ``--repeats`` timings each; the machine is shared and noisy, so compare
ratios, not seconds):

- ``collision``: our compiled separating-axis test (and the numpy one) against python-fcl called
  pair by pair on the same random box pairs; pairs per second, ratio, agreement count.
- ``ik``: our batched IK (every branch and 2 pi copy, limits applied) against
  py-opw-kinematics' ``reach`` (8 branches, no copies) on the same poses; agreement of branches.
- ``search``: DM against GM on obj1..obj6, the same (reference) order, cold caches.
- ``scaling``: DM calc time for N = 25, 50, 75, 150, 300 goals (random objects), fitted exponent.
- ``pipelines``: the whole ``dm`` and ``rs_dm1`` pipelines (outer loop to convergence) on obj1..obj6.
- ``envs``: steps per second of the Gymnasium environments.
- ``moves``: the certified move check against the 1-degree sampler on the moves that DM (obj3) and
  GM (obj5) checked and that random masked play of both envs checked (GoalOrdering-v1 on obj3,
  TableAngle-v1 on obj5), one numba thread, moves per second (``benchmarks/certified.py``).
- ``modes``: certified against sampled moves, the same run: T and calc time of every Table II
  pipeline and ``joint`` (20 kicks) on obj1..obj6, and both envs' steps per second.
- ``verify``: not a timing: every emitter of solutions (each registry method, capped; both envs
  with a seeded policy; the baselines and shipped agents: ``tests/emitted.py``) on the 50 mixed
  random objects of ``tests/test_emitted_solutions.py`` (N = 5..15, random faces, spin, free
  spin; the test runs 54 of these 900 pairs), each solution through the certified verifier,
  every 10th object's also through ``armtable verify``; counts per emitter (emitted, valid,
  infeasible, invalid, crashed), every run in ``benchmarks/results/emitted_verify.json``.
  ``--workers 2`` runs the objects in two processes (2134 s on 2 shared, busy cores). N stops at 15
  because free-spin objects dominate: all 18 emitters (of 0.4; 0.5 adds ``exact``) on one of 19 goals
  take about 6 CPU minutes.
- ``warm_start``: target (d) of issue 16: ``joint`` warm-started from a given order for 30 s
  (``start_method="none"``, no matrix start: all of its time is local search from that order)
  against ``joint`` from its own starts for 60 s, on obj1..obj6; T of each, ratio cold / warm
  (>= 1: the target is met). The orders are ``--orders DIR/objK.json`` (a solution, e.g. the best
  agent's from ``armtable evaluate``, or a list of goal ids); without ``--orders``, LKH's tour on
  the cheapest-move matrix (``matrix_tour_order``: no torch needed). Computing the order is not
  counted in the 30 s. ``--quick``: obj1 and obj3, 10 s against 20 s. With the matrix orders
  (``results/warm_start_matrix_lkh.json``, 2 shared cores) the ratio is 0.98 to 1.02: from an order
  14-18 % above the final T, 30 s of local search match 60 s of joint's own starts. With the
  shipped PPO agent's orders (best of 16 episodes, ``results/warm_start_ppo.json``) the ratios
  are 1.00, 1.00, 0.99, 1.01, 1.02, 1.01 (obj1..obj6; mean T 3.492 warm in 30 s against 3.494 s
  cold in 60 s): met on four objects, 0.3 % and 0.9 % short on obj1 and obj3.

Results are also written as JSON (atomically), so that a later change can be compared with this
one.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import functools
import multiprocessing
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from armtable.planners.cell.collision import Boxes, boxes_overlap, pairs_overlap
from armtable.planners.cell.kinematics import flange_pose, inverse_kinematics
from armtable.planners.cell.transforms import random_rotations
from armtable.planners.fileio import write_json
from armtable.planners.methods.paper import Solver, SolverOptions
from armtable.planners.problem.generator import PAPER_OBJECTS, paper_instance, random_instance
from armtable.planners.search import dijkstra_search, greedy_search

SECTIONS = ("collision", "ik", "search", "scaling", "pipelines", "envs", "moves", "modes", "verify", "warm_start")
#: The shared helpers of the tests (``tests/emitted.py``: the mixed objects and the emitters).
TESTS = Path(__file__).resolve().parent.parent / "tests"
#: Where the ``verify`` section writes every run.
VERIFY_OUT = Path(__file__).resolve().parent / "results" / "emitted_verify.json"
#: Outcomes of one emitter run: solutions emitted (valid or not), none found, an exception.
STATUSES = ("valid", "invalid", "infeasible", "crashed")


def timed(fn: Callable[[], Any], repeats: int) -> tuple[float, Any]:
    """Median wall time of ``repeats`` calls (s) and the last result."""
    times, out = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), out


def bench_collision(args: argparse.Namespace, report: Callable[..., None]) -> dict[str, Any]:
    import fcl

    n = 200_000 if args.quick else 1_000_000
    rng = np.random.default_rng(0)
    a = Boxes(rng.uniform(-0.5, 0.5, (n, 3)), random_rotations(n, rng), rng.uniform(0.01, 0.4, (n, 3)))
    b = Boxes(rng.uniform(-0.5, 0.5, (n, 3)), random_rotations(n, rng), rng.uniform(0.01, 0.4, (n, 3)))
    pairs_overlap(
        Boxes(a.center[:10], a.rotation[:10], a.half[:10]), Boxes(b.center[:10], b.rotation[:10], b.half[:10])
    )
    t_numba, ours = timed(lambda: pairs_overlap(a, b), args.repeats)
    t_numpy, plain = timed(lambda: boxes_overlap(a, b), max(1, args.repeats // 2))

    def fcl_pass() -> tuple[float, np.ndarray]:
        """python-fcl pair by pair; objects built outside the clock, only collide() is timed."""
        out = np.empty(n, dtype=bool)
        request, clock = fcl.CollisionRequest(), 0.0
        for lo in range(0, n, 50_000):
            hi = min(lo + 50_000, n)
            objs = [
                (
                    fcl.CollisionObject(fcl.Box(*(2 * a.half[i])), fcl.Transform(a.rotation[i], a.center[i])),
                    fcl.CollisionObject(fcl.Box(*(2 * b.half[i])), fcl.Transform(b.rotation[i], b.center[i])),
                )
                for i in range(lo, hi)
            ]
            start = time.perf_counter()
            for k, (oa, ob) in enumerate(objs):
                out[lo + k] = fcl.collide(oa, ob, request, fcl.CollisionResult()) > 0
            clock += time.perf_counter() - start
        return clock, out

    t_fcl, theirs = fcl_pass()
    agree = int(np.sum(ours == theirs))
    result = {
        "pairs": n,
        "numba_pairs_per_s": n / t_numba,
        "numpy_pairs_per_s": n / t_numpy,
        "fcl_pairs_per_s": n / t_fcl,
        "ratio_numba_vs_fcl": t_fcl / t_numba,
        "ratio_numpy_vs_fcl": t_fcl / t_numpy,
        "agreement": agree,
        "numpy_equals_numba": bool(np.array_equal(ours, plain)),
    }
    report("collision: SAT (numba) pairs/s", n / t_numba, n / t_fcl, "python-fcl pair by pair")
    report("collision: SAT (numpy) pairs/s", n / t_numpy, n / t_fcl, "python-fcl pair by pair")
    print(f"    agreement with fcl: {agree} / {n} ({100 * agree / n:.4f} %)")
    return result


def bench_ik(args: argparse.Namespace, report: Callable[..., None]) -> dict[str, Any]:
    from py_opw_kinematics import KinematicModel, Robot
    from scipy.spatial.transform import RigidTransform

    cell = paper_instance("obj1").cell
    arm, p = cell.arm, cell.arm.opw
    n = 20_000 if args.quick else 100_000
    rng = np.random.default_rng(1)
    q = rng.uniform(np.asarray(arm.lower), np.asarray(arm.upper), size=(n, 6))
    poses = flange_pose(arm, q)
    t_ours, (sols, valid) = timed(lambda: inverse_kinematics(arm, poses), args.repeats)
    robot = Robot(KinematicModel(a1=p.a1, a2=p.a2, b=p.b, c1=p.c1, c2=p.c2, c3=p.c3, c4=p.c4), degrees=False)
    rigid = RigidTransform.from_matrix(poses)
    limits = np.column_stack([arm.lower, arm.upper])
    t_theirs, reach = timed(lambda: robot.reach(rigid, joint_limits=limits), args.repeats)
    # Every branch of theirs inside our limits is among our solutions (modulo 2 pi copies).
    theirs = reach.joints
    ok = np.isfinite(theirs).all(axis=-1) & (reach.limit_margin >= 1e-9)
    found = 0
    for i in np.flatnonzero(ok.any(axis=1))[:2000]:
        for s in np.flatnonzero(ok[i]):
            d = np.abs(np.angle(np.exp(1j * (sols[i][valid[i]] - theirs[i, s])))).max(axis=1)
            found += bool(np.any(d < 1e-6))
    checked = int(ok[np.flatnonzero(ok.any(axis=1))[:2000]].sum())
    report("ik: poses/s (all branches)", n / t_ours, n / t_theirs, "py-opw-kinematics reach")
    print(f"    their in-limit branches found among ours: {found} / {checked}")
    return {"poses": n, "ours_poses_per_s": n / t_ours, "theirs_poses_per_s": n / t_theirs,
            "ratio": t_theirs / t_ours, "branches_found": found, "branches_checked": checked}  # fmt: skip


def _reference_order(solver: Solver) -> list[int]:
    return [int(i) for i in solver.order_for(list(range(5)))]


def bench_search(args: argparse.Namespace, report: Callable[..., None]) -> dict[str, Any]:
    rows = []
    objects = ["obj1", "obj6"] if args.quick else list(PAPER_OBJECTS)
    for name in objects:
        inst = paper_instance(name)
        start = time.perf_counter()
        Solver(inst, SolverOptions(method="gm"))
        setup = time.perf_counter() - start

        def run(kind: str, inst: Any = inst) -> tuple[float, float]:
            solver = Solver(inst, SolverOptions(method=kind))  # fresh graph: cold verdict cache
            g = solver.graph
            order = _reference_order(solver)
            sel = [g.select(i) for i in order]
            start = time.perf_counter()
            res = greedy_search(g, order, sel) if kind == "gm" else dijkstra_search(g, order, sel)
            return time.perf_counter() - start, res.working_time

        gm = [run("gm") for _ in range(args.repeats)]
        dm = [run("dm") for _ in range(args.repeats)]
        t_gm, t_dm = statistics.median(x[0] for x in gm), statistics.median(x[0] for x in dm)
        rows.append({"object": name, "n_goals": inst.n_goals, "setup_s": setup, "gm_s": t_gm, "dm_s": t_dm,
                     "ratio_dm_vs_gm": t_dm / t_gm, "gm_T": gm[0][1], "dm_T": dm[0][1]})  # fmt: skip
        report(f"search {name}: DM time / GM time", t_dm / t_gm, 1.0, "GM, same order = 1")
        print(f"    T: GM {gm[0][1]:.4f} s, DM {dm[0][1]:.4f} s; candidate setup {setup:.2f} s")
    return {"rows": rows}


def bench_scaling(args: argparse.Namespace, report: Callable[..., None]) -> dict[str, Any]:
    sizes = [25, 50, 75] if args.quick else [25, 50, 75, 150, 300]
    rows = []
    for n in sizes:
        inst = random_instance(n, np.random.default_rng(1000 + n), name=f"scale{n}")
        solver = Solver(inst, SolverOptions(method="dm"))
        g = solver.graph
        order = _reference_order(solver)
        sel = [g.select(i) for i in order]
        start = time.perf_counter()
        res = dijkstra_search(g, order, sel)
        t = time.perf_counter() - start
        rows.append({"n_goals": n, "dm_s": t, "T": res.working_time, "checks": g.checks})
        print(f"  scaling N={n:4d}: DM {t:7.2f} s, T = {res.working_time:.4f} s, {g.checks} collision checks")
    ns, ts = np.array([r["n_goals"] for r in rows]), np.array([r["dm_s"] for r in rows])
    exponent = float(np.polyfit(np.log(ns), np.log(ts), 1)[0])
    print(f"  scaling: DM calc time ~ N^{exponent:.2f}")
    return {"rows": rows, "exponent": exponent}


def bench_pipelines(args: argparse.Namespace, report: Callable[..., None]) -> dict[str, Any]:
    rows = []
    objects = ["obj1"] if args.quick else list(PAPER_OBJECTS)
    for name in objects:
        inst = paper_instance(name)
        for method in ("rs_dm1", "dm"):
            start = time.perf_counter()
            sol = Solver(inst, SolverOptions(method=method, time_limit=args.time_limit)).solve()
            calc = time.perf_counter() - start
            rows.append({"object": name, "method": method, "calc_s": calc, "T": sol.working_time,
                         "orders": sol.stats["orders_tried"]})  # fmt: skip
            print(f"  pipeline {name} {method:>6}: T = {sol.working_time:.4f} s, calc {calc:7.2f} s, "
                  f"{sol.stats['orders_tried']} orders")  # fmt: skip
    return {"rows": rows}


def _random_steps(env: Any, seconds: float, seed: int = 0) -> float:
    """Steps/s of random masked actions on ``env`` (a single env or a vector env), resets included."""
    rng = np.random.default_rng(seed)
    vector = hasattr(env, "num_envs")
    _, info = env.reset(seed=seed)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        if vector:
            masks = env.action_masks()
            masks[~masks.any(axis=1)] = True  # an autoreset step ignores the action
            env.step(np.array([rng.choice(np.flatnonzero(m)) for m in masks]))
            steps += env.num_envs
            continue
        mask = info["action_mask"].astype(bool)
        _, _, terminated, truncated, info = env.step(int(rng.choice(np.flatnonzero(mask))) if mask.any() else 0)
        steps += 1
        if terminated or truncated:
            _, info = env.reset()
    return steps / (time.perf_counter() - start)


def bench_envs(args: argparse.Namespace, report: Callable[..., None], **env_kwargs: Any) -> dict[str, Any]:
    """Steps/s at the paper's sizes (N = 25..75), one numba thread, as ratios to CartPole-v1 of the same run.

    Warmed: a pool of 16 instances, stepped once through before timing (their graphs and
    verdicts cached); fresh: a new instance at every reset. With ``env_kwargs`` (the ``modes``
    section) only the v0 ids are timed, on a warmed pool, as before.
    """
    import gymnasium as gym
    import numba

    import armtable.envs  # noqa: F401  (registers the ids)
    from armtable.envs.generator import RandomInstanceGenerator

    numba.set_num_threads(1)
    seconds = 5 if args.quick else 20
    cartpole = _random_cartpole(seconds)
    out: dict[str, Any] = {"CartPole-v1": cartpole}
    print(f"  envs CartPole-v1: {cartpole:.0f} steps/s")
    if env_kwargs:
        ids = [("armtable/GoalOrdering-v0", "warmed"), ("armtable/TableAngle-v0", "warmed")]
    else:
        ids = [(f"armtable/{name}-{v}", pool) for name in ("GoalOrdering", "TableAngle") for v in ("v1", "v0")
               for pool in ("warmed", "fresh") if not (name == "TableAngle" and pool == "fresh")]  # fmt: skip
    for env_id, pool in ids:
        gen = RandomInstanceGenerator((25, 75), pool_size=16 if pool == "warmed" else None, pool_seed=1)
        env = gym.make(env_id, generator=gen, **env_kwargs)
        if pool == "warmed":
            _random_steps(env, 10 if args.quick else 60)  # visit the pool once
        rate = _random_steps(env, seconds)
        out[f"{env_id} {pool}"] = rate
        print(f"  envs {env_id} ({pool}) {env_kwargs}: {rate:.1f} steps/s = CartPole / {cartpole / rate:.0f}")
        if not env_kwargs:
            report(f"{env_id} {pool} steps/s", rate, cartpole, "CartPole-v1, steps/s")
    if not env_kwargs:
        for k in (8,):
            gen = RandomInstanceGenerator((25, 75), pool_size=16, pool_seed=1)
            vec = gym.make_vec("armtable/GoalOrdering-v1", num_envs=k, vectorization_mode="vector_entry_point",
                               generator=gen)  # fmt: skip
            _random_steps(vec, 10 if args.quick else 60)
            rate = _random_steps(vec, seconds)
            out[f"vector GoalOrdering-v1 x{k} warmed"] = rate
            print(f"  envs vector GoalOrdering-v1 x{k} (warmed, one core): {rate:.1f} steps/s "
                  f"= CartPole / {cartpole / rate:.0f}")  # fmt: skip
            report(f"vector GoalOrdering-v1 x{k} steps/s", rate, cartpole, "CartPole-v1, steps/s")
        out["maskable_ppo"] = _ppo_rates(2048 if args.quick else 8192)
    return out


def _random_cartpole(seconds: float) -> float:
    import gymnasium as gym

    env = gym.make("CartPole-v1")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, _, terminated, truncated, _ = env.step(int(rng.integers(2)))
        steps += 1
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def _ppo_rates(timesteps: int) -> dict[str, float]:
    """MaskablePPO ``learn()`` steps/s on GoalOrdering-v1 (N = 25..75, warmed pool of 16): one env, and 8 in one."""
    import gymnasium as gym
    from sb3_contrib import MaskablePPO

    from armtable.envs.generator import RandomInstanceGenerator

    rates = {}
    for k in (1, 8):
        gen = RandomInstanceGenerator((25, 75), pool_size=16, pool_seed=1)
        vec = gym.make_vec("armtable/GoalOrdering-v1", num_envs=k, vectorization_mode="vector_entry_point",
                           generator=gen)  # fmt: skip
        _random_steps(vec, 30)  # warm the pool
        model = MaskablePPO("MultiInputPolicy", vec.to_sb3(), n_steps=max(64, 512 // k), batch_size=64, seed=0,
                            device="cpu")  # fmt: skip
        start = time.perf_counter()
        model.learn(timesteps)
        rates[f"x{k}"] = model.num_timesteps / (time.perf_counter() - start)
        print(f"  envs MaskablePPO learn on GoalOrdering-v1 x{k}: {rates[f'x{k}']:.1f} steps/s")
    return rates


def bench_moves(args: argparse.Namespace, report: Callable[..., None]) -> dict[str, Any]:
    """Moves/s of the certified check against the 1-degree sampler, one numba thread, on recorded moves.

    The moves as checked, batch by batch: DM's search of obj3's reference order, GM's of obj5's
    (both recorded in the sampled mode, as before), and random masked play of GoalOrdering-v1
    on obj3 and TableAngle-v1 on obj5 (the envs' default, certified; TableAngle checks one move
    a step).
    """
    import numba
    from certified import best_time, limit, record_env_moves, record_moves  # benchmarks/certified.py

    from armtable.planners.cell.certified import certified_moves_collide
    from armtable.planners.cell.collision import CellBoxes, moves_collide

    numba.set_num_threads(1)
    sets = []
    for name, method in (("obj3", "dm"), ("obj5", "gm")):
        solver, batches = record_moves(name, method, collision="sampled")
        sets.append((f"{name}_{method}", f"{name} {method}", solver.instance.cell, batches))
    for env, name, steps in (("GoalOrdering-v1", "obj3", 400), ("TableAngle-v1", "obj5", 3000)):
        batches = record_env_moves(f"armtable/{env}", name, steps // 10 if args.quick else steps, seed=0)
        sets.append((f"{name}_{env}", f"{name} {env}", paper_instance(name).cell, batches))
    out = {}
    for key, label, cell, batches in sets:
        batches = limit(batches, 5_000 if args.quick else 100_000)
        boxes = CellBoxes.of(cell)
        n = sum(len(a) for a, _ in batches)
        sampled = functools.partial(moves_collide, cell, boxes=boxes)
        certified = functools.partial(certified_moves_collide, cell, boxes=boxes)
        for check in (sampled, certified):
            check(*batches[0])
        # Interleaved passes, the best of each: a shared machine's load then weighs on both alike.
        passes = [(best_time(sampled, batches, 1), best_time(certified, batches, 1)) for _ in range(args.repeats)]
        t_s, t_c = min(p[0] for p in passes), min(p[1] for p in passes)
        report(f"moves {label} ({n})", n / t_c, n / t_s, "1-degree sampler, moves/s")
        out[key] = {"moves": n, "batches": len(batches), "sampled_moves_per_s": n / t_s,
                    "certified_moves_per_s": n / t_c, "ratio": t_s / t_c}  # fmt: skip
    return out


def bench_modes(args: argparse.Namespace, report: Callable[..., None]) -> dict[str, Any]:
    from armtable.planners.methods import make_options, solve
    from armtable.planners.methods.paper import METHODS

    names = ["obj1", "obj3"] if args.quick else list(PAPER_OBJECTS)
    rows = []
    for name in names:
        inst = paper_instance(name)
        for method in [*METHODS, "joint"]:
            row = {"instance": name, "method": method}
            for mode in ("sampled", "certified"):
                opts = (make_options("joint", collision=mode, max_kicks=20, time_limit=600) if method == "joint"
                        else make_options(method, collision=mode, time_limit=args.time_limit))  # fmt: skip
                sol = solve(inst, method, opts)
                row[f"{mode}_T_s"], row[f"{mode}_calc_s"] = sol.working_time, sol.calc_time
            rows.append(row)
            rise = row["certified_T_s"] / row["sampled_T_s"] - 1
            print(f"  {name} {method}: T sampled {row['sampled_T_s']:.4f} s, certified {row['certified_T_s']:.4f} s "
                  f"({100 * rise:+.2f} %); calc {row['sampled_calc_s']:.1f} s vs {row['certified_calc_s']:.1f} s",
                  flush=True)  # fmt: skip
            if method == "dm":
                report(f"dm pipeline {name} calc", row["certified_calc_s"], row["sampled_calc_s"], "sampled, s",
                       lower_is_better=True)  # fmt: skip
    envs = {mode: bench_envs(args, report, collision=mode) for mode in ("sampled", "certified")}
    for env_id in envs["sampled"]:
        report(f"{env_id} steps/s", envs["certified"][env_id], envs["sampled"][env_id], "sampled, steps/s")
    return {"rows": rows, "envs": envs}


def bench_warm_start(args: argparse.Namespace, report: Callable[..., None]) -> dict[str, Any]:
    """Issue 16 (d): joint warm-started for 30 s against joint from its own starts for 60 s (module docstring)."""
    from armtable.planners.methods import make_options, solve
    from armtable.planners.ordering import matrix_tour_order
    from armtable.planners.search import build_graph
    from armtable.planners.search.matrix import goal_distance_matrix
    from armtable.planners.solution import read_order

    warm_s, cold_s = (10.0, 20.0) if args.quick else (30.0, 60.0)
    names = ["obj1", "obj3"] if args.quick else list(PAPER_OBJECTS)
    rows = []
    for name in names:
        inst = paper_instance(name)
        if args.orders:
            source = str(Path(args.orders) / f"{name}.json")
            order = read_order(source, inst)
        else:
            source = "matrix_lkh"
            order = [int(i) for i in matrix_tour_order(goal_distance_matrix(build_graph(inst)), seed=0)]
        cold = solve(inst, "joint", make_options("joint", time_limit=cold_s))
        warm_options = make_options("joint", time_limit=warm_s, start_method="none", matrix_start=False,
                                    start_order=tuple(order))  # fmt: skip
        warm = solve(inst, "joint", warm_options)
        given = warm.stats["start_working_times_s"]["start_order"]
        row = {"instance": name, "order": source, "given_T_s": given, "warm_T_s": warm.working_time,
               "warm_calc_s": warm.calc_time, "cold_T_s": cold.working_time, "cold_calc_s": cold.calc_time,
               "ratio_cold_over_warm": cold.working_time / warm.working_time}  # fmt: skip
        rows.append(row)
        report(f"warm_start {name} T ({warm_s:g} s)", warm.working_time, cold.working_time,
               f"joint cold {cold_s:g} s, T s", lower_is_better=True)  # fmt: skip
        print(f"  {name}: given order T {given:.4f} s -> warm {warm.working_time:.4f} s in {warm.calc_time:.1f} s;"
              f" cold {cold.working_time:.4f} s in {cold.calc_time:.1f} s", flush=True)  # fmt: skip
    return {"warm_s": warm_s, "cold_s": cold_s, "rows": rows}


def _one_thread() -> None:
    """Worker initialiser: one numba thread per process (the processes share the cores)."""
    import numba

    numba.set_num_threads(1)


def verify_object(index: int, n_range: tuple[int, int], cli_every: int, folder: str) -> dict[str, Any]:
    """Every emitter on mixed object ``index``; each run's outcome, the CLI's exit code on every
    ``cli_every``-th object. An emitter's exception is a ``crashed`` run, not an abort."""
    if str(TESTS) not in sys.path:
        sys.path.insert(0, str(TESTS))
    from emitted import EMITTERS, cli_verify, emit_and_verify, mixed_object

    clock = time.perf_counter()
    instance = mixed_object(index, n_range)
    runs = []
    for name in EMITTERS:
        try:
            outcome, solution = emit_and_verify(name, instance, seed=index)
            run = dataclasses.asdict(outcome)
        except Exception as exc:  # a crash of the emitter: counted, reported, the benchmark goes on
            solution = None
            run = {"emitter": name, "instance": instance.name, "n_goals": instance.n_goals, "status": "crashed",
                   "errors": [f"{type(exc).__name__}: {exc}"]}  # fmt: skip
        if solution is not None and index % cli_every == 0:
            run["cli_exit"] = cli_verify(instance, solution, Path(folder))
        runs.append(run)
    faces = sorted(set(instance.faces()))
    spec = {"index": index, "name": instance.name, "n_goals": instance.n_goals, "faces": faces,
            "free_spin": bool(instance.free_spin().all())}  # fmt: skip
    return {"object": spec, "runs": runs, "wall_s": time.perf_counter() - clock}


def bench_verify(args: argparse.Namespace, report: Callable[..., None]) -> dict[str, Any]:
    if str(TESTS) not in sys.path:
        sys.path.insert(0, str(TESTS))
    from emitted import EMITTERS, METHOD_CAPS

    count, n_range, cli_every = (10, (5, 15), 5) if args.quick else (50, (5, 15), 10)
    clock = time.perf_counter()
    results: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="emitted-verify-") as folder:
        work = functools.partial(verify_object, n_range=n_range, cli_every=cli_every, folder=folder)
        if args.workers > 1:
            context = multiprocessing.get_context("spawn")  # no fork after numba's threads started
            with concurrent.futures.ProcessPoolExecutor(args.workers, mp_context=context,
                                                        initializer=_one_thread) as pool:  # fmt: skip
                done = pool.map(work, range(count))
                results = _progress(done)
        else:
            results = _progress(map(work, range(count)))
    wall = time.perf_counter() - clock
    runs = [run for r in results for run in r["runs"]]
    counts = {name: {s: 0 for s in STATUSES} for name in EMITTERS}
    for run in runs:
        counts[run["emitter"]][run["status"]] += 1
    for c in counts.values():
        c["emitted"] = c["valid"] + c["invalid"]
    total = {key: sum(c[key] for c in counts.values()) for key in ("emitted", *STATUSES)}
    cli = [run["cli_exit"] == (0 if run["status"] == "valid" else 1) for run in runs if "cli_exit" in run]
    columns = ("emitted", "valid", "infeasible", "invalid", "crashed")
    print(f"  {'emitter':<28}" + "".join(f"{col:>11}" for col in columns))
    for name, c in [*counts.items(), ("total", total)]:
        print(f"  {name:<28}" + "".join(f"{c[col]:11d}" for col in columns))
    print(f"  armtable verify (CLI) agreed on {sum(cli)} / {len(cli)} solutions; {wall:.0f} s wall, "
          f"{args.workers} worker(s)")  # fmt: skip
    for run in runs:
        if run["status"] in ("invalid", "crashed"):
            print(f"    {run['status']}: {run['emitter']} on {run['instance']}: {run['errors'][:2]}")
    summary = {"objects": count, "n_range": list(n_range), "counts": counts, "total": total,
               "cli_checked": len(cli), "cli_agreed": sum(cli), "wall_s": wall, "workers": args.workers}  # fmt: skip
    write_json(VERIFY_OUT, {"meta": {"date": time.strftime("%Y-%m-%d %H:%M:%S"), "python": sys.version.split()[0],
                                     "quick": args.quick, "caps": METHOD_CAPS},
                            **summary, "object_list": [r["object"] for r in results], "runs": runs})  # fmt: skip
    print(f"  wrote {VERIFY_OUT}", flush=True)
    return summary


def _progress(results: Any) -> list[dict[str, Any]]:
    """The per-object results, each printed as it arrives (in object order)."""
    out = []
    for r in results:
        statuses = [run["status"] for run in r["runs"]]
        tally = ", ".join(f"{statuses.count(s)} {s}" for s in STATUSES if statuses.count(s))
        print(f"  {r['object']['name']} (N={r['object']['n_goals']}): {tally}; {r['wall_s']:.0f} s", flush=True)
        out.append(r)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sections", nargs="+", default=["collision", "ik", "search", "scaling"], choices=SECTIONS)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="smaller sizes, for a smoke run")
    parser.add_argument("--time-limit", type=float, default=1200.0, help="for the pipelines section (s)")
    parser.add_argument("--workers", type=int, default=1, help="processes of the verify section")
    parser.add_argument("--orders", metavar="DIR", help="warm_start: DIR/objK.json, the order of each object"
                        " (a solution or a list of goal ids; default: LKH on the cheapest-move matrix)")  # fmt: skip
    parser.add_argument("--out", default="benchmarks/results/latest.json")
    args = parser.parse_args()

    table: list[tuple[str, float, float, float, str]] = []

    def report(name: str, ours: float, baseline: float, against: str, lower_is_better: bool = False) -> None:
        ratio = baseline / ours if lower_is_better else ours / baseline
        table.append((name, ours, baseline, ratio, against))
        print(f"  {name}: {ours:.4g} vs {baseline:.4g} ({against}) -> ratio {ratio:.2f}", flush=True)

    results: dict[str, Any] = {
        "meta": {
            "python": sys.version.split()[0],
            "machine": platform.machine(),
            "repeats": args.repeats,
            "quick": args.quick,
            "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        },
    }
    for section in args.sections:
        print(f"[{section}]", flush=True)
        results[section] = globals()[f"bench_{section}"](args, report)
    print("\nsummary (collision and ik: ratio > 1 means ours is faster; search: DM's slowdown against GM)")
    for name, ours, baseline, ratio, against in table:
        print(f"  {name:<36} ours {ours:12.4g}   baseline {baseline:12.4g}   ratio {ratio:8.2f}   [{against}]")
    write_json(Path(args.out), results)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
