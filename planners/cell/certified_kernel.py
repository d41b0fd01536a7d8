"""Compiled kernels (numba) of the certified move check of :mod:`armtable.planners.cell.certified`.

Conservative advancement over the segment parameter ``s`` in [0, 1]: an interval ``[lo, hi]`` is
certified from its midpoint ``m``, where every box pair gets a lower bound ``d`` on its distance
(the largest separating-axis gap over the 15 unit axes, or the centre-to-box distance less the
arm box's half diagonal). A pair whose points approach by at most ``D(r)`` metres within
``|s - m| <= r`` keeps a clearance of at least ``d - margin - D(r)`` there, so that ball is free
with clearance above the margin when ``D(r) <= d - margin - tol / 2`` for every pair. ``D`` is
the least of three bounds: ``V r`` with the move's global per-pair speed ``V`` (lever arms valid
at every configuration, world frame); ``a1 r + a2 r^2 / 2`` with lever arms measured at ``m``
(table frame, where the table-side boxes stand still) plus their possible growth; and the
first-order (Taylor) bound ``b1 r + b2 r^2 / 2``, ``b1`` from the exact velocity and angular
velocity of the arm box relative to the table at ``m`` (joint motions that cancel count once),
``b2`` a bound on its points' acceleration over the move. Along a face normal ``u`` of the
table-side box (fixed in the table frame) the gap along ``u`` closes no faster than
``|u . v| + rho |u x w|`` (directional bound), which certifies a ball from that gap when the
tool slides along a face. Uncovered parts of the interval are queued (breadth first while the
queue is short, so that colliding moves are found by coarse probes, then depth first); each
part inherits the pair bounds of the evaluation that left it, less the global speed times the
distance, and a pair that bound covers is neither posed nor measured there. A pair whose bound
is at most ``margin + tol`` ends the move as colliding.

Link frames follow :func:`armtable.planners.cell.collision_kernel._config_collides` (the same OPW chain, the
same helpers). Units: metres, radians.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from armtable.planners.cell.collision_kernel import place_table

__all__ = ["certified_moves_kernel", "certified_moves_serial", "pair_gaps_kernel", "taylor_bounds_kernel"]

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
def _link_frames(q, opw, offsets, Rl, pl, t):
    """Rotations ``Rl`` (8, 3, 3) and origins ``pl`` (8, 3) of ARM_LINKS in the base for ``q`` (7,).

    The operations of collision_kernel's chain (``_rot_mul``, ``_matvec``), written out on the
    buffers so that the compiler keeps them in registers (the same floating-point results).
    """
    a1, a2, b, c1, c2, c3, c4, tool = opw[0], opw[1], opw[2], opw[3], opw[4], opw[5], opw[6], opw[7]
    for k in range(6):
        t[k] = q[k + 1] - offsets[k]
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
def _gap(ca, Ra, ha, ia, cb, Rb, hb, ib, jb, enough, R, AbsR):
    """Largest separating-axis gap (m) of two boxes over the 15 unit axes: a distance lower bound.

    Boxes: centres ``ca[ia]``, ``cb[ib]`` (3,), rotations ``Ra[ia]``, ``Rb[jb]`` (3, 3) (columns = axes),
    half sizes ``ha[ia]``, ``hb[ib]`` (3,) (indices, not views: no reference counting). Stops as soon as a
    gap reaches ``enough``. Non-positive when no axis separates them (they overlap; the value is
    then not the largest negative gap, cross axes that do not separate being skipped). ``R`` and
    ``AbsR`` (3, 3) are scratch buffers. Returns ``(gap, gap_b, j_b)``: also the largest gap over
    b's face normals examined and its axis (column of ``Rb``; -1 if none was).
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
    best_b, j_b = -np.inf, -1
    # Face normals of a.
    for i in range(3):
        ti = t0 if i == 0 else (t1 if i == 1 else t2)
        g = abs(ti) - ha[ia, i] - (AbsR[i, 0] * hb[ib, 0] + AbsR[i, 1] * hb[ib, 1] + AbsR[i, 2] * hb[ib, 2])
        if g > best:
            best = g
            if best >= enough:
                return best, best_b, j_b
    # Face normals of b.
    for j in range(3):
        g = abs(t0 * R[0, j] + t1 * R[1, j] + t2 * R[2, j])
        g -= AbsR[0, j] * ha[ia, 0] + AbsR[1, j] * ha[ia, 1] + AbsR[2, j] * ha[ia, 2] + hb[ib, j]
        if g > best_b:
            best_b, j_b = g, j
        if g > best:
            best = g
            if best >= enough:
                return best, best_b, j_b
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
                    return best, best_b, j_b
    return best, best_b, j_b


