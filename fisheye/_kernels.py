"""Compiled per-point kernels (numba) for the lookup-table undistorter."""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["lut_undistort", "lut_point", "forward_map_kb", "kb_project", "kb_unproject"]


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


@njit(cache=True, nogil=True)
def kb_unproject(pts, out, K, D, theta_max, rho_max, iters, tol):  # pragma: no cover - compiled
    """Pixels (N, 2) -> unit rays ``out`` (N, 3): Newton inverse of the Kannala-Brandt radius, per point.

    The same iteration, stopping rule and validity test as ``KannalaBrandt._solve_theta``
    (start at min(rho, theta_max), steps clipped to [0, theta_max], converged when a step is
    below ``tol``, valid when the residual is below 1e-9 and rho within ``rho_max``); NaN rows
    where invalid.
    """
    k1, k2, k3, k4 = D[0], D[1], D[2], D[3]
    for i in range(pts.shape[0]):
        y = (pts[i, 1] - K[1, 2]) / K[1, 1]
        x = (pts[i, 0] - K[0, 2] - K[0, 1] * y) / K[0, 0]
        rho = np.sqrt(x * x + y * y)
        th = min(rho, theta_max)
        done = False
        for _ in range(iters):
            t2 = th * th
            f = th * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)))) - rho
            df = 1 + t2 * (3 * k1 + t2 * (5 * k2 + t2 * (7 * k3 + t2 * 9 * k4)))
            step = f / df if df != 0.0 else (np.inf if f > 0 else (-np.inf if f < 0 else np.nan))
            t = th - step
            if t < 0.0:
                t = 0.0
            elif t > theta_max:
                t = theta_max
            th = t
            if abs(step) < tol:
                done = True
                break
        t2 = th * th
        resid = abs(th * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)))) - rho)
        if done and resid < 1e-9 and rho <= rho_max * (1 + 1e-12):
            s = np.sin(th) / rho if rho > 0 else 1.0
            out[i, 0] = x * s
            out[i, 1] = y * s
            out[i, 2] = np.cos(th)
        else:
            out[i, 0] = np.nan
            out[i, 1] = np.nan
            out[i, 2] = np.nan


@njit(cache=True, nogil=True, inline="always")
def lut_point(u, v, table, inv_step, fx_inv, fy_inv, cx, cy, skew):  # pragma: no cover - compiled
    """One pixel through the lookup table: normalised ``(x, y, ok)``, ``ok`` False outside the table."""
    wy = (v - cy) * fy_inv
    wx = (u - cx - skew * wy) * fx_inv
    t = (wx * wx + wy * wy) * inv_step
    if t < table.shape[0] - 1:
        k = int(t)
        f = t - k
        s = table[k] + f * (table[k + 1] - table[k])
        return wx * s, wy * s, True
    return 0.0, 0.0, False


@njit(cache=True, nogil=True, fastmath=False)
def lut_undistort(pts, out, table, inv_step, fx_inv, fy_inv, cx, cy, skew):  # pragma: no cover - compiled
    """``out[i] = w_i * scale(|w_i|^2)`` with ``w = K^-1 p``; NaN outside the table."""
    for i in range(pts.shape[0]):
        x, y, ok = lut_point(pts[i, 0], pts[i, 1], table, inv_step, fx_inv, fy_inv, cx, cy, skew)
        if ok:
            out[i, 0] = x
            out[i, 1] = y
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
