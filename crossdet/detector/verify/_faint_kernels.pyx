# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True, embedsignature=True
"""Compiled kernel (Cython) of the faint small-ring test: the centre with the strongest fourth harmonic."""

from libc.math cimport sqrt

__all__ = ["best_fourth_harmonic"]


def best_fourth_harmonic(const unsigned char[:, ::1] img, double c, double R, const double[:, ::1] shifts,
                         double r_lo, double r_hi):
    """The centre shift whose annulus (``r_lo``-``r_hi`` ring radii around patch centre ``c`` + shift * ``R``)
    has the strongest fourth angular harmonic of the gray levels (an X's four arms), as ``verify_faint`` measures
    it: the mean-free levels times ``exp(4 i angle)``, summed. Returns (index, amplitude). ``cos 4a`` and
    ``sin 4a`` come from the unit offset as a complex number to the fourth power (no trigonometry)."""
    cdef Py_ssize_t n = img.shape[0], k, i, j, best_k = 0
    cdef double best_a = -1.0, cx, cy, s0, sc, ss, wc, ws, dy, dx, r2, q, re, im, c4, s4, v, mean, ac, as_, amp
    cdef long cnt
    with nogil:
        for k in range(shifts.shape[0]):
            cx = c + shifts[k, 0] * R
            cy = c + shifts[k, 1] * R
            s0 = 0.0
            cnt = 0
            sc = 0.0
            ss = 0.0
            wc = 0.0
            ws = 0.0
            for i in range(n):
                dy = i - cy
                for j in range(n):
                    dx = j - cx
                    r2 = (dx * dx + dy * dy) / (R * R)
                    if not (r_lo * r_lo < r2 < r_hi * r_hi):
                        continue
                    q = dx * dx + dy * dy
                    re = (dx * dx - dy * dy) / q   # cos 2a
                    im = 2.0 * dx * dy / q         # sin 2a
                    c4 = re * re - im * im         # cos 4a
                    s4 = 2.0 * re * im             # sin 4a
                    v = <double>img[i, j]
                    s0 += v
                    cnt += 1
                    sc += v * c4
                    ss += v * s4
                    wc += c4
                    ws += s4
            if cnt == 0:
                continue
            mean = s0 / cnt
            ac = sc - mean * wc  # sum (v - mean) cos 4a
            as_ = ss - mean * ws
            amp = sqrt(ac * ac + as_ * as_)
            if amp > best_a:
                best_k, best_a = k, amp
    return best_k, best_a
