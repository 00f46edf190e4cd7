"""Compiled core of ``verify.verify_model``: a least-squares fit of the pattern's blurred image to a tiny ring.

A ring 8-12 px across has strokes under a pixel wide: thresholds and skeletons lose its cross, but
the gray levels still carry it. Each image pixel near the ring is modelled as the board's white minus
the ink it sees, ``y = white - ring * f_ring - cross * f_cross``, where ``f`` is the share of the pixel
(blurred by a Gaussian PSF, mapped into the ring's unit frame) that falls on the ring (0.8-1.0 ring
radii) or on the cross (two bars 0.2 ring radii wide, tips at 0.76). The shares are products of normal
CDFs across (and along) each stroke, read from a table. Hypotheses are the cross's rotation, a small
shift of its centre and a scale of the pattern; the best is the one whose cross is the most
significant. That one is fitted again with each bar's two arms (0.3-0.76 ring radii out) and the
crossing as separate strokes, and the lag-1 correlation of its residuals between neighbouring pixels
is measured (sensor noise: about 0; a texture: more).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["MBZIRC_SHAPE", "PHI_TABLE", "PHI_RANGE", "pattern_fit", "pattern_search", "pattern_shape"]

#: the standard normal CDF on [-PHI_RANGE, PHI_RANGE], for linear interpolation
PHI_RANGE = 6.0
_PHI_N = 4097
_PHI_SCALE = (_PHI_N - 1) / (2.0 * PHI_RANGE)
PHI_TABLE = np.array([0.5 * (1.0 + math.erf(x / math.sqrt(2.0))) for x in np.linspace(-PHI_RANGE, PHI_RANGE, _PHI_N)])

# the pattern in ring radii (PATTERN.md: outer diameter 1.0 m, ring and bars 0.1 m wide, bars 0.76 m tip to tip)
R_IN, R_OUT = 0.8, 1.0
BAR_HALF_WIDTH = 0.1
BAR_HALF_LENGTH = 0.76
ARM_START = 0.3  #: the final fit's arms start this far from the centre (the crossing within is fitted apart)
#: the kernels' ``shape`` argument for MBZIRC's pattern: ring inner and outer radius, a bar's half width and half
#: length, the arms' start (``pattern_shape`` makes it for any pattern)
MBZIRC_SHAPE = np.array([R_IN, R_OUT, BAR_HALF_WIDTH, BAR_HALF_LENGTH, ARM_START])


def pattern_shape(inner: float, bar_half: float, tip: float) -> np.ndarray:
    """The kernels' ``shape`` argument of a pattern in ring radii (``crossdet.detector.proportions``)."""
    return np.array([inner, 1.0, bar_half, tip, min(ARM_START, 0.4 * tip)])


@njit(cache=True, nogil=True, inline="always")
def _phi(x, table):  # pragma: no cover - compiled
    t = (x + PHI_RANGE) * _PHI_SCALE
    if t <= 0.0:
        return 0.0
    if t >= _PHI_N - 1:
        return 1.0
    i = int(t)
    f = t - i
    return table[i] * (1.0 - f) + table[i + 1] * f


@njit(cache=True, nogil=True, inline="always")
def _band(d, half, s, table):  # pragma: no cover - compiled
    """Share of a Gaussian (mean ``d``, std ``s``) within ``[-half, half]``."""
    return _band_inv(d, half, 1.0 / s, table)


@njit(cache=True, nogil=True, inline="always")
def _band_inv(d, half, inv_s, table):  # pragma: no cover - compiled
    """``_band`` with ``1 / s`` given."""
    return _phi((half - d) * inv_s, table) - _phi((-half - d) * inv_s, table)


@njit(cache=True, nogil=True, inline="always")
def _dir_sigma(c00, c01, c11, x, y):  # pragma: no cover - compiled
    """Standard deviation of the PSF (covariance ``c``) along the unit direction ``(x, y)``."""
    return math.sqrt(max(c00 * x * x + 2.0 * c01 * x * y + c11 * y * y, 1e-12))


@njit(cache=True, nogil=True, inline="always")
def _solve(A, b, k, x, inv_diag, M):  # pragma: no cover - compiled
    """Solve the ``k`` x ``k`` (at most 5) symmetric system ``A x = b`` (Gauss-Jordan, partial pivoting) and the diagonal of
    ``A^-1``; False when singular. ``b`` is overwritten; ``M`` (5 x 10) is the caller's workspace."""
    M[:, :] = 0.0
    for i in range(k):
        for j in range(k):
            M[i, j] = A[i, j]
        M[i, 5 + i] = 1.0
    for c in range(k):
        p = c
        for r in range(c + 1, k):
            if abs(M[r, c]) > abs(M[p, c]):
                p = r
        if abs(M[p, c]) < 1e-12:
            return False
        if p != c:
            for j in range(10):
                M[c, j], M[p, j] = M[p, j], M[c, j]
            b[c], b[p] = b[p], b[c]
        piv = M[c, c]
        for j in range(10):
            M[c, j] /= piv
        b[c] /= piv
        for r in range(k):
            if r != c and M[r, c] != 0.0:
                f = M[r, c]
                for j in range(10):
                    M[r, j] -= f * M[c, j]
                b[r] -= f * b[c]
    for i in range(k):
        x[i] = b[i]
        inv_diag[i] = M[i, 5 + i]
    return True


