# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True, embedsignature=True
"""Compiled kernel (Cython) of ``guo_hall``: the two-subiteration thinning passes over a padded binary."""

import numpy as np

__all__ = ["_thin"]


def _thin(img_a, const unsigned char[::1] t1, const unsigned char[::1] t2,
          const long[::1] dy, const long[::1] dx):
    """Thin ``img`` (uint8, 0 / 1, zero border) in place with the deletion tables ``t1``, ``t2`` (``guo_hall_tables``)
    and the neighbour offsets ``dy``, ``dx`` of x1..x8; returns ``img``."""
    cdef unsigned char[:, ::1] img = img_a
    cdef Py_ssize_t H = img.shape[0], W = img.shape[1], n, y, x, i
    cdef int sub, k, code
    rm_y_a = np.zeros(max(H * W, 1), np.int64)
    rm_x_a = np.zeros(max(H * W, 1), np.int64)
    cdef long[::1] rm_y = rm_y_a, rm_x = rm_x_a
    cdef const unsigned char[::1] table
    cdef bint changed = True
    while changed:
        changed = False
        for sub in range(2):
            table = t1 if sub == 0 else t2
            n = 0
            with nogil:
                for y in range(1, H - 1):
                    for x in range(1, W - 1):
                        if img[y, x] == 0:
                            continue
                        code = 0
                        for k in range(8):
                            if img[y + dy[k], x + dx[k]]:
                                code |= 1 << k
                        if table[code]:
                            rm_y[n] = y
                            rm_x[n] = x
                            n += 1
                for i in range(n):
                    img[rm_y[i], rm_x[i]] = 0
            if n:
                changed = True
    return img_a
