"""Compiled helpers (numba) for the detector's hot loops."""

from __future__ import annotations

import numpy as np
from numba import njit

from fisheye.kernels import kb_project

__all__ = ["patch_map_kb", "ring_contrast", "annulus_levels", "ellipse_residual"]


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


@njit(cache=True, nogil=True)
def ring_contrast(gray, cx, cy, w, h, ang_deg, uc, us):  # pragma: no cover - compiled
    """Median(white just outside) - median(dark on the ring), and white - darkest 3x3 at the centre.

    ``uc, us`` (4, K): unit-circle samples at radii (ring, ring, outside, outside).
    """
    H, W = gray.shape
    t = np.radians(ang_deg)
    c, s = np.cos(t), np.sin(t)
    K = uc.shape[1]
    ring = np.empty(K, np.float64)
    out = np.empty(K, np.float64)
    for k in range(K):
        v = np.empty(4, np.float64)
        for i in range(4):
            x = cx + c * w / 2 * uc[i, k] - s * h / 2 * us[i, k]
            y = cy + s * w / 2 * uc[i, k] + c * h / 2 * us[i, k]
            xi = min(max(int(np.rint(x)), 0), W - 1)
            yi = min(max(int(np.rint(y)), 0), H - 1)
            v[i] = gray[yi, xi]
        ring[k] = min(v[0], v[1])
        out[k] = max(v[2], v[3])
    white = np.median(out)
    xi = int(np.rint(min(max(cx, 1.0), W - 2.0)))
    yi = int(np.rint(min(max(cy, 1.0), H - 2.0)))
    centre = 255.0
    for i in range(yi - 1, yi + 2):
        for j in range(xi - 1, xi + 2):
            centre = min(centre, float(gray[i, j]))
    return white - np.median(ring), white - centre


@njit(cache=True, nogil=True)
def annulus_levels(img, radius, valid, inner):  # pragma: no cover - compiled
    """Ring (0.84-0.96), outside (1.06-1.22) and inner-disk (< ``inner``) statistics of a canonical patch.

    Returns (n_ring, n_out, n_inner, median ring, median outside, 85th percentile inside, ring values).
    """
    n = img.shape[0] * img.shape[1]
    fi = img.ravel()
    fr = radius.ravel()
    fv = valid.ravel()
    ring = np.empty(n, np.float64)
    out = np.empty(n, np.float64)
    ins = np.empty(n, np.float64)
    a = b = c = 0
    for k in range(n):
        if not fv[k]:
            continue
        r = fr[k]
        if 0.84 < r < 0.96:
            ring[a] = fi[k]
            a += 1
        elif 1.06 < r < 1.22:
            out[b] = fi[k]
            b += 1
        elif r < inner:
            ins[c] = fi[k]
            c += 1
    if a < 8 or b < 8 or c < 8:
        return a, b, c, 0.0, 0.0, 0.0, ring[:a]
    return a, b, c, np.median(ring[:a]), np.median(out[:b]), np.percentile(ins[:c], 85.0), ring[:a]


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
