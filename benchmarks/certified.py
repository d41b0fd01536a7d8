"""The certified move check against the 1-degree sampler, on the moves DM actually checks.

    python -m benchmarks.certified [--object obj3] [--method dm] [--max-moves 5000] [--repeat 3]
    python -m benchmarks.certified --positioners [--object obj3] [--max-moves 5000] [--out FILE]

Records every batch of moves that one search of the reference order sends to
:func:`armtable.planners.cell.collision.moves_collide` (free and colliding, as they come), then times both
checks on the same batches in the same run, after a numba warm-up: moves/s of each, the ratio,
how often the verdicts differ (the certified check is never less safe; where it says colliding
and the sampler free, the move grazes within ``tol`` or collides between samples), and the
work per move (samples vs. examined configurations). Run it with ``NUMBA_NUM_THREADS=1`` for
single-core numbers.

``--positioners``: certified moves/s on the tilt-rotate cell against the rotary cell, the same
object's goals, in the same run: moves between random candidates of consecutive goals (the
edges DM checks; candidates on the default grids of :func:`positioner_grid`), and the rotary cell
once more with the local motion bound off (what the tilt cell, global bound only, gives up).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from armtable.planners.cell import certified as certified_module
from armtable.planners.cell.certified import CERTIFIED_TOL, certified_moves_collide, move_clearance
from armtable.planners.cell.collision import CellBoxes, move_sample_counts, moves_collide
from armtable.planners.fileio import write_json
from armtable.planners.methods.paper import Solver, SolverOptions
from armtable.planners.problem.candidates import goal_candidates, positioner_grid
from armtable.planners.problem.generator import paper_instance
from armtable.planners.problem.instance import Instance

Batches = list[tuple[np.ndarray, np.ndarray]]


def record_moves(object_name: str, method: str, collision: str = "sampled") -> tuple[Solver, Batches]:
    """The solver and every batch ``(q_a, q_b)`` ``(M, 7)`` its search of the reference order checked."""
    solver = Solver(paper_instance(object_name), SolverOptions(method=method, collision=collision))
    batches: Batches = []
    graph = solver.graph
    original = graph._collide

    def recording(q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
        batches.append((np.array(q_a, dtype=float), np.array(q_b, dtype=float)))
        return original(q_a, q_b)

    graph._collide = recording  # type: ignore[method-assign]
    try:
        solver.solve_order(solver.order_for(solver.reference_cluster_order()))
    finally:
        graph._collide = original  # type: ignore[method-assign]
    return solver, batches


def record_env_moves(env_id: str, object_name: str, steps: int, seed: int = 0, collision: str = "certified") -> Batches:
    """Every batch ``(q_a, q_b)`` ``(M, 7)`` that ``steps`` random masked steps of ``env_id`` on one object checked.

    The env (e.g. ``armtable/GoalOrdering-v1``) draws only ``object_name``; actions are uniform among
    the allowed ones (numpy Generator seeded with ``seed``), resets included.
    """
    import gymnasium as gym

    import armtable.envs  # noqa: F401  (registers the ids)
    from armtable.envs.generator import FixedInstanceGenerator
    from armtable.planners.search.graph import SearchGraph

    batches: Batches = []
    original = SearchGraph._collide

    def recording(graph: SearchGraph, q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
        batches.append((np.array(q_a, dtype=float), np.array(q_b, dtype=float)))
        return original(graph, q_a, q_b)

    rng = np.random.default_rng(seed)
    SearchGraph._collide = recording  # type: ignore[method-assign]
    try:
        env = gym.make(env_id, generator=FixedInstanceGenerator([paper_instance(object_name)]), collision=collision)
        _, info = env.reset(seed=seed)
        for _ in range(steps):
            mask = info["action_mask"].astype(bool)
            action = int(rng.choice(np.flatnonzero(mask))) if mask.any() else 0
            _, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                _, info = env.reset()
    finally:
        SearchGraph._collide = original  # type: ignore[method-assign]
    return batches


def limit(batches: Batches, max_moves: int) -> Batches:
    """The first batches, cut so that they hold at most ``max_moves`` moves in all."""
    out, total = [], 0
    for q_a, q_b in batches:
        take = min(len(q_a), max_moves - total)
        if take <= 0:
            break
        out.append((q_a[:take], q_b[:take]))
        total += take
    return out


def best_time(check: Callable[[np.ndarray, np.ndarray], np.ndarray], batches: Batches, repeat: int) -> float:
    """Smallest wall time (s) of ``repeat`` passes of ``check`` over all batches."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        for q_a, q_b in batches:
            check(q_a, q_b)
        times.append(time.perf_counter() - start)
    return min(times)


