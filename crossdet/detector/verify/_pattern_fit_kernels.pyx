# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True, embedsignature=True
"""Compiled kernels (Cython) of ``_pattern_fit``: the hypothesis search and the final fit of the pattern's blurred
image to a tiny ring."""

from libc.math cimport cos, fabs, sin, sqrt
from libc.stdlib cimport free, malloc

__all__ = ["pattern_fit", "pattern_search"]

cdef double PHI_RANGE = 6.0
cdef Py_ssize_t _PHI_N = 4097
cdef double _PHI_SCALE = (4097 - 1) / (2.0 * 6.0)


cdef inline double _phi(double x, const double[::1] table) noexcept nogil:
    cdef double t = (x + PHI_RANGE) * _PHI_SCALE
    cdef Py_ssize_t i
    cdef double f
    if t <= 0.0:
        return 0.0
    if t >= _PHI_N - 1:
        return 1.0
    i = <Py_ssize_t>t
    f = t - i
    return table[i] * (1.0 - f) + table[i + 1] * f


cdef inline double _band_inv(double d, double half, double inv_s, const double[::1] table) noexcept nogil:
    """Share of a Gaussian (mean ``d``, std ``1 / inv_s``) within ``[-half, half]``."""
    return _phi((half - d) * inv_s, table) - _phi((-half - d) * inv_s, table)


cdef inline double _band(double d, double half, double s, const double[::1] table) noexcept nogil:
    """Share of a Gaussian (mean ``d``, std ``s``) within ``[-half, half]``."""
    return _band_inv(d, half, 1.0 / s, table)


cdef inline double _dir_sigma(double c00, double c01, double c11, double x, double y) noexcept nogil:
    """Standard deviation of the PSF (covariance ``c``) along the unit direction ``(x, y)``."""
    return sqrt(max(c00 * x * x + 2.0 * c01 * x * y + c11 * y * y, 1e-12))


cdef inline bint _solve(double* A, double* b, int k, double* x, double* inv_diag, double* M) noexcept nogil:
    """Solve the ``k`` x ``k`` (at most 5) symmetric system ``A x = b`` (``A`` 5 x 5 row-major; Gauss-Jordan, partial
    pivoting) and the diagonal of ``A^-1``; False when singular. ``b`` is overwritten; ``M`` (5 x 10) is workspace."""
    cdef int i, j, c, p, r
    cdef double piv, f, tmp
    for i in range(50):
        M[i] = 0.0
    for i in range(k):
        for j in range(k):
            M[i * 10 + j] = A[i * 5 + j]
        M[i * 10 + 5 + i] = 1.0
    for c in range(k):
        p = c
        for r in range(c + 1, k):
            if fabs(M[r * 10 + c]) > fabs(M[p * 10 + c]):
                p = r
        if fabs(M[p * 10 + c]) < 1e-12:
            return False
        if p != c:
            for j in range(10):
                tmp = M[c * 10 + j]
                M[c * 10 + j] = M[p * 10 + j]
                M[p * 10 + j] = tmp
            tmp = b[c]
            b[c] = b[p]
            b[p] = tmp
        piv = M[c * 10 + c]
        for j in range(10):
            M[c * 10 + j] /= piv
        b[c] /= piv
        for r in range(k):
            if r != c and M[r * 10 + c] != 0.0:
                f = M[r * 10 + c]
                for j in range(10):
                    M[r * 10 + j] -= f * M[c * 10 + j]
                b[r] -= f * b[c]
    for i in range(k):
        x[i] = b[i]
        inv_diag[i] = M[i * 10 + 5 + i]
    return True


cdef inline void _ring_shares(const double[:, ::1] u, double sx, double sy, double inv_k, double c00, double c01,
                              double c11, const double[::1] table, double* ring, double r_in,
                              double r_out) noexcept nogil:
    """The ring's share of each pixel, the pattern shifted by ``(sx, sy)`` and scaled by ``1 / inv_k`` (``c``: the
    PSF's covariance in the scaled frame)."""
    cdef Py_ssize_t i
    cdef double ux, uy, r, s_r
    for i in range(u.shape[0]):
        ux = (u[i, 0] - sx) * inv_k
        uy = (u[i, 1] - sy) * inv_k
        r = sqrt(ux * ux + uy * uy)
        if r > 1e-9:
            s_r = _dir_sigma(c00, c01, c11, ux / r, uy / r)
        else:
            s_r = _dir_sigma(c00, c01, c11, 1.0, 0.0)
        ring[i] = _band(r - 0.5 * (r_in + r_out), 0.5 * (r_out - r_in), s_r, table)


