"""Compiled kernel (numba) of a patch's ring and board levels."""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["annulus_levels"]


@njit(cache=True, nogil=True, inline="always")
def _kth_smallest(hist, k):  # pragma: no cover - compiled
    """The ``k``-th smallest (0-based) of the values counted in a 256-bin histogram."""
    c = 0
    for v in range(256):
        c += hist[v]
        if c > k:
            return float(v)
    return 255.0


@njit(cache=True, nogil=True, inline="always")
def _hist_median(hist, n):  # pragma: no cover - compiled
    """``np.median`` of the ``n`` values counted in ``hist`` (as numba computes it)."""
    half = n >> 1
    if n & 1 == 0:
        return (_kth_smallest(hist, half - 1) + _kth_smallest(hist, half)) / 2
    return _kth_smallest(hist, half)


@njit(cache=True, nogil=True)
def annulus_levels(img, radius, valid, inner, ring_lo, ring_hi):  # pragma: no cover - compiled
    """Ring (``ring_lo``-``ring_hi``: 0.84-0.96 on MBZIRC's pattern), outside (1.06-1.22) and inner-disk (< ``inner``) statistics of a canonical uint8 patch.

    Returns (n_ring, n_out, n_inner, median ring, median outside, 85th percentile inside, ring pixels darker
    than the midpoint of the ring's median and the lower of the two white levels). The order statistics
    come from 256-bin histograms and equal ``np.median`` / ``np.percentile`` (linear) of the pixels.
    """
    n = img.shape[0] * img.shape[1]
    fi = img.ravel()
    fr = radius.ravel()
    fv = valid.ravel()
    h_ring = np.zeros(256, np.int64)
    h_out = np.zeros(256, np.int64)
    h_in = np.zeros(256, np.int64)
    a = b = c = 0
    for k in range(n):
        if not fv[k]:
            continue
        r = fr[k]
        if ring_lo < r < ring_hi:
            h_ring[fi[k]] += 1
            a += 1
        elif 1.06 < r < 1.22:
            h_out[fi[k]] += 1
            b += 1
        elif r < inner:
            h_in[fi[k]] += 1
            c += 1
    if a < 8 or b < 8 or c < 8:
        return a, b, c, 0.0, 0.0, 0.0, 0
    dark = _hist_median(h_ring, a)
    white_out = _hist_median(h_out, b)
    rank = 1 + (c - 1) * (85.0 / 100.0)  # np.percentile(inside, 85), linear, as numba computes it
    f = np.floor(rank)
    m = rank - f
    white_in = _kth_smallest(h_in, int(f) - 1) * (1 - m) + _kth_smallest(h_in, int(f)) * m
    thr = 0.5 * (dark + min(white_out, white_in))
    below = 0
    for v in range(256):
        if v < thr:
            below += h_ring[v]
    return a, b, c, dark, white_out, white_in, below