@njit(cache=True)
def pair_gaps_kernel(ca, Ra, ha, cb, Rb, hb):
    """:func:`_gap` (all 15 axes) per box pair ``i`` of flat arrays ``(n, 3)``, ``(n, 3, 3)``, ``(n, 3)``."""
    out = np.empty(ca.shape[0])
    R = np.empty((3, 3))
    AbsR = np.empty((3, 3))
    for i in range(ca.shape[0]):
        out[i] = _gap(ca, Ra, ha, i, cb, Rb, hb, i, i, np.inf, R, AbsR)[0]
    return out


@njit(cache=True)
def _scratch(n_arm, n_tab):
    """Work buffers of one thread: views of one float buffer (one allocation), and two index buffers."""
    n_pairs = n_arm * n_tab
    shapes = (72, 24, 6, 7, 3 * n_tab, 9, 9 * n_arm, 3 * n_arm, 9, 9, n_pairs, n_pairs, QUEUE, QUEUE, n_pairs,
              3 * n_arm, n_arm, n_arm, QUEUE, QUEUE * n_pairs, 3 * n_arm, 3 * n_arm, n_pairs, n_pairs)  # fmt: skip
    total = 0
    for size in shapes:
        total += size
    buf = np.empty(total)
    o = np.zeros(len(shapes) + 1, dtype=np.int64)
    for i in range(len(shapes)):
        o[i + 1] = o[i] + shapes[i]
    buf[: o[2]] = 0.0  # link rotations and origins (entries the chain does not write stay 0)
    buf[o[5] : o[6]] = 0.0  # table rotation (place_table writes only the non-zero entries)
    return (
        buf[o[0] : o[1]].reshape((8, 3, 3)),  # 0 link rotations
        buf[o[1] : o[2]].reshape((8, 3)),  # 1 link origins
        buf[o[2] : o[3]],  # 2 OPW angles
        buf[o[3] : o[4]],  # 3 configuration
        buf[o[4] : o[5]].reshape((n_tab, 3)),  # 4 table box centres
        buf[o[5] : o[6]].reshape((1, 3, 3)),  # 5 table rotation
        buf[o[6] : o[7]].reshape((n_arm, 3, 3)),  # 6 arm box rotations (posed when needed)
        buf[o[7] : o[8]].reshape((n_arm, 3)),  # 7 arm box centres
        buf[o[8] : o[9]].reshape((3, 3)),  # 8 SAT R
        buf[o[9] : o[10]].reshape((3, 3)),  # 9 SAT |R|
        buf[o[10] : o[11]],  # 10 pair clearances above the margin
        buf[o[11] : o[12]],  # 11 pair speeds
        buf[o[12] : o[13]],  # 12 queue lo
        buf[o[13] : o[14]],  # 13 queue hi
        buf[o[14] : o[15]],  # 14 pair squared centre-to-box distances
        np.empty(n_pairs, dtype=np.int64),  # 15 pairs by that distance
        np.zeros(n_arm, dtype=np.bool_),  # 16 arm box rotation posed
        buf[o[15] : o[16]].reshape((n_arm, 3)),  # 17 arm box centres in the base
        buf[o[16] : o[17]],  # 18 arm box local speeds
        buf[o[17] : o[18]],  # 19 arm box first-order speeds (Taylor bound)
        buf[o[18] : o[19]],  # 20 queue: point of the evaluation that left the part
        buf[o[19] : o[20]].reshape((QUEUE, n_pairs)),  # 21 queue: that evaluation's pair bounds
        buf[o[20] : o[21]].reshape((n_arm, 3)),  # 22 arm box centre velocities relative to the table (world axes)
        buf[o[21] : o[22]].reshape((n_arm, 3)),  # 23 arm box angular velocities relative to the table (world axes)
        buf[o[22] : o[23]],  # 24 pair gaps along a table-side face normal (directional bound; -inf: none)
        buf[o[23] : o[24]],  # 25 pair closing rates along that normal
    )


