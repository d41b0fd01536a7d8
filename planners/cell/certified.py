"""Certified collision-free moves: every configuration of the segment, not only its samples.

**Definition.** A straight joint-space move ``q_a -> q_b`` (``P + 6`` joints, positioner first; rad) is
*certified free* with margin ``m`` when at every configuration ``q(s) = q_a + s (q_b - q_a)``,
``s`` in [0, 1], every arm box (links, tool) is at least ``m`` metres from every table-side box
(table, workpiece), where the tool's boxes (frames in :data:`TOOL_LINKS`) need only clearance 0:
the tool works 10-30 mm off the face at the goals. With ``margin = 0`` this is the sampled
definition of :mod:`armtable.planners.cell.collision` taken to its limit (no grazing between the 1-degree
samples).

**Method.** Conservative advancement (Schwarzer, Saha, Latombe, "Adaptive dynamic collision
checking for single and multiple articulated robots in complex environments", IEEE T-RO 21(3),
2005), see :mod:`armtable.planners.cell.certified_kernel`:

- *distance bound*: at a configuration, each arm box / table box pair gets a lower bound ``d``
  on its Euclidean distance, the larger of a cheap one (distance from the arm box's centre to the
  table-side box, less the arm box's half diagonal) and the largest separating-axis gap over the
  15 axes of Gottschalk's test, each axis normalised (cross products of near-parallel edges,
  sine below 1e-3, are skipped: that only loosens the bound). :func:`box_distance_bound`;
- *motion bound*: over the move no point of an arm box travels further than
  ``sum_i r_bi |dq_i|`` (:func:`lever_arms`, :func:`motion_bound`): ``r_bi`` bounds the distance
  of the box's points from the axis of joint i over *every* configuration, by the triangle
  inequality along the chain of link offsets from that axis to the box's corners. A table-side
  box's points travel at most ``R_n |d theta|`` on a rotary cell (``R_n``: distance of its
  farthest corner from the table axis), and at most ``R_tilt,n |d alpha| + R_z,n |d theta|`` on a
  tilt-rotate one (:func:`lever_arms` says how each is bounded over every pose; fixed
  ``positioner`` boxes do not move, ``tilt`` boxes move with ``alpha`` only). The two sides' sum
  ``V`` (m per unit ``s``) bounds how fast a pair may approach. Near a configuration the kernel
  also uses a local bound, tighter where the arm is folded: the lever arms measured there (in the
  table frame, the positioner's axes being the first joints of the chain: table axis, then the
  tilt axis, whose distance from a point grows with the arm and, for the table axis, with the
  tilt by at most :func:`tilt_reach` per radian), plus the most they can grow (see
  :func:`armtable.planners.cell.certified_kernel._certified_moves_py`); it holds for ``tilt`` and ``positioner``
  boxes too, whose frames need only part of that chain;
- *advancement*: the ball ``|s' - s| <= r`` around an examined ``s`` is certified when no pair can
  approach by more than ``d - m - tol / 2`` within it (``r = (d - m - tol / 2) / V`` with the
  global bound); intervals not covered yet are bisected around their midpoints (coarse to fine
  while few are pending, so colliding moves end early).

**Verdicts.** *Free*: every configuration of the segment keeps clearance ``>= m + tol / 2``
(tool: ``>= tol / 2``); this includes both end configurations. *Colliding*: some examined
configuration has a pair whose distance bound is at most ``m + tol`` (m for the tool: 0); this is
a real collision, or a grazing pass within ``tol`` of the required clearance (the distance bound
can be up to a factor ~sqrt(3) below the true distance for corner-to-corner approaches), so the
verdict is conservative there. ``tol`` also absorbs rounding. Units: metres, radians. Shapes:
configurations ``(M, P + 6)``; verdicts and clearances ``(M,)``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from armtable.planners.cell.collision import SERIAL_BELOW, Boxes, CellBoxes
from armtable.planners.cell.model import ARM_LINKS, TABLE_LINKS, Cell

__all__ = [
    "CERTIFIED_TOL",
    "TOOL_LINKS",
    "MoveClearance",
    "box_distance_bound",
    "certified_moves_collide",
    "lever_arms",
    "motion_bound",
    "move_clearance",
    "tilt_reach",
]

#: Tolerance (m) of the certified check: a pair within ``margin + tol`` of contact (by the distance
#: bound) makes a move colliding; a free move keeps ``margin + tol / 2`` everywhere. 0.1 mm.
CERTIFIED_TOL: float = 1e-4
#: Frames whose boxes are the tool: they need clearance 0, whatever the margin.
TOOL_LINKS: tuple[str, ...] = ("link_6", "tcp")

#: Axis of joint j (1..6) in the frame of link_j, through its origin (OPW chain of kinematics.py).
_JOINT_AXES = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [0, 0, 1]])
_SIGNS = np.array([[x, y, z] for x in (-1.0, 1.0) for y in (-1.0, 1.0) for z in (-1.0, 1.0)])


class MoveClearance(NamedTuple):
    """Per-move result of :func:`move_clearance`, all ``(M,)``.

    free : bool, the certified verdict (as :func:`certified_moves_collide` says, negated).
    found : smallest distance lower bound above the required margin (m) at the configurations
        examined (for a colliding move: up to the first one found within ``tol``).
    certified : lower bound (m) of the clearance above the margin over the whole segment (free
        moves; ``>= tol / 2``); for colliding moves it is ``found`` or lower.
    evaluations : int, configurations examined.
    """

    free: np.ndarray
    found: np.ndarray
    certified: np.ndarray
    evaluations: np.ndarray


def box_distance_bound(a: Boxes, b: Boxes) -> np.ndarray:
    """Lower bound (m) on the distance of box pairs ``a[i]``, ``b[i]`` (flat batches ``(n, ...)``).

    The largest separating-axis gap over the 15 unit axes (the kernel's bound, without the
    bounding spheres); non-positive where the boxes overlap. Returns ``(n,)``.
    """
    from armtable.planners.cell.certified_kernel import pair_gaps_kernel

    def flat(x: Boxes) -> tuple[np.ndarray, ...]:
        return tuple(np.ascontiguousarray(np.asarray(v, dtype=float)) for v in x)

    return pair_gaps_kernel(*flat(a), *flat(b))


def _perp(v: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Length of the part of ``v`` ``(..., 3)`` perpendicular to the unit ``axis`` (3,)."""
    return np.linalg.norm(v - (v @ axis)[..., None] * axis, axis=-1)


