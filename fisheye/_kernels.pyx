# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True, embedsignature=True
"""Compiled per-point kernels (Cython) for the camera models and the lookup-table undistorter.

Compiled callers ``cimport fisheye._kernels`` for ``kb_project_c``, ``lut_point_c`` and the copies of small matrices
and vectors in any layout, ``mat3_c`` and ``kb4_c`` (``_kernels.pxd``).
"""

from libc.math cimport INFINITY, NAN, cos, fabs, fabsf, nearbyint, sin, sqrt

__all__ = ["lut_undistort", "lut_point", "forward_map_kb", "kb_project", "kb_unproject", "remap_linear", "warp_linear"]


def kb_project(double X, double Y, double Z, const double[:, :] K, const double[:] D, double theta_max):
    """One camera-frame point through the Kannala-Brandt model: (u, v, ok); atan2, valid to theta_max."""
    cdef double u, v
    cdef double Kp[9]
    cdef double Dp[4]
    mat3_c(K, Kp)
    kb4_c(D, Dp)
    cdef bint ok = kb_project_c(X, Y, Z, Kp, Dp, theta_max, &u, &v)
    return u, v, ok


def kb_unproject(const double[:, ::1] pts, double[:, ::1] out, const double[:, :] K, const double[:] D,
                 double theta_max, double rho_max, long iters, double tol):
    """Pixels (N, 2) -> unit rays ``out`` (N, 3): Newton inverse of the Kannala-Brandt radius, per point.

    The same iteration, stopping rule and validity test as ``KannalaBrandt._solve_theta``
    (start at min(rho, theta_max), steps clipped to [0, theta_max], converged when a step is
    below ``tol``, valid when the residual is below 1e-9 and rho within ``rho_max``); NaN rows
    where invalid.
    """
    cdef double Dp[4]
    kb4_c(D, Dp)
    if K.shape[0] != 3 or K.shape[1] != 3:
        raise ValueError(f"expected a 3 x 3 matrix, got {K.shape[0]} x {K.shape[1]}")
    cdef double k1 = Dp[0], k2 = Dp[1], k3 = Dp[2], k4 = Dp[3]
    cdef double x, y, rho, th, t2, f, df, step, t, resid, s
    cdef bint done
    cdef Py_ssize_t i
    cdef long it
    with nogil:
        for i in range(pts.shape[0]):
            y = (pts[i, 1] - K[1, 2]) / K[1, 1]
            x = (pts[i, 0] - K[0, 2] - K[0, 1] * y) / K[0, 0]
            rho = sqrt(x * x + y * y)
            th = min(rho, theta_max)
            done = False
            for it in range(iters):
                t2 = th * th
                f = th * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)))) - rho
                df = 1 + t2 * (3 * k1 + t2 * (5 * k2 + t2 * (7 * k3 + t2 * 9 * k4)))
                step = f / df if df != 0.0 else (INFINITY if f > 0 else (-INFINITY if f < 0 else NAN))
                t = th - step
                if t < 0.0:
                    t = 0.0
                elif t > theta_max:
                    t = theta_max
                th = t
                if fabs(step) < tol:
                    done = True
                    break
            t2 = th * th
            resid = fabs(th * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)))) - rho)
            if done and resid < 1e-9 and rho <= rho_max * (1 + 1e-12):
                s = sin(th) / rho if rho > 0 else 1.0
                out[i, 0] = x * s
                out[i, 1] = y * s
                out[i, 2] = cos(th)
            else:
                out[i, 0] = NAN
                out[i, 1] = NAN
                out[i, 2] = NAN


def lut_point(double u, double v, const double[::1] table, double inv_step, double fx_inv, double fy_inv,
              double cx, double cy, double skew):
    """One pixel through the lookup table: normalised ``(x, y, ok)``, ``ok`` False outside the table."""
    cdef double x, y
    cdef bint ok = lut_point_c(u, v, &table[0], table.shape[0], inv_step, fx_inv, fy_inv, cx, cy, skew, &x, &y)
    return x, y, ok


