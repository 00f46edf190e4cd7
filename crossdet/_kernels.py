"""Compiled helpers (numba) for the detector's hot loops."""

from __future__ import annotations

from numba import njit

from fisheye.kernels import kb_project

__all__ = ["patch_map_kb"]


@njit(cache=True, nogil=True)
def patch_map_kb(M, R, f, K, D, theta_max, W, H, mx, my):  # pragma: no cover - compiled
    """Source pixels of a canonical patch: patch pixel -(M)-> virtual view -(R, f)-> ray -(Kannala-Brandt)-> pixel.

    Writes ``mx, my`` (float32, n x n); -10 where the ray is invalid or falls outside the W x H frame.
    Returns the number of valid pixels.
    """
    n = mx.shape[0]
    valid = 0
    for i in range(n):
        for j in range(n):
            q0 = M[0, 0] * j + M[0, 1] * i + M[0, 2]
            q1 = M[1, 0] * j + M[1, 1] * i + M[1, 2]
            q2 = M[2, 0] * j + M[2, 1] * i + M[2, 2]
            if q2 <= 0:
                mx[i, j] = -10.0
                my[i, j] = -10.0
                continue
            vx = q0 / q2 / f
            vy = q1 / q2 / f
            X = R[0, 0] * vx + R[0, 1] * vy + R[0, 2]
            Y = R[1, 0] * vx + R[1, 1] * vy + R[1, 2]
            Z = R[2, 0] * vx + R[2, 1] * vy + R[2, 2]
            u, v, ok = kb_project(X, Y, Z, K, D, theta_max)
            if not ok or u < -0.5 or v < -0.5 or u > W - 0.5 or v > H - 0.5:
                mx[i, j] = -10.0
                my[i, j] = -10.0
                continue
            mx[i, j] = u
            my[i, j] = v
            valid += 1
    return valid
