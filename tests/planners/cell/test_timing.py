"""The time models (armtable.planners.cell.timing): properties of the trapezoid against the velocity model."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from armtable.planners.cell.model import default_cell
from armtable.planners.cell.timing import check_time_model, move_time, path_profile

CELL = default_cell()
SPEED, ACCEL = CELL.max_speed, CELL.max_acceleration

moves = st.lists(st.floats(-7.0, 7.0, allow_nan=False), min_size=7, max_size=7).map(np.array)
limits = st.lists(st.floats(0.05, 50.0), min_size=7, max_size=7).map(np.array)


def textbook(d: float, v: float, a: float) -> float:
    """One joint's rest-to-rest time: trapezoid when it reaches v, triangle when short."""
    d = abs(d)
    return d / v + v / a if d >= v * v / a else 2.0 * np.sqrt(d / a)


@given(moves, limits, limits)
def test_trapezoid_is_at_least_every_joints_own_time_and_the_velocity_model(d, v, a):
    t = float(move_time(d, v, a, "trapezoid"))
    assert t >= float(move_time(d, v, a, "velocity")) - 1e-12
    assert t >= max(textbook(x, vj, aj) for x, vj, aj in zip(d, v, a, strict=True)) * (1 - 1e-12) - 1e-12


@given(moves, limits)
def test_trapezoid_tends_to_the_velocity_model_as_accelerations_grow(d, v):
    velocity = float(move_time(d, v, None, "velocity"))
    for scale in (1e6, 1e10):
        t = float(move_time(d, v, np.full(7, scale), "trapezoid"))
        assert t >= velocity
        # the extra time of a trapezoid is at most 2 sqrt(w) with w = max |d| / a
        assert t - velocity <= 2.0 * np.sqrt(np.abs(d).max() / scale) + 1e-12
    assert float(move_time(d, v, np.full(7, 1e12), "trapezoid")) == pytest.approx(velocity, rel=1e-5, abs=1e-5)


@given(st.integers(0, 6), st.floats(1e-6, 7.0), limits, limits)
def test_a_single_moving_joint_takes_the_textbook_time(j, x, v, a):
    d = np.zeros(7)
    d[j] = x
    assert float(move_time(d, v, a, "trapezoid")) == pytest.approx(textbook(x, v[j], a[j]), rel=1e-12)


@given(moves, st.integers(0, 6), st.floats(0.0, 3.0), limits, limits)
def test_longer_moves_never_take_less_time(d, j, extra, v, a):
    longer = np.abs(d)
    longer[j] += extra
    assert float(move_time(longer, v, a, "trapezoid")) >= float(move_time(d, v, a, "trapezoid")) - 1e-12


@given(moves, limits, limits)
def test_the_sampled_profile_keeps_every_joint_within_its_limits_and_ends_on_time(d, v, a):
    total = float(move_time(d, v, a, "trapezoid"))
    if total == 0:  # no move: the profile stays at its end
        return
    t = np.linspace(0.0, total, 401)
    s, ds, dds = path_profile(d, v, a, "trapezoid", t)
    assert s[0] == pytest.approx(0.0, abs=1e-12) and s[-1] == pytest.approx(1.0, rel=1e-9)
    assert np.all(np.diff(s) >= -1e-12)  # one way along the line
    assert ds[0] == pytest.approx(0.0, abs=1e-9) and ds[-1] == pytest.approx(0.0, abs=1e-9)  # rest to rest
    speed = np.abs(ds[:, None] * d[None, :])
    accel = np.abs(dds[:, None] * d[None, :])
    assert np.all(speed <= v * (1 + 1e-9) + 1e-12)
    assert np.all(accel <= a * (1 + 1e-9) + 1e-12)
    # s' and s'' are the derivatives of s: finite differences between samples (exact for the
    # piecewise-quadratic s, up to one acceleration switch inside a step)
    h, peak = t[1] - t[0], np.abs(dds).max()
    assert np.all(np.abs(np.diff(s) / h - 0.5 * (ds[1:] + ds[:-1])) <= peak * h + 1e-9)
    assert np.all(np.abs(np.diff(ds) / h) <= peak * (1 + 1e-9) + 1e-9)


def test_velocity_profile_is_constant_speed_and_zero_moves_take_no_time():
    d = np.array([0.3, -0.2, 0.1, 0.0, 0.5, 0.0, 1.0])
    total = float(move_time(d, SPEED, ACCEL, "velocity"))
    s, ds, dds = path_profile(d, SPEED, ACCEL, "velocity", np.array([0.0, 0.5 * total, total]))
    assert np.allclose(s, [0.0, 0.5, 1.0]) and np.allclose(ds, 1.0 / total) and np.all(dds == 0)
    assert float(move_time(np.zeros(7), SPEED, ACCEL, "trapezoid")) == 0.0
    with pytest.raises(ValueError, match="time_model"):
        check_time_model("jerk")
    with pytest.raises(ValueError, match="max_acceleration"):
        move_time(d, SPEED, None, "trapezoid")


def test_batches_broadcast_like_single_moves():
    rng = np.random.default_rng(0)
    d = rng.uniform(-3, 3, size=(4, 5, 7))
    batched = move_time(d, SPEED, ACCEL, "trapezoid")
    assert batched.shape == (4, 5)
    assert np.allclose(batched, [[move_time(x, SPEED, ACCEL, "trapezoid") for x in row] for row in d], rtol=1e-15)