@njit(cache=True, inline="always")
def _evaluate(s, qa, qb, geo, motion, tol, fraction, cap, report, work, par_s, par_e):
    """Certify a ball ``|s' - s| <= r`` of the move ``qa -> qb`` (7,) around ``s``.

    ``motion``: the move's bounds of :func:`_motion` and the arm's lever arms (Ba, 7). Returns
    ``(r, e_min, e_ball)``: the radius (at most ``cap``; -1 if a pair's clearance above its
    margin is at most ``tol``), and with ``report`` the smallest clearance lower bound above the
    margin at ``s`` and the smallest over the ball (m; else inf). Leaves each pair's clearance
    lower bound at ``s`` in ``work[10]`` (for the evaluations of the parts this one leaves).

    A pair first gets a bound inherited from the evaluation at ``par_s`` whose ball left this
    part: its bound there ``par_e[p]`` less the most the pair may approach from ``par_s`` to
    ``s`` (the global speed bound). A pair whose inherited bound already covers ``cap`` is
    neither posed nor measured again (its clearance over the ball follows from the bound at
    ``s``, as for a measured one). The others are bounded cheaply, by the distance from the arm
    box's centre to the table-side box (axis-aligned in the table frame) less the arm box's half
    diagonal; the separating-axis bound only where that does not cover the current radius. A
    pair may approach within ``r`` by the least of ``speed * r`` (global levers, world frame),
    ``a1 r + a2 r^2 / 2`` (local levers, table frame) and ``b1 r + b2 r^2 / 2`` (first-order
    Taylor bound, table frame; see :func:`_pose`).
    """
    opw, offsets, Rwb, pwb, link_idx, arm_c, arm_h, arm_rho, margin, tab_c, tab_h, top = geo
    Rl, pl, t, q, tc, Rt, Rw, ac, Rsat, AbsR, pe, pv = work[:12]
    pd, order, posed, cb, a1, b1 = work[14], work[15], work[16], work[17], work[18], work[19]
    vel, omega, pg, prate = work[22], work[23], work[24], work[25]
    speed, dq, a2, lever, dqs, b2 = motion
    n_tab = tab_c.shape[0]
    n_arm = link_idx.shape[0]
    half_tol = 0.5 * tol
    step = abs(s - par_s)
    # Pass 0: inherited bounds; pd < 0 marks the pairs still to be examined here.
    n_open = 0
    for m in range(n_arm):
        posed[m] = False
        a1[m] = np.inf
        b1[m] = np.inf
        for n in range(n_tab):
            p = m * n_tab + n
            v = speed[m, n]
            pv[p] = v
            e = par_e[p] - v * step
            pe[p] = e
            pg[p], prate[p] = -np.inf, 0.0
            if e >= max(tol, half_tol + v * cap / fraction):
                pd[p] = np.inf
            else:
                pd[p] = -1.0
                n_open += 1
    if n_open == 0:  # every pair is covered by its inherited bound: no configuration to compute
        return _ball(cap, n_arm * n_tab, n_tab, pe, pv, a1, a2, b1, b2, pg, prate, report)
    for k in range(7):
        q[k] = qa[k] + s * (qb[k] - qa[k])
    _link_frames(q, opw, offsets, Rl, pl, t)
    ct, st = place_table(q[0], tab_c, top, Rt[0], tc)
    rho_max = -np.inf  # largest arm_rho + margin over the open pairs' arm boxes
    v_max = -np.inf  # largest open pair speed
    # Pass 1: box centres, cheap bounds (squared centre-to-box distances), open pairs by that distance.
    n_sorted = 0
    for m in range(n_arm):
        wanted = False
        for n in range(n_tab):
            if pd[m * n_tab + n] < 0.0:
                wanted = True
        if not wanted:
            continue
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
        px, py, pz = ct * wx + st * wy, -st * wx + ct * wy, wz - top
        rm = arm_rho[m] + margin[m]
        for n in range(n_tab):
            p = m * n_tab + n
            if pd[p] >= 0.0:
                continue
            if rm > rho_max:
                rho_max = rm
            gx = max(abs(px - tab_c[n, 0]) - tab_h[n, 0], 0.0)
            gy = max(abs(py - tab_c[n, 1]) - tab_h[n, 1], 0.0)
            gz = max(abs(pz - tab_c[n, 2]) - tab_h[n, 2], 0.0)
            d2 = gx * gx + gy * gy + gz * gz
            if d2 == 0.0:  # the arm box's centre is inside the table-side box
                return -1.0, -margin[m], -margin[m]
            pd[p] = d2
            v = pv[p]
            if v > v_max:
                v_max = v
            i = n_sorted
            while i > 0 and pd[order[i - 1]] > d2:
                order[i] = order[i - 1]
                i -= 1
            order[i] = p
            n_sorted += 1
    # Pass 2: nearest pairs first, the separating-axis bound where the cheap one does not cover r.
    r = cap
    for i in range(n_sorted):
        p = order[i]
        # Every pair from here on is at least this far: when even the largest reach any of them
        # could have (rounding is monotone) does not get there, none is examined nor posed.
        far = rho_max + max(tol, half_tol + v_max * r / fraction)
        if pd[p] >= far * far:
            for j in range(i, n_sorted):
                p = order[j]
                m = p // n_tab
                pe[p] = max(pe[p], np.sqrt(pd[p]) - arm_rho[m] - margin[m])
            break
        m, n = p // n_tab, p % n_tab
        v = pv[p]
        reach = arm_rho[m] + margin[m] + max(tol, half_tol + v * r / fraction)
        if pd[p] < reach * reach and not posed[m]:
            _pose(m, link_idx[m], Rwb, Rl, pl, ac, cb, arm_rho[m], dq, lever, Rw, a1, dqs, b1, vel, omega)
            posed[m] = True
        # How far the pair may approach within r: the least of the three bounds.
        dist = min(v * r, (a1[m] + 0.5 * a2[m] * r) * r, (b1[m] + 0.5 * b2[m] * r) * r)
        need = max(tol, half_tol + dist / fraction)
        reach = arm_rho[m] + margin[m] + need
        e = max(pe[p], np.sqrt(pd[p]) - arm_rho[m] - margin[m])
        if pd[p] >= reach * reach:  # the cheap bound covers the radius
            pe[p] = e
            continue
        g_b, j_b = -np.inf, -1
        if e < need:
            g, g_b, j_b = _gap(ac, Rw, arm_h, m, tc, Rt, tab_h, n, 0, need + margin[m], Rsat, AbsR)
            g -= margin[m]
            g_b -= margin[m]
            if g > e:
                e = g
        if e <= tol:
            return -1.0, e, e
        if e < need:
            c = fraction * (e - half_tol)
            r_pair = max(
                c / v,
                2.0 * c / (a1[m] + np.sqrt(a1[m] * a1[m] + 2.0 * a2[m] * c)),
                2.0 * c / (b1[m] + np.sqrt(b1[m] * b1[m] + 2.0 * b2[m] * c)),
            )
            if j_b >= 0 and posed[m] and g_b > half_tol and fraction == 1.0:
                # Directional bound: the gap along a face normal u of the table-side box (fixed in
                # the table frame) closes no faster than |u.v| + rho |u x w| plus b2 r / 2 per unit s.
                # (Not with fraction < 1: a report's certified clearance is then at least
                # (1 - fraction) times the largest gap, which the gap along u may be below.)
                ux, uy, uz = Rt[0, 0, j_b], Rt[0, 1, j_b], Rt[0, 2, j_b]
                wx, wy, wz = omega[m, 0], omega[m, 1], omega[m, 2]
                cx, cy, cz = uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx
                rate = abs(ux * vel[m, 0] + uy * vel[m, 1] + uz * vel[m, 2])
                rate = (rate + arm_rho[m] * np.sqrt(cx * cx + cy * cy + cz * cz)) * (1.0 + 1e-9)
                c_b = fraction * (g_b - half_tol)
                r_pair = max(r_pair, 2.0 * c_b / (rate + np.sqrt(rate * rate + 2.0 * b2[m] * c_b)))
                pg[p], prate[p] = g_b, rate
            r = min(r, r_pair)
        pe[p] = e
    return _ball(r, n_arm * n_tab, n_tab, pe, pv, a1, a2, b1, b2, pg, prate, report)


