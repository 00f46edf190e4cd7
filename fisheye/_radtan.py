"""The radial-tangential distortion (OpenCV's ``k1, k2, p1, p2, k3``) and its Newton inverse, for the models
that apply it to their normalised coordinates (:class:`~fisheye.Pinhole`, :class:`~fisheye.Unified`)."""

from __future__ import annotations

import numpy as np

__all__ = ["distort", "undistort"]

ITERS = 50
TOL = 1e-14


def _radial(r2, k1, k2, k3):
    return 1 + r2 * (k1 + r2 * (k2 + r2 * k3))


def distort(x, y, k1, k2, p1, p2, k3=0.0):
    """Undistorted normalised ``(x, y)`` -> distorted ``(xd, yd)``."""
    r2 = x * x + y * y
    rad = _radial(r2, k1, k2, k3)
    return x * rad + 2 * p1 * x * y + p2 * (r2 + 2 * x * x), y * rad + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y


def undistort(xd, yd, k1, k2, p1, p2, k3=0.0, *, r_max=np.inf):
    """Newton inverse of :func:`distort` with its 2x2 Jacobian; returns ``x, y, valid`` (converged, exact to 1e-9
    and within the monotonic radius ``r_max``)."""
    x, y = xd.copy(), yd.copy()
    done = np.zeros(xd.shape, dtype=bool)
    for _ in range(ITERS):
        fx, fy = distort(x, y, k1, k2, p1, p2, k3)
        ex, ey = fx - xd, fy - yd
        r2 = x * x + y * y
        rad = _radial(r2, k1, k2, k3)
        drad = k1 + r2 * (2 * k2 + 3 * k3 * r2)  # d rad / d r2
        a = rad + 2 * x * x * drad + 2 * p1 * y + 6 * p2 * x
        b = 2 * x * y * drad + 2 * p1 * x + 2 * p2 * y
        d = rad + 2 * y * y * drad + 6 * p1 * y + 2 * p2 * x
        det = a * d - b * b
        with np.errstate(divide="ignore", invalid="ignore"):
            sx = (d * ex - b * ey) / det
            sy = (a * ey - b * ex) / det
        x = np.where(done, x, x - sx)
        y = np.where(done, y, y - sy)
        done |= np.hypot(sx, sy) < TOL * (1 + np.hypot(x, y))
        if done.all():
            break
    fx, fy = distort(x, y, k1, k2, p1, p2, k3)
    ok = done & (np.hypot(fx - xd, fy - yd) < 1e-9) & (x * x + y * y <= r_max ** 2)
    return x, y, ok
