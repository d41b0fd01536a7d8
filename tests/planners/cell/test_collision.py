"""The batched separating-axis test against python-fcl, and the move checker's definition."""

from __future__ import annotations

import numpy as np
import pytest

from armtable.planners.cell.collision import (
    MOVE_STEP,
    Boxes,
    CellBoxes,
    FCLChecker,
    boxes_overlap,
    configurations_collide,
    move_sample_counts,
    moves_collide,
    pairs_overlap,
    sample_moves,
)
from armtable.planners.cell.transforms import random_rotations


def random_pairs(n: int, rng: np.random.Generator) -> tuple[Boxes, Boxes]:
    a = Boxes(rng.uniform(-0.5, 0.5, (n, 3)), random_rotations(n, rng), rng.uniform(0.01, 0.4, (n, 3)))
    b = Boxes(rng.uniform(-0.5, 0.5, (n, 3)), random_rotations(n, rng), rng.uniform(0.01, 0.4, (n, 3)))
    return a, b


def near_touching_pairs(n: int, rng: np.random.Generator) -> tuple[Boxes, Boxes, np.ndarray]:
    """Pairs whose projections on an axis n are ``delta`` apart (|delta| in 1e-5..1e-2 m).

    Half of the axes are face normals of ``a`` (face contact), half are random directions
    (edge or vertex contact). ``delta > 0`` means n separates the boxes, so they are disjoint.
    """
    a = Boxes(rng.uniform(-0.5, 0.5, (n, 3)), random_rotations(n, rng), rng.uniform(0.01, 0.4, (n, 3)))
    rot_b, half_b = random_rotations(n, rng), rng.uniform(0.01, 0.4, (n, 3))
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    face = rng.random(n) < 0.5
    axis[face] = a.rotation[face, :, 0] * rng.choice([-1.0, 1.0], size=(face.sum(), 1))
    r_a = np.sum(np.abs(np.einsum("ni,nij->nj", axis, a.rotation)) * a.half, axis=1)
    r_b = np.sum(np.abs(np.einsum("ni,nij->nj", axis, rot_b)) * half_b, axis=1)
    delta = rng.choice([-1.0, 1.0], size=n) * 10 ** rng.uniform(-5, -2, size=n)
    center_b = a.center + (r_a + r_b + delta)[:, None] * axis
    return a, Boxes(center_b, rot_b, half_b), delta


def test_sat_agrees_with_fcl_on_100k_random_pairs(rng):
    a, b = random_pairs(100_000, rng)
    ours = boxes_overlap(a, b)
    np.testing.assert_array_equal(pairs_overlap(a, b), ours)
    theirs = FCLChecker.boxes_collide(a, b)
    assert 0.05 < ours.mean() < 0.95, "the sample must hold both verdicts"
    assert np.array_equal(ours, theirs), f"{np.sum(ours != theirs)} disagreements"


def test_sat_agrees_with_fcl_near_touching(rng):
    a, b, delta = near_touching_pairs(20_000, rng)
    ours = boxes_overlap(a, b)
    np.testing.assert_array_equal(pairs_overlap(a, b), ours)
    theirs = FCLChecker.boxes_collide(a, b)
    # Where an axis separates them by delta > 0 they are certainly disjoint.
    assert not ours[delta > 0].any()
    assert np.array_equal(ours, theirs), f"{np.sum(ours != theirs)} disagreements of {len(ours)}"
    assert ours[delta < 0].mean() > 0.15, "the sample must hold overlapping pairs too"


def test_sat_is_symmetric_and_broadcasts(rng):
    a, b = random_pairs(2000, rng)
    np.testing.assert_array_equal(boxes_overlap(a, b), boxes_overlap(b, a))
    grid = boxes_overlap(
        Boxes(a.center[:50, None], a.rotation[:50, None], a.half[:50, None]),
        Boxes(b.center[None, :40], b.rotation[None, :40], b.half[None, :40]),
    )
    assert grid.shape == (50, 40)
    assert grid[7, 13] == boxes_overlap(
        Boxes(a.center[7], a.rotation[7], a.half[7]), Boxes(b.center[13], b.rotation[13], b.half[13])
    )