@njit(cache=True, inline="always")
def _ball(r, n_pairs, n_tab, pe, pv, a1, a2, b1, b2, pg, prate, report):
    """``(r, e_min, e_ball)`` of :func:`_evaluate` from the pairs' bounds at ``s`` (inf without ``report``).

    A pair's clearance over the ball is at least its bound ``pe`` less the least approach bound,
    or its gap ``pg`` along a table-side face normal less the directional one (``prate``).
    """
    e_min = np.inf
    e_ball = np.inf
    if report:
        for p in range(n_pairs):
            m = p // n_tab
            e_min = min(e_min, pe[p])
            ball = pe[p] - min(pv[p] * r, (a1[m] + 0.5 * a2[m] * r) * r, (b1[m] + 0.5 * b2[m] * r) * r)
            ball = max(ball, pg[p] - (prate[p] + 0.5 * b2[m] * r) * r)
            e_ball = min(e_ball, ball)
    return r, e_min, e_ball


@njit(cache=True, inline="always")
def _pose(m, k, Rwb, Rl, pl, ac, cb, rho, dq, lever, Rw, a1, dqs, b1, vel, omega):
    """Rotation ``Rw[m]`` of arm box ``m`` (on link ``k``) in the world, and its local speed ``a1[m]``.

    ``a1[m]`` (m per unit s): ``sum_i |dq_i| L_i`` where ``L_i`` bounds, at this configuration,
    the distance of the box's points from the axis of joint i (the table axis for i = 0: the
    motion relative to the table): centre distance plus half diagonal, at most the global lever.
    Within ``|s' - s| <= r`` the box's points move relative to the table by at most
    ``a1 r + a2 r^2 / 2`` (``a2``: the growth of those distances, see :func:`_motion`).

    ``b1[m]`` (m per unit s): the first-order (Taylor) speed, ``|v| + |w| rho`` with ``v`` the
    exact velocity of the box's centre and ``w`` the box's angular velocity, both relative to the
    table, for the signed joint steps ``dqs`` (7,): joint motions that cancel count once, not
    twice. Within ``|s' - s| <= r`` the box's points move relative to the table by at most
    ``b1 r + b2 r^2 / 2`` (``b2``: a bound on their acceleration, see :func:`_motion`). ``v`` and
    ``w`` (world axes) are left in ``vel[m]`` and ``omega[m]``.
    """
    for i in range(3):
        for j in range(3):
            Rw[m, i, j] = Rwb[i, 0] * Rl[k, 0, j] + Rwb[i, 1] * Rl[k, 1, j] + Rwb[i, 2] * Rl[k, 2, j]
    speed = dq[0] * (np.sqrt(ac[m, 0] * ac[m, 0] + ac[m, 1] * ac[m, 1]) + rho)
    vx, vy, vz = 0.0, 0.0, 0.0  # velocity of the centre in the base (m per unit s)
    wx, wy, wz = 0.0, 0.0, 0.0  # angular velocity in the base (rad per unit s)
    for i in range(1, min(k, 6) + 1):
        col = 2 if (i == 1 or i == 4 or i == 6) else 1  # joint axes: z, y, y, z, y, z
        ux, uy, uz = Rl[i, 0, col], Rl[i, 1, col], Rl[i, 2, col]
        dx, dy, dz = cb[m, 0] - pl[i, 0], cb[m, 1] - pl[i, 1], cb[m, 2] - pl[i, 2]
        along = dx * ux + dy * uy + dz * uz
        off = np.sqrt(max(dx * dx + dy * dy + dz * dz - along * along, 0.0))
        speed += dq[i] * min(off + rho, lever[m, i])
        w = dqs[i]
        vx += w * (uy * dz - uz * dy)
        vy += w * (uz * dx - ux * dz)
        vz += w * (ux * dy - uy * dx)
        wx, wy, wz = wx + w * ux, wy + w * uy, wz + w * uz
    a1[m] = speed
    # In the world, less the table's motion (rotation dqs[0] about the world z axis).
    w0 = dqs[0]
    tx = Rwb[0, 0] * vx + Rwb[0, 1] * vy + Rwb[0, 2] * vz + w0 * ac[m, 1]
    ty = Rwb[1, 0] * vx + Rwb[1, 1] * vy + Rwb[1, 2] * vz - w0 * ac[m, 0]
    tz = Rwb[2, 0] * vx + Rwb[2, 1] * vy + Rwb[2, 2] * vz
    ox = Rwb[0, 0] * wx + Rwb[0, 1] * wy + Rwb[0, 2] * wz
    oy = Rwb[1, 0] * wx + Rwb[1, 1] * wy + Rwb[1, 2] * wz
    oz = Rwb[2, 0] * wx + Rwb[2, 1] * wy + Rwb[2, 2] * wz - w0
    vel[m, 0], vel[m, 1], vel[m, 2] = tx, ty, tz
    omega[m, 0], omega[m, 1], omega[m, 2] = ox, oy, oz
    # Rounding: the bound is a sum of non-negative terms, enlarged by a relative 1e-9.
    b1[m] = (np.sqrt(tx * tx + ty * ty + tz * tz) + np.sqrt(ox * ox + oy * oy + oz * oz) * rho) * (1.0 + 1e-9)