def _link_offsets(cell: Cell) -> np.ndarray:
    """``(7, 3)``: origin of link_(j+1) in link_j's frame (m), j = 1..6 (row 6: flange to tcp); row 0 unused."""
    p = cell.arm.opw
    return np.array(
        [
            [0, 0, 0],
            [p.a1, p.b, p.c1],
            [0, 0, p.c2],
            [p.a2, 0, p.c3],
            [0, 0, 0],
            [0, 0, p.c4],
            [0, 0, cell.arm.tool_length],
        ],
        dtype=float,
    )


def _arm_box_levers(link: int, corners: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """``(7,)`` lever arms (m) of a box on ARM_LINKS[link] with ``corners`` (8, 3) in that frame."""
    if link == 7:  # tcp: rigid on the flange
        link, corners = 6, corners + offsets[6]
    lever = np.zeros(7)
    reach = np.linalg.norm(corners, axis=1).max()  # from the link's origin, any configuration
    for i in range(1, link + 1):
        axis = _JOINT_AXES[i - 1]
        if i == link:
            lever[i] = _perp(corners, axis).max()
        else:
            chain = np.linalg.norm(offsets[i + 1 : link], axis=1).sum()
            lever[i] = _perp(offsets[i], axis) + chain + reach
    return lever


def lever_arms(cell: Cell, boxes: CellBoxes | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per-joint lever arms of every box, valid at every configuration (columns: the ``P + 6`` joints).

    A point's travel over a straight move is at most ``sum_i lever_i |dq_i|`` (its speed about
    each axis is the joint speed times its distance from that axis).

    Returns
    -------
    arm : ndarray, shape (Ba, P + 6)
        ``arm[b, P + j - 1]`` (m): no point of arm box ``b`` is further from the axis of joint
        ``j`` (1..6) than this, whatever the configuration; the positioner columns are 0 (the
        positioner does not move the arm).
    table : ndarray, shape (Bt, P + 6)
        Rotary cell (P = 1): ``table[n, 0] = R_z``, the distance of box ``n``'s farthest corner
        from the table axis (0 for a fixed ``positioner`` box). Tilt-rotate (P = 2): ``table[n, 0]
        = R_tilt``, ``table[n, 1] = R_z``, so a point travels at most ``R_tilt |d alpha| + R_z |d
        theta|``: for ``table``/``object`` boxes ``R_z`` as above (invariant) and ``R_tilt`` the
        largest corner distance from the tilt frame's origin (on the tilt axis) over every table
        angle, ``sqrt(x^2 + y^2 + (z + top - h)^2)`` in the table frame (``h``: axis height);
        ``tilt`` boxes ``R_tilt`` = corner distance from the axis in the tilt frame, ``hypot(x,
        z)``, and ``R_z`` = 0; ``positioner`` boxes 0. Arm columns 0.
    """
    boxes = boxes or CellBoxes.of(cell)
    p = cell.n_positioner
    offsets = _link_offsets(cell)
    arm7 = np.array(
        [
            _arm_box_levers(int(k), boxes.arm_local[b, :3, 3] + _SIGNS * boxes.arm_half[b], offsets)
            for b, k in enumerate(boxes.arm_link_index)
        ]
    ).reshape(-1, 7)
    arm = np.zeros((len(arm7), p + 6))
    arm[:, p:] = arm7[:, 1:]
    table = np.zeros((len(boxes.table_half), p + 6))
    for n in range(len(table)):
        corners = boxes.table_local[n, :3, 3] + _SIGNS * boxes.table_half[n]
        link = TABLE_LINKS[boxes.table_link_index[n]]
        if link == "positioner":
            continue
        if p == 1:
            table[n, 0] = np.hypot(corners[:, 0], corners[:, 1]).max()
        elif link == "tilt":
            table[n, 0] = np.hypot(corners[:, 0], corners[:, 2]).max()
        else:
            lift = cell.table.top_height - cell.tilt.axis_height
            table[n, 0] = np.linalg.norm(corners + np.array([0.0, 0.0, lift]), axis=1).max()
            table[n, 1] = np.hypot(corners[:, 0], corners[:, 1]).max()
    return arm, table


def tilt_reach(cell: Cell, boxes: CellBoxes | None = None) -> np.ndarray:
    """``(Ba,)`` (m): no point of arm box ``b`` is further from the tilt axis than this, any configuration.

    The distance of the arm base's origin from the axis plus the box's farthest corner from that
    origin along the chain of link offsets; zeros on a rotary cell (no tilt axis).
    """
    boxes = boxes or CellBoxes.of(cell)
    out = np.zeros(len(boxes.arm_half))
    if cell.tilt is None:
        return out
    offsets = _link_offsets(cell)
    base = cell.arm.world_from_base[:3, 3]
    base_off = np.hypot(base[0], base[2] - cell.tilt.axis_height)  # the axis: along y through (0, *, h)
    for b, k in enumerate(boxes.arm_link_index):
        link, corners = int(k), boxes.arm_local[b, :3, 3] + _SIGNS * boxes.arm_half[b]
        if link == 7:  # tcp: rigid on the flange
            link, corners = 6, corners + offsets[6]
        chain = np.linalg.norm(offsets[1:link], axis=1).sum() if link >= 2 else 0.0
        out[b] = base_off + chain + np.linalg.norm(corners, axis=1).max()
    return out


def motion_bound(
    cell: Cell, q_a: ArrayLike, q_b: ArrayLike, boxes: CellBoxes | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """How far (m) any point of each box may travel over the moves ``q_a -> q_b`` ``(M, P + 6)``.

    Returns ``(arm (M, Ba), table (M, Bt))``: ``sum_i lever[b, i] |q_b[i] - q_a[i]|`` with
    :func:`lever_arms`, in the world frame: an arm box's travel ``sum_j r_bj |dq_j|`` over the arm
    joints; a table-side box's ``R_z |d theta|`` (rotary) or ``R_tilt |d alpha| + R_z |d theta|``
    (tilt-rotate; ``tilt`` boxes ``R_tilt |d alpha|``, ``positioner`` boxes 0). Their sum bounds
    how far a pair may approach.
    """
    arm, table = lever_arms(cell, boxes)
    dq = np.abs(np.atleast_2d(np.asarray(q_b, dtype=float)) - np.atleast_2d(np.asarray(q_a, dtype=float)))
    return dq @ arm.T, dq @ table.T


def _geometry(cell: Cell, boxes: CellBoxes, margin: float) -> tuple:
    """The kernel's geometry tuple (see :func:`armtable.planners.cell.certified_kernel._certified_moves_py`)."""
    opw, offsets, Rwb, pwb, link_idx, arm_c, arm_h, tab_c, tab_h, top, _, tab_link, n_pos, tilt_h, fast = (
        boxes.kernel_args(cell)
    )
    tab_link = np.ascontiguousarray(boxes.table_link_index, dtype=np.int64)  # kernel_args' is None on the fast path
    tool = np.array([ARM_LINKS[k] in TOOL_LINKS for k in boxes.arm_link_index], dtype=bool)
    margins = np.where(tool, 0.0, float(margin))
    return (
        opw,
        offsets,
        Rwb,
        pwb,
        link_idx,
        arm_c,
        arm_h,
        np.linalg.norm(arm_h, axis=1),
        margins,
        tab_c,
        tab_h,
        float(top),
        tab_link,
        n_pos,
        tilt_h,
        fast,
        True,  # the local bound (benchmarks/certified.py turns it off to measure it)
        tilt_reach(cell, boxes),
    )


_F64 = np.dtype(np.float64)


def _as_moves(q: ArrayLike) -> np.ndarray:
    """``q`` as a C-contiguous float64 array of at least 2 dimensions (itself when it is one)."""
    if type(q) is np.ndarray and q.dtype is _F64 and q.ndim == 2 and q.flags.c_contiguous:
        return q
    return np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=float)))


