# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True, embedsignature=True
"""Compiled kernels (Cython) of the ring candidates: outer contours and ellipse residuals."""

import numpy as np

from libc.math cimport M_PI, cos, fabs, sin, sqrt

__all__ = ["ellipse_residual", "outer_contours"]


def ellipse_residual(const double[:, ::1] pts, double cx, double cy, double w, double h, double ang_deg):
    """Mean ``| |A^-1 (p - c)| - 1 |`` of points (N, 2) from the ellipse ((cx, cy), (w, h), ang)."""
    cdef double t = ang_deg * (M_PI / 180.0)
    cdef double c = cos(t), s = sin(t)
    cdef double acc = 0.0, dx, dy, u, v
    cdef Py_ssize_t n = pts.shape[0], k
    with nogil:
        for k in range(n):
            dx = pts[k, 0] - cx
            dy = pts[k, 1] - cy
            u = (c * dx + s * dy) / (w / 2)
            v = (-s * dx + c * dy) / (h / 2)
            acc += fabs(sqrt(u * u + v * v) - 1.0)
    return acc / max(n, 1)


def outer_contours(const long[::1] lengths, const int[:, ::1] hier, long min_points, bint holeless):
    """Indices of the contours (``cv2.findContours`` hierarchy ``hier`` (n, 4), point counts ``lengths``) that are
    outer boundaries of at least ``min_points`` points with a hole, or also without one (``holeless``); in order."""
    cdef Py_ssize_t n = lengths.shape[0], m = 0, i
    out = np.zeros(n, np.int64)
    cdef long[::1] o = out
    for i in range(n):
        if hier[i, 3] < 0 and lengths[i] >= min_points and (holeless or hier[i, 2] >= 0):
            o[m] = i
            m += 1
    return out[:m]
