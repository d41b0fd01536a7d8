"""Compiled kernels (numba) of the certified move check of :mod:`armtable.planners.cell.certified`.

Conservative advancement over the segment parameter ``s`` in [0, 1]: an interval ``[lo, hi]`` is
certified from its midpoint ``m``, where every box pair gets a lower bound ``d`` on its distance
(the largest separating-axis gap over the 15 unit axes, or the centre-to-box distance less the
arm box's half diagonal). A pair whose points approach by at most ``D(r)`` metres within
``|s - m| <= r`` keeps a clearance of at least ``d - margin - D(r)`` there, so that ball is free
with clearance above the margin when ``D(r) <= d - margin - tol / 2`` for every pair. ``D`` is
the smaller of two bounds: ``V r`` with the move's global per-pair speed ``V`` (lever arms valid
at every configuration, world frame), and ``a1 r + a2 r^2 / 2`` with lever arms measured at
``m`` (table frame, where the table-side boxes stand still) plus their possible growth.
Uncovered parts of the interval are queued (breadth first while the queue is short, so that
colliding moves are found by coarse probes, then depth first). A pair whose bound is at most
``margin + tol`` ends the move as colliding.

Link frames follow :func:`armtable.planners.cell.collision_kernel._config_collides` (the same OPW chain, the
same helpers), the table side :func:`armtable.planners.cell.collision_kernel.place_side` (the rotary
cell's fast path is today's arithmetic, so its verdicts are unchanged). Configurations are
``(P + 6,)``, the positioner first. The local bound works in the table frame, the positioner's
axes being the first joints of the chain table -> (table axis) -> (tilt axis) -> world -> arm
(see :func:`_certified_moves_py`); it is valid for boxes on the ``tilt`` and ``positioner`` links too, whose
frames need only a part of that chain. Units: metres, radians.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from armtable.planners.cell.collision_kernel import _place_frames, place_table

__all__ = ["certified_moves_kernel", "certified_moves_serial", "pair_gaps_kernel"]

#: Capacity of the interval queue of one move; past half of it the queue is worked depth first.
QUEUE: int = 512
#: Cross-product axes shorter than this (sine of the angle between the two edges) are skipped.
MIN_AXIS: float = 1e-3


@njit(cache=True, inline="always")
def _turn(Rl, k, axis, angle):
    """``Rl[k + 1] = Rl[k] @ R_axis(angle)`` for axis 1 (y) or 2 (z): collision_kernel's ``_rot_mul``, in place."""
    c = np.cos(angle)
    s = np.sin(angle)
    for i in range(3):
        a0, a1, a2 = Rl[k, i, 0], Rl[k, i, 1], Rl[k, i, 2]
        if axis == 2:
            Rl[k + 1, i, 0] = a0 * c + a1 * s
            Rl[k + 1, i, 1] = -a0 * s + a1 * c
            Rl[k + 1, i, 2] = a2
        else:
            Rl[k + 1, i, 0] = a0 * c - a2 * s
            Rl[k + 1, i, 1] = a1
            Rl[k + 1, i, 2] = a0 * s + a2 * c


@njit(cache=True, inline="always")
def _origin(Rl, pl, k, v0, v1, v2):
    """``pl[k + 1] = pl[k] + Rl[k] @ (v0, v1, v2)`` (collision_kernel's ``_matvec``, then the sum)."""
    x = Rl[k, 0, 0] * v0 + Rl[k, 0, 1] * v1 + Rl[k, 0, 2] * v2
    y = Rl[k, 1, 0] * v0 + Rl[k, 1, 1] * v1 + Rl[k, 1, 2] * v2
    z = Rl[k, 2, 0] * v0 + Rl[k, 2, 1] * v1 + Rl[k, 2, 2] * v2
    pl[k + 1, 0], pl[k + 1, 1], pl[k + 1, 2] = pl[k, 0] + x, pl[k, 1] + y, pl[k, 2] + z