@njit(cache=True, nogil=True, inline="always")
def _ring_shares(u, sx, sy, inv_k, c00, c01, c11, table, ring, r_in, r_out):  # pragma: no cover - compiled
    """The ring's share of each pixel, the pattern shifted by ``(sx, sy)`` and scaled by ``1 / inv_k`` (``c``: the
    PSF's covariance in the scaled frame)."""
    for i in range(u.shape[0]):
        ux, uy = (u[i, 0] - sx) * inv_k, (u[i, 1] - sy) * inv_k
        r = math.sqrt(ux * ux + uy * uy)
        if r > 1e-9:
            s_r = _dir_sigma(c00, c01, c11, ux / r, uy / r)
        else:
            s_r = _dir_sigma(c00, c01, c11, 1.0, 0.0)
        ring[i] = _band(r - 0.5 * (r_in + r_out), 0.5 * (r_out - r_in), s_r, table)


@njit(cache=True, nogil=True, inline="always")
def _workspace(n):  # pragma: no cover - compiled
    """The normal equations' matrix, right-hand side, solution, inverse diagonal and solver workspace (reused by
    every hypothesis), and the ring's shares of ``n`` pixels."""
    return np.zeros((5, 5)), np.zeros(5), np.zeros(5), np.zeros(5), np.empty((5, 10)), np.empty(n)


@njit(cache=True, nogil=True, inline="always")
def _search(u, y, c00, c01, c11, hyps, table, shape, A, b, x, inv, work, ring):  # pragma: no cover - compiled
    """The hypothesis search of ``pattern_fit``: ``(best row or -1, its cross t value, sum y, sum y^2)``."""
    n = y.shape[0]
    sy_ = 0.0
    yy = 0.0
    for i in range(n):
        sy_ += y[i]
        yy += y[i] * y[i]
    best_t = -1e300
    best = -1
    r_in, r_out, half_w, half_l = shape[0], shape[1], shape[2], shape[3]
    last_x, last_y, last_k = np.nan, np.nan, np.nan
    s_1 = s_11 = s_1y = 0.0
    for h in range(hyps.shape[0]):
        theta, sx, sy, inv_k = hyps[h, 0], hyps[h, 1], hyps[h, 2], 1.0 / hyps[h, 3]
        k00, k01, k11 = c00 * inv_k * inv_k, c01 * inv_k * inv_k, c11 * inv_k * inv_k
        if not (sx == last_x and sy == last_y and inv_k == last_k):
            _ring_shares(u, sx, sy, inv_k, k00, k01, k11, table, ring, r_in, r_out)
            last_x, last_y, last_k = sx, sy, inv_k
            s_1 = s_11 = s_1y = 0.0
            for i in range(n):
                s_1 += ring[i]
                s_11 += ring[i] * ring[i]
                s_1y += ring[i] * y[i]
        ct, st = math.cos(theta), math.sin(theta)
        s_n = _dir_sigma(k00, k01, k11, -st, ct)
        s_a = _dir_sigma(k00, k01, k11, ct, st)
        i_n, i_a = 1.0 / s_n, 1.0 / s_a
        s_2 = s_22 = s_12 = s_2y = 0.0
        for i in range(n):
            ux, uy = (u[i, 0] - sx) * inv_k, (u[i, 1] - sy) * inv_k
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
        A[0, 0], A[0, 1], A[0, 2] = n, s_1, s_2
        A[1, 0], A[1, 1], A[1, 2] = s_1, s_11, s_12
        A[2, 0], A[2, 1], A[2, 2] = s_2, s_12, s_22
        b[0], b[1], b[2] = sy_, s_1y, s_2y
        rhs0, rhs1, rhs2 = sy_, s_1y, s_2y
        if not _solve(A, b, 3, x, inv, work):
            continue
        rss = yy - (x[0] * rhs0 + x[1] * rhs1 + x[2] * rhs2)
        s2 = max(rss, 0.0) / max(n - 3, 1)
        if s2 <= 0.0 or inv[2] <= 0.0:
            continue
        t = -x[2] / math.sqrt(s2 * inv[2])
        if t > best_t:
            best_t = t
            best = h
    return best, best_t, sy_, yy


