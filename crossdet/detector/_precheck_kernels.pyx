# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True, embedsignature=True
"""Compiled kernels (Cython) of the candidates' contrast precheck and the snap onto a ring nearby."""

import numpy as np

from libc.math cimport M_PI, cos, rint, sin
from libc.stdlib cimport free, malloc

from crossdet.detector._sampling cimport Image, bilinear, image_of, median_of

__all__ = ["ellipse_ring_score", "ring_contrast", "ring_score", "snap_ring"]


def ring_contrast(const unsigned char[:, ::1] gray, double cx, double cy, double w, double h, double ang_deg,
                  const double[:, ::1] uc, const double[:, ::1] us):
    """Median(white just outside) - median(dark on the ring), and white - darkest 3x3 at the centre.

    ``uc, us`` (4, K): unit-circle samples at radii (ring, ring, outside, outside).
    """
    cdef Py_ssize_t H = gray.shape[0], W = gray.shape[1], K = uc.shape[1], k, i, j, xi, yi
    cdef double t = ang_deg * (M_PI / 180.0)
    cdef double c = cos(t), s = sin(t), x, y, white, dark, centre
    cdef double v[4]
    cdef double* ring = <double*>malloc(max(K, 1) * sizeof(double))
    cdef double* out = <double*>malloc(max(K, 1) * sizeof(double))
    if ring == NULL or out == NULL:
        free(ring)
        free(out)
        raise MemoryError()
    with nogil:
        for k in range(K):
            for i in range(4):
                x = cx + c * w / 2 * uc[i, k] - s * h / 2 * us[i, k]
                y = cy + s * w / 2 * uc[i, k] + c * h / 2 * us[i, k]
                xi = min(max(<Py_ssize_t>rint(x), 0), W - 1)
                yi = min(max(<Py_ssize_t>rint(y), 0), H - 1)
                v[i] = gray[yi, xi]
            ring[k] = min(v[0], v[1])
            out[k] = max(v[2], v[3])
        white = median_of(out, K)
        dark = median_of(ring, K)
        xi = <Py_ssize_t>rint(min(max(cx, 1.0), W - 2.0))
        yi = <Py_ssize_t>rint(min(max(cy, 1.0), H - 2.0))
        centre = 255.0
        for i in range(yi - 1, yi + 2):
            for j in range(xi - 1, xi + 2):
                centre = min(centre, <double>gray[i, j])
    free(ring)
    free(out)
    return white - dark, white - centre


cdef double _ring_score(Image gray, double cx, double cy, const double* ex, const double* ey, Py_ssize_t K,
                        double scale) noexcept nogil:
    cdef double ring = 0.0, out = 0.0, px, py, dark
    cdef Py_ssize_t k
    for k in range(K):
        px = scale * ex[k]
        py = scale * ey[k]
        dark = 1e9
        dark = min(dark, bilinear(gray, cx + 0.86 * px, cy + 0.86 * py))
        dark = min(dark, bilinear(gray, cx + 0.92 * px, cy + 0.92 * py))
        dark = min(dark, bilinear(gray, cx + 0.97 * px, cy + 0.97 * py))
        ring += dark
        out += max(bilinear(gray, cx + 1.12 * px, cy + 1.12 * py), bilinear(gray, cx + 1.2 * px, cy + 1.2 * py))
    return (out - ring) / K


def ring_score(const unsigned char[:, ::1] gray, double cx, double cy, const double[::1] ex, const double[::1] ey,
               double scale):
    """Mean(white just outside the ellipse, radii 1.12-1.2) - mean(darkest on the ring, radii 0.86-0.97), over
    spokes from ``(cx, cy)`` to the ellipse points ``(cx + scale * ex, cy + scale * ey)``, sampled bilinearly."""
    return _ring_score(image_of(gray), cx, cy, &ex[0], &ey[0], ex.shape[0], scale)