cdef struct Work:
    double A[25]
    double b[5]
    double x[5]
    double inv[5]
    double M[50]


cdef Py_ssize_t _search(const double[:, ::1] u, const double[::1] y, double c00, double c01, double c11,
                        const double[:, ::1] hyps, const double[::1] table, const double[::1] shape, Work* w,
                        double* ring, double* out_t, double* out_sy, double* out_yy) noexcept nogil:
    """The hypothesis search of ``pattern_fit``: the best row or -1; its cross t value, sum y and sum y^2 into
    ``out_t``, ``out_sy``, ``out_yy``."""
    cdef Py_ssize_t n = y.shape[0], i, h, best = -1
    cdef double sy_ = 0.0, yy = 0.0, best_t = -1e300
    cdef double r_in = shape[0], r_out = shape[1], half_w = shape[2], half_l = shape[3]
    cdef double last_x = 0.0, last_y = 0.0, last_k = 0.0
    cdef bint have_last = False
    cdef double s_1 = 0.0, s_11 = 0.0, s_1y = 0.0
    cdef double theta, sx, sy, inv_k, k00, k01, k11, ct, st, s_n, s_a, i_n, i_a, s_2, s_22, s_12, s_2y
    cdef double ux, uy, a1, n1, b1, b2, f, rhs0, rhs1, rhs2, rss, s2, t
    for i in range(n):
        sy_ += y[i]
        yy += y[i] * y[i]
    for h in range(hyps.shape[0]):
        theta = hyps[h, 0]
        sx = hyps[h, 1]
        sy = hyps[h, 2]
        inv_k = 1.0 / hyps[h, 3]
        k00 = c00 * inv_k * inv_k
        k01 = c01 * inv_k * inv_k
        k11 = c11 * inv_k * inv_k
        if not (have_last and sx == last_x and sy == last_y and inv_k == last_k):
            _ring_shares(u, sx, sy, inv_k, k00, k01, k11, table, ring, r_in, r_out)
            last_x = sx
            last_y = sy
            last_k = inv_k
            have_last = True
            s_1 = s_11 = s_1y = 0.0
            for i in range(n):
                s_1 += ring[i]
                s_11 += ring[i] * ring[i]
                s_1y += ring[i] * y[i]
        ct = cos(theta)
        st = sin(theta)
        s_n = _dir_sigma(k00, k01, k11, -st, ct)
        s_a = _dir_sigma(k00, k01, k11, ct, st)
        i_n = 1.0 / s_n
        i_a = 1.0 / s_a
        s_2 = s_22 = s_12 = s_2y = 0.0
        for i in range(n):
            ux = (u[i, 0] - sx) * inv_k
            uy = (u[i, 1] - sy) * inv_k
            a1 = ct * ux + st * uy
            n1 = -st * ux + ct * uy
            b1 = _band_inv(n1, half_w, i_n, table)
            if b1 > 0.0:
                b1 *= _band_inv(a1, half_l, i_a, table)
            b2 = _band_inv(a1, half_w, i_a, table)
            if b2 > 0.0:
                b2 *= _band_inv(n1, half_l, i_n, table)
            f = b1 + b2 - b1 * b2  # the two bars' union
            s_2 += f
            s_22 += f * f
            s_12 += ring[i] * f
            s_2y += f * y[i]
        w.A[0] = n
        w.A[1] = s_1
        w.A[2] = s_2
        w.A[5] = s_1
        w.A[6] = s_11
        w.A[7] = s_12
        w.A[10] = s_2
        w.A[11] = s_12
        w.A[12] = s_22
        w.b[0] = sy_
        w.b[1] = s_1y
        w.b[2] = s_2y
        rhs0 = sy_
        rhs1 = s_1y
        rhs2 = s_2y
        if not _solve(w.A, w.b, 3, w.x, w.inv, w.M):
            continue
        rss = yy - (w.x[0] * rhs0 + w.x[1] * rhs1 + w.x[2] * rhs2)
        s2 = max(rss, 0.0) / max(n - 3, 1)
        if s2 <= 0.0 or w.inv[2] <= 0.0:
            continue
        t = -w.x[2] / sqrt(s2 * w.inv[2])
        if t > best_t:
            best_t = t
            best = h
    out_t[0] = best_t
    out_sy[0] = sy_
    out_yy[0] = yy
    return best


