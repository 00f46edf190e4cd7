"""Compiled per-point kernels (numba) for the lookup-table undistorter."""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["lut_undistort", "forward_map_kb", "kb_project"]


@njit(cache=True, nogil=True, inline="always")
def kb_project(X, Y, Z, K, D, theta_max):  # pragma: no cover - compiled
    """One camera-frame point through the Kannala-Brandt model: (u, v, ok); atan2, valid to theta_max."""
    r = np.sqrt(X * X + Y * Y)
    th = np.arctan2(r, Z)
    if th > theta_max or (r == 0.0 and Z <= 0.0):
        return 0.0, 0.0, False
    t2 = th * th
    rho = th * (1 + t2 * (D[0] + t2 * (D[1] + t2 * (D[2] + t2 * D[3]))))
    s = rho / r if r > 0 else 0.0
    x = X * s
    y = Y * s
    return K[0, 0] * x + K[0, 1] * y + K[0, 2], K[1, 1] * y + K[1, 2], True


@njit(cache=True, nogil=True, fastmath=False)
def lut_undistort(pts, out, table, inv_step, fx_inv, fy_inv, cx, cy, skew):  # pragma: no cover - compiled
    """``out[i] = w_i * scale(|w_i|^2)`` with ``w = K^-1 p``; NaN outside the table."""
    n = pts.shape[0]
    last = table.shape[0] - 1
    for i in range(n):
        wy = (pts[i, 1] - cy) * fy_inv
        wx = (pts[i, 0] - cx - skew * wy) * fx_inv
        t = (wx * wx + wy * wy) * inv_step
        if t < last:
            k = int(t)
            f = t - k
            s = table[k] + f * (table[k + 1] - table[k])
            out[i, 0] = wx * s
            out[i, 1] = wy * s
        else:
            out[i, 0] = np.nan
            out[i, 1] = np.nan


@njit(cache=True, nogil=True)
def forward_map_kb(map_x, map_y, kinv, k, d, theta_max):  # pragma: no cover - compiled
    """For each output pixel of a pinhole view, the source pixel in a Kannala-Brandt image."""
    h, w = map_x.shape
    for v in range(h):
        for u in range(w):
            X = kinv[0, 0] * u + kinv[0, 1] * v + kinv[0, 2]
            Y = kinv[1, 0] * u + kinv[1, 1] * v + kinv[1, 2]
            Z = kinv[2, 0] * u + kinv[2, 1] * v + kinv[2, 2]
            pu, pv, ok = kb_project(X, Y, Z, k, d, theta_max)
            map_x[v, u] = pu if ok else -1.0
            map_y[v, u] = pv if ok else -1.0