@njit(cache=True, inline="always")
def _motion(qa, qb, arm_lever, tab_lever, arm_reach, speed, dq, a2, dqs, b2):
    """Per-move motion bounds: pair speeds ``speed`` (Ba, Bt), ``|dq|`` (7,), growth ``a2`` (Ba,),
    the signed joint steps ``dqs`` (7,) and acceleration bounds ``b2`` (Ba,).

    ``speed[m, n]`` (m per unit s) bounds how fast arm box m and table-side box n approach in the
    world, at any configuration; ``a2[m] = sum_i |dq_i| W_i`` with ``W_i = sum_(j > i) lever_j
    |dq_j|`` (joints 1..6 for the table axis i = 0) bounds how fast box m's distances from the
    axes grow.

    ``b2[m]`` (m per unit s^2) bounds the acceleration of any point ``p`` of arm box m in the
    table frame, where the table axis is joint 0 of the chain: ``p' = sum_i dq_i u_i x (p - o_i)``
    (axis ``u_i`` through ``o_i``), so ``p'' = sum_i dq_i (u_i' x (p - o_i) + u_i x (p' - o_i'))``
    with ``|u_i'| <= S_i = sum_(j < i) |dq_j|`` and ``p' - o_i' = sum_(j < i) dq_j u_j x (p - o_i)
    + sum_(j >= i) dq_j u_j x (p - o_j)``: ``|p''| <= sum_i |dq_i| (2 S_i D_i + sum_(j >= i)
    |dq_j| L_j)``, ``D_i`` = ``arm_reach[m, i]`` (distance from ``o_i``), ``L_j`` the lever arms
    (``arm_reach[m, 0]`` for the table axis).
    """
    n_arm, n_tab = arm_lever.shape[0], tab_lever.shape[0]
    for i in range(7):
        dqs[i] = qb[i] - qa[i]
        dq[i] = abs(dqs[i])
    for m in range(n_arm):
        acc = 0.0
        tail = 0.0  # sum over j >= i of L_j |dq_j|, from the last joint down
        before = 0.0
        for i in range(7):
            before += dq[i]
        for i in range(6, -1, -1):
            before -= dq[i]  # S_i = sum over j < i
            tail += (arm_reach[m, 0] if i == 0 else arm_lever[m, i]) * dq[i]
            acc += dq[i] * (2.0 * max(before, 0.0) * arm_reach[m, i] + tail)
        b2[m] = acc * (1.0 + 1e-9)
        arm = 0.0
        grow = 0.0
        tail = 0.0  # sum over j > i of lever_j |dq_j|, from the last joint down
        for i in range(6, -1, -1):
            grow += dq[i] * tail
            tail += arm_lever[m, i] * dq[i]
        arm = tail
        a2[m] = grow
        for n in range(n_tab):
            table = 0.0
            for i in range(7):
                table += tab_lever[n, i] * dq[i]
            # Never zero: a pair that does not move is certified by one evaluation.
            speed[m, n] = arm + table + 1e-12