cdef void _clear(Work* w) noexcept nogil:
    cdef int i
    for i in range(25):
        w.A[i] = 0.0
    for i in range(5):
        w.b[i] = 0.0
        w.x[i] = 0.0
        w.inv[i] = 0.0


def pattern_search(const double[:, ::1] u, const double[::1] y, double c00, double c01, double c11,
                   const double[:, ::1] hyps, const double[::1] table, const double[::1] shape, double[::1] out):
    """``pattern_fit``'s search alone: the best hypothesis (the largest t value of the cross), without the final
    fit. ``out[0:3]`` receives its theta and shift, ``out[10]`` its t value, ``out[14]`` its scale (the other entries
    are left as they were). Returns the best row, or -1 when no fit is determined (or there are fewer than 8 pixels).
    """
    cdef Py_ssize_t n = y.shape[0], best
    cdef double best_t, sy_, yy
    cdef Work w
    if n < 8:
        return -1
    cdef double* ring = <double*>malloc(n * sizeof(double))
    if ring == NULL:
        raise MemoryError()
    _clear(&w)
    with nogil:
        best = _search(u, y, c00, c01, c11, hyps, table, shape, &w, ring, &best_t, &sy_, &yy)
    free(ring)
    if best >= 0:
        out[0] = hyps[best, 0]
        out[1] = hyps[best, 1]
        out[2] = hyps[best, 2]
        out[10] = best_t
        out[14] = hyps[best, 3]
    return best


