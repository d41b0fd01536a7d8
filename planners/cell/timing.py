"""How long a straight joint-space move takes: the one time model every method, bound and env uses.

Two models, chosen by name (:data:`TIME_MODELS`):

``"velocity"`` (the paper's eq. 3, the default)
    ``T = max_j |d_j| / v_j``: every joint at constant speed, infinite accelerations.
``"trapezoid"``
    All joints follow ONE path parameter ``s(t)`` in [0, 1], ``q(t) = q_a + s(t) (q_b - q_a)``,
    so the move stays a straight line in joint space. Joint j moves at ``|d_j| s'`` with
    acceleration ``|d_j| s''``, so its limits ``v_j``, ``a_j`` are all kept exactly when
    ``s' <= V = min_j v_j / |d_j|`` and ``|s''| <= A = min_j a_j / |d_j|``. The quickest such
    ``s`` is the rest-to-rest trapezoid for distance 1 under (V, A)::

        T = 1/V + V/A      if V^2 / A <= 1   (reaches V: accelerate, cruise, brake)
        T = 2 / sqrt(A)    otherwise         (triangle: never reaches V)

    With ``u = 1/V = max_j |d_j| / v_j`` (the velocity model's time) and ``w = 1/A = max_j |d_j| / a_j``
    (s^2) this is ``T = m + w / m`` with ``m = max(u, sqrt(w))``. It is never below the slowest
    joint's own trapezoid time ``max_j t_j`` (``t_j = |d_j|/v_j + v_j/a_j`` if ``|d_j| >= v_j^2/a_j``,
    else ``2 sqrt(|d_j|/a_j)``), and equals it when one joint limits both speed and acceleration.
    Time-scaling each joint's own trapezoid to ``max_j t_j`` (the issue's first wording) would bend
    the path when the speed- and the acceleration-limiting joints differ: each stretched
    trapezoid then has another shape, and the straight line, whose collisions were checked,
    is left. As ``a -> inf``, ``w -> 0`` and ``T -> u``, the velocity model.

``T`` grows with every ``|d_j|`` (``m + w/m`` is non-decreasing in ``u`` and in ``w``), is symmetric
in the two ends and is 0 for no move, so the searches stay exact and the bounds stay bounds.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "TIME_MODELS",
    "check_time_model",
    "move_time",
    "pairwise_move_time",
    "path_profile",
    "time_terms",
    "trapezoid_time",
]

#: The time models, the default first.
TIME_MODELS: tuple[str, ...] = ("velocity", "trapezoid")


def check_time_model(time_model: str) -> str:
    """``time_model`` if it names a model of :data:`TIME_MODELS`; ``ValueError`` naming them otherwise."""
    if time_model not in TIME_MODELS:
        raise ValueError(f"time_model must be one of {', '.join(TIME_MODELS)}, got {time_model!r}")
    return time_model


def time_terms(d: np.ndarray, max_speed: np.ndarray, max_acceleration: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(u, w)`` of moves ``d``: ``u = max_j |d_j| / v_j`` (s) and ``w = max_j |d_j| / a_j`` (s^2).

    ``d``: ``(..., 7)`` joint displacements (rad; their sign is ignored); ``max_speed`` (rad/s) and
    ``max_acceleration`` (rad/s^2): ``(7,)``, table first. Returns two arrays of shape ``(...)``.
    """
    d = np.abs(np.asarray(d, dtype=float))
    return np.max(d / max_speed, axis=-1), np.max(d / max_acceleration, axis=-1)


