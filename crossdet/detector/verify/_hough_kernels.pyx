# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True, embedsignature=True
"""Compiled kernels (Cython) of ``_hough``: OpenCV's standard Hough transform, the parallel-pair search of the
lines variant, and a line's support."""

import numpy as np

from libc.math cimport M_PI, fabs, rintf, sqrt
from libc.stdint cimport int16_t, int32_t, int64_t

__all__ = ["_hough", "line_support", "parallel_pairs", "rho_bins"]

cdef enum:
    _NUM_ANGLE = 180
cdef float _HALF_PI32 = <float>(M_PI / 2)  #: numpy compares float32 with a Python float in float32

ctypedef fused acc_t:
    int16_t
    int32_t


cdef inline void _rho_bins(Py_ssize_t h, Py_ssize_t w, Py_ssize_t* lo, Py_ssize_t* hi) noexcept nogil:
    cdef Py_ssize_t numrho = 2 * (w + h) + 1
    cdef Py_ssize_t half = (numrho - 1) // 2
    lo[0] = max(0, half - w - 1)
    hi[0] = min(numrho - 1, half + <Py_ssize_t>sqrt(<double>(w * w + h * h)) + 1)


def rho_bins(Py_ssize_t h, Py_ssize_t w):
    """The rho bins (OpenCV's numbering) that can get votes: rho = x cos + y sin >= -(w - 1) (theta in [0, pi))
    and at most the farthest pixel's distance. In the compact accumulator of only these bins the bins keep
    OpenCV's angle-major order (its tie-break)."""
    cdef Py_ssize_t lo, hi
    _rho_bins(h, w, &lo, &hi)
    return lo, hi


cdef void _vote(const unsigned char[:, ::1] img, const float[::1] cos, const float[::1] sin, acc_t[::1] acc,
                Py_ssize_t stride, Py_ssize_t offset) noexcept nogil:
    """Votes of the nonzero pixels into ``acc`` (angle-major, one bin of padding around; bin ``r`` of angle
    ``n`` at ``(n + 1) * stride + r + offset``)."""
    cdef Py_ssize_t h = img.shape[0], w = img.shape[1], i, j, n
    cdef Py_ssize_t rs[_NUM_ANGLE]
    cdef float fi, fj
    for i in range(h):
        fi = <float>i
        for j in range(w):
            if img[i, j] != 0:
                fj = <float>j
                for n in range(_NUM_ANGLE):
                    rs[n] = <Py_ssize_t>rintf(fj * cos[n] + fi * sin[n])
                for n in range(_NUM_ANGLE):
                    acc[(n + 1) * stride + rs[n] + offset] += 1


cdef Py_ssize_t _peaks(acc_t[::1] acc, Py_ssize_t stride, Py_ssize_t r_lo, Py_ssize_t r_hi, long threshold,
                       int64_t[::1] keys) noexcept nogil:
    """Local maxima above ``threshold`` in rho bins ``r_lo..r_hi``, as sort keys (votes descending, bin index)."""
    cdef Py_ssize_t count = 0, n, r, row, base
    cdef int64_t v
    for n in range(_NUM_ANGLE):
        row = (n + 1) * stride + 1
        for r in range(r_lo, r_hi + 1):
            base = row + r
            v = acc[base]
            if (v > threshold and v > acc[base - 1] and v >= acc[base + 1] and v > acc[base - stride]
                    and v >= acc[base + stride]):
                if count < keys.shape[0]:
                    keys[count] = ((<int64_t>1 << 30) - v) * (<int64_t>1 << 31) + base
                count += 1
    return count


def _hough(const unsigned char[:, ::1] img, long threshold, long max_lines, const float[::1] cos,
           const float[::1] sin, const float[::1] angle, acc_t[::1] acc):
    """``acc``: zeros, ``(_NUM_ANGLE + 2) * (r_hi - r_lo + 3)`` (``rho_bins``), of a type that holds the votes."""
    cdef Py_ssize_t h = img.shape[0], w = img.shape[1], r_lo, r_hi, count, m, k, n, r
    cdef Py_ssize_t numrho = 2 * (w + h) + 1
    cdef Py_ssize_t half = (numrho - 1) // 2
    cdef int64_t base
    _rho_bins(h, w, &r_lo, &r_hi)
    cdef Py_ssize_t stride = r_hi - r_lo + 3
    with nogil:
        _vote(img, cos, sin, acc, stride, half - r_lo + 1)
    keys_a = np.zeros(4096, np.int64)  # a patch's edges give a few hundred peaks; more: scanned again
    cdef int64_t[::1] kv = keys_a
    count = _peaks(acc, stride, 0, r_hi - r_lo, threshold, kv)
    if count > kv.shape[0]:
        keys_a = np.zeros(count, np.int64)
        kv = keys_a
        _peaks(acc, stride, 0, r_hi - r_lo, threshold, kv)
    keys_a = np.sort(keys_a[:count])
    cdef const int64_t[::1] keys = keys_a
    m = min(count, max_lines)
    out_a = np.zeros((m, 2), np.float32)
    cdef float[:, ::1] out = out_a
    for k in range(m):
        base = keys[k] & ((<int64_t>1 << 31) - 1)
        n = base // stride - 1
        r = base - (n + 1) * stride - 1 + r_lo
        out[k, 0] = <float>r - <float>(numrho - 1) * <float>0.5
        out[k, 1] = angle[n]
    return out_a


def parallel_pairs(const float[:, ::1] lines, double max_dtheta, float sep_lo, float sep_hi):
    """Bars of the lines variant: every pair ``i < j`` of Hough lines ``(rho, theta)`` (float32, strongest first)
    at most ``max_dtheta`` apart in direction (float64, radians) and ``sep_lo``..``sep_hi`` apart (float32 bounds),
    as the pair's mean ``(rho, theta)`` (float32), ordered by ``i + j`` then ``i`` (strongest lines first).

    A pair across the theta wrap (directions near 0 and near pi) is compared, and averaged, with the
    second line turned by pi (its rho negated). float32 as numpy computes it on OpenCV's float32 lines.
    """
    cdef Py_ssize_t n = lines.shape[0], m = 0, s, i, j
    out_a = np.zeros((max(n * (n - 1) // 2, 1), 2), np.float32)
    cdef float[:, ::1] out = out_a
    cdef float r1, t1, r2, t2, sep
    with nogil:
        for s in range(1, 2 * n - 2):
            for i in range(max(0, s - n + 1), (s + 1) // 2):
                j = s - i
                r1 = lines[i, 0]
                t1 = lines[i, 1]
                r2 = lines[j, 0]
                t2 = lines[j, 1]
                if fabs(t1 - t2) > _HALF_PI32:
                    t2 = <float>(t2 - M_PI) if t2 > t1 else <float>(t2 + M_PI)
                    r2 = -r2
                sep = <float>fabs(r1 - r2)
                if fabs(t1 - t2) <= max_dtheta and sep >= sep_lo and sep <= sep_hi:
                    out[m, 0] = (r1 + r2) / <float>2
                    out[m, 1] = (t1 + t2) / <float>2
                    m += 1
    return out_a[:m]


def line_support(const unsigned char[:, ::1] img, double cos_t, double sin_t, double rho, double tol):
    """Nonzero pixels of ``img`` within ``tol`` px of the line ``x cos_t + y sin_t = rho`` (strictly)."""
    cdef Py_ssize_t h = img.shape[0], w = img.shape[1], i, j
    cdef long count = 0
    with nogil:
        for i in range(h):
            for j in range(w):
                if img[i, j] and fabs(j * cos_t + i * sin_t - rho) < tol:
                    count += 1
    return count
