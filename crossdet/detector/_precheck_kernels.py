"""Compiled kernels (numba) of the candidates' contrast precheck and the snap onto a ring nearby."""

from __future__ import annotations

import numpy as np
from numba import njit

from ._rectify_kernels import _bilinear

__all__ = ["ellipse_ring_score", "ring_contrast", "ring_score", "snap_ring"]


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
def ring_score(gray, cx, cy, ex, ey, scale):  # pragma: no cover - compiled
    """Mean(white just outside the ellipse, radii 1.12-1.2) - mean(darkest on the ring, radii 0.86-0.97), over
    spokes from ``(cx, cy)`` to the ellipse points ``(cx + scale * ex, cy + scale * ey)``, sampled bilinearly."""
    ring = 0.0
    out = 0.0
    for k in range(ex.shape[0]):
        px, py = scale * ex[k], scale * ey[k]
        dark = 1e9
        for r in (0.86, 0.92, 0.97):
            dark = min(dark, _bilinear(gray, cx + r * px, cy + r * py))
        ring += dark
        out += max(_bilinear(gray, cx + 1.12 * px, cy + 1.12 * py), _bilinear(gray, cx + 1.2 * px, cy + 1.2 * py))
    return (out - ring) / ex.shape[0]


@njit(cache=True, nogil=True, inline="always")
def _ellipse_spokes(w, h, ang_deg, cs, sn):  # pragma: no cover - compiled
    """Points of the ellipse ((0, 0), (w, h), ang) at the spoke angles (cosines ``cs``, sines ``sn``), from its centre."""
    t = np.radians(ang_deg)
    c, s = np.cos(t), np.sin(t)
    K = cs.shape[0]
    ux = np.empty(K)
    uy = np.empty(K)
    for k in range(K):
        px, py = cs[k] * w / 2, sn[k] * h / 2
        ux[k], uy[k] = c * px - s * py, s * px + c * py
    return ux, uy


@njit(cache=True, nogil=True)
def ellipse_ring_score(gray, cx, cy, w, h, ang_deg, cs, sn):  # pragma: no cover - compiled
    """``ring_score`` of the ellipse ((cx, cy), (w, h), ang) itself, over the spokes ``cs, sn``."""
    ux, uy = _ellipse_spokes(w, h, ang_deg, cs, sn)
    return ring_score(gray, cx, cy, ux, uy, 1.0)


@njit(cache=True, nogil=True)
def snap_ring(gray, cx, cy, w, h, ang_deg, ratios, shift, cs, sn):  # pragma: no cover - compiled
    """The ellipse ``((cx, cy), (w, h), ang)`` scaled by one of ``ratios`` and moved by up to ``shift`` ring radii
    that best fits a dark ring on white (``ring_score``, spokes at angles with cosines ``cs`` and sines ``sn``).
    Coordinate search: a 5 x 5 grid of moves at the middle ratio, then the ratios, then a 3 x 3 grid at a third
    of the step, then the ratio +-1/3 of the ratios' step. Returns (score, cx, cy, ratio)."""
    ux, uy = _ellipse_spokes(w, h, ang_deg, cs, sn)
    a = max(w, h) / 2
    bk = ratios[len(ratios) // 2]
    best, bx, by = -1e9, cx, cy
    for i in range(-2, 3):  # the move, at the middle ratio
        for j in range(-2, 3):
            x, y = cx + j * shift / 2 * bk * a, cy + i * shift / 2 * bk * a
            sc = ring_score(gray, x, y, ux, uy, bk)
            if sc > best:
                best, bx, by = sc, x, y
    for k in ratios:  # the size
        sc = ring_score(gray, bx, by, ux, uy, k)
        if sc > best:
            best, bk = sc, k
    x0, y0 = bx, by
    for i in range(-1, 2):  # the move, finer
        for j in range(-1, 2):
            x, y = x0 + j * shift / 6 * bk * a, y0 + i * shift / 6 * bk * a
            sc = ring_score(gray, x, y, ux, uy, bk)
            if sc > best:
                best, bx, by = sc, x, y
    dk = (ratios[1] - ratios[0]) / 3 if len(ratios) > 1 else 0.0
    k0 = bk
    for k in (k0 - dk, k0 + dk):  # the size, finer
        sc = ring_score(gray, bx, by, ux, uy, k)
        if sc > best:
            best, bk = sc, k
    return best, bx, by, bk
