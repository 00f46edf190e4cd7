# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True, embedsignature=True
"""Compiled kernel (Cython) of ``ellipse_fit.fit_ellipse``: the least-squares fits of ``cv2.fitEllipse`` through
their normal equations."""

from libc.math cimport M_PI, atan2, fabs, isfinite, sin, sqrt

__all__ = ["fit_ellipse_kernel"]

cdef double _FLT_EPSILON = 1.1920929e-07
#: a normal-equation pivot below this share of its diagonal: ill-conditioned, left to OpenCV's SVD
cdef double _MIN_PIVOT = 1e-10


cdef inline bint _cholesky_solve(double* M, double* r, int n) noexcept nogil:
    """Solve the symmetric positive definite ``M[:n, :n] x = r[:n]`` (``M`` 5 x 5, row-major) in place (``r``
    becomes ``x``); False if a pivot is not clearly positive."""
    cdef int i, j, k
    cdef double d, s
    for j in range(n):
        d = M[j * 5 + j]
        for k in range(j):
            d -= M[j * 5 + k] * M[j * 5 + k]
        if not d > _MIN_PIVOT * M[j * 5 + j]:
            return False
        d = sqrt(d)
        M[j * 5 + j] = d
        for i in range(j + 1, n):
            s = M[i * 5 + j]
            for k in range(j):
                s -= M[i * 5 + k] * M[j * 5 + k]
            M[i * 5 + j] = s / d
    for i in range(n):  # L y = r
        s = r[i]
        for k in range(i):
            s -= M[i * 5 + k] * r[k]
        r[i] = s / M[i * 5 + i]
    for i in range(n - 1, -1, -1):  # L^T x = y
        s = r[i]
        for k in range(i + 1, n):
            s -= M[k * 5 + i] * r[k]
        r[i] = s / M[i * 5 + i]
    return True


def fit_ellipse_kernel(const float[:, ::1] pts):
    """``(ok, cx, cy, width, height, angle_deg, swapped)`` of float32 points (N, 2), N >= 5.

    As ``cv2.fitEllipse``: the centroid and the points about it in float32, scaled so that their absolute
    coordinates sum to 100; ``-x^2 a - y^2 b - xy c + x d + y e = 10^4`` in least squares; the centre where the
    conic's gradient vanishes; ``a (x - x0)^2 + b (y - y0)^2 + c (x - x0)(y - y0) = 1`` refitted about it. Width
    is the smaller axis; ``swapped`` tells that the fit's first axis was the larger (OpenCV sets the angle only
    then). ``ok`` is False for an ill-conditioned fit or a degenerate conic.
    """
    cdef Py_ssize_t n = pts.shape[0], i
    cdef int a, b
    # float32 as the reference outputs computed it: the centroid, the points about it, and the sum of a point's
    # two absolute offsets
    cdef float cx = 0.0, cy = 0.0, ax, ay
    cdef double s = 0.0, scale, px, py, a00, a01, a11, det, x0, y0, ang, t, ra, rb, w, h, deg, ex, ey
    cdef double M[25]
    cdef double r[5]
    cdef double row[5]
    cdef double M3[25]
    cdef double g[5]
    cdef bint swapped
    with nogil:
        for i in range(n):
            cx += pts[i, 0]
            cy += pts[i, 1]
        cx = cx / <float>n
        cy = cy / <float>n
        for i in range(n):
            ax = <float>(pts[i, 0] - cx)
            ay = <float>(pts[i, 1] - cy)
            s += <float>((ax if ax >= 0 else -ax) + (ay if ay >= 0 else -ay))
        scale = 100.0 / (s if s > _FLT_EPSILON else _FLT_EPSILON)
        for a in range(25):
            M[a] = 0.0
            M3[a] = 0.0
        for a in range(5):
            r[a] = 0.0
            g[a] = 0.0
        for i in range(n):
            px = <double>(<float>(pts[i, 0] - cx)) * scale
            py = <double>(<float>(pts[i, 1] - cy)) * scale
            row[0] = -px * px
            row[1] = -py * py
            row[2] = -px * py
            row[3] = px
            row[4] = py
            for a in range(5):
                r[a] += row[a] * 10000.0
                for b in range(a + 1):
                    M[a * 5 + b] += row[a] * row[b]
    if not _cholesky_solve(M, r, 5):
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, False
    a00, a01, a11 = 2.0 * r[0], r[2], 2.0 * r[1]  # the gradient: [[2a, c], [c, 2b]] (x0, y0) = (d, e)
    det = a00 * a11 - a01 * a01
    if det == 0.0 or not isfinite(det):
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, False
    x0 = (r[3] * a11 - a01 * r[4]) / det
    y0 = (a00 * r[4] - a01 * r[3]) / det
    with nogil:
        for i in range(n):
            px = <double>(<float>(pts[i, 0] - cx)) * scale - x0
            py = <double>(<float>(pts[i, 1] - cy)) * scale - y0
            row[0] = px * px
            row[1] = py * py
            row[2] = px * py
            for a in range(3):
                g[a] += row[a]
                for b in range(a + 1):
                    M3[a * 5 + b] += row[a] * row[b]
    if not _cholesky_solve(M3, g, 3):
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, False
    ang = -0.5 * atan2(g[2], g[1] - g[0])
    t = g[2] / sin(-2.0 * ang) if fabs(g[2]) > 1e-8 else g[1] - g[0]
    ra = fabs(g[0] + g[1] - t)
    if ra > 1e-8:
        ra = sqrt(2.0 / ra)
    rb = fabs(g[0] + g[1] + t)
    if rb > 1e-8:
        rb = sqrt(2.0 / rb)
    w = <double>(<float>(ra * 2.0 / scale))
    h = <double>(<float>(rb * 2.0 / scale))
    deg = ang * 180.0 / M_PI
    swapped = w > h
    if swapped:
        w, h = h, w
        deg = 90.0 + deg
    ex = <double>(<float>(<float>(x0 / scale) + cx))
    ey = <double>(<float>(<float>(y0 / scale) + cy))
    return True, ex, ey, w, h, <double>(<float>deg), swapped
