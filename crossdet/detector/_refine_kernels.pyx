# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True, embedsignature=True
"""Compiled kernels (Cython) of the centre refinement: the bars' crossing and their edges."""

import numpy as np

from libc.math cimport NAN, atan2, ceil, cos, fabs, floor, hypot, isfinite, sin, sqrt
from libc.stdlib cimport free, malloc

from crossdet.detector._sampling cimport Image, bilinear, image_of, median_of

__all__ = ["bar_crossing", "bar_edge_line", "bar_nodes", "bar_profiles", "edge_line", "edge_pair_midpoints"]


def bar_crossing(const unsigned char[:, ::1] img, const double[:, ::1] radius, const unsigned char[:, ::1] valid,
                 double inner, double cx, double cy, double a1, double a2, double white, double contrast, double R,
                 long iterations):
    """Intersection of the two bar centre lines fitted to dark-pixel weights (see ``verify.refine_center``).

    Returns (ok, x, y, spread1, spread2); spreads are the bars' weighted perpendicular
    standard deviations in ring radii.
    """
    cdef Py_ssize_t n = img.shape[0], i, j
    cdef double angles[2]
    cdef double spreads[2]
    cdef double mx[2]
    cdef double my[2]
    cdef double dx[2]
    cdef double dy[2]
    cdef double scale = 1.0 / max(contrast, 1.0)
    cdef double ca, sa, sw, sx, sy, sxx, sxy, syy, rx, ry, along, perp, w, m0, m1, cxx, cxy, cyy, half, root
    cdef double lam1, lam2, ex, ey, nrm, det, bx, by, t
    cdef long it
    cdef int k
    cdef bint ok = True
    angles[0] = a1
    angles[1] = a2
    spreads[0] = spreads[1] = 0.0
    with nogil:
        for it in range(iterations):
            for k in range(2):
                ca = cos(angles[k])
                sa = sin(angles[k])
                sw = sx = sy = sxx = sxy = syy = 0.0  # one pass: weighted moments of the bar's pixels
                for i in range(n):
                    for j in range(n):
                        if not valid[i, j] or radius[i, j] >= inner:
                            continue
                        rx = j - cx
                        ry = i - cy
                        along = rx * ca + ry * sa
                        perp = -rx * sa + ry * ca
                        if fabs(along) <= 0.22 * R or fabs(perp) >= 0.22 * R:
                            continue
                        w = min(max((white - img[i, j]) * scale, 0.0), 1.0)
                        sw += w
                        sx += w * j
                        sy += w * i
                        sxx += w * j * j
                        sxy += w * j * i
                        syy += w * i * i
                if sw < 0.5 * R:
                    ok = False
                    break
                m0 = sx / sw
                m1 = sy / sw
                cxx = sxx / sw - m0 * m0
                cxy = sxy / sw - m0 * m1
                cyy = syy / sw - m1 * m1
                half = 0.5 * (cxx - cyy)
                root = sqrt(half * half + cxy * cxy)
                lam1 = 0.5 * (cxx + cyy) + root
                lam2 = 0.5 * (cxx + cyy) - root
                if fabs(cxy) > 1e-12:
                    ex = lam1 - cyy
                    ey = cxy
                elif cxx >= cyy:
                    ex = 1.0
                    ey = 0.0
                else:
                    ex = 0.0
                    ey = 1.0
                nrm = sqrt(ex * ex + ey * ey)
                ex = ex / nrm
                ey = ey / nrm
                angles[k] = atan2(ey, ex)
                spreads[k] = sqrt(max(lam2, 0.0)) / R
                mx[k] = m0
                my[k] = m1
                dx[k] = ex
                dy[k] = ey
            if not ok:
                break
            det = dx[0] * (-dy[1]) - (-dx[1]) * dy[0]
            if fabs(det) < 1e-3:
                ok = False
                break
            bx = mx[1] - mx[0]
            by = my[1] - my[0]
            t = (bx * (-dy[1]) - (-dx[1]) * by) / det
            cx = mx[0] + t * dx[0]
            cy = my[0] + t * dy[0]
    if not ok:
        return False, 0.0, 0.0, 0.0, 0.0
    return True, cx, cy, spreads[0], spreads[1]