@njit(cache=True, inline="always")
def _certify(qa, qb, geo, motion, tol, fraction, report, work):
    """Certified verdict of one move: ``(free, e_min, e_cert, evaluations)``.

    ``e_min``: smallest clearance lower bound above the margin at the configurations examined;
    ``e_cert``: a lower bound on it over the whole segment (free moves: at least ``tol / 2``).
    Each queued part keeps the point of the evaluation that left it and that evaluation's pair
    bounds (``work[20]``, ``work[21]``), which :func:`_evaluate` inherits.
    """
    lo_q, hi_q, pe = work[12], work[13], work[10]
    par_s, par_e = work[20], work[21]
    head, size = 0, 1
    lo_q[0], hi_q[0] = 0.0, 1.0
    par_s[0] = 0.5
    n_pairs = pe.shape[0]
    for p in range(n_pairs):
        par_e[0, p] = -np.inf  # the first evaluation inherits nothing
    e_min, e_cert = np.inf, np.inf
    evals = 0
    while size > 0:
        if size < QUEUE // 2:  # breadth first: pop the oldest interval
            slot = head
            head = (head + 1) % QUEUE
        else:  # depth first: pop the newest
            slot = (head + size - 1) % QUEUE
        size -= 1
        lo, hi = lo_q[slot], hi_q[slot]
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        r, e, e_ball = _evaluate(mid, qa, qb, geo, motion, tol, fraction, half, report, work, par_s[slot], par_e[slot])
        evals += 1
        e_min = min(e_min, e)
        if r < 0.0:
            return False, e_min, min(e_cert, e), evals
        e_cert = min(e_cert, e_ball)
        if r < half:
            if size + 2 > QUEUE:  # cannot happen for sane tolerances; stay conservative
                return False, e_min, -np.inf, evals
            tail = (head + size) % QUEUE
            other = (tail + 1) % QUEUE
            lo_q[tail], hi_q[tail], par_s[tail] = lo, mid - r, mid
            lo_q[other], hi_q[other], par_s[other] = mid + r, hi, mid
            for p in range(n_pairs):
                par_e[tail, p] = pe[p]
                par_e[other, p] = pe[p]
            size += 2
    return True, e_min, e_cert, evals