@njit(cache=True, inline="always")
def _link_frames(q, n_pos, opw, offsets, Rl, pl, t):
    """Rotations ``Rl`` (8, 3, 3) and origins ``pl`` (8, 3) of ARM_LINKS in the base for ``q`` (n_pos + 6,).

    The operations of collision_kernel's chain (``_rot_mul``, ``_matvec``), written out on the
    buffers so that the compiler keeps them in registers (the same floating-point results).
    """
    a1, a2, b, c1, c2, c3, c4, tool = opw[0], opw[1], opw[2], opw[3], opw[4], opw[5], opw[6], opw[7]
    for k in range(6):
        t[k] = q[k + n_pos] - offsets[k]
    for i in range(3):
        for j in range(3):
            Rl[0, i, j] = 1.0 if i == j else 0.0
        pl[0, i] = 0.0
        pl[1, i] = 0.0
    _turn(Rl, 0, 2, t[0])
    x = Rl[1, 0, 0] * a1 + Rl[1, 0, 1] * b + Rl[1, 0, 2] * c1
    y = Rl[1, 1, 0] * a1 + Rl[1, 1, 1] * b + Rl[1, 1, 2] * c1
    z = Rl[1, 2, 0] * a1 + Rl[1, 2, 1] * b + Rl[1, 2, 2] * c1
    pl[2, 0], pl[2, 1], pl[2, 2] = x, y, z
    _turn(Rl, 1, 1, t[1])
    _origin(Rl, pl, 2, 0.0, 0.0, c2)
    _turn(Rl, 2, 1, t[2])
    _origin(Rl, pl, 3, a2, 0.0, c3)
    _turn(Rl, 3, 2, t[3])
    pl[5, 0], pl[5, 1], pl[5, 2] = pl[4, 0], pl[4, 1], pl[4, 2]
    _turn(Rl, 4, 1, t[4])
    _origin(Rl, pl, 5, 0.0, 0.0, c4)
    _turn(Rl, 5, 2, t[5])
    for i in range(3):
        for j in range(3):
            Rl[7, i, j] = Rl[6, i, j]
    x = Rl[6, 0, 0] * 0.0 + Rl[6, 0, 1] * 0.0 + Rl[6, 0, 2] * tool
    y = Rl[6, 1, 0] * 0.0 + Rl[6, 1, 1] * 0.0 + Rl[6, 1, 2] * tool
    z = Rl[6, 2, 0] * 0.0 + Rl[6, 2, 1] * 0.0 + Rl[6, 2, 2] * tool
    pl[7, 0], pl[7, 1], pl[7, 2] = pl[6, 0] + x, pl[6, 1] + y, pl[6, 2] + z