cdef inline double _vertex(double a, double b, double c) noexcept nogil:
    """Offset (-0.5..0.5) of the vertex of the parabola through (-1, a), (0, b), (1, c)."""
    cdef double den = a - 2.0 * b + c
    if den >= 0.0:
        return 0.0
    return min(max(0.5 * (a - c) / den, -0.5), 0.5)


cdef int _edge_pair_midpoints(const double[:, ::1] prof, Py_ssize_t k_lo, Py_ssize_t k_hi, double[::1] mid,
                              double[::1] strength) except -1:
    cdef Py_ssize_t P = prof.shape[0], n = prof.shape[1], r, i, j, q, p, bi, bj, t
    cdef double rise, best, f, v, fi, rj, xi, xj
    cdef double* g = <double*>malloc(max(n, 1) * sizeof(double))
    cdef Py_ssize_t* order = <Py_ssize_t*>malloc(max(n, 1) * sizeof(Py_ssize_t))
    if g == NULL or order == NULL:
        free(g)
        free(order)
        raise MemoryError()
    with nogil:
        for r in range(P):
            g[0] = 0.0
            g[n - 1] = 0.0
            for i in range(1, n - 1):
                g[i] = 0.5 * (prof[r, i + 1] - prof[r, i - 1])
            # the pair with the largest sum, the first (i, then j) of equal sums; falling edges strongest first, so
            # that the search stops once no rising edge (at most ``rise``) could lift one to the best sum
            rise = 0.0
            for i in range(1, n - 1):
                rise = max(rise, g[i])
            q = 0  # 1..n-2 by ascending g (insertion sort; ties in index order, which the tie rule below makes moot)
            for i in range(1, n - 1):
                p = q
                while p > 0 and g[order[p - 1]] > g[i]:
                    order[p] = order[p - 1]
                    p -= 1
                order[p] = i
                q += 1
            best = -1.0
            bi = 0
            bj = 0
            for t in range(q):
                i = order[t]
                f = -g[i]
                if f <= 0.0 or f + rise < best:
                    break
                for j in range(i + k_lo, min(i + k_hi, n - 2) + 1):
                    if g[j] > 0.0:
                        v = f + g[j]
                        if v > best or (v == best and (i < bi or (i == bi and j < bj))):
                            best = v
                            bi = i
                            bj = j
            strength[r] = max(best, 0.0)
            mid[r] = NAN
            if best <= 0.0:
                continue
            fi = -g[bi]
            rj = g[bj]
            if min(fi, rj) < 0.25 * max(fi, rj):
                continue
            xi = bi + _vertex(-g[bi - 1], fi, -g[bi + 1])
            xj = bj + _vertex(g[bj - 1], rj, g[bj + 1])
            mid[r] = 0.5 * (xi + xj)
    free(g)
    free(order)
    return 0


def edge_pair_midpoints(const double[:, ::1] prof, Py_ssize_t k_lo, Py_ssize_t k_hi, double[::1] mid,
                        double[::1] strength):
    """Per profile (rows of ``prof``, float64): the strongest falling-then-rising edge pair ``k_lo..k_hi``
    samples apart (central differences), its midpoint in samples into ``mid`` (sub-sample by parabolas; NaN:
    no clear pair, neither edge may be under a quarter of the other) and the pair's strength into ``strength``."""
    _edge_pair_midpoints(prof, k_lo, k_hi, mid, strength)