def pattern_fit(const double[:, ::1] u, const double[::1] y, const long[:, ::1] nbr, double c00, double c01,
                double c11, const double[:, ::1] hyps, const double[::1] table, const double[::1] shape,
                double[::1] out):
    """Fit every hypothesis (rows of ``hyps``: theta, shift x, shift y in unit coordinates, scale of the pattern;
    rows with the same shift and scale best next to each other) to the pixels ``y`` at unit coordinates ``u``; the
    PSF's covariance in unit coordinates is ``[[c00, c01], [c01, c11]]``; ``nbr`` (N x 2) holds each pixel's right
    and lower neighbour among them (row index, -1 for none).

    The best hypothesis has the largest t value of the cross (both bars, one coefficient, with the ring and the
    white). For it, ``out`` (16) receives, from a fit with the bars' arms (0.3-0.76 ring radii out) and their
    crossing apart: ``theta, shift x, shift y, white, ring depth, arms 1 depth, arms 2 depth, t ring, t arms 1,
    t arms 2, t cross (the search's), residual sigma, crossing depth, t crossing, scale`` (depths are gray levels of
    full coverage, positive for ink darker than the board) and, in ``out[15]``, the lag-1 correlation of the
    final fit's residuals between neighbouring pixels (about 0 for sensor noise; a texture's is larger, and its
    t values overstate: ``verify_model`` discounts them). Returns the best row, or -1 when no fit is determined.
    """
    cdef Py_ssize_t n = y.shape[0], best, i, j, k, d, q
    cdef double best_t, sy_, yy
    cdef Work w
    if n < 8:
        return -1
    cdef double* ring = <double*>malloc(n * sizeof(double))
    cdef double* feats = <double*>malloc(n * 5 * sizeof(double))
    cdef double* res = <double*>malloc(n * sizeof(double))
    if ring == NULL or feats == NULL or res == NULL:
        free(ring)
        free(feats)
        free(res)
        raise MemoryError()
    cdef double theta, sx, sy, inv_k, k00, k01, k11, ct, st, s_n, s_a, ux, uy, a1, n1, w1, w2, in1, in2, c1, c2
    cdef double rss, s2, num, den
    cdef double f[5]
    cdef double bb[5]
    cdef bint solved = False
    _clear(&w)
    with nogil:
        best = _search(u, y, c00, c01, c11, hyps, table, shape, &w, ring, &best_t, &sy_, &yy)
        if best >= 0:
            # the best hypothesis with the bars' arms apart: each bar's two arms (0.3-0.76 ring radii from the
            # centre) and the crossing (both bars within 0.3), so that a dark blob in the middle is not taken for
            # two bars
            theta = hyps[best, 0]
            sx = hyps[best, 1]
            sy = hyps[best, 2]
            inv_k = 1.0 / hyps[best, 3]
            k00 = c00 * inv_k * inv_k
            k01 = c01 * inv_k * inv_k
            k11 = c11 * inv_k * inv_k
            _ring_shares(u, sx, sy, inv_k, k00, k01, k11, table, ring, shape[0], shape[1])
            ct = cos(theta)
            st = sin(theta)
            s_n = _dir_sigma(k00, k01, k11, -st, ct)
            s_a = _dir_sigma(k00, k01, k11, ct, st)
            for j in range(25):
                w.A[j] = 0.0
            for j in range(5):
                w.b[j] = 0.0
            f[0] = 1.0
            for i in range(n):
                ux = (u[i, 0] - sx) * inv_k
                uy = (u[i, 1] - sy) * inv_k
                a1 = ct * ux + st * uy
                n1 = -st * ux + ct * uy
                w1 = _band(n1, shape[2], s_n, table)  # across bar 1
                w2 = _band(a1, shape[2], s_a, table)  # across bar 2
                in1 = _band(a1, shape[4], s_a, table)
                in2 = _band(n1, shape[4], s_n, table)
                c1 = w1 * in1
                c2 = w2 * in2
                f[1] = ring[i]
                f[2] = w1 * (_band(a1, shape[3], s_a, table) - in1)
                f[3] = w2 * (_band(n1, shape[3], s_n, table) - in2)
                f[4] = c1 + c2 - c1 * c2
                for j in range(5):
                    feats[i * 5 + j] = f[j]
                for j in range(5):
                    w.b[j] += f[j] * y[i]
                    for k in range(j, 5):
                        w.A[j * 5 + k] += f[j] * f[k]
            for j in range(5):
                for k in range(j):
                    w.A[j * 5 + k] = w.A[k * 5 + j]
            for j in range(5):
                bb[j] = w.b[j]
            solved = _solve(w.A, w.b, 5, w.x, w.inv, w.M)
            if solved:
                rss = yy
                for j in range(5):
                    rss -= w.x[j] * bb[j]
                s2 = max(rss, 0.0) / max(n - 5, 1)
                out[0] = theta
                out[1] = sx
                out[2] = sy
                out[3] = w.x[0]
                for j in range(1, 4):
                    out[3 + j] = -w.x[j]
                    out[6 + j] = -w.x[j] / sqrt(max(s2 * w.inv[j], 1e-300))
                out[10] = best_t
                out[11] = sqrt(s2)
                out[12] = -w.x[4]
                out[13] = -w.x[4] / sqrt(max(s2 * w.inv[4], 1e-300))
                out[14] = hyps[best, 3]
                for i in range(n):
                    res[i] = y[i] - (feats[i * 5] * w.x[0] + feats[i * 5 + 1] * w.x[1] + feats[i * 5 + 2] * w.x[2]
                                     + feats[i * 5 + 3] * w.x[3] + feats[i * 5 + 4] * w.x[4])
                num = 0.0
                den = 0.0
                for i in range(n):
                    for d in range(2):
                        q = nbr[i, d]
                        if q >= 0:
                            num += res[i] * res[q]
                            den += 0.5 * (res[i] * res[i] + res[q] * res[q])
                out[15] = num / den if den > 0.0 else 0.0
    free(ring)
    free(feats)
    free(res)
    if best < 0 or not solved:
        return -1
    return best
