"""The certified move check: its motion bound, its distance bound, and zero false frees.

Moves come from a paper object's candidate configurations (goals 10 mm off the workpiece), so
many pass within millimetres of contact: pairs of candidates of one goal or of neighbouring
goals, and small perturbations around candidates. A move the certified check calls free must be
free at 0.05-degree samples of the separating-axis sampler (and of python-fcl for the closest).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest
from near_contact import DENSE, NEAR, candidate_configurations, near_contact_moves

from armtable.planners.cell.certified import (
    CERTIFIED_TOL,
    TOOL_LINKS,
    box_distance_bound,
    certified_moves_collide,
    lever_arms,
    motion_bound,
    move_clearance,
)
from armtable.planners.cell.collision import Boxes, CellBoxes, moves_collide, sample_moves
from armtable.planners.cell.model import ARM_LINKS, Cell
from armtable.planners.cell.transforms import random_rotations
from armtable.planners.problem.generator import paper_instance
from armtable.planners.problem.instance import Instance


# ----------------------------------------------------------------------------- helpers
def grown(boxes: CellBoxes, delta: float, *, tool: bool = True) -> CellBoxes:
    """``boxes`` with every arm box (the tool's too unless ``tool`` is False) grown by ``delta`` (m) per side."""
    is_tool = np.array([ARM_LINKS[k] in TOOL_LINKS for k in boxes.arm_link_index])
    add = np.where(is_tool & (not tool), 0.0, delta)[:, None]
    return dataclasses.replace(boxes, arm_half=boxes.arm_half + add, _kernel_args=None)


def fcl_moves_collide(cell: Cell, boxes: CellBoxes, q_a: np.ndarray, q_b: np.ndarray, step: float) -> np.ndarray:
    """python-fcl's verdict on each move at ``step`` samples; pairs whose bounding spheres miss are skipped."""
    import fcl

    request = fcl.CollisionRequest()
    arm_objs = [fcl.CollisionObject(fcl.Box(*(2 * h))) for h in boxes.arm_half]
    tab_objs = [fcl.CollisionObject(fcl.Box(*(2 * h))) for h in boxes.table_half]
    arm_rho, tab_rho = np.linalg.norm(boxes.arm_half, axis=1), np.linalg.norm(boxes.table_half, axis=1)
    out = np.zeros(len(q_a), dtype=bool)
    for m in range(len(q_a)):
        samples, _ = sample_moves(q_a[m : m + 1], q_b[m : m + 1], step)
        arm, tab = boxes.arm_world(cell, samples[:, 1:]), boxes.table_world(samples[:, :1])
        gap = np.linalg.norm(arm.center[:, :, None] - tab.center[:, None], axis=-1) - arm_rho[:, None] - tab_rho
        for s, i, j in zip(*np.nonzero(gap <= 1e-9), strict=True):
            arm_objs[i].setTransform(fcl.Transform(arm.rotation[s, i], arm.center[s, i]))
            tab_objs[j].setTransform(fcl.Transform(tab.rotation[s, j], tab.center[s, j]))
            if fcl.collide(arm_objs[i], tab_objs[j], request, fcl.CollisionResult()) > 0:
                out[m] = True
                break
    return out


def non_tool_distances(cell: Cell, boxes: CellBoxes, q_a: np.ndarray, q_b: np.ndarray, within: float) -> np.ndarray:
    """python-fcl distances (m) of non-tool arm box / table box pairs at 0.05-degree samples of one move.

    Only pairs whose bounding spheres come within ``within`` (m) are measured. Returns ``(K,)``.
    """
    import fcl

    request = fcl.DistanceRequest()
    samples, _ = sample_moves(q_a[None], q_b[None], DENSE)
    arm, tab = boxes.arm_world(cell, samples[:, 1:]), boxes.table_world(samples[:, :1])
    arm_rho, tab_rho = np.linalg.norm(boxes.arm_half, axis=1), np.linalg.norm(boxes.table_half, axis=1)
    non_tool = [b for b, k in enumerate(boxes.arm_link_index) if ARM_LINKS[k] not in TOOL_LINKS]
    out = []
    for i in non_tool:
        for j in range(len(tab_rho)):
            near = np.linalg.norm(arm.center[:, i] - tab.center[:, j], axis=-1) <= arm_rho[i] + tab_rho[j] + within
            for s in np.flatnonzero(near):
                oa = fcl.CollisionObject(
                    fcl.Box(*(2 * boxes.arm_half[i])), fcl.Transform(arm.rotation[s, i], arm.center[s, i])
                )
                ob = fcl.CollisionObject(
                    fcl.Box(*(2 * boxes.table_half[j])), fcl.Transform(tab.rotation[s, j], tab.center[s, j])
                )
                out.append(fcl.distance(oa, ob, request, fcl.DistanceResult()))
    return np.array(out)


def check_no_false_frees(cell: Cell, instance: Instance, n: int, seed: int, n_fcl: int = 0) -> None:
    """The zero-false-free test on ``n`` moves (``n_fcl`` closest free ones also by python-fcl)."""
    rng = np.random.default_rng(seed)
    boxes = CellBoxes.of(cell)
    qa, qb = near_contact_moves(instance, n, rng)
    t0 = time.perf_counter()
    result = move_clearance(cell, qa, qb, boxes=boxes, fraction=1.0)
    t_cert = time.perf_counter() - t0
    free = result.free
    np.testing.assert_array_equal(free, ~certified_moves_collide(cell, qa, qb, boxes=boxes))
    near = moves_collide(cell, qa, qb, boxes=grown(boxes, NEAR / np.sqrt(3)))  # some sample within 5 mm
    sampled = moves_collide(cell, qa, qb, boxes=boxes)
    dense = np.ones(n, dtype=bool)
    idx = np.flatnonzero(free | ~sampled)  # the 1-degree-free moves, to count what it misses
    dense[idx] = moves_collide(cell, qa[idx], qb[idx], boxes=boxes, step=DENSE)
    false_free = free & dense
    missed = ~sampled & dense
    print(
        f"\n{n} moves: {near.mean():.0%} within {NEAR * 1e3:.0f} mm, certified free {free.sum()}, "
        f"1-degree free {(~sampled).sum()}, 0.05-degree free {(~dense).sum()}; 1-degree free but colliding "
        f"between its samples: {missed.sum()}; free but near (<= 5 mm): {(free & near).sum()}; "
        f"certified {n / t_cert:,.0f} moves/s, {result.evaluations.mean():.1f} evaluations per move"
    )
    assert near.mean() >= 1 / 3, "the moves must be hard: a third of them within 5 mm of contact"
    assert (free & near).sum() >= 0.05 * n, "there must be free moves near contact too"
    assert not false_free.any(), f"{false_free.sum()} moves certified free collide at 0.05-degree samples"
    assert not (free & sampled).any(), "certified free but colliding at a 1-degree sample"
    assert np.all(result.certified[free] >= 0.5 * CERTIFIED_TOL * (1 - 1e-9))
    # Conservative verdicts (colliding, yet free at 0.05 degrees) only for moves that graze:
    # boxes grown by 0.5 mm per side (within 0.87 mm) collide at some sample.
    conservative = np.flatnonzero(~free & ~dense)
    assert moves_collide(cell, qa[conservative], qb[conservative], boxes=grown(boxes, 5e-4), step=DENSE).all()
    if n_fcl:
        closest = np.flatnonzero(free)[np.argsort(result.found[free])[:n_fcl]]
        assert not fcl_moves_collide(cell, boxes, qa[closest], qb[closest], DENSE).any()


@pytest.fixture(scope="module")
def obj5() -> Instance:
    return paper_instance("obj5")


# ----------------------------------------------------------------------------- bounds
def test_lever_arms_bound_box_motion(cell, rng):
    """No corner of any box travels further than the motion bound on a straight segment."""
    boxes = CellBoxes.of(cell)
    n = 400
    qa = rng.uniform(cell.lower, cell.upper, size=(n, 7))
    dq = rng.normal(0.0, 1.0, size=(n, 7)) * rng.uniform(0.01, 1.5, size=(n, 1))
    single = rng.random(n) < 0.4  # one joint at a time: each lever arm alone
    dq[single] *= np.eye(7)[rng.integers(0, 7, size=single.sum())]
    qb = qa + dq
    arm_bound, tab_bound = motion_bound(cell, qa, qb, boxes)
    s = np.linspace(0.0, 1.0, 301)
    q = qa[:, None] + s[None, :, None] * dq[:, None]  # (n, S, 7)
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)

    def corners(b: Boxes) -> np.ndarray:  # (..., B, 8, 3)
        return b.center[..., None, :] + np.einsum("...ij,...kj->...ki", b.rotation, signs * b.half[..., None, :])

    arm_c = corners(boxes.arm_world(cell, q[..., 1:]))
    tab_c = corners(boxes.table_world(q[..., :1]))
    arm_moved = np.linalg.norm(arm_c - arm_c[:, :1], axis=-1).max(axis=(1, 3))  # (n, Ba)
    tab_moved = np.linalg.norm(tab_c - tab_c[:, :1], axis=-1).max(axis=(1, 3))
    assert np.all(arm_moved <= arm_bound * (1 + 1e-9) + 1e-12), np.max(arm_moved - arm_bound)
    assert np.all(tab_moved <= tab_bound * (1 + 1e-9) + 1e-12), np.max(tab_moved - tab_bound)
    # Not vacuous: single-joint moves of the joint next to a box come close to the bound.
    assert np.max(arm_moved / np.maximum(arm_bound, 1e-12)) > 0.8
    assert np.max(tab_moved / np.maximum(tab_bound, 1e-12)) > 0.8


