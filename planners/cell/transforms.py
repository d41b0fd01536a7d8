"""Rigid transforms: small, pure, vectorised helpers.

Conventions follow pytransform3d: a transform ``A_from_B`` of shape ``(..., 4, 4)`` maps
coordinates in frame B to frame A; rotations are ``(..., 3, 3)`` matrices whose columns are
B's axes expressed in A. Angles are radians, lengths metres. Every function accepts a leading
batch axis.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "check_rotation",
    "invert_transform",
    "random_rotations",
    "rot_x",
    "rot_y",
    "rot_z",
    "transform",
    "translation",
]


def rot_x(angle: ArrayLike) -> np.ndarray:
    """Rotation about x by ``angle`` (rad); shape ``(*angle.shape, 3, 3)``."""
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([o, z, z, z, c, -s, z, s, c], axis=-1).reshape(*a.shape, 3, 3)


def rot_y(angle: ArrayLike) -> np.ndarray:
    """Rotation about y by ``angle`` (rad); shape ``(*angle.shape, 3, 3)``."""
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([c, z, s, z, o, z, -s, z, c], axis=-1).reshape(*a.shape, 3, 3)


def rot_z(angle: ArrayLike) -> np.ndarray:
    """Rotation about z by ``angle`` (rad); shape ``(*angle.shape, 3, 3)``."""
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([c, -s, z, s, c, z, z, z, o], axis=-1).reshape(*a.shape, 3, 3)


def transform(rotation: ArrayLike, position: ArrayLike) -> np.ndarray:
    """Homogeneous transforms ``(..., 4, 4)`` from rotations ``(..., 3, 3)`` and positions ``(..., 3)``."""
    rotation = np.asarray(rotation, dtype=float)
    position = np.asarray(position, dtype=float)
    batch = np.broadcast_shapes(rotation.shape[:-2], position.shape[:-1])
    out = np.zeros((*batch, 4, 4))
    out[..., :3, :3] = rotation
    out[..., :3, 3] = position
    out[..., 3, 3] = 1.0
    return out


def translation(position: ArrayLike) -> np.ndarray:
    """Pure translations ``(..., 4, 4)`` from positions ``(..., 3)`` (metres)."""
    position = np.asarray(position, dtype=float)
    return transform(np.broadcast_to(np.eye(3), (*position.shape[:-1], 3, 3)), position)


def invert_transform(A_from_B: ArrayLike) -> np.ndarray:
    """``B_from_A`` for rigid transforms ``(..., 4, 4)``, using R^T instead of a general inverse."""
    A_from_B = np.asarray(A_from_B, dtype=float)
    R_t = np.swapaxes(A_from_B[..., :3, :3], -1, -2)
    return transform(R_t, -np.einsum("...ij,...j->...i", R_t, A_from_B[..., :3, 3]))


def check_rotation(R: ArrayLike, tolerance: float = 1e-6) -> np.ndarray:
    """Return ``R`` as a float array ``(3, 3)`` or raise ``ValueError`` saying why it is no rotation.

    A rotation is finite, orthonormal (``R^T R = I`` within ``tolerance``) and right-handed
    (``det R = +1``).
    """
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3):
        raise ValueError(f"expected a 3x3 matrix, got shape {R.shape}")
    if not np.all(np.isfinite(R)):
        raise ValueError("matrix has non-finite entries")
    error = np.abs(R.T @ R - np.eye(3)).max()
    if error > tolerance:
        raise ValueError(f"matrix is not orthonormal (max |R^T R - I| = {error:.2e})")
    if np.linalg.det(R) < 0:
        raise ValueError("matrix is a reflection (det = -1), not a rotation")
    return R


def random_rotations(n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` rotations ``(n, 3, 3)`` uniformly distributed over SO(3) (from unit quaternions)."""
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
            2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
            2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
        ],
        axis=-1,
    ).reshape(n, 3, 3)  # fmt: skip