def _run(
    cell: Cell,
    q_a: ArrayLike,
    q_b: ArrayLike,
    margin: float,
    tol: float,
    fraction: float,
    boxes: CellBoxes | None,
    report: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The kernel's ``(free, found, certified, evaluations)`` (see :class:`MoveClearance`) of the moves.

    Small batches (and any batch when numba runs on one thread) go to the serial kernel, which
    gives the same results as the threaded one without its start-up cost.
    """
    if margin < 0:
        raise ValueError(f"margin must be >= 0 m, got {margin}")
    if not tol > 0:
        raise ValueError(f"tol must be > 0 m, got {tol}")
    if not 0 < fraction <= 1:
        raise ValueError(f"fraction must be in (0, 1], got {fraction}")
    q_a, q_b = _as_moves(q_a), _as_moves(q_b)
    if q_a.shape != q_b.shape or q_a.shape[-1] != cell.n_joints:
        raise ValueError(f"expected two (M, {cell.n_joints}) arrays, got {q_a.shape} and {q_b.shape}")
    arm, table, geo = _prepared(cell, boxes, float(margin))
    serial, threaded, threads = _KERNELS or _load_kernels()
    if len(q_a) < SERIAL_BELOW or threads() == 1:
        return serial(q_a, q_b, arm, table, geo, float(tol), float(fraction), report, 1)
    return threaded(q_a, q_b, arm, table, geo, float(tol), float(fraction), report, 64)


#: ``(serial kernel, threaded kernel, numba.get_num_threads)`` once loaded (numba is imported on first use).
_KERNELS: tuple = ()


def _load_kernels() -> tuple:
    """Import the compiled kernels once; returns :data:`_KERNELS`."""
    global _KERNELS
    from numba import get_num_threads

    from armtable.planners.cell.certified_kernel import certified_moves_kernel, certified_moves_serial

    _KERNELS = (certified_moves_serial, certified_moves_kernel, get_num_threads)
    return _KERNELS


#: Lever arms and kernel geometry by (id(cell), id(boxes), margin); each entry keeps its cell and
#: boxes alive, so an id is never reused while its entry exists. ``boxes=None`` is keyed by
#: ``id(None)``: the cell's own boxes, collected once (the entry keeps them).
_PREPARED: dict[tuple[int, int, float], tuple] = {}


def _prepared(cell: Cell, boxes: CellBoxes | None, margin: float) -> tuple[np.ndarray, np.ndarray, tuple]:
    """``(arm levers, table levers, geometry)`` for the kernel, computed once per cell, boxes and margin."""
    key = (id(cell), id(boxes), margin)
    entry = _PREPARED.get(key)
    if entry is None:
        if len(_PREPARED) > 64:
            _PREPARED.clear()
        own = boxes or CellBoxes.of(cell)
        arm, table = lever_arms(cell, own)
        entry = _PREPARED[key] = (cell, boxes, arm, table, _geometry(cell, own, margin))
    return entry[2:]


def certified_moves_collide(
    cell: Cell,
    q_a: ArrayLike,
    q_b: ArrayLike,
    *,
    margin: float = 0.0,
    tol: float = CERTIFIED_TOL,
    boxes: CellBoxes | None = None,
) -> np.ndarray:
    """True for each move ``q_a[m] -> q_b[m]`` (``(M, P + 6)``, rad) not certified free.

    ``margin`` (m): clearance every arm box except the tool must keep from the table side;
    ``tol`` (m): see the module docstring. Returns ``(M,)`` bool.
    """
    return ~_run(cell, q_a, q_b, margin, tol, 1.0, boxes, False)[0]


def move_clearance(
    cell: Cell,
    q_a: ArrayLike,
    q_b: ArrayLike,
    *,
    margin: float = 0.0,
    tol: float = CERTIFIED_TOL,
    fraction: float = 0.5,
    boxes: CellBoxes | None = None,
) -> MoveClearance:
    """Certified verdicts and clearances of the moves ``q_a -> q_b`` (``(M, P + 6)``) for a report.

    Each examined configuration certifies only ``fraction`` of the ball it could, so the
    certified clearance of a free move is at least ``(1 - fraction) * found + fraction * tol / 2``
    (more work than :func:`certified_moves_collide`, the same verdicts up to moves within ``tol``).
    """
    return MoveClearance(*_run(cell, q_a, q_b, margin, tol, fraction, boxes, True))