cdef void _ellipse_spokes(double w, double h, double ang_deg, const double[::1] cs, const double[::1] sn, double* x,
                          double* y) noexcept nogil:
    """Points of the ellipse ((0, 0), (w, h), ang) at the spoke angles (cosines ``cs``, sines ``sn``), from its
    centre, into ``x``, ``y``."""
    cdef double t = ang_deg * (M_PI / 180.0)
    cdef double c = cos(t), s = sin(t), px, py
    cdef Py_ssize_t K = cs.shape[0], k
    for k in range(K):
        px = cs[k] * w / 2
        py = sn[k] * h / 2
        x[k] = c * px - s * py
        y[k] = s * px + c * py


cdef double* _spokes(Py_ssize_t K) except NULL:
    """Room for ``K`` spoke points in x, then y (free it)."""
    cdef double* u = <double*>malloc(max(2 * K, 1) * sizeof(double))
    if u == NULL:
        raise MemoryError()
    return u


def ellipse_ring_score(const unsigned char[:, ::1] gray, double cx, double cy, double w, double h, double ang_deg,
                       const double[::1] cs, const double[::1] sn):
    """``ring_score`` of the ellipse ((cx, cy), (w, h), ang) itself, over the spokes ``cs, sn``."""
    cdef Py_ssize_t K = cs.shape[0]
    cdef double* u = _spokes(K)
    cdef double sc
    _ellipse_spokes(w, h, ang_deg, cs, sn, u, u + K)
    sc = _ring_score(image_of(gray), cx, cy, u, u + K, K, 1.0)
    free(u)
    return sc


def snap_ring(const unsigned char[:, ::1] gray, double cx, double cy, double w, double h, double ang_deg,
              const double[::1] ratios, double shift, const double[::1] cs, const double[::1] sn):
    """The ellipse ``((cx, cy), (w, h), ang)`` scaled by one of ``ratios`` and moved by up to ``shift`` ring radii
    that best fits a dark ring on white (``ring_score``, spokes at angles with cosines ``cs`` and sines ``sn``).
    Coordinate search: a 5 x 5 grid of moves at the middle ratio, then the ratios, then a 3 x 3 grid at a third
    of the step, then the ratio +-1/3 of the ratios' step. Returns (score, cx, cy, ratio)."""
    cdef Py_ssize_t K = cs.shape[0]
    cdef double* ux = _spokes(K)
    cdef double* uy = ux + K
    _ellipse_spokes(w, h, ang_deg, cs, sn, ux, uy)
    cdef Image im = image_of(gray)
    cdef double a = max(w, h) / 2
    cdef Py_ssize_t nr = ratios.shape[0], i, j, q
    cdef double bk = ratios[nr // 2]
    cdef double best = -1e9, bx = cx, by = cy, x, y, sc, k, x0, y0, dk, k0
    with nogil:
        for i in range(-2, 3):  # the move, at the middle ratio
            for j in range(-2, 3):
                x = cx + j * shift / 2 * bk * a
                y = cy + i * shift / 2 * bk * a
                sc = _ring_score(im, x, y, ux, uy, K, bk)
                if sc > best:
                    best, bx, by = sc, x, y
        for q in range(nr):  # the size
            k = ratios[q]
            sc = _ring_score(im, bx, by, ux, uy, K, k)
            if sc > best:
                best, bk = sc, k
        x0, y0 = bx, by
        for i in range(-1, 2):  # the move, finer
            for j in range(-1, 2):
                x = x0 + j * shift / 6 * bk * a
                y = y0 + i * shift / 6 * bk * a
                sc = _ring_score(im, x, y, ux, uy, K, bk)
                if sc > best:
                    best, bx, by = sc, x, y
        dk = (ratios[1] - ratios[0]) / 3 if nr > 1 else 0.0
        k0 = bk
        for q in range(2):  # the size, finer
            k = k0 - dk if q == 0 else k0 + dk
            sc = _ring_score(im, bx, by, ux, uy, K, k)
            if sc > best:
                best, bk = sc, k
    free(ux)
    return best, bx, by, bk