def edge_line(const double[:, ::1] prof, const double[::1] t, double step, Py_ssize_t k_lo, Py_ssize_t k_hi,
              double tol, Py_ssize_t min_points):
    """A bar's centre line from profiles across it (rows of ``prof`` at along-positions ``t``, samples ``step``
    apart, centred on the first estimate): ``(ok, a, b)`` with the across-offset ``a + b * along``.

    Edge-pair midpoints (``edge_pair_midpoints``) of profiles with at least 0.3 of the strongest pair's
    strength; then Theil-Sen (median of the pairwise slopes: a shadow's edge can take a third of the
    profiles) and least squares over the points within ``max(3 * median residual, tol)`` of it.
    """
    cdef Py_ssize_t P = prof.shape[0], n = prof.shape[1], m = 0, r, i, j, k
    mid_a = np.zeros(P)
    strength_a = np.zeros(P)
    _edge_pair_midpoints(prof, k_lo, k_hi, mid_a, strength_a)
    cdef const double[::1] mid = mid_a, strength = strength_a
    cdef double top = strength_a.max() if P else 0.0
    tt_a = np.zeros(P)
    ss_a = np.zeros(P)
    cdef double[::1] tt = tt_a, ss = ss_a
    for r in range(P):
        if isfinite(mid[r]) and strength[r] >= 0.3 * top:
            tt[m] = t[r]
            ss[m] = (mid[r] - 0.5 * (n - 1)) * step
            m += 1
    if m < min_points:
        return False, 0.0, 0.0
    slopes_a = np.zeros(max(m * (m - 1) // 2, 1))
    cdef double[::1] slopes = slopes_a
    k = 0
    for i in range(m):
        for j in range(i + 1, m):
            if fabs(tt[j] - tt[i]) > 1e-9:
                slopes[k] = (ss[j] - ss[i]) / (tt[j] - tt[i])
                k += 1
    if k == 0:
        return False, 0.0, 0.0
    cdef double b = median_of(&slopes[0], k)
    work_a = np.zeros(m)
    cdef double[::1] work = work_a
    for i in range(m):
        work[i] = ss[i] - b * tt[i]
    cdef double a = median_of(&work[0], m)
    res_a = np.zeros(m)
    cdef double[::1] res = res_a
    for i in range(m):
        res[i] = fabs(ss[i] - a - b * tt[i])
        work[i] = res[i]
    cdef double lim = max(3.0 * median_of(&work[0], m), tol)
    cdef double sw = 0.0, st = 0.0, s_ = 0.0, stt = 0.0, sts = 0.0, var
    for i in range(m):
        if res[i] <= lim:
            sw += 1.0
            st += tt[i]
            s_ += ss[i]
            stt += tt[i] * tt[i]
            sts += tt[i] * ss[i]
    if sw >= 3.0:
        var = stt - st * st / sw
        if var > 1e-12:
            b = (sts - st * s_ / sw) / var
            a = (s_ - b * st) / sw
    return True, a, b


def bar_profiles(const unsigned char[:, ::1] gray, const double[:, :, ::1] q3, Py_ssize_t n_s):
    """Profiles across a bar, sampled bilinearly from ``gray`` (uint8): ``q3`` (P, 3, 2) holds each profile's
    start, middle and end in image pixels; ``n_s`` samples follow the quadratic through them. Returns
    ``(profiles (P, n_s) float64, wholly-in-frame mask (P,))``."""
    cdef Py_ssize_t H = gray.shape[0], W = gray.shape[1], P = q3.shape[0], p, i
    prof_a = np.zeros((P, n_s))
    ok_a = np.ones(P, np.bool_)
    cdef double[:, ::1] prof = prof_a
    cdef unsigned char[::1] ok = ok_a.view(np.uint8)
    cdef double x0, y0, x1, y1, x2, y2, u, x, y
    cdef Image im = image_of(gray)
    with nogil:
        for p in range(P):
            x0 = q3[p, 0, 0]
            y0 = q3[p, 0, 1]
            x1 = q3[p, 1, 0]
            y1 = q3[p, 1, 1]
            x2 = q3[p, 2, 0]
            y2 = q3[p, 2, 1]
            for i in range(n_s):
                u = -1.0 + 2.0 * i / (n_s - 1)
                x = x1 + 0.5 * u * (x2 - x0) + 0.5 * u * u * (x2 - 2.0 * x1 + x0)
                y = y1 + 0.5 * u * (y2 - y0) + 0.5 * u * u * (y2 - 2.0 * y1 + y0)
                if not (x >= 0.0 and y >= 0.0 and x <= W - 1 and y <= H - 1):  # NaN fails too
                    ok[p] = False
                    break
                prof[p, i] = bilinear(im, x, y)
    return prof_a, ok_a


def bar_nodes(double cx, double cy, const double[:, ::1] dirs, const double[::1] t, const double[::1] across,
              double[:, :, :, ::1] out):
    """Profile nodes of ``bar_edges.refine_center_edges``: for bar ``b`` (direction ``dirs[b]``, unit), along-position
    ``t[k]`` and across-offset ``across[m]`` from the crossing ``(cx, cy)``, ``out[b, k, m]`` =
    ``c + t[k] * dir + across[m] * normal`` (normal: the direction turned by +90 deg), in that order of sums."""
    cdef Py_ssize_t b, k, m
    cdef double dx, dy, nx, ny
    with nogil:
        for b in range(dirs.shape[0]):
            dx = dirs[b, 0]
            dy = dirs[b, 1]
            nx = -dy
            ny = dx
            for k in range(t.shape[0]):
                for m in range(across.shape[0]):
                    out[b, k, m, 0] = (cx + t[k] * dx) + across[m] * nx
                    out[b, k, m, 1] = (cy + t[k] * dy) + across[m] * ny


def bar_edge_line(const unsigned char[:, ::1] gray, const double[:, :, ::1] q3, const double[::1] t, double h,
                  double R, double min_bar_px, Py_ssize_t min_points, double w_lo, double w_hi, Py_ssize_t max_samples):
    """One bar's edge midline from its profiles (``bar_edges.refine_center_edges``, per bar): ``(status, a, b)``.

    ``q3`` (P, 3, 2) are the profiles' start, middle and end in image pixels (NaN off the image), ``t`` their
    along-positions, ``h`` their half-length (patch px). The bar's width across in the image is the median
    span of the profiles over ``2 h`` patch px times ``0.2 R``; ``status`` is 1 if it is under ``min_bar_px``,
    2 if fewer than ``min_points`` profiles lie in the frame or no edge line is found (``edge_line``), else 0
    with the across-offset ``a + b * along`` of the bar's centre line.
    """
    cdef Py_ssize_t P = q3.shape[0], m = 0, p, k, n_s
    spans_a = np.zeros(max(P, 1))
    cdef double[::1] spans = spans_a
    cdef double v, across = 0.0, step
    for p in range(P):
        v = hypot(q3[p, 2, 0] - q3[p, 0, 0], q3[p, 2, 1] - q3[p, 0, 1])
        if isfinite(v):
            spans[m] = v
            m += 1
    if m:
        across = median_of(&spans[0], m) / (2 * h)
    if 0.2 * R * across < min_bar_px:
        return 1, 0.0, 0.0
    n_s = <Py_ssize_t>min(<double>max_samples, 2 * ceil(2 * h * across / 2) + 1)  # ~0.5 image px per sample
    prof_a, keep_a = bar_profiles(gray, q3, n_s)
    keep = keep_a
    k = int(np.count_nonzero(keep))
    if k < min_points:
        return 2, 0.0, 0.0
    rows = np.ascontiguousarray(prof_a[keep])
    tk = np.ascontiguousarray(np.asarray(t)[keep])
    step = 2 * h / (n_s - 1)
    good, a, b = edge_line(rows, tk, step, <Py_ssize_t>floor(w_lo * R / step), <Py_ssize_t>ceil(w_hi * R / step),
                           0.01 * R, min_points)
    if not good:
        return 2, 0.0, 0.0
    return 0, a, b
