# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True, embedsignature=True
"""Compiled kernel (Cython) of the white-quadrant test between two bar lines."""

from libc.math cimport fabs

__all__ = ["white_away_from_lines"]


def white_away_from_lines(const unsigned char[:, ::1] img, const double[:, ::1] radius,
                          const unsigned char[:, ::1] valid, double rmax, double c1, double s1, double rho1,
                          double c2, double s2, double rho2, double dist, double threshold):
    """``(white, count)``: of the valid pixels within ``rmax`` ring radii farther than ``dist`` from both lines
    ``x cos + y sin = rho`` (``c = cos``, ``s = sin`` given), how many are brighter than ``threshold``, and how many
    there are (``verify._quadrants_white``)."""
    cdef long white = 0, count = 0
    cdef Py_ssize_t i, j
    with nogil:
        for i in range(img.shape[0]):
            for j in range(img.shape[1]):
                if not valid[i, j] or not radius[i, j] < rmax:
                    continue
                if fabs(j * c1 + i * s1 - rho1) > dist and fabs(j * c2 + i * s2 - rho2) > dist:
                    count += 1
                    if img[i, j] > threshold:
                        white += 1
    return white, count
