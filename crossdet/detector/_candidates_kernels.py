"""Compiled kernels (numba) of the ring candidates: outer contours and ellipse residuals."""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["ellipse_residual", "outer_contours"]


@njit(cache=True, nogil=True)
def ellipse_residual(pts, cx, cy, w, h, ang_deg):  # pragma: no cover - compiled
    """Mean ``| |A^-1 (p - c)| - 1 |`` of points (N, 2) from the ellipse ((cx, cy), (w, h), ang)."""
    t = np.radians(ang_deg)
    c, s = np.cos(t), np.sin(t)
    acc = 0.0
    n = pts.shape[0]
    for k in range(n):
        dx = pts[k, 0] - cx
        dy = pts[k, 1] - cy
        u = (c * dx + s * dy) / (w / 2)
        v = (-s * dx + c * dy) / (h / 2)
        acc += abs(np.sqrt(u * u + v * v) - 1.0)
    return acc / max(n, 1)


@njit(cache=True, nogil=True)
def outer_contours(lengths, hier, min_points, holeless):  # pragma: no cover - compiled
    """Indices of the contours (``cv2.findContours`` hierarchy ``hier`` (n, 4), point counts ``lengths``) that are
    outer boundaries of at least ``min_points`` points with a hole, or also without one (``holeless``); in order."""
    n = lengths.shape[0]
    out = np.empty(n, np.int64)
    m = 0
    for i in range(n):
        if hier[i, 3] < 0 and lengths[i] >= min_points and (holeless or hier[i, 2] >= 0):
            out[m] = i
            m += 1
    return out[:m]