def trapezoid_time(u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The trapezoid model's ``T = m + w / m``, ``m = max(u, sqrt(w))`` (s), from :func:`time_terms`; broadcast."""
    u, w = np.asarray(u, dtype=float), np.asarray(w, dtype=float)
    m = np.maximum(u, np.sqrt(w))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(m > 0, m + w / np.where(m > 0, m, 1.0), 0.0)


def move_time(
    d: np.ndarray, max_speed: np.ndarray, max_acceleration: np.ndarray | None = None, time_model: str = "velocity"
) -> np.ndarray:
    """Rest-to-rest time (s) of straight moves with joint displacements ``d`` under ``time_model``.

    ``d``: ``(..., 7)`` (rad, table first; only ``|d|`` matters); ``max_speed``: ``(7,)`` rad/s;
    ``max_acceleration``: ``(7,)`` rad/s^2 (needed by ``"trapezoid"`` only). Returns shape ``(...)``.
    See the module docstring for the models.
    """
    if time_model == "velocity":
        return np.max(np.abs(np.asarray(d, dtype=float)) / max_speed, axis=-1)
    check_time_model(time_model)
    if max_acceleration is None:
        raise ValueError("the trapezoid time model needs max_acceleration")
    return trapezoid_time(*time_terms(d, max_speed, max_acceleration))


@njit(cache=True)
def _pairwise(q_a, q_b, max_speed, max_acceleration, trapezoid):
    """:func:`move_time` of every pair of rows, the same floating-point operations in the same order."""
    out = np.empty((q_a.shape[0], q_b.shape[0]))
    for i in range(q_a.shape[0]):
        for j in range(q_b.shape[0]):
            u, w = 0.0, 0.0
            for k in range(q_a.shape[1]):
                d = abs(q_a[i, k] - q_b[j, k])
                u = max(u, d / max_speed[k])
                if trapezoid:
                    w = max(w, d / max_acceleration[k])
            if trapezoid:
                m = max(u, np.sqrt(w))
                out[i, j] = m + w / m if m > 0 else 0.0
            else:
                out[i, j] = u
    return out


def pairwise_move_time(
    q_a: np.ndarray, q_b: np.ndarray, max_speed: np.ndarray, max_acceleration: np.ndarray | None = None,
    time_model: str = "velocity",
) -> np.ndarray:
    """``(A, B)`` times (s) of the moves between every row of ``q_a`` (``(A, 7)``, rad) and of ``q_b`` (``(B, 7)``).

    Bit for bit :func:`move_time` of ``q_a[:, None] - q_b[None]`` (compiled, without the ``(A, B, 7)``
    temporary); ``max_speed``, ``max_acceleration``: ``(7,)``.
    """
    check_time_model(time_model)
    trapezoid = time_model == "trapezoid"
    if trapezoid and max_acceleration is None:
        raise ValueError("the trapezoid time model needs max_acceleration")
    speed = np.ascontiguousarray(max_speed, dtype=float)
    accel = speed if max_acceleration is None else np.ascontiguousarray(max_acceleration, dtype=float)
    return _pairwise(np.ascontiguousarray(q_a, dtype=float), np.ascontiguousarray(q_b, dtype=float), speed, accel,
                     trapezoid)  # fmt: skip


def path_profile(
    d: np.ndarray, max_speed: np.ndarray, max_acceleration: np.ndarray | None, time_model: str, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The path parameter of one move at times ``t``: ``s``, ``s'`` (1/s) and ``s''`` (1/s^2).

    ``d``: ``(7,)`` the move (rad); ``t``: ``(K,)`` times (s) in ``[0, T]`` (clipped there), ``T`` by
    :func:`move_time`. ``q(t) = q_a + s(t) d`` and ``q'(t) = s'(t) d``. Velocity model: ``s = t / T``,
    constant ``s' = 1/T`` and ``s'' = 0`` inside the move (the jumps at its ends are the model's
    infinite accelerations). Trapezoid: accelerate at ``A``, cruise at ``V`` (if reached), brake at ``A``.
    Each returned array has shape ``(K,)``; a zero move gives ``s = 1``, ``s' = s'' = 0``.
    """
    t = np.asarray(t, dtype=float)
    total = float(move_time(d, max_speed, max_acceleration, time_model))
    if total <= 0:
        return np.ones_like(t), np.zeros_like(t), np.zeros_like(t)
    t = np.clip(t, 0.0, total)
    if time_model == "velocity":
        return t / total, np.full_like(t, 1.0 / total), np.zeros_like(t)
    u, w = (float(x) for x in time_terms(d, max_speed, max_acceleration))
    if w <= 0:  # no joint moves against an acceleration limit: constant speed
        return t / total, np.full_like(t, 1.0 / total), np.zeros_like(t)
    m = max(u, np.sqrt(w))
    peak, accel = 1.0 / m, 1.0 / w  # the top of s' (V, or the triangle's peak) and A
    t_ramp = peak / accel  # = w / m
    rise = np.minimum(t, t_ramp)
    fall = np.clip(t - (total - t_ramp), 0.0, t_ramp)
    cruise = np.clip(t - t_ramp, 0.0, total - 2 * t_ramp)
    s = 0.5 * accel * rise**2 + peak * cruise + peak * fall - 0.5 * accel * fall**2
    ds = np.where(t < t_ramp, accel * t, np.where(t > total - t_ramp, accel * (total - t), peak))
    dds = np.where(t < t_ramp, accel, np.where(t > total - t_ramp, -accel, 0.0))
    return np.minimum(s, 1.0), ds, dds