def _certified_moves_py(qa, qb, arm_lever, tab_lever, arm_reach, geo, tol, fraction, report, n_chunks):
    """Certified verdicts of moves ``qa[m] -> qb[m]`` (M, 7).

    ``arm_lever`` (Ba, 7), ``tab_lever`` (Bt, 7): metres per radian of each joint (see
    :func:`armtable.planners.cell.certified.lever_arms`); ``arm_reach`` (Ba, 7) m (see
    :func:`armtable.planners.cell.certified.reach_arms`). The moves are worked in at most
    ``n_chunks`` chunks, one set of work buffers each (1 on the calling thread: small batches
    then pay for one set). Returns ``free`` (M,) bool, ``e_min`` (M,), ``e_cert`` (M,) metres
    (inf unless ``report``) and ``evaluations`` (M,) int64.
    """
    n_moves = qa.shape[0]
    n_arm, n_tab = arm_lever.shape[0], tab_lever.shape[0]
    free = np.zeros(n_moves, dtype=np.bool_)
    e_min = np.empty(n_moves)
    e_cert = np.empty(n_moves)
    evals = np.zeros(n_moves, dtype=np.int64)
    n_chunks = max(min(n_chunks, n_moves), 1)
    chunk = (n_moves + n_chunks - 1) // n_chunks
    for c in prange(n_chunks):
        work = _scratch(n_arm, n_tab)
        speed = np.empty((n_arm, n_tab))
        dq = np.empty(7)
        a2 = np.empty(n_arm)
        dqs = np.empty(7)
        b2 = np.empty(n_arm)
        for mv in range(c * chunk, min((c + 1) * chunk, n_moves)):
            _motion(qa[mv], qb[mv], arm_lever, tab_lever, arm_reach, speed, dq, a2, dqs, b2)
            motion = (speed, dq, a2, arm_lever, dqs, b2)
            free[mv], e_min[mv], e_cert[mv], evals[mv] = _certify(
                qa[mv], qb[mv], geo, motion, tol, fraction, report, work
            )
    return free, e_min, e_cert, evals


