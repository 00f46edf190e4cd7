# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True, embedsignature=True
"""Compiled core of ``verify.verify_closing``: the closed dark mask of a small ring's patch and its white areas.

The closing variant thresholds the patch, closes the dark mask with a 3x3 cross (OpenCV's
``MORPH_ELLIPSE`` of that size), and labels the white areas inside the ring (4-connected). As
OpenCV calls on a 40-50 px patch this was a dozen small-array operations, about 0.1 ms per small
ring; here it is one pass, with OpenCV's results: the morphology ignores pixels beyond the patch (its
default border) and a component's centroid is the mean of its pixels' coordinates.
"""

import numpy as np

__all__ = ["closing_areas"]


cdef inline void _cross_filter(const unsigned char[:, ::1] src, unsigned char[:, ::1] dst, bint grow) noexcept nogil:
    """``dst``: the maximum (``grow``) or minimum of ``src`` over each pixel's 3x3 cross, within the image."""
    cdef Py_ssize_t n0 = src.shape[0], n1 = src.shape[1], i, j
    cdef unsigned char v, w
    for i in range(n0):
        for j in range(n1):
            v = src[i, j]
            if i > 0:
                w = src[i - 1, j]
                v = max(v, w) if grow else min(v, w)
            if i + 1 < n0:
                w = src[i + 1, j]
                v = max(v, w) if grow else min(v, w)
            if j > 0:
                w = src[i, j - 1]
                v = max(v, w) if grow else min(v, w)
            if j + 1 < n1:
                w = src[i, j + 1]
                v = max(v, w) if grow else min(v, w)
            dst[i, j] = v


def closing_areas(const unsigned char[:, ::1] img, const double[:, ::1] radius, const unsigned char[:, ::1] valid,
                  double dark_below, double r_white, double r_dark, double min_area, double[::1] areas,
                  double[::1] cx, double[::1] cy):
    """White areas of a small ring's patch and the dark pixels' centroid.

    ``img`` (n x n uint8) is dark where below ``dark_below``; the dark mask is closed (dilated, then eroded,
    by the 3x3 cross; pixels beyond the patch are ignored). White areas are the 4-connected components of
    the not-dark valid pixels within ``r_white`` ring radii (``radius``, per pixel). The first 8 with more
    than ``min_area`` pixels go to ``areas``, ``cx``, ``cy`` (pixel count, centroid) in label order.

    Returns ``(n_big, sum_x, sum_y, n_dark)``: how many areas exceed ``min_area`` (all of them, also beyond
    8), and the sums of the coordinates of the closed dark pixels within ``r_dark`` ring radii and valid.
    """
    cdef Py_ssize_t n0 = img.shape[0], n1 = img.shape[1], i, j, top, k, a, b
    dark_a = np.zeros((n0, n1), np.uint8)
    grown_a = np.zeros((n0, n1), np.uint8)
    white_a = np.zeros((n0, n1), np.uint8)
    stack_a = np.zeros(max(n0 * n1, 1), np.int64)
    cdef unsigned char[:, ::1] dark = dark_a, grown = grown_a, white = white_a
    cdef long[::1] stack = stack_a
    cdef double sx = 0.0, sy = 0.0, s_x, s_y
    cdef long nd = 0, n_big = 0, count
    with nogil:
        for i in range(n0):
            for j in range(n1):
                if img[i, j] < dark_below:
                    dark[i, j] = 1
        _cross_filter(dark, grown, True)  # dilation by the cross
        _cross_filter(grown, dark, False)  # then erosion: the closed mask, back in ``dark``
        for i in range(n0):
            for j in range(n1):
                if not valid[i, j]:
                    continue
                if dark[i, j]:
                    if radius[i, j] < r_dark:
                        sx += j
                        sy += i
                        nd += 1
                elif radius[i, j] < r_white:
                    white[i, j] = 1
        # 4-connected components of ``white``, labelled in raster order of their first pixel (as OpenCV)
        for i in range(n0):
            for j in range(n1):
                if white[i, j] != 1:
                    continue
                white[i, j] = 2
                stack[0] = i * n1 + j
                top = 1
                count = 0
                s_x = 0.0
                s_y = 0.0
                while top > 0:
                    top -= 1
                    k = stack[top]
                    a = k // n1
                    b = k % n1
                    count += 1
                    s_x += b
                    s_y += a
                    if a > 0 and white[a - 1, b] == 1:
                        white[a - 1, b] = 2
                        stack[top] = k - n1
                        top += 1
                    if a < n0 - 1 and white[a + 1, b] == 1:
                        white[a + 1, b] = 2
                        stack[top] = k + n1
                        top += 1
                    if b > 0 and white[a, b - 1] == 1:
                        white[a, b - 1] = 2
                        stack[top] = k - 1
                        top += 1
                    if b < n1 - 1 and white[a, b + 1] == 1:
                        white[a, b + 1] = 2
                        stack[top] = k + 1
                        top += 1
                if count > min_area:
                    if n_big < areas.shape[0]:
                        areas[n_big] = count
                        cx[n_big] = s_x / count
                        cy[n_big] = s_y / count
                    n_big += 1
    return n_big, sx, sy, nd