@njit(cache=True, inline="always")
def _gap(ca, ia, Ra, ha, cb, ib, Rb, jb, hb, enough, R, AbsR):
    """Largest separating-axis gap (m) of two boxes over the 15 unit axes: a distance lower bound.

    Box a: centre ``ca[ia]``, rotation ``Ra[ia]`` (columns = axes), half sizes ``ha[ia]``; box b:
    ``cb[ib]``, ``Rb[jb]``, ``hb[ib]`` (indices into batches, not views: a view costs the kernel a
    reference count on every call, see :func:`_certified_moves_py`). Stops as soon as a
    gap reaches ``enough``. Non-positive when no axis separates them (they overlap; the value is
    then not the largest negative gap, cross axes that do not separate being skipped). ``R`` and
    ``AbsR`` (3, 3) are scratch buffers.
    """
    for i in range(3):
        for j in range(3):
            R[i, j] = Ra[ia, 0, i] * Rb[jb, 0, j] + Ra[ia, 1, i] * Rb[jb, 1, j] + Ra[ia, 2, i] * Rb[jb, 2, j]
            AbsR[i, j] = abs(R[i, j])
    d0, d1, d2 = cb[ib, 0] - ca[ia, 0], cb[ib, 1] - ca[ia, 1], cb[ib, 2] - ca[ia, 2]
    t0 = Ra[ia, 0, 0] * d0 + Ra[ia, 1, 0] * d1 + Ra[ia, 2, 0] * d2
    t1 = Ra[ia, 0, 1] * d0 + Ra[ia, 1, 1] * d1 + Ra[ia, 2, 1] * d2
    t2 = Ra[ia, 0, 2] * d0 + Ra[ia, 1, 2] * d1 + Ra[ia, 2, 2] * d2
    best = -np.inf
    # Face normals of a.
    for i in range(3):
        ti = t0 if i == 0 else (t1 if i == 1 else t2)
        g = abs(ti) - ha[ia, i] - (AbsR[i, 0] * hb[ib, 0] + AbsR[i, 1] * hb[ib, 1] + AbsR[i, 2] * hb[ib, 2])
        if g > best:
            best = g
            if best >= enough:
                return best
    # Face normals of b.
    for j in range(3):
        g = abs(t0 * R[0, j] + t1 * R[1, j] + t2 * R[2, j])
        g -= AbsR[0, j] * ha[ia, 0] + AbsR[1, j] * ha[ia, 1] + AbsR[2, j] * ha[ia, 2] + hb[ib, j]
        if g > best:
            best = g
            if best >= enough:
                return best
    # Edge cross products A_i x B_j, length sqrt(1 - R_ij^2) (i1 = i+1, i2 = i+2 cyclic).
    for i in range(3):
        i1 = (i + 1) % 3
        i2 = (i + 2) % 3
        ti1 = t0 if i1 == 0 else (t1 if i1 == 1 else t2)
        ti2 = t0 if i2 == 0 else (t1 if i2 == 1 else t2)
        for j in range(3):
            s2 = 1.0 - R[i, j] * R[i, j]
            if s2 < MIN_AXIS * MIN_AXIS:
                continue
            j1 = (j + 1) % 3
            j2 = (j + 2) % 3
            ra = ha[ia, i1] * AbsR[i2, j] + ha[ia, i2] * AbsR[i1, j]
            rb = hb[ib, j1] * AbsR[i, j2] + hb[ib, j2] * AbsR[i, j1]
            g = abs(ti2 * R[i1, j] - ti1 * R[i2, j]) - ra - rb
            if g <= 0.0:
                continue  # no separation: a bound <= 0 is all it could give
            if best > 0.0 and g * g <= best * best * s2:
                continue
            g /= np.sqrt(s2)
            if g > best:
                best = g
                if best >= enough:
                    return best
    return best


@njit(cache=True)
def pair_gaps_kernel(ca, Ra, ha, cb, Rb, hb):
    """:func:`_gap` (all 15 axes) per box pair ``i`` of flat arrays ``(n, 3)``, ``(n, 3, 3)``, ``(n, 3)``."""
    out = np.empty(ca.shape[0])
    R = np.empty((3, 3))
    AbsR = np.empty((3, 3))
    for i in range(ca.shape[0]):
        out[i] = _gap(ca, i, Ra, ha, cb, i, Rb, i, hb, np.inf, R, AbsR)
    return out


@njit(cache=True)
def _scratch(n_arm, n_tab, n_joints):
    """Work buffers of one thread."""
    n_pairs = n_arm * n_tab
    return (
        np.zeros((8, 3, 3)),  # 0 link rotations
        np.zeros((8, 3)),  # 1 link origins
        np.empty(6),  # 2 OPW angles
        np.empty(n_joints),  # 3 configuration
        np.empty((n_tab, 3)),  # 4 table-side box centres
        np.zeros((n_tab, 3, 3)),  # 5 table-side box rotations
        np.empty((n_arm, 3, 3)),  # 6 arm box rotations (posed when needed)
        np.empty((n_arm, 3)),  # 7 arm box centres
        np.empty((3, 3)),  # 8 SAT R
        np.empty((3, 3)),  # 9 SAT |R|
        np.empty(n_pairs),  # 10 pair clearances above the margin
        np.empty(n_pairs),  # 11 pair speeds
        np.empty(QUEUE),  # 12 queue lo
        np.empty(QUEUE),  # 13 queue hi
        np.empty(n_pairs),  # 14 pair squared centre-to-box distances
        np.empty(n_pairs, dtype=np.int64),  # 15 pairs by that distance
        np.zeros(n_arm, dtype=np.bool_),  # 16 arm box rotation posed
        np.empty((n_arm, 3)),  # 17 arm box centres in the base
        np.empty(n_arm),  # 18 arm box local speeds
        np.zeros((4, 3, 3)),  # 19 TABLE_LINKS frame rotations (general path)
        np.zeros((4, 3)),  # 20 TABLE_LINKS frame origins (general path)
    )