@njit(cache=True, nogil=True)
def pattern_search(u, y, c00, c01, c11, hyps, table, shape, out):  # pragma: no cover - compiled
    """``pattern_fit``'s search alone: the best hypothesis (the largest t value of the cross), without the final
    fit. ``out[0:3]`` receives its theta and shift, ``out[10]`` its t value, ``out[14]`` its scale (the other entries
    are left as they were). Returns the best row, or -1 when no fit is determined (or there are fewer than 8 pixels).
    """
    n = y.shape[0]
    if n < 8:
        return -1
    A, b, x, inv, work, ring = _workspace(n)
    best, best_t, _, _ = _search(u, y, c00, c01, c11, hyps, table, shape, A, b, x, inv, work, ring)
    if best >= 0:
        out[0], out[1], out[2] = hyps[best, 0], hyps[best, 1], hyps[best, 2]
        out[10] = best_t
        out[14] = hyps[best, 3]
    return best


@njit(cache=True, nogil=True)
def pattern_fit(u, y, nbr, c00, c01, c11, hyps, table, shape, out):  # pragma: no cover - compiled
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
    n = y.shape[0]
    if n < 8:
        return -1
    A, b, x, inv, work, ring = _workspace(n)
    best, best_t, sy_, yy = _search(u, y, c00, c01, c11, hyps, table, shape, A, b, x, inv, work, ring)
    if best < 0:
        return -1
    # the best hypothesis with the bars' arms apart: each bar's two arms (0.3-0.76 ring radii from the centre) and
    # the crossing (both bars within 0.3), so that a dark blob in the middle is not taken for two bars
    theta, sx, sy, inv_k = hyps[best, 0], hyps[best, 1], hyps[best, 2], 1.0 / hyps[best, 3]
    k00, k01, k11 = c00 * inv_k * inv_k, c01 * inv_k * inv_k, c11 * inv_k * inv_k
    _ring_shares(u, sx, sy, inv_k, k00, k01, k11, table, ring, shape[0], shape[1])
    ct, st = math.cos(theta), math.sin(theta)
    s_n = _dir_sigma(k00, k01, k11, -st, ct)
    s_a = _dir_sigma(k00, k01, k11, ct, st)
    A[:, :] = 0.0
    b[:] = 0.0
    f = np.empty(5)
    f[0] = 1.0
    feats = np.empty((n, 5))
    for i in range(n):
        ux, uy = (u[i, 0] - sx) * inv_k, (u[i, 1] - sy) * inv_k
        a1 = ct * ux + st * uy
        n1 = -st * ux + ct * uy
        w1 = _band(n1, shape[2], s_n, table)  # across bar 1
        w2 = _band(a1, shape[2], s_a, table)  # across bar 2
        in1 = _band(a1, shape[4], s_a, table)
        in2 = _band(n1, shape[4], s_n, table)
        c1, c2 = w1 * in1, w2 * in2
        f[1] = ring[i]
        f[2] = w1 * (_band(a1, shape[3], s_a, table) - in1)
        f[3] = w2 * (_band(n1, shape[3], s_n, table) - in2)
        f[4] = c1 + c2 - c1 * c2
        feats[i] = f
        for j in range(5):
            b[j] += f[j] * y[i]
            for k in range(j, 5):
                A[j, k] += f[j] * f[k]
    for j in range(5):
        for k in range(j):
            A[j, k] = A[k, j]
    bb = b.copy()
    if not _solve(A, b, 5, x, inv, work):
        return -1
    rss = yy
    for j in range(5):
        rss -= x[j] * bb[j]
    s2 = max(rss, 0.0) / max(n - 5, 1)
    out[0], out[1], out[2] = theta, sx, sy
    out[3] = x[0]
    for j in range(1, 4):
        out[3 + j] = -x[j]
        out[6 + j] = -x[j] / math.sqrt(max(s2 * inv[j], 1e-300))
    out[10] = best_t
    out[11] = math.sqrt(s2)
    out[12] = -x[4]
    out[13] = -x[4] / math.sqrt(max(s2 * inv[4], 1e-300))
    out[14] = hyps[best, 3]
    res = np.empty(n)
    for i in range(n):
        res[i] = y[i] - (feats[i, 0] * x[0] + feats[i, 1] * x[1] + feats[i, 2] * x[2] + feats[i, 3] * x[3]
                         + feats[i, 4] * x[4])
    num = 0.0
    den = 0.0
    for i in range(n):
        for d in range(2):
            j = nbr[i, d]
            if j >= 0:
                num += res[i] * res[j]
                den += 0.5 * (res[i] * res[i] + res[j] * res[j])
    out[15] = num / den if den > 0.0 else 0.0
    return best
