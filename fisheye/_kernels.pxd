# Per-point camera functions for other compiled loops: ``cimport fisheye._kernels``.
from libc.math cimport atan2, sqrt


cdef inline bint kb_project_c(double X, double Y, double Z, const double* K, const double* D,
                              double theta_max, double* u, double* v) noexcept nogil:
    """One camera-frame point through the Kannala-Brandt model into ``u``, ``v``; False beyond theta_max. ``K``:
    the 3 x 3 intrinsics, row-major; ``D``: k1..k4."""
    cdef double r = sqrt(X * X + Y * Y)
    cdef double th = atan2(r, Z)
    cdef double t2, rho, s, x, y
    if th > theta_max or (r == 0.0 and Z <= 0.0):
        u[0] = 0.0
        v[0] = 0.0
        return False
    t2 = th * th
    rho = th * (1 + t2 * (D[0] + t2 * (D[1] + t2 * (D[2] + t2 * D[3]))))
    s = rho / r if r > 0 else 0.0
    x = X * s
    y = Y * s
    u[0] = K[0] * x + K[1] * y + K[2]
    v[0] = K[4] * y + K[5]
    return True


cdef inline bint lut_point_c(double u, double v, const double* table, Py_ssize_t n, double inv_step, double fx_inv,
                             double fy_inv, double cx, double cy, double skew, double* x, double* y) noexcept nogil:
    """One pixel through the lookup table (``n`` entries) into normalised ``x``, ``y``; False outside the table."""
    cdef double wy = (v - cy) * fy_inv
    cdef double wx = (u - cx - skew * wy) * fx_inv
    cdef double t = (wx * wx + wy * wy) * inv_step
    cdef Py_ssize_t k
    cdef double f, s
    if t < n - 1:
        k = <Py_ssize_t>t
        f = t - k
        s = table[k] + f * (table[k + 1] - table[k])
        x[0] = wx * s
        y[0] = wy * s
        return True
    x[0] = 0.0
    y[0] = 0.0
    return False


cdef inline void mat3_c(const double[:, :] A, double* out) except *:
    """A 3 x 3 matrix in any memory layout, row-major, into ``out``; ValueError for another shape."""
    if A.shape[0] != 3 or A.shape[1] != 3:
        raise ValueError(f"expected a 3 x 3 matrix, got {A.shape[0]} x {A.shape[1]}")
    cdef int i, j
    for i in range(3):
        for j in range(3):
            out[3 * i + j] = A[i, j]


cdef inline void kb4_c(const double[:] D, double* out) except *:
    """Kannala-Brandt's k1..k4 (of a vector in any layout) into ``out``; ValueError for fewer."""
    if D.shape[0] < 4:
        raise ValueError(f"expected the 4 Kannala-Brandt coefficients, got {D.shape[0]}")
    cdef int i
    for i in range(4):
        out[i] = D[i]