def layer_moves(instance: Instance, n_moves: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``n_moves`` moves ``(n, P + 6)`` x 2 from a random candidate of goal g to one of goal g + 1 (g random)."""
    cell = instance.cell
    cand = goal_candidates(cell, instance.goal_poses(), positioner_grid(cell))
    vertices = [cand.vertices(g) for g in range(cand.n_goals)]
    goals = [g for g in range(cand.n_goals - 1) if len(vertices[g]) and len(vertices[g + 1])]
    g = rng.choice(goals, size=n_moves)
    q_a = np.array([vertices[k][rng.integers(len(vertices[k]))] for k in g])
    q_b = np.array([vertices[k + 1][rng.integers(len(vertices[k + 1]))] for k in g])
    return q_a, q_b


def certified_kernel(cell, boxes: CellBoxes, local: bool = True) -> Callable[[np.ndarray, np.ndarray], tuple]:
    """The threaded certified kernel's ``(free, e_min, e_cert, evaluations)``; ``local`` False: the
    local motion bound off (global lever arms only)."""
    arm, table, geo = certified_module._prepared(cell, boxes, 0.0)
    geo = (*geo[:16], local, *geo[17:])  # the local-bound flag (see certified._geometry)
    _, threaded, _ = certified_module._load_kernels()
    return lambda a, b: threaded(a, b, arm, table, geo, CERTIFIED_TOL, 1.0, False, 64)


def positioners(args: argparse.Namespace) -> int:
    """Certified moves/s, tilt-rotate cell against rotary, the same run (see the module docstring).

    ``configs/move``: configurations examined per move (certified; the sampler's: its 1-degree
    samples, at most), the machine-independent part of the cost.
    """
    rows = {}
    for positioner in ("rotary", "tilt-rotate"):
        instance = paper_instance(args.object, positioner=positioner)
        cell = instance.cell
        boxes = CellBoxes.of(cell)
        q_a, q_b = layer_moves(instance, args.max_moves, np.random.default_rng(0))
        local, no_local = certified_kernel(cell, boxes), certified_kernel(cell, boxes, local=False)
        checks = {"certified": lambda a, b, c=cell, x=boxes: certified_moves_collide(c, a, b, boxes=x),
                  "certified, no local bound": lambda a, b, k=no_local: ~k(a, b)[0],
                  "sampler": lambda a, b, c=cell, x=boxes: moves_collide(c, a, b, boxes=x)}  # fmt: skip
        work = {"certified": local(q_a, q_b)[3], "certified, no local bound": no_local(q_a, q_b)[3],
                "sampler": move_sample_counts(q_a, q_b) + 1}  # fmt: skip
        for label, check in checks.items():
            check(q_a[:8], q_b[:8])  # numba warm-up, both kernels
            check(q_a[:200], q_b[:200])
            hit = check(q_a, q_b)
            t = best_time(check, [(q_a, q_b)], args.repeat)
            rows[f"{positioner} {label}"] = {"moves": len(q_a), "moves_per_s": len(q_a) / t,
                                             "colliding": float(hit.mean()),
                                             "configurations_per_move": float(np.mean(work[label]))}  # fmt: skip
    base = rows["rotary certified"]["moves_per_s"]
    print(f"{args.object}, {args.max_moves} moves between candidates of consecutive goals, per cell:")
    print(f"{'':>38} {'moves/s':>10} {'vs rotary certified':>20} {'colliding':>10} {'configs/move':>13}")
    for label, row in rows.items():
        print(f"{label:>38} {row['moves_per_s']:10,.0f} {row['moves_per_s'] / base:20.2f} {row['colliding']:10.1%} "
              f"{row['configurations_per_move']:13.1f}")  # fmt: skip
        row["ratio_to_rotary_certified"] = row["moves_per_s"] / base
    if args.out:
        write_json(args.out, {"object": args.object, "kind": "positioners", "rows": rows})
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--object", default="obj3")
    parser.add_argument("--method", default="dm")
    parser.add_argument("--max-moves", type=int, default=5000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", help="also write the numbers as JSON (atomically)")
    parser.add_argument("--positioners", action="store_true", help="tilt-rotate cell against rotary (see above)")
    args = parser.parse_args()
    if args.positioners:
        return positioners(args)

    solver, batches = record_moves(args.object, args.method)
    batches = limit(batches, args.max_moves)
    cell = solver.instance.cell
    boxes = CellBoxes.of(cell)
    q_a, q_b = np.concatenate([b[0] for b in batches]), np.concatenate([b[1] for b in batches])
    n = len(q_a)

    def sampler(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return moves_collide(cell, a, b, boxes=boxes)

    def certified(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return certified_moves_collide(cell, a, b, boxes=boxes)

    for check in (sampler, certified):  # numba warm-up (compile or load the cache), both paths
        check(q_a[:8], q_b[:8])
        check(q_a[:200], q_b[:200])
    hit_s, hit_c = sampler(q_a, q_b), certified(q_a, q_b)
    assert not (hit_s & ~hit_c).any(), "the certified check must never be less safe than the sampler"
    report = move_clearance(cell, q_a, q_b, boxes=boxes, fraction=1.0)
    median = np.median([len(b[0]) for b in batches])
    print(
        f"{args.object} {args.method}: {n} moves in {len(batches)} batches (median {median:.0f}), "
        f"{hit_s.mean():.1%} colliding (sampler), {hit_c.mean():.1%} (certified); "
        f"certified colliding but sampler free: {(hit_c & ~hit_s).sum()}"
    )
    extra = hit_c & ~hit_s  # certified colliding, sampler free: a collision between samples, or a graze
    between = moves_collide(cell, q_a[extra], q_b[extra], boxes=boxes, step=np.deg2rad(0.05)) if extra.any() else []
    print(f"of those, colliding at 0.05-degree samples: {int(np.sum(between))}; the rest pass within the tolerance")
    free = ~hit_c
    print(
        f"work per move: sampler {np.mean(move_sample_counts(q_a, q_b) + 1):.1f} samples (at most); certified "
        f"{report.evaluations.mean():.1f} configurations ({report.evaluations[free].mean():.1f} on free moves, "
        f"{report.evaluations[~free].mean():.1f} on colliding)"
    )
    rows = []
    for label, runs in (("batches as recorded", batches), ("one batch", [(q_a, q_b)])):
        t_s = best_time(sampler, runs, args.repeat)
        t_c = best_time(certified, runs, args.repeat)
        rows.append((label, n / t_s, n / t_c, t_s / t_c))
    print(f"{'':>20} {'sampler [moves/s]':>18} {'certified [moves/s]':>20} {'ratio':>6}")
    for label, rs, rc, ratio in rows:
        print(f"{label:>20} {rs:18,.0f} {rc:20,.0f} {ratio:6.2f}")
    if args.out:
        write_json(args.out, {
            "object": args.object, "method": args.method, "moves": n, "batches": len(batches),
            "colliding_sampler": float(hit_s.mean()), "colliding_certified": float(hit_c.mean()),
            "certified_only_colliding": int(extra.sum()), "of_those_colliding_at_0_05_deg": int(np.sum(between)),
            "rows": [{"batching": label, "sampler_moves_per_s": rs, "certified_moves_per_s": rc, "ratio": ratio}
                     for label, rs, rc, ratio in rows],
        })  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
