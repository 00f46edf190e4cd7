# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True, embedsignature=True
"""Compiled per-point kernels (Cython) for the camera models and the lookup-table undistorter.

Compiled callers ``cimport fisheye._kernels`` for ``kb_project_c``, ``lut_point_c`` and the copies of small matrices
and vectors in any layout, ``mat3_c`` and ``kb4_c`` (``_kernels.pxd``).
"""

from libc.math cimport INFINITY, NAN, cos, fabs, sin, sqrt

__all__ = ["lut_undistort", "lut_point", "forward_map_kb", "kb_project", "kb_unproject"]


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