def test_parallel_boxes_exact_contact_cases():
    eye = np.eye(3)
    unit = np.full(3, 0.5)
    a = Boxes(np.zeros(3), eye, unit)
    for gap, expected in ((1e-6, False), (-1e-6, True), (0.5, False)):
        b = Boxes(np.array([1.0 + gap, 0.3, -0.2]), eye, unit)
        assert bool(boxes_overlap(a, b)) is expected


def test_configurations_agree_with_fcl_checker(cell, rng):
    q = rng.uniform(cell.lower, cell.upper, size=(1500, 7))
    ours = configurations_collide(cell, q)
    fcl_checker = FCLChecker(cell)
    theirs = np.array([fcl_checker.configuration_collides(row) for row in q])
    assert 0.01 < ours.mean() < 0.99
    np.testing.assert_array_equal(ours, theirs)


def test_move_samples_respect_one_degree(rng):
    qa = rng.uniform(-3, 3, size=(200, 7))
    qb = rng.uniform(-3, 3, size=(200, 7))
    samples, starts = sample_moves(qa, qb)
    n = move_sample_counts(qa, qb)
    assert len(samples) == np.sum(n + 1)
    np.testing.assert_allclose(samples[starts], qa)
    np.testing.assert_allclose(samples[starts + n], qb)
    for m in range(0, 200, 17):
        seg = samples[starts[m] : starts[m] + n[m] + 1]
        steps = np.abs(np.diff(seg, axis=0)).max(axis=1)
        assert steps.max() <= MOVE_STEP + 1e-12
        # The sampling is as coarse as the definition allows: one sample fewer would break 1 degree.
        assert np.abs(qb[m] - qa[m]).max() / (n[m] - 1 if n[m] > 1 else 0.5) > MOVE_STEP - 1e-12


def test_moves_collide_is_any_sample_colliding(cell, rng):
    boxes = CellBoxes.of(cell)
    qa = rng.uniform(cell.lower, cell.upper, size=(60, 7))
    qb = rng.uniform(cell.lower, cell.upper, size=(60, 7))
    verdict = moves_collide(cell, qa, qb, boxes=boxes, chunk=777)
    samples, starts = sample_moves(qa, qb)
    per_sample = configurations_collide(cell, samples, boxes)
    ends = np.r_[starts[1:], len(samples)]
    expected = np.array([per_sample[s:e].any() for s, e in zip(starts, ends, strict=True)])
    np.testing.assert_array_equal(verdict, expected)
    assert 0 < verdict.sum() < len(verdict)


@pytest.mark.slow
def test_moves_agree_with_fcl(cell, rng):
    qa = rng.uniform(cell.lower, cell.upper, size=(20, 7))
    qb = rng.uniform(cell.lower, cell.upper, size=(20, 7))
    checker = FCLChecker(cell)
    ours = moves_collide(cell, qa, qb)
    np.testing.assert_array_equal(ours, [checker.move_collides(a, b) for a, b in zip(qa, qb, strict=True)])
    assert 0 < ours.sum() < len(ours)


def test_numba_and_numpy_backends_agree(cell, rng):
    boxes = CellBoxes.of(cell)
    q = rng.uniform(cell.lower, cell.upper, size=(20_000, 7))
    fast = configurations_collide(cell, q, boxes)
    plain = configurations_collide(cell, q, boxes, backend="numpy")
    np.testing.assert_array_equal(fast, plain)
    qa = rng.uniform(cell.lower, cell.upper, size=(400, 7))
    qb = rng.uniform(cell.lower, cell.upper, size=(400, 7))
    for stride in (1, 8):
        np.testing.assert_array_equal(
            moves_collide(cell, qa, qb, boxes=boxes, coarse_stride=stride),
            moves_collide(cell, qa, qb, boxes=boxes, backend="numpy", coarse_stride=stride),
        )
    with pytest.raises(ValueError, match="backend"):
        configurations_collide(cell, q[:2], boxes, backend="cuda")