@njit(cache=True)
def _in_frame(Rf, pf, f, wx, wy, wz):
    """World point ``(wx, wy, wz)`` in frame ``f`` of ``Rf`` (4, 3, 3), ``pf`` (4, 3): ``Rf[f]^T (w - pf[f])``."""
    ex, ey, ez = wx - pf[f, 0], wy - pf[f, 1], wz - pf[f, 2]
    return (
        Rf[f, 0, 0] * ex + Rf[f, 1, 0] * ey + Rf[f, 2, 0] * ez,
        Rf[f, 0, 1] * ex + Rf[f, 1, 1] * ey + Rf[f, 2, 1] * ez,
        Rf[f, 0, 2] * ex + Rf[f, 1, 2] * ey + Rf[f, 2, 2] * ez,
    )


@njit(cache=True)
def _motion(qa, qb, arm_lever, tab_lever, tilt_reach, n_pos, speed, dq, a2):
    """Per-move motion bounds: pair speeds ``speed`` (Ba, Bt), ``|dq|`` (P + 6,), growth ``a2`` (Ba,).

    ``speed[m, n]`` (m per unit s) bounds how fast arm box m and table-side box n approach in the
    world, at any configuration; ``a2[m] = sum_i |dq_i| W_i`` with ``W_i = sum_(j > i) lever_j
    |dq_j|`` (joints 1..6 for the positioner axes) bounds how fast box m's distances from the
    axes grow. On a tilt-rotate cell the distance from the table axis also grows with the tilt,
    by at most ``tilt_reach[m] |d alpha|`` (``tilt_reach``: the box's farthest point from the tilt
    axis, any configuration): the term ``|d theta| |d alpha| tilt_reach[m]`` is added.
    """
    n_arm, n_tab = arm_lever.shape[0], tab_lever.shape[0]
    n_joints = qa.shape[0]
    for i in range(n_joints):
        dq[i] = abs(qb[i] - qa[i])
    for m in range(n_arm):
        arm = 0.0
        grow = 0.0
        tail = 0.0  # sum over j > i of lever_j |dq_j|, from the last joint down
        for i in range(n_joints - 1, -1, -1):
            grow += dq[i] * tail
            tail += arm_lever[m, i] * dq[i]
        arm = tail
        if n_pos == 2:
            grow += dq[1] * dq[0] * tilt_reach[m]
        a2[m] = grow
        for n in range(n_tab):
            table = 0.0
            for i in range(n_joints):
                table += tab_lever[n, i] * dq[i]
            # Never zero: a pair that does not move is certified by one evaluation.
            speed[m, n] = arm + table + 1e-12


