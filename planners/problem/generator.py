"""Instances from a seed: the paper's six objects and random objects of any size.

Goals lie on the 4 side faces and the top of the workpiece box, ``offset`` (10 mm) outside the
face, the tool approaching along the inward normal. On a side face the tool's x axis points
down (world -z), on the top face along the workpiece's x axis; with ``random_spin`` it is
turned by a random angle about the approach axis instead. A goal is kept only if the arm reaches
it without collision at some table angle of a 5-degree grid, so every emitted goal is reachable.
Every random draw comes from a ``numpy.random.Generator`` seeded by the caller.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from armtable.planners.cell.collision import configurations_collide
from armtable.planners.cell.kinematics import inverse_kinematics
from armtable.planners.cell.model import HOME_TCP_POSITION, TOOL_DOWN, Cell, default_cell
from armtable.planners.cell.transforms import invert_transform, rot_z, transform
from armtable.planners.problem.candidates import goal_candidates, table_angles
from armtable.planners.problem.instance import FACES, Goal, Instance, load_instance

__all__ = [
    "PAPER_OBJECTS",
    "face_goal_rotation",
    "home_configuration",
    "paper_instance",
    "random_instance",
    "resolve_instance",
]

#: The paper's objects: name -> (number of goals, seed). Fixed seeds make them the same everywhere.
PAPER_OBJECTS: dict[str, tuple[int, int]] = {
    "obj1": (25, 101),
    "obj2": (25, 102),
    "obj3": (50, 103),
    "obj4": (50, 104),
    "obj5": (75, 105),
    "obj6": (75, 106),
}

_NORMALS = {
    "top": np.array([0.0, 0.0, 1.0]),
    "+x": np.array([1.0, 0.0, 0.0]),
    "-x": np.array([-1.0, 0.0, 0.0]),
    "+y": np.array([0.0, 1.0, 0.0]),
    "-y": np.array([0.0, -1.0, 0.0]),
}


def face_goal_rotation(face: str, spin: float = 0.0) -> np.ndarray:
    """Tool rotation ``(3, 3)`` in the workpiece frame for a goal on ``face``.

    Columns are the tool axes; z is the inward normal; ``spin`` (rad) turns x and y about z.
    """
    z = -_NORMALS[face]
    x = np.array([1.0, 0.0, 0.0]) if face == "top" else np.array([0.0, 0.0, -1.0])
    R = np.column_stack([x, np.cross(z, x), z])
    return R @ rot_z(spin)


def home_configuration(cell: Cell) -> np.ndarray:
    """The paper's home ``q0`` ``(7,)``: table at 0, TCP at (0, 0, 0.7) m pointing down.

    Of the collision-free IK solutions the one closest to the arm's zero pose is taken.
    """
    world_from_tcp = transform(TOOL_DOWN, HOME_TCP_POSITION)
    tcp_from_flange = transform(np.eye(3), [0.0, 0.0, -cell.arm.tool_length])
    target = invert_transform(cell.arm.world_from_base) @ world_from_tcp @ tcp_from_flange
    q_arm, valid = inverse_kinematics(cell.arm, target)
    q = np.concatenate([np.zeros((len(q_arm), 1)), q_arm], axis=1)[valid]
    q = q[~configurations_collide(cell, q)] if len(q) else q
    if not len(q):
        raise ValueError(f"cell {cell.name!r}: the home pose (TCP at {HOME_TCP_POSITION.tolist()} m) is unreachable")
    return q[np.argmin(np.linalg.norm(q[:, 1:], axis=1))]


def _draw_face_goals(
    face: str,
    n: int,
    half: np.ndarray,
    height: float,
    offset: float,
    margin: float,
    rng: np.random.Generator,
    random_spin: bool,
) -> np.ndarray:
    """``n`` random goal poses ``(n, 4, 4)`` on one face (workpiece bottom centre at the origin)."""
    u = rng.uniform(-1.0, 1.0, size=n)
    v = rng.uniform(-1.0, 1.0, size=n)
    spin = rng.uniform(-np.pi, np.pi, size=n) if random_spin else np.zeros(n)
    if face == "top":
        pos = np.column_stack([u * (half[0] - margin), v * (half[1] - margin), np.full(n, height + offset)])
    else:
        axis = 0 if face in ("+x", "-x") else 1
        sign = 1.0 if face[0] == "+" else -1.0
        pos = np.empty((n, 3))
        pos[:, axis] = sign * (half[axis] + offset)
        pos[:, 1 - axis] = u * (half[1 - axis] - margin)
        pos[:, 2] = margin + 0.5 * (v + 1.0) * (height - 2.0 * margin)
    poses = np.array([transform(face_goal_rotation(face, s), p) for s, p in zip(spin, pos, strict=True)])
    return poses


def random_instance(
    n_goals: int,
    rng: np.random.Generator,
    *,
    name: str = "random",
    cell: Cell | None = None,
    faces: Sequence[str] = FACES,
    offset: float = 0.010,
    margin: float = 0.020,
    random_spin: bool = False,
    free_spin: bool = False,
    max_draws: int = 50,
) -> Instance:
    """An instance with ``n_goals`` reachable goals spread as evenly as possible over ``faces``.

    Goals are drawn face by face from ``rng``; unreachable ones are dropped and redrawn (at most
    ``max_draws`` batches per face, else ``ValueError``). With ``free_spin`` every goal is
    marked free to turn about its approach axis. ``faces``: names from ``FACES`` (at least one;
    a face named twice gets twice the goals); anything else is a ``ValueError``.
    """
    if n_goals < 1:
        raise ValueError(f"n_goals must be >= 1, got {n_goals}")
    if isinstance(faces, str):
        raise ValueError(f"faces must be a sequence of face names, not the string {faces!r}")
    faces = tuple(faces)
    if not faces:
        raise ValueError(f"faces must name at least one face of {list(FACES)}")
    unknown = [f for f in faces if f not in FACES]
    if unknown:
        raise ValueError(f"unknown face {unknown[0]!r}; known: {list(FACES)}")
    cell = cell or default_cell()
    workpiece = cell.workpiece_box()
    half = 0.5 * np.asarray(workpiece.size)
    bottom = workpiece.center[2] - half[2]
    height = float(2 * half[2])
    angles = table_angles(cell.table.lower, cell.table.upper, np.deg2rad(5.0))
    per_face = [n_goals // len(faces) + (i < n_goals % len(faces)) for i in range(len(faces))]
    width = max(2, len(str(n_goals)))
    goals: list[Goal] = []
    for face, wanted in zip(faces, per_face, strict=True):
        kept: list[np.ndarray] = []
        for _ in range(max_draws):
            if len(kept) >= wanted:
                break
            batch = max(2 * (wanted - len(kept)), 4)
            poses = _draw_face_goals(face, batch, half, height, offset, margin, rng, random_spin)
            poses[:, :3, 3] += [workpiece.center[0], workpiece.center[1], bottom]
            reachable = goal_candidates(cell, poses, angles).valid.any(axis=(1, 2))
            kept.extend(poses[i] for i in np.flatnonzero(reachable))
        if len(kept) < wanted:
            raise ValueError(f"face {face!r}: only {len(kept)} of {wanted} goals reachable after {max_draws} draws")
        for pose in kept[:wanted]:
            goals.append(
                Goal(
                    id=f"g{len(goals) + 1:0{width}d}",
                    face=face,
                    position=tuple(float(x) for x in pose[:3, 3]),
                    rotation=tuple(tuple(float(x) for x in row) for row in pose[:3, :3]),
                    free_spin=free_spin,
                )
            )
    home = home_configuration(cell)
    return Instance(name=name, cell=cell, home=tuple(float(x) for x in home), goals=tuple(goals))


def paper_instance(
    name: str, *, cell: Cell | None = None, random_spin: bool = False, free_spin: bool = False
) -> Instance:
    """One of the paper's objects ``obj1`` .. ``obj6`` (N = 25, 25, 50, 50, 75, 75), from its fixed seed."""
    if name not in PAPER_OBJECTS:
        raise ValueError(f"unknown paper object {name!r}; known: {list(PAPER_OBJECTS)}")
    n, seed = PAPER_OBJECTS[name]
    return random_instance(
        n, np.random.default_rng(seed), name=name, cell=cell, random_spin=random_spin, free_spin=free_spin
    )


def resolve_instance(arg: str | os.PathLike[str]) -> Instance:
    """An instance from a file path, or a paper object by name (``obj1`` .. ``obj6``).

    A path that exists wins over a paper name; anything else is loaded as a file, so a missing
    file gives :class:`~armtable.planners.fileio.InputError` naming it.
    """
    path = Path(arg)
    if not path.exists() and str(arg) in PAPER_OBJECTS:
        return paper_instance(str(arg))
    return load_instance(path)