def lut_undistort(const double[:, ::1] pts, double[:, ::1] out, const double[::1] table, double inv_step,
                  double fx_inv, double fy_inv, double cx, double cy, double skew):
    """``out[i] = w_i * scale(|w_i|^2)`` with ``w = K^-1 p``; NaN outside the table."""
    cdef Py_ssize_t i
    cdef double x, y
    with nogil:
        for i in range(pts.shape[0]):
            if lut_point_c(pts[i, 0], pts[i, 1], &table[0], table.shape[0], inv_step, fx_inv, fy_inv, cx, cy, skew, &x, &y):
                out[i, 0] = x
                out[i, 1] = y
            else:
                out[i, 0] = NAN
                out[i, 1] = NAN


def forward_map_kb(float[:, ::1] map_x, float[:, ::1] map_y, const double[:, :] kinv, const double[:, :] k,
                   const double[:] d, double theta_max):
    """For each output pixel of a pinhole view, the source pixel in a Kannala-Brandt image."""
    cdef Py_ssize_t h = map_x.shape[0], w = map_x.shape[1], u, v
    cdef double X, Y, Z, pu, pv
    cdef double Kp[9]
    cdef double Dp[4]
    mat3_c(k, Kp)
    kb4_c(d, Dp)
    with nogil:
        for v in range(h):
            for u in range(w):
                X = kinv[0, 0] * u + kinv[0, 1] * v + kinv[0, 2]
                Y = kinv[1, 0] * u + kinv[1, 1] * v + kinv[1, 2]
                Z = kinv[2, 0] * u + kinv[2, 1] * v + kinv[2, 2]
                if kb_project_c(X, Y, Z, Kp, Dp, theta_max, &pu, &pv):
                    map_x[v, u] = <float>pu
                    map_y[v, u] = <float>pv
                else:
                    map_x[v, u] = -1.0
                    map_y[v, u] = -1.0


cdef inline unsigned char _bilinear(const unsigned char* base, Py_ssize_t s0, Py_ssize_t s1, Py_ssize_t w,
                                    Py_ssize_t h, float x, float y, bint replicate) noexcept nogil:
    """One bilinear sample at ``(x, y)``: OpenCV 5's ``INTER_LINEAR`` arithmetic (see ``remap_linear``)."""
    cdef Py_ssize_t x0, y0, xa, xb, ya, yb
    cdef float fx, fy, p00, p01, p10, p11, top, bot, v
    cdef const unsigned char* row0
    cdef double vd
    cdef long r
    if not (fabsf(x) < 1e7):
        x = -1e7
    if not (fabsf(y) < 1e7):
        y = -1e7
    x0 = <Py_ssize_t>x  # floor: truncation, one less below zero (exact for |x| < 1e7)
    if <float>x0 > x:
        x0 -= 1
    fx = x - <float>x0
    y0 = <Py_ssize_t>y
    if <float>y0 > y:
        y0 -= 1
    fy = y - <float>y0
    if 0 <= x0 < w - 1 and 0 <= y0 < h - 1:
        row0 = base + y0 * s0 + x0 * s1
        p00 = row0[0]
        p01 = row0[s1]
        p10 = row0[s0]
        p11 = row0[s0 + s1]
    elif replicate:
        xa = 0 if x0 < 0 else (w - 1 if x0 > w - 1 else x0)
        xb = 0 if x0 + 1 < 0 else (w - 1 if x0 + 1 > w - 1 else x0 + 1)
        ya = 0 if y0 < 0 else (h - 1 if y0 > h - 1 else y0)
        yb = 0 if y0 + 1 < 0 else (h - 1 if y0 + 1 > h - 1 else y0 + 1)
        p00 = base[ya * s0 + xa * s1]
        p01 = base[ya * s0 + xb * s1]
        p10 = base[yb * s0 + xa * s1]
        p11 = base[yb * s0 + xb * s1]
    else:
        p00 = base[y0 * s0 + x0 * s1] if 0 <= x0 < w and 0 <= y0 < h else 0.0
        p01 = base[y0 * s0 + (x0 + 1) * s1] if 0 <= x0 + 1 < w and 0 <= y0 < h else 0.0
        p10 = base[(y0 + 1) * s0 + x0 * s1] if 0 <= x0 < w and 0 <= y0 + 1 < h else 0.0
        p11 = base[(y0 + 1) * s0 + (x0 + 1) * s1] if 0 <= x0 + 1 < w and 0 <= y0 + 1 < h else 0.0
    top = p00 + fx * (p01 - p00)
    bot = p10 + fx * (p11 - p10)
    v = top + fy * (bot - top)
    vd = <double>v + 0.5  # exact: v has 24 bits and is under 2**9
    r = <long>vd
    if <double>r == vd and (r & 1):
        r -= 1  # half to even
    return 0 if r < 0 else (255 if r > 255 else <unsigned char>r)


