"""Least-squares ellipse fit: the algorithm of ``cv2.fitEllipse``, compiled, without its per-call overhead.

``cv2.fitEllipse`` (a least-squares conic through the points, then the centre, then
the axes refitted about that centre) costs 20-50 us per call here, mostly in its
SVD solves of 5 and 3 unknowns; the detector fits a few ellipses per candidate.
This module solves the same least-squares problems through their normal
equations (Cholesky) in one compiled pass, and gives the same ellipse to float32
rounding. Point sets too ill-conditioned for the normal equations (nearly
collinear points) go to OpenCV. Where the least-squares conic is a hyperbola (a
short noisy arc: 1-4 % of the detector's fits) OpenCV still returns an ellipse,
with the axes' absolute lengths and the angle left at 0; so does this fit.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numba import njit

__all__ = ["fit_ellipse"]

_FLT_EPSILON = 1.1920929e-07
#: a normal-equation pivot below this share of its diagonal: ill-conditioned, left to OpenCV's SVD
_MIN_PIVOT = 1e-10


@njit(cache=True, nogil=True, inline="always")
def _cholesky_solve(M, r, n):  # pragma: no cover - compiled
    """Solve the symmetric positive definite ``M[:n, :n] x = r[:n]`` in place (``r`` becomes ``x``); False if a
    pivot is not clearly positive."""
    for j in range(n):
        d = M[j, j]
        for k in range(j):
            d -= M[j, k] * M[j, k]
        if not d > _MIN_PIVOT * M[j, j]:
            return False
        d = math.sqrt(d)
        M[j, j] = d
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s -= M[i, k] * M[j, k]
            M[i, j] = s / d
    for i in range(n):  # L y = r
        s = r[i]
        for k in range(i):
            s -= M[i, k] * r[k]
        r[i] = s / M[i, i]
    for i in range(n - 1, -1, -1):  # L^T x = y
        s = r[i]
        for k in range(i + 1, n):
            s -= M[k, i] * r[k]
        r[i] = s / M[i, i]
    return True


@njit(cache=True, nogil=True)
def fit_ellipse_kernel(pts):  # pragma: no cover - compiled
    """``(ok, cx, cy, width, height, angle_deg, swapped)`` of float32 points (N, 2), N >= 5.

    As ``cv2.fitEllipse``: the centroid and the points about it in float32, scaled so that their absolute
    coordinates sum to 100; ``-x^2 a - y^2 b - xy c + x d + y e = 10^4`` in least squares; the centre where the
    conic's gradient vanishes; ``a (x - x0)^2 + b (y - y0)^2 + c (x - x0)(y - y0) = 1`` refitted about it. Width
    is the smaller axis; ``swapped`` tells that the fit's first axis was the larger (OpenCV sets the angle only
    then). ``ok`` is False for an ill-conditioned fit or a degenerate conic.
    """
    n = pts.shape[0]
    cx = np.float32(0.0)
    cy = np.float32(0.0)
    for i in range(n):
        cx += pts[i, 0]
        cy += pts[i, 1]
    cx = np.float32(cx / np.float32(n))
    cy = np.float32(cy / np.float32(n))
    s = 0.0
    for i in range(n):
        s += abs(float(np.float32(pts[i, 0] - cx))) + abs(float(np.float32(pts[i, 1] - cy)))
    scale = 100.0 / (s if s > _FLT_EPSILON else _FLT_EPSILON)
    M = np.zeros((5, 5))
    r = np.zeros(5)
    row = np.empty(5)
    for i in range(n):
        px = float(np.float32(pts[i, 0] - cx)) * scale
        py = float(np.float32(pts[i, 1] - cy)) * scale
        row[0] = -px * px
        row[1] = -py * py
        row[2] = -px * py
        row[3] = px
        row[4] = py
        for a in range(5):
            r[a] += row[a] * 10000.0
            for b in range(a + 1):
                M[a, b] += row[a] * row[b]
    if not _cholesky_solve(M, r, 5):
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, False
    a00, a01, a11 = 2.0 * r[0], r[2], 2.0 * r[1]  # the gradient: [[2a, c], [c, 2b]] (x0, y0) = (d, e)
    det = a00 * a11 - a01 * a01
    if det == 0.0 or not math.isfinite(det):
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, False
    x0 = (r[3] * a11 - a01 * r[4]) / det
    y0 = (a00 * r[4] - a01 * r[3]) / det
    M3 = np.zeros((5, 5))
    g = np.zeros(5)
    for i in range(n):
        px = float(np.float32(pts[i, 0] - cx)) * scale - x0
        py = float(np.float32(pts[i, 1] - cy)) * scale - y0
        row[0] = px * px
        row[1] = py * py
        row[2] = px * py
        for a in range(3):
            g[a] += row[a]
            for b in range(a + 1):
                M3[a, b] += row[a] * row[b]
    if not _cholesky_solve(M3, g, 3):
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, False
    ang = -0.5 * math.atan2(g[2], g[1] - g[0])
    t = g[2] / math.sin(-2.0 * ang) if abs(g[2]) > 1e-8 else g[1] - g[0]
    ra = abs(g[0] + g[1] - t)
    if ra > 1e-8:
        ra = math.sqrt(2.0 / ra)
    rb = abs(g[0] + g[1] + t)
    if rb > 1e-8:
        rb = math.sqrt(2.0 / rb)
    w = float(np.float32(ra * 2.0 / scale))
    h = float(np.float32(rb * 2.0 / scale))
    deg = ang * 180.0 / math.pi
    swapped = w > h
    if swapped:
        w, h = h, w
        deg = 90.0 + deg
    ex = float(np.float32(np.float32(x0 / scale) + cx))
    ey = float(np.float32(np.float32(y0 / scale) + cy))
    return True, ex, ey, w, h, float(np.float32(deg)), swapped


def fit_ellipse(points: np.ndarray) -> tuple[tuple[float, float], tuple[float, float], float]:
    """Least-squares ellipse through 2-D points, as ``cv2.fitEllipse`` returns it: ``((cx, cy), (w, h), angle_deg)``.

    Parameters
    ----------
    points : array_like, shape (N, 2) or (N, 1, 2)
        At least 5 points (pixels).

    Returns
    -------
    tuple
        Centre, full axes (width the smaller) and the rotation of the width axis (degrees), with the values
        ``cv2.fitEllipse`` gives to float32 rounding (OpenCV's own fit for ill-conditioned or non-finite points).

    Raises
    ------
    ValueError
        Not an (N, 2) array of at least 5 points.

    Examples
    --------
    >>> t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    >>> (cx, cy), (w, h), ang = fit_ellipse(np.column_stack([50 + 20 * np.cos(t), 40 + 10 * np.sin(t)]))
    >>> round(cx, 3), round(cy, 3), round(w, 3), round(h, 3)
    (50.0, 40.0, 20.0, 40.0)
    """
    pts = np.ascontiguousarray(points, dtype=np.float32)
    if pts.ndim == 3 and pts.shape[1] == 1:
        pts = pts.reshape(-1, 2)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must have shape (N, 2) or (N, 1, 2), got {np.shape(points)}")
    if len(pts) < 5:
        raise ValueError(f"an ellipse needs at least 5 points, got {len(pts)}")
    ok, cx, cy, w, h, ang, swapped = fit_ellipse_kernel(pts)
    if not ok:
        return cv2.fitEllipse(pts)
    return (cx, cy), (w, h), ang if swapped else 0.0