def _certified_moves_py(qa, qb, arm_lever, tab_lever, geo, tol, fraction, report, n_chunks):
    """Certified verdicts of moves ``qa[m] -> qb[m]`` (M, P + 6).

    ``arm_lever`` (Ba, P + 6), ``tab_lever`` (Bt, P + 6): metres per radian of each joint (see
    :func:`armtable.planners.cell.certified.lever_arms`). The moves are worked in at most
    ``n_chunks`` chunks, one set of work buffers each (1 on the calling thread: small batches
    then pay for one set). Returns ``free`` (M,) bool, ``e_min`` (M,), ``e_cert`` (M,) metres
    (``e_min``: the smallest clearance lower bound above the margin at the configurations
    examined; ``e_cert``: a lower bound on it over the whole segment, at least ``tol / 2`` on free
    moves; both inf unless ``report``) and ``evaluations`` (M,) int64.

    One move: intervals of ``s`` are popped from a queue (breadth first while it is short, then
    depth first) and each is certified from its midpoint (see the module docstring); the parts
    left uncovered are queued. One evaluation, at ``s``: the configuration's link frames and
    table-side boxes; pass 1, per pair a cheap bound (the distance from the arm box's centre to
    the table-side box, axis-aligned in the table frame, general path: in its link's frame, less
    the arm box's half diagonal) and the pairs by it; pass 2, nearest pairs first, the
    separating-axis bound where the cheap one does not cover the current radius. A pair may
    approach within ``r`` by the smaller of ``speed * r`` (global levers, world frame) and, where
    ``local``, ``a1 r + a2 r^2 / 2`` (local levers, table frame, below).

    Posing arm box ``m`` (on link ``k``), once per evaluation where a pair of it needs more than
    the cheap bound: its rotation ``Rw[m]`` in the world and its local speed ``a1[m]``.
    ``a1[m]`` (m per unit s): ``sum_i |dq_i| L_i`` where ``L_i`` bounds, at this configuration,
    the distance of the box's points from the axis of joint i (the table axis for the rotary
    cell's i = 0: the motion relative to the table): centre distance plus half diagonal, at most
    the global lever. On a tilt-rotate cell the positioner terms are ``|d theta| (d_z + rho) +
    |d alpha| (d_tilt + rho)``: the velocity of an arm point relative to the table frame is its
    world velocity less the table frame's, ``alpha' e_y x (w - a_tilt) + theta' u_z x (w -
    a_table)``, so at most ``|v_w| + |alpha'| d_tilt + |theta'| d_z`` (``d_tilt``, ``d_z``: the
    point's distances from the tilt axis, fixed in the world, and the table axis, turned by the
    tilt; ``Rf[2]`` holds the table frame). Relative to the ``tilt`` or ``positioner`` frames the
    motion drops terms of this sum, so the bound holds for their boxes too. Within ``|s' - s| <= r``
    the box's points move relative to the table by at most ``a1 r + a2 r^2 / 2`` (``a2``: the growth
    of those distances, see :func:`_motion`). ``local`` False: no local bound, ``a1[m]`` stays inf.

    The evaluation and the posing are written out in this loop, not called, and the helpers it
    calls take indices, not views: each array that a call binds (an argument of an inlined
    function, a view, a tuple item) costs numba two atomic reference counts, and those were 63 %
    of the kernel's time when the evaluation was a function (``perf``, DM's moves on obj3).
    """
    opw, offsets, Rwb, pwb, link_idx, arm_c, arm_h, arm_rho, margin, tab_c, tab_h, top = geo[:12]
    tab_link, n_pos, tilt_h, fast, local, tilt_reach = geo[12:18]
    n_moves = qa.shape[0]
    n_arm, n_tab, n_joints = arm_lever.shape[0], tab_lever.shape[0], qa.shape[1]
    n_pairs = n_arm * n_tab
    half_tol = 0.5 * tol
    free = np.zeros(n_moves, dtype=np.bool_)
    e_min = np.empty(n_moves)
    e_cert = np.empty(n_moves)
    evals = np.zeros(n_moves, dtype=np.int64)
    n_chunks = max(min(n_chunks, n_moves), 1)
    chunk = (n_moves + n_chunks - 1) // n_chunks
    for c in prange(n_chunks):
        work = _scratch(n_arm, n_tab, n_joints)
        Rl, pl, t, q, tc, Rt, Rw, ac, Rsat, AbsR, pe, pv, lo_q, hi_q = work[:14]
        pd, order, posed, cb, a1, Rf, pf = work[14:]
        Rt0 = Rt[0]
        speed = np.empty((n_arm, n_tab))
        dq = np.empty(n_joints)
        a2 = np.empty(n_arm)
        for mv in range(c * chunk, min((c + 1) * chunk, n_moves)):
            _motion(qa[mv], qb[mv], arm_lever, tab_lever, tilt_reach, n_pos, speed, dq, a2)
            head, size = 0, 1
            lo_q[0], hi_q[0] = 0.0, 1.0
            e_found, e_ball = np.inf, np.inf
            n_evals = 0
            hit = False
            while size > 0:
                if size < QUEUE // 2:  # breadth first: pop the oldest interval
                    slot = head
                    head = (head + 1) % QUEUE
                else:  # depth first: pop the newest
                    slot = (head + size - 1) % QUEUE
                size -= 1
                lo, hi = lo_q[slot], hi_q[slot]
                mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
                n_evals += 1
                for k in range(n_joints):
                    q[k] = qa[mv, k] + mid * (qb[mv, k] - qa[mv, k])
                _link_frames(q, n_pos, opw, offsets, Rl, pl, t)
                if fast:
                    ct, st = place_table(q[0], tab_c, top, Rt0, tc)
                else:
                    ct, st = _place_frames(q, n_pos, tab_link, tab_c, top, tilt_h, Rf, pf, Rt, tc)
                rho_max = -np.inf  # largest arm_rho + margin over the arm boxes
                v_max = -np.inf  # largest pair speed
                # Pass 1: box centres, cheap bounds (squared centre-to-box distances), pairs by that distance.
                for m in range(n_arm):
                    k = link_idx[m]
                    # Centre in the base, then the world (the same operations as _matvec plus the origin).
                    v0, v1, v2 = arm_c[m, 0], arm_c[m, 1], arm_c[m, 2]
                    x = Rl[k, 0, 0] * v0 + Rl[k, 0, 1] * v1 + Rl[k, 0, 2] * v2 + pl[k, 0]
                    y = Rl[k, 1, 0] * v0 + Rl[k, 1, 1] * v1 + Rl[k, 1, 2] * v2 + pl[k, 1]
                    z = Rl[k, 2, 0] * v0 + Rl[k, 2, 1] * v1 + Rl[k, 2, 2] * v2 + pl[k, 2]
                    cb[m, 0], cb[m, 1], cb[m, 2] = x, y, z
                    wx = Rwb[0, 0] * x + Rwb[0, 1] * y + Rwb[0, 2] * z + pwb[0]
                    wy = Rwb[1, 0] * x + Rwb[1, 1] * y + Rwb[1, 2] * z + pwb[1]
                    wz = Rwb[2, 0] * x + Rwb[2, 1] * y + Rwb[2, 2] * z + pwb[2]
                    ac[m, 0], ac[m, 1], ac[m, 2] = wx, wy, wz
                    px, py, pz = 0.0, 0.0, 0.0
                    if fast:  # every table-side box is axis-aligned in the table frame
                        px, py, pz = ct * wx + st * wy, -st * wx + ct * wy, wz - top
                    posed[m] = False
                    a1[m] = np.inf
                    rm = arm_rho[m] + margin[m]
                    if rm > rho_max:
                        rho_max = rm
                    for n in range(n_tab):
                        p = m * n_tab + n
                        if not fast:  # the centre in the frame of box n's link, where the box is axis-aligned
                            px, py, pz = _in_frame(Rf, pf, tab_link[n], wx, wy, wz)
                        gx = max(abs(px - tab_c[n, 0]) - tab_h[n, 0], 0.0)
                        gy = max(abs(py - tab_c[n, 1]) - tab_h[n, 1], 0.0)
                        gz = max(abs(pz - tab_c[n, 2]) - tab_h[n, 2], 0.0)
                        d2 = gx * gx + gy * gy + gz * gz
                        if d2 == 0.0:  # the arm box's centre is inside the table-side box
                            hit = True
                            e_hit = -margin[m]
                            break
                        pd[p] = d2
                        v = speed[m, n]
                        pv[p] = v
                        if v > v_max:
                            v_max = v
                        i = p
                        while i > 0 and pd[order[i - 1]] > d2:
                            order[i] = order[i - 1]
                            i -= 1
                        order[i] = p
                    if hit:
                        break
                # Pass 2: nearest pairs first, the separating-axis bound where the cheap one does not cover r.
                r = half
                for i_p in range(0 if hit else n_pairs):
                    p = order[i_p]
                    # Every pair from here on is at least this far: when even the largest reach any of them
                    # could have (rounding is monotone) does not get there, none is examined nor posed.
                    far = rho_max + max(tol, half_tol + v_max * r / fraction)
                    if pd[p] >= far * far:
                        if report:
                            for j in range(i_p, n_pairs):
                                p = order[j]
                                m = p // n_tab
                                pe[p] = np.sqrt(pd[p]) - arm_rho[m] - margin[m]
                        break
                    m, n = p // n_tab, p % n_tab
                    v = pv[p]
                    reach = arm_rho[m] + margin[m] + max(tol, half_tol + v * r / fraction)
                    if pd[p] < reach * reach and not posed[m]:
                        # Pose box m: its rotation in the world and its local speed a1[m] (see above).
                        k = link_idx[m]
                        rho = arm_rho[m]
                        for i in range(3):
                            for j in range(3):
                                x = Rwb[i, 0] * Rl[k, 0, j] + Rwb[i, 1] * Rl[k, 1, j]
                                Rw[m, i, j] = x + Rwb[i, 2] * Rl[k, 2, j]
                        if local:
                            if n_pos == 2:  # the table axis (sin alpha, 0, cos alpha) through (0, 0, h)
                                sa, ca = Rf[2, 0, 2], Rf[2, 2, 2]
                                ex, ey, ez = ac[m, 0], ac[m, 1], ac[m, 2] - tilt_h
                                along = ex * sa + ez * ca
                                d_z = np.sqrt(max(ex * ex + ey * ey + ez * ez - along * along, 0.0))
                                sp = dq[0] * (np.sqrt(ex * ex + ez * ez) + rho) + dq[1] * (d_z + rho)
                            else:
                                sp = dq[0] * (np.sqrt(ac[m, 0] * ac[m, 0] + ac[m, 1] * ac[m, 1]) + rho)
                            for i in range(1, min(k, 6) + 1):
                                col = 2 if (i == 1 or i == 4 or i == 6) else 1  # joint axes: z, y, y, z, y, z
                                ux, uy, uz = Rl[i, 0, col], Rl[i, 1, col], Rl[i, 2, col]
                                dx, dy, dz = cb[m, 0] - pl[i, 0], cb[m, 1] - pl[i, 1], cb[m, 2] - pl[i, 2]
                                along = dx * ux + dy * uy + dz * uz
                                off = np.sqrt(max(dx * dx + dy * dy + dz * dz - along * along, 0.0))
                                sp += dq[i + n_pos - 1] * min(off + rho, arm_lever[m, i + n_pos - 1])
                            a1[m] = sp
                        posed[m] = True
                    dist = min(v * r, (a1[m] + 0.5 * a2[m] * r) * r)  # how far the pair may approach within r
                    need = max(tol, half_tol + dist / fraction)
                    reach = arm_rho[m] + margin[m] + need
                    if pd[p] >= reach * reach:  # the cheap bound covers the radius
                        if report:
                            pe[p] = np.sqrt(pd[p]) - arm_rho[m] - margin[m]
                        continue
                    e = np.sqrt(pd[p]) - arm_rho[m] - margin[m]
                    g = _gap(ac, m, Rw, arm_h, tc, n, Rt, 0 if fast else n, tab_h, need + margin[m], Rsat, AbsR)
                    g -= margin[m]
                    if g > e:
                        e = g
                    if e <= tol:
                        hit = True
                        e_hit = e
                        break
                    if e < need:
                        c_r = fraction * (e - half_tol)
                        r = max(c_r / v, 2.0 * c_r / (a1[m] + np.sqrt(a1[m] * a1[m] + 2.0 * a2[m] * c_r)))
                    pe[p] = e
                if hit:  # colliding
                    e_found = min(e_found, e_hit)
                    e_ball = min(e_ball, e_hit)
                    break
                if report:
                    for p in range(n_pairs):
                        m = p // n_tab
                        e_found = min(e_found, pe[p])
                        e_ball = min(e_ball, pe[p] - min(pv[p] * r, (a1[m] + 0.5 * a2[m] * r) * r))
                if r < half:
                    if size + 2 > QUEUE:  # cannot happen for sane tolerances; stay conservative
                        hit = True
                        e_ball = -np.inf
                        break
                    tail = (head + size) % QUEUE
                    lo_q[tail], hi_q[tail] = lo, mid - r
                    tail = (tail + 1) % QUEUE
                    lo_q[tail], hi_q[tail] = mid + r, hi
                    size += 2
            free[mv], e_min[mv], e_cert[mv], evals[mv] = not hit, e_found, e_ball, n_evals
    return free, e_min, e_cert, evals


#: Certified verdicts, threads over chunks of moves (large batches; ``n_chunks`` 64).
certified_moves_kernel = njit(cache=True, parallel=True)(_certified_moves_py)
#: The same on the calling thread (small batches do not pay for a thread pool; ``n_chunks`` 1).
certified_moves_serial = njit(cache=True)(_certified_moves_py)
