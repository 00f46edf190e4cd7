# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True, embedsignature=True
"""Compiled kernel (Cython) of a patch's ring and board levels."""

from libc.math cimport floor

__all__ = ["annulus_levels"]


cdef inline double _kth_smallest(const long* hist, long k) noexcept nogil:
    """The ``k``-th smallest (0-based) of the values counted in a 256-bin histogram."""
    cdef long c = 0
    cdef int v
    for v in range(256):
        c += hist[v]
        if c > k:
            return <double>v
    return 255.0


cdef inline double _hist_median(const long* hist, long n) noexcept nogil:
    """``np.median`` of the ``n`` values counted in ``hist``."""
    cdef long half = n >> 1
    if n & 1 == 0:
        return (_kth_smallest(hist, half - 1) + _kth_smallest(hist, half)) / 2
    return _kth_smallest(hist, half)


def annulus_levels(const unsigned char[:, ::1] img, const double[:, ::1] radius, const unsigned char[:, ::1] valid,
                   double inner, double ring_lo, double ring_hi):
    """Ring (``ring_lo``-``ring_hi``: 0.84-0.96 on MBZIRC's pattern), outside (1.06-1.22) and inner-disk (< ``inner``) statistics of a canonical uint8 patch.

    Returns (n_ring, n_out, n_inner, median ring, median outside, 85th percentile inside, ring pixels darker
    than the midpoint of the ring's median and the lower of the two white levels). The order statistics
    come from 256-bin histograms and equal ``np.median`` / ``np.percentile`` (linear) of the pixels.
    """
    cdef long h_ring[256]
    cdef long h_out[256]
    cdef long h_in[256]
    cdef long a = 0, b = 0, c = 0, below = 0
    cdef Py_ssize_t i, j
    cdef int v
    cdef double r, dark, white_out, white_in, rank, f, m, thr
    with nogil:
        for v in range(256):
            h_ring[v] = 0
            h_out[v] = 0
            h_in[v] = 0
        for i in range(img.shape[0]):
            for j in range(img.shape[1]):
                if not valid[i, j]:
                    continue
                r = radius[i, j]
                if ring_lo < r < ring_hi:
                    h_ring[img[i, j]] += 1
                    a += 1
                elif 1.06 < r < 1.22:
                    h_out[img[i, j]] += 1
                    b += 1
                elif r < inner:
                    h_in[img[i, j]] += 1
                    c += 1
    if a < 8 or b < 8 or c < 8:
        return a, b, c, 0.0, 0.0, 0.0, 0
    with nogil:
        dark = _hist_median(h_ring, a)
        white_out = _hist_median(h_out, b)
        rank = 1 + (c - 1) * (85.0 / 100.0)  # np.percentile(inside, 85), linear
        f = floor(rank)
        m = rank - f
        white_in = _kth_smallest(h_in, <long>f - 1) * (1 - m) + _kth_smallest(h_in, <long>f) * m
        thr = 0.5 * (dark + min(white_out, white_in))
        for v in range(256):
            if v < thr:
                below += h_ring[v]
    return a, b, c, dark, white_out, white_in, below