def remap_linear(const unsigned char[:, :] img, const float[:, ::1] map_x, const float[:, ::1] map_y,
                 unsigned char[:, ::1] out, bint replicate):
    """Bilinear samples of a gray image at ``(map_x, map_y)`` into ``out``, in single precision.

    Per sample: ``top = p00 + fx * (p01 - p00)``, ``bottom = p10 + fx * (p11 - p10)``,
    ``top + fy * (bottom - top)``, rounded half to even and saturated to 0..255. Neighbours outside
    the image take the nearest edge pixel (``replicate``) or 0; a coordinate that is NaN or beyond
    1e7 px counts as far outside. The same arithmetic, in the same order, as OpenCV 5's ``cv2.remap``
    with ``INTER_LINEAR`` (OpenCV 4 rounds the weights to 1/32 first).
    """
    cdef Py_ssize_t h = img.shape[0], w = img.shape[1], rows = out.shape[0], cols = out.shape[1], i, j
    cdef Py_ssize_t s0 = img.strides[0], s1 = img.strides[1]
    cdef const unsigned char* base = &img[0, 0]
    cdef const float* px
    cdef const float* py
    cdef unsigned char* po
    with nogil:
        for i in range(rows):
            px = &map_x[i, 0]
            py = &map_y[i, 0]
            po = &out[i, 0]
            for j in range(cols):
                po[j] = _bilinear(base, s0, s1, w, h, px[j], py[j], replicate)


def warp_linear(const unsigned char[:, :] img, const double[:, :] M, unsigned char[:, ::1] out,
                unsigned char[:, ::1] valid):
    """``out[i, j]``: the bilinear sample (``remap_linear``, edge pixels replicated) at ``M @ (j, i, 1)``
    (homogeneous, divided in double precision, rounded to single); ``valid[i, j]``: 1 where that point rounds
    (half to even) to a pixel of the image. Returns the number of valid pixels."""
    cdef Py_ssize_t h = img.shape[0], w = img.shape[1], n = out.shape[0], m = out.shape[1], i, j
    cdef Py_ssize_t s0 = img.strides[0], s1 = img.strides[1]
    cdef const unsigned char* base = &img[0, 0]
    cdef double a0 = M[0, 0], a1 = M[0, 1], a2 = M[0, 2], b0 = M[1, 0], b1 = M[1, 1], b2 = M[1, 2]
    cdef double c0 = M[2, 0], c1 = M[2, 1], c2 = M[2, 2], X, Y, Z, rx, ry
    cdef Py_ssize_t count = 0
    cdef bint ok
    with nogil:
        for i in range(n):
            for j in range(m):
                Z = (c1 * i + c2) + c0 * j  # OpenCV's order of the sums
                Z = 1.0 / Z if Z != 0.0 else 0.0
                X = ((a1 * i + a2) + a0 * j) * Z
                Y = ((b1 * i + b2) + b0 * j) * Z
                out[i, j] = _bilinear(base, s0, s1, w, h, <float>X, <float>Y, True)
                rx = nearbyint(X)
                ry = nearbyint(Y)
                ok = 0.0 <= rx < w and 0.0 <= ry < h
                valid[i, j] = ok
                count += ok
    return count