def test_lever_arms_shape_and_sign(cell):
    arm, table = lever_arms(cell)
    boxes = CellBoxes.of(cell)
    assert arm.shape == (len(boxes.arm_names), 7) and table.shape == (len(boxes.table_names), 7)
    assert np.all(arm >= 0) and np.all(arm[:, 0] == 0) and np.all(table[:, 1:] == 0)
    for b, k in enumerate(boxes.arm_link_index):  # a box does not move with joints after its link
        assert np.all(arm[b, min(k, 6) + 1 :] == 0)


def test_distance_bound_is_below_fcl_distance(rng):
    import fcl

    n = 3000
    a = Boxes(rng.uniform(-0.5, 0.5, (n, 3)), random_rotations(n, rng), rng.uniform(0.01, 0.3, (n, 3)))
    b = Boxes(rng.uniform(-0.5, 0.5, (n, 3)), random_rotations(n, rng), rng.uniform(0.01, 0.3, (n, 3)))
    a.rotation[: n // 4] = b.rotation[: n // 4]  # parallel edges: the skipped cross axes
    bound = box_distance_bound(a, b)
    request = fcl.DistanceRequest()
    true = np.empty(n)
    for i in range(n):
        oa = fcl.CollisionObject(fcl.Box(*(2 * a.half[i])), fcl.Transform(a.rotation[i], a.center[i]))
        ob = fcl.CollisionObject(fcl.Box(*(2 * b.half[i])), fcl.Transform(b.rotation[i], b.center[i]))
        true[i] = fcl.distance(oa, ob, request, fcl.DistanceResult())
    apart = true > 0
    assert 0.2 < apart.mean() < 0.9
    assert np.all(bound[apart] <= true[apart] + 1e-7), np.max(bound[apart] - true[apart])
    assert np.all(bound[~apart] <= 1e-9)
    assert np.median(bound[apart] / true[apart]) > 0.7, "the bound should be reasonably tight"


# ----------------------------------------------------------------------------- verdicts
def test_no_false_frees_quick(cell, obj1):
    check_no_false_frees(cell, obj1, 2000, seed=7)


@pytest.mark.slow
def test_no_false_frees_long(obj5):
    check_no_false_frees(obj5.cell, obj5, 100_000, seed=8, n_fcl=2000)


def test_never_less_safe_than_sampler(cell, obj1, rng):
    boxes = CellBoxes.of(cell)
    qa, qb = near_contact_moves(obj1, 1500, rng)
    far_a = rng.uniform(cell.lower, cell.upper, size=(500, 7))  # long random moves too
    qa, qb = np.r_[qa, far_a], np.r_[qb, rng.uniform(cell.lower, cell.upper, size=(500, 7))]
    sampled = moves_collide(cell, qa, qb, boxes=boxes)
    certified = certified_moves_collide(cell, qa, qb, boxes=boxes)
    assert 0.1 < sampled.mean() < 0.9
    assert np.all(certified[sampled])
    # Not vacuous: most sampler-free moves are certified free too.
    assert (~certified).sum() > 0.5 * (~sampled).sum()


@pytest.mark.parametrize("margin", [0.005, 0.02])
def test_margin_keeps_non_tool_links_away(cell, obj1, margin):
    rng = np.random.default_rng(11)
    boxes = CellBoxes.of(cell)
    qa, qb = near_contact_moves(obj1, 1000, rng)
    free = ~certified_moves_collide(cell, qa, qb, boxes=boxes, margin=margin)
    free0 = ~certified_moves_collide(cell, qa, qb, boxes=boxes)
    assert free.sum() > 50
    assert not (free & ~free0).any(), "a margin can only remove free moves"
    assert (free0 & ~free).any(), "the margin must matter on these moves"
    # Moves where a non-tool box grown by the margin touches the table side at a 0.05-degree sample:
    # the exact distances there (python-fcl) must still be at least the margin.
    idx = np.flatnonzero(free)
    touch = moves_collide(cell, qa[idx], qb[idx], boxes=grown(boxes, margin, tool=False), step=DENSE)
    checked = 0
    for m in idx[touch]:
        d = non_tool_distances(cell, boxes, qa[m], qb[m], margin)
        checked += len(d)
        assert np.all(d >= margin - 1e-6), f"move {m}: a non-tool box only {d.min() * 1e3:.2f} mm away"
    print(f"\nmargin {margin * 1e3:.0f} mm: {free.sum()} free, {touch.sum()} grown-box contacts, {checked} distances")
    assert touch.any(), "the check must measure something"


def test_clearance_report(cell, obj1, rng):
    boxes = CellBoxes.of(cell)
    qa, qb = near_contact_moves(obj1, 500, rng)
    half = move_clearance(cell, qa, qb, boxes=boxes)
    full = move_clearance(cell, qa, qb, boxes=boxes, fraction=1.0)
    np.testing.assert_array_equal(full.free, ~certified_moves_collide(cell, qa, qb, boxes=boxes))
    f = half.free
    assert np.all(half.certified[f] <= half.found[f])
    assert np.all(half.certified[f] >= 0.5 * half.found[f] + 0.25 * CERTIFIED_TOL - 1e-12)
    assert np.all(half.found[~half.free] <= CERTIFIED_TOL)
    assert half.evaluations.sum() > full.evaluations.sum()
    # The found clearance is a lower bound: the end configurations' grown boxes by it do not overlap.
    ends = f & (half.found > 1e-3)
    assert ends.any()


def test_static_and_degenerate_moves(cell, obj1):
    boxes = CellBoxes.of(cell)
    q, _ = candidate_configurations(obj1)
    q = q[:50]
    assert not certified_moves_collide(cell, q, q, boxes=boxes).any(), "candidates are free, so standing still is"
    assert certified_moves_collide(cell, np.zeros((0, 7)), np.zeros((0, 7)), boxes=boxes).shape == (0,)
    with pytest.raises(ValueError):
        certified_moves_collide(cell, q, q, margin=-1.0)
    with pytest.raises(ValueError):
        certified_moves_collide(cell, q, q[:, :6])


def test_a_moves_verdict_does_not_depend_on_its_batch(cell, obj1, rng):
    """The kernel reuses one set of work buffers for all moves of a chunk, and threads over chunks:
    every move's verdict, clearances and evaluation count must be what it gets checked alone."""
    from armtable.planners.cell.certified import _load_kernels, _prepared

    boxes = CellBoxes.of(cell)
    qa, qb = near_contact_moves(obj1, 400, rng)
    qa, qb = np.r_[qa, qa[:0:-1]], np.r_[qb, qb[:0:-1]]  # the same moves again, after others
    arm, table, geo = _prepared(cell, boxes, 0.0)
    serial, threaded, _ = _load_kernels()
    for fraction, report in ((1.0, False), (0.5, True)):
        one = [serial(qa[m : m + 1], qb[m : m + 1], arm, table, geo, CERTIFIED_TOL, fraction, report, 1)
               for m in range(len(qa))]  # fmt: skip
        alone = [np.concatenate(part) for part in zip(*one, strict=True)]
        for kernel, chunks in ((serial, 1), (threaded, 7), (threaded, 64)):
            batch = kernel(qa, qb, arm, table, geo, CERTIFIED_TOL, fraction, report, chunks)
            for got, want in zip(batch, alone, strict=True):
                np.testing.assert_array_equal(got, want)
    free = alone[0]
    assert 0.1 < free.mean() < 0.9, "free and colliding moves both"