#: Certified verdicts, threads over chunks of moves (large batches; ``n_chunks`` 64).
certified_moves_kernel = njit(cache=True, parallel=True)(_certified_moves_py)
#: The same on the calling thread (small batches do not pay for a thread pool; ``n_chunks`` 1).
certified_moves_serial = njit(cache=True)(_certified_moves_py)


@njit(cache=True)
def taylor_bounds_kernel(qa, qb, s, arm_lever, tab_lever, arm_reach, geo):
    """First-order terms of the kernel's Taylor bounds at ``q(s[m])`` of the moves ``qa[m] -> qb[m]`` (M, 7).

    Returns ``b1`` (M, Ba) m per unit s (:func:`_pose`), ``b2`` (M, Ba) m per unit s^2
    (:func:`_motion`), and the box centres' velocities and angular velocities relative to the
    table, world axes, (M, Ba, 3) each. For tests of the bounds.
    """
    opw, offsets, Rwb, pwb, link_idx, arm_c, arm_rho = geo[0], geo[1], geo[2], geo[3], geo[4], geo[5], geo[7]
    n_arm, n_tab = arm_lever.shape[0], tab_lever.shape[0]
    work = _scratch(n_arm, n_tab)
    Rl, pl, t, q, Rw, ac, cb, a1, b1, vel, omega = (
        work[0], work[1], work[2], work[3], work[6], work[7], work[17], work[18], work[19], work[22], work[23]
    )
    speed, dq, a2, dqs = np.empty((n_arm, n_tab)), np.empty(7), np.empty(n_arm), np.empty(7)
    b2 = np.empty(n_arm)
    out_b1, out_b2 = np.empty((qa.shape[0], n_arm)), np.empty((qa.shape[0], n_arm))
    out_v, out_w = np.empty((qa.shape[0], n_arm, 3)), np.empty((qa.shape[0], n_arm, 3))
    for mv in range(qa.shape[0]):
        _motion(qa[mv], qb[mv], arm_lever, tab_lever, arm_reach, speed, dq, a2, dqs, b2)
        for k in range(7):
            q[k] = qa[mv, k] + s[mv] * (qb[mv, k] - qa[mv, k])
        _link_frames(q, opw, offsets, Rl, pl, t)
        for m in range(n_arm):
            k = link_idx[m]
            for i in range(3):
                cb[m, i] = Rl[k, i, 0] * arm_c[m, 0] + Rl[k, i, 1] * arm_c[m, 1] + Rl[k, i, 2] * arm_c[m, 2] + pl[k, i]
            for i in range(3):
                ac[m, i] = Rwb[i, 0] * cb[m, 0] + Rwb[i, 1] * cb[m, 1] + Rwb[i, 2] * cb[m, 2] + pwb[i]
            _pose(m, k, Rwb, Rl, pl, ac, cb, arm_rho[m], dq, arm_lever, Rw, a1, dqs, b1, vel, omega)
            out_b1[mv, m], out_b2[mv, m] = b1[m], b2[m]
            for i in range(3):
                out_v[mv, m, i], out_w[mv, m, i] = vel[m, i], omega[m, i]
    return out_b1, out_b2, out_v, out_w
