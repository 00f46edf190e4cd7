"""Input checks shared by the camera models (raise, never assert)."""

from __future__ import annotations

import numpy as np

__all__ = ["as_points", "as_matrix3", "restore_shape"]


def as_points(points, dim: int, *, name: str = "points") -> tuple[np.ndarray, tuple[int, ...]]:
    """Return ``points`` as a float64 ``(N, dim)`` array plus the original leading shape.

    Accepts ``(N, dim)``, OpenCV's ``(N, 1, dim)``, a single ``(dim,)`` point or
    any ``(..., dim)`` batch.
    """
    arr = np.asarray(points)
    if arr.dtype == object or not (np.issubdtype(arr.dtype, np.number) or arr.dtype == bool):
        raise TypeError(f"{name} must be a numeric array, got dtype {arr.dtype}")
    if arr.ndim == 0 or arr.shape[-1] != dim:
        raise ValueError(f"{name} must have shape (N, {dim}) (or (N, 1, {dim})), got {arr.shape}")
    lead = arr.shape[:-1]
    return np.ascontiguousarray(arr.reshape(-1, dim), dtype=np.float64), lead


def restore_shape(out: np.ndarray, lead: tuple[int, ...]) -> np.ndarray:
    """Give ``out`` (N, k) back the caller's leading shape, except OpenCV's (N, 1)."""
    if len(lead) == 2 and lead[1] == 1:
        return out
    return out.reshape(*lead, out.shape[-1])


def as_matrix3(K, *, name: str = "K") -> np.ndarray:
    """Validate a 3x3 intrinsic matrix with positive, finite focal lengths; a C-ordered float64 copy (the caller's
    array is never kept, nor made read-only with the camera's)."""
    arr = np.array(K, dtype=np.float64, order="C")
    if arr.shape != (3, 3):
        raise ValueError(f"{name} must be a 3x3 matrix, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    if arr[0, 0] <= 0 or arr[1, 1] <= 0:
        raise ValueError(f"{name} focal lengths must be positive, got fx={arr[0, 0]}, fy={arr[1, 1]}")
    return arr
