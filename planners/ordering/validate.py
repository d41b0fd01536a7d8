"""Argument checks shared by the ordering modules: each returns a cleaned value or raises ValueError."""

from __future__ import annotations

import numpy as np

__all__ = ["MAX_SEED", "as_index", "as_index_array", "as_permutation", "as_point", "as_points", "as_seed",
           "distance_matrix"]  # fmt: skip

#: Largest seed accepted (LKH reads SEED = seed + 1 as a C int).
MAX_SEED = 2**31 - 2


def as_points(positions: object, name: str = "positions") -> np.ndarray:
    """Return ``positions`` as a finite float64 array of shape (N, 3)."""
    try:
        arr = np.asarray(positions, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array of shape (N, 3)") from exc
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must contain only finite values")
    return arr


def as_point(point: object, name: str = "home") -> np.ndarray:
    """Return ``point`` as a finite float64 array of shape (3,)."""
    try:
        arr = np.asarray(point, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array of shape (3,)") from exc
    if arr.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must contain only finite values")
    return arr


def as_index(value: object, size: int, name: str) -> int:
    """Return ``value`` as a Python int in ``[0, size)``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    idx = int(value)
    if not 0 <= idx < size:
        raise ValueError(f"{name} = {idx} is out of range [0, {size})")
    return idx


def as_index_array(values: object, size: int, name: str) -> np.ndarray:
    """Return ``values`` as a 1-D int64 array with entries in ``[0, size)``."""
    arr = np.asarray(values)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {arr.shape}")
    if arr.size == 0:
        return np.zeros(0, dtype=np.int64)
    if arr.dtype == np.bool_ or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"{name} must contain integers, got dtype {arr.dtype}")
    arr = arr.astype(np.int64)
    if arr.min() < 0 or arr.max() >= size:
        raise ValueError(f"{name} has indices out of range [0, {size})")
    return arr


def as_permutation(order: object, size: int, name: str) -> list[int]:
    """Return ``order`` as a list that is a permutation of ``range(size)``."""
    arr = np.asarray(order)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {arr.shape}")
    if arr.size and (arr.dtype == np.bool_ or not np.issubdtype(arr.dtype, np.integer)):
        raise ValueError(f"{name} must contain integers, got dtype {arr.dtype}")
    values = [int(v) for v in arr]
    if sorted(values) != list(range(size)):
        raise ValueError(f"{name} must be a permutation of range({size}), got {values}")
    return values


def as_seed(seed: object) -> int:
    """Return ``seed`` as a Python int in ``[0, MAX_SEED]``."""
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    if not 0 <= int(seed) <= MAX_SEED:
        raise ValueError(f"seed must be in [0, {MAX_SEED}], got {seed}")
    return int(seed)


def distance_matrix(points: np.ndarray) -> np.ndarray:
    """Symmetric Euclidean distance matrix (metres) of (N, 3) points."""
    diff = points[:, None, :] - points[None, :, :]
    dist = np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
    return np.maximum(dist, dist.T)


