# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True, embedsignature=True
"""Compiled kernels (Cython) of the rectification: patch maps through the lens, radial edges, the two-circle frame."""

import numpy as np

from libc.math cimport M_PI, NAN, acos, cbrt, cos, fabs, isnan, rint, sin, sqrt
from libc.stdlib cimport free, malloc

from crossdet.detector._sampling cimport Image, bilinear, image_of
from fisheye._kernels cimport kb4_c, kb_project_c, lut_point_c, mat3_c

__all__ = ["conic_of", "patch_map_kb", "patch_map_kb_coarse", "project_patch_points", "radial_edges",
           "radial_edges_mapped", "send_line_to_infinity", "two_circle_back", "two_circle_line", "vanishing_line",
           "virtual_from_lut"]

# small matrices and vectors in any memory layout (copied into C arrays once per call); the per-point helpers take
# pointers: a memoryview argument costs a reference count per call
ctypedef const double[:, :] mat_t
ctypedef const double[:] vec_t


cdef inline void _view_and_lens(mat_t M, mat_t R, mat_t K, vec_t D, double* Mp, double* Rp, double* Kp,
                                double* Dp) except *:
    """The patch frame ``M``, the view's rotation ``R`` and the lens' ``K`` and ``D`` into C arrays."""
    mat3_c(M, Mp)
    mat3_c(R, Rp)
    mat3_c(K, Kp)
    kb4_c(D, Dp)


cdef inline bint _project_point(const double* M, double x, double y, const double* R, double f, const double* K,
                                const double* D, double theta_max, double* u, double* v) noexcept nogil:
    """Patch point (x, y) -(M)-> virtual view -(R, f)-> ray -(Kannala-Brandt)-> (u, v); not bounded by the frame."""
    cdef double q2 = M[6] * x + M[7] * y + M[8]
    cdef double vx, vy, X, Y, Z
    if q2 <= 0:
        u[0] = 0.0
        v[0] = 0.0
        return False
    vx = (M[0] * x + M[1] * y + M[2]) / q2 / f
    vy = (M[3] * x + M[4] * y + M[5]) / q2 / f
    X = R[0] * vx + R[1] * vy + R[2]
    Y = R[3] * vx + R[4] * vy + R[5]
    Z = R[6] * vx + R[7] * vy + R[8]
    return kb_project_c(X, Y, Z, K, D, theta_max, u, v)


cdef inline bint _in_frame(double u, double v, Py_ssize_t W, Py_ssize_t H) noexcept nogil:
    return -0.5 <= u <= W - 0.5 and -0.5 <= v <= H - 0.5


cdef inline bint _map_point(const double* M, double x, double y, const double* R, double f, const double* K,
                            const double* D, double theta_max, Py_ssize_t W, Py_ssize_t H, double* u,
                            double* v) noexcept nogil:
    if not _project_point(M, x, y, R, f, K, D, theta_max, u, v) or not _in_frame(u[0], v[0], W, H):
        u[0] = 0.0
        v[0] = 0.0
        return False
    return True


cdef inline int _map_pixel(const double* M, Py_ssize_t i, Py_ssize_t j, const double* R, double f, const double* K,
                           const double* D, double theta_max, Py_ssize_t W, Py_ssize_t H, float* mx, float* my,
                           Py_ssize_t n) noexcept nogil:
    """Exact map of patch pixel (i, j) into ``mx, my`` (n x n, -10 where invalid); 1 if valid, else 0."""
    cdef double u, v
    if _map_point(M, <double>j, <double>i, R, f, K, D, theta_max, W, H, &u, &v):
        mx[i * n + j] = <float>u
        my[i * n + j] = <float>v
        return 1
    mx[i * n + j] = -10.0
    my[i * n + j] = -10.0
    return 0


def patch_map_kb(mat_t M, mat_t R, double f, mat_t K, vec_t D, double theta_max, Py_ssize_t W, Py_ssize_t H,
                 float[:, ::1] mx, float[:, ::1] my):
    """Source pixels of a canonical patch: patch pixel -(M)-> virtual view -(R, f)-> ray -(Kannala-Brandt)-> pixel.

    Writes ``mx, my`` (float32, n x n); -10 where the ray is invalid or falls outside the W x H frame.
    Returns the number of valid pixels.
    """
    cdef Py_ssize_t n = mx.shape[0], i, j
    cdef long valid = 0
    cdef double Mp[9]
    cdef double Rp[9]
    cdef double Kp[9]
    cdef double Dp[4]
    _view_and_lens(M, R, K, D, Mp, Rp, Kp, Dp)
    with nogil:
        for i in range(n):
            for j in range(n):
                valid += _map_pixel(Mp, i, j, Rp, f, Kp, Dp, theta_max, W, H, &mx[0, 0], &my[0, 0], n)
    return valid


cdef void _node_bends(const double* cx, const double* cy, const unsigned char* ok_n, double* bj, double* bi,
                      Py_ssize_t m) noexcept nogil:
    """|second difference| (u plus v) of the node map at each node along j (``bj``) and i (``bi``);
    -1 where a neighbour is missing (grid border, invalid node)."""
    cdef Py_ssize_t i, j
    for i in range(m):
        for j in range(m):
            bj[(i) * m + j] = -1.0
            bi[(i) * m + j] = -1.0
            if not ok_n[(i) * m + j]:
                continue
            if 0 < j < m - 1 and ok_n[(i) * m + j - 1] and ok_n[(i) * m + j + 1]:
                bj[(i) * m + j] = (fabs(cx[(i) * m + j - 1] - 2.0 * cx[(i) * m + j] + cx[(i) * m + j + 1])
                            + fabs(cy[(i) * m + j - 1] - 2.0 * cy[(i) * m + j] + cy[(i) * m + j + 1]))
            if 0 < i < m - 1 and ok_n[(i - 1) * m + j] and ok_n[(i + 1) * m + j]:
                bi[(i) * m + j] = (fabs(cx[(i - 1) * m + j] - 2.0 * cx[(i) * m + j] + cx[(i + 1) * m + j])
                            + fabs(cy[(i - 1) * m + j] - 2.0 * cy[(i) * m + j] + cy[(i + 1) * m + j]))


cdef inline bint _beyond_edge(const double* cx, const double* cy, const unsigned char* ok_n, Py_ssize_t m,
                              double e0, double e1, double e2, double e3, Py_ssize_t a, Py_ssize_t b, Py_ssize_t W,
                              Py_ssize_t H) noexcept nogil:
    """The four nodes of cell (a, b) (of the m x m node grids) lie beyond one and the same frame edge, farther than
    the map can bend between them: by more than one pixel plus the largest bend of the cell's edges (``e0..e3``,
    eight times the bilinear error bound)."""
    cdef double margin, u0, u1, u2, u3, v0, v1, v2, v3, lo_u, hi_u, lo_v, hi_v
    cdef Py_ssize_t k = a * m + b
    if not (ok_n[k] and ok_n[k + m] and ok_n[k + 1] and ok_n[k + m + 1]):
        return False
    if min(e0, e1, e2, e3) < 0.0:
        return False  # a bend unknown (grid border next to a missing node)
    margin = 1.0 + max(e0, e1, e2, e3)
    u0 = cx[k]
    u1 = cx[k + m]
    u2 = cx[k + 1]
    u3 = cx[k + m + 1]
    v0 = cy[k]
    v1 = cy[k + m]
    v2 = cy[k + 1]
    v3 = cy[k + m + 1]
    lo_u = -0.5 - margin
    hi_u = W - 0.5 + margin
    lo_v = -0.5 - margin
    hi_v = H - 0.5 + margin
    return ((u0 < lo_u and u1 < lo_u and u2 < lo_u and u3 < lo_u) or (u0 > hi_u and u1 > hi_u and u2 > hi_u and u3 > hi_u)
            or (v0 < lo_v and v1 < lo_v and v2 < lo_v and v3 < lo_v) or (v0 > hi_v and v1 > hi_v and v2 > hi_v and v3 > hi_v))


cdef inline void _fill(float* mx, float* my, Py_ssize_t n, Py_ssize_t r0, Py_ssize_t r1, Py_ssize_t c0, Py_ssize_t c1,
                       Py_ssize_t h, double u00, double v00, double u01, double v01, double u10, double v10, double u11,
                       double v11) noexcept nogil:
    """Bilinear fill of rows r0..r1-1, columns c0..c1-1 from the map at (r0, c0), (r0, c0 + h), (r0 + h, c0), (r0 + h, c0 + h)."""
    cdef double inv = 1.0 / h, k, ul, vl, sx, sy
    cdef Py_ssize_t i, j, t
    for i in range(r0, r1):
        k = (i - r0) * inv
        ul = u00 + k * (u10 - u00)
        vl = v00 + k * (v10 - v00)
        sx = (u01 + k * (u11 - u01) - ul) * inv
        sy = (v01 + k * (v11 - v01) - vl) * inv
        for j in range(c0, c1):
            t = j - c0
            mx[i * n + j] = <float>(ul + t * sx)
            my[i * n + j] = <float>(vl + t * sy)


def patch_map_kb_coarse(mat_t M, Py_ssize_t step, double tol, double tol_patch, mat_t R, double f, mat_t K, vec_t D,
                        double theta_max, Py_ssize_t W, Py_ssize_t H, float[:, ::1] mx, float[:, ::1] my):
    """``patch_map_kb`` evaluated on a grid every ``step`` pixels and interpolated bilinearly cell by cell.

    Bilinear interpolation reproduces a map's constant, linear and ``x*y`` terms; its error
    comes from the bend along the grid lines, at most an eighth of the second difference
    of the nodes. A cell is interpolated when its four nodes fall in the frame (so does the
    whole cell: the frame is convex) and that bound, taken from the second differences of
    the exact nodes along its four edges, is within ``tol`` image pixels or ``tol_patch`` patch
    pixels, whichever is larger (large rings: the patch samples the image coarser than an image
    pixel, and its own positions need no finer than that). A cell whose four nodes lie beyond the same frame edge,
    farther than the map bends there, is off the frame. Any other cell (the lens' or the
    frame's edge runs through it, or the map bends too much) is evaluated pixel by pixel, so
    the valid pixels are exactly the exact map's. Same output and return value (the number
    of valid pixels) as ``patch_map_kb``.
    """
    cdef Py_ssize_t n = mx.shape[0]
    cdef Py_ssize_t m = (n - 1 + step - 1) // step + 1
    # scratch, m x m each: node maps, bends, split cells' edge midpoints (projected once; NaN: not yet)
    cdef double* dbuf = <double*>malloc(max(8 * m * m, 1) * sizeof(double))
    cdef unsigned char* ubuf = <unsigned char*>malloc(max(4 * m * m, 1))
    if dbuf == NULL or ubuf == NULL:
        free(dbuf)
        free(ubuf)
        raise MemoryError()
    cdef double* cx = dbuf
    cdef double* cy = dbuf + m * m
    cdef double* bj = dbuf + 2 * m * m
    cdef double* bi = dbuf + 3 * m * m
    cdef double* hu = dbuf + 4 * m * m  # midpoint of the grid edge from node (a, b) to (a, b + 1)
    cdef double* hv = dbuf + 5 * m * m
    cdef double* vu = dbuf + 6 * m * m  # midpoint of the grid edge from node (a, b) to (a + 1, b)
    cdef double* vv = dbuf + 7 * m * m
    cdef unsigned char* ok_n = ubuf
    cdef unsigned char* inside = ubuf + m * m
    cdef unsigned char* hk = ubuf + 2 * m * m
    cdef unsigned char* vk = ubuf + 3 * m * m
    cdef Py_ssize_t i, j, a, b, i0, i1, j0, j1, hh, q, aa, bb
    cdef double u, v, e0, e1, e2, e3, sc, lc, inv = 1.0 / step
    cdef double u00, v00, u01, v01, u10, v10, u11, v11, u12, v12, u21, v21, u02, v02, u20, v20, u22, v22
    cdef bint ok, smooth, k01, k10, k11, k12, k21
    cdef bint split = step % 2 == 0
    cdef long valid = 0
    cdef double Mp[9]
    cdef double Rp[9]
    cdef double Kp[9]
    cdef double Dp[4]
    _view_and_lens(M, R, K, D, Mp, Rp, Kp, Dp)
    cdef float* mxp = &mx[0, 0]
    cdef float* myp = &my[0, 0]
    with nogil:
        for i in range(4 * m * m):
            dbuf[4 * m * m + i] = NAN if i < m * m or 2 * m * m <= i < 3 * m * m else 0.0
            ubuf[i] = 0
        for i in range(m):
            for j in range(m):
                ok = _project_point(Mp, <double>(j * step), <double>(i * step), Rp, f, Kp, Dp, theta_max, &u, &v)
                cx[(i) * m + j] = u
                cy[(i) * m + j] = v
                ok_n[(i) * m + j] = ok
                inside[(i) * m + j] = ok and _in_frame(u, v, W, H)
        _node_bends(cx, cy, ok_n, bj, bi, m)
        for a in range(m - 1):
            i0 = a * step
            i1 = min(n if a == m - 2 else (a + 1) * step, n)
            for b in range(m - 1):
                j0 = b * step
                j1 = min(n if b == m - 2 else (b + 1) * step, n)
                e0 = max(bj[(a) * m + b], bj[(a) * m + b + 1])
                e1 = max(bj[(a + 1) * m + b], bj[(a + 1) * m + b + 1])
                e2 = max(bi[(a) * m + b], bi[(a + 1) * m + b])
                e3 = max(bi[(a) * m + b + 1], bi[(a + 1) * m + b + 1])
                if _beyond_edge(cx, cy, ok_n, m, e0, e1, e2, e3, a, b, W, H):
                    # all four nodes well beyond the same frame edge: the whole cell is off the frame
                    for i in range(i0, i1):
                        for j in range(j0, j1):
                            mx[i, j] = -10.0
                            my[i, j] = -10.0
                    continue
                smooth = inside[(a) * m + b] and inside[(a + 1) * m + b] and inside[(a) * m + b + 1] and inside[(a + 1) * m + b + 1]
                lc = 0.0
                if smooth:
                    # tolerance: tol image pixels or tol_patch patch pixels (sc image px each), whichever is larger
                    sc = (fabs(cx[(a) * m + b + 1] - cx[(a) * m + b]) + fabs(cy[(a) * m + b + 1] - cy[(a) * m + b])
                          + fabs(cx[(a + 1) * m + b] - cx[(a) * m + b]) + fabs(cy[(a + 1) * m + b] - cy[(a) * m + b])) * inv * 0.5
                    lc = 8.0 * max(tol, tol_patch * sc)
                    smooth = (e0 >= 0.0 and e1 >= 0.0 and e2 >= 0.0 and e3 >= 0.0
                              and e0 <= lc and e1 <= lc and e2 <= lc and e3 <= lc)
                if not smooth and split and lc > 0.0 and max(e0, e1, e2, e3) <= 4.0 * lc:
                    # bent, but within the tolerance at half the node spacing (second differences fall
                    # with its square): five more exact nodes, four half-size cells
                    hh = step // 2
                    for q in range(2):
                        aa = a + q
                        if isnan(hu[(aa) * m + b]):
                            hk[(aa) * m + b] = _map_point(Mp, <double>(j0 + hh), <double>(aa * step), Rp, f, Kp, Dp, theta_max,
                                                   W, H, &hu[(aa) * m + b], &hv[(aa) * m + b])
                    for q in range(2):
                        bb = b + q
                        if isnan(vu[(a) * m + bb]):
                            vk[(a) * m + bb] = _map_point(Mp, <double>(bb * step), <double>(i0 + hh), Rp, f, Kp, Dp, theta_max,
                                                   W, H, &vu[(a) * m + bb], &vv[(a) * m + bb])
                    u01 = hu[(a) * m + b]
                    v01 = hv[(a) * m + b]
                    k01 = hk[(a) * m + b]
                    u10 = vu[(a) * m + b]
                    v10 = vv[(a) * m + b]
                    k10 = vk[(a) * m + b]
                    k11 = _map_point(Mp, <double>(j0 + hh), <double>(i0 + hh), Rp, f, Kp, Dp, theta_max, W, H, &u11, &v11)
                    u12 = vu[(a) * m + b + 1]
                    v12 = vv[(a) * m + b + 1]
                    k12 = vk[(a) * m + b + 1]
                    u21 = hu[(a + 1) * m + b]
                    v21 = hv[(a + 1) * m + b]
                    k21 = hk[(a + 1) * m + b]
                    if k01 and k10 and k11 and k12 and k21:
                        u00 = cx[(a) * m + b]
                        v00 = cy[(a) * m + b]
                        u02 = cx[(a) * m + b + 1]
                        v02 = cy[(a) * m + b + 1]
                        u20 = cx[(a + 1) * m + b]
                        v20 = cy[(a + 1) * m + b]
                        u22 = cx[(a + 1) * m + b + 1]
                        v22 = cy[(a + 1) * m + b + 1]
                        _fill(mxp, myp, n, i0, i0 + hh, j0, j0 + hh, hh, u00, v00, u01, v01, u10, v10, u11, v11)
                        _fill(mxp, myp, n, i0, i0 + hh, j0 + hh, j1, hh, u01, v01, u02, v02, u11, v11, u12, v12)
                        _fill(mxp, myp, n, i0 + hh, i1, j0, j0 + hh, hh, u10, v10, u11, v11, u20, v20, u21, v21)
                        _fill(mxp, myp, n, i0 + hh, i1, j0 + hh, j1, hh, u11, v11, u12, v12, u21, v21, u22, v22)
                        valid += (i1 - i0) * (j1 - j0)
                        continue
                if not smooth:
                    for i in range(i0, i1):
                        for j in range(j0, j1):
                            valid += _map_pixel(Mp, i, j, Rp, f, Kp, Dp, theta_max, W, H, mxp, myp, n)
                    continue
                _fill(mxp, myp, n, i0, i1, j0, j1, step, cx[(a) * m + b], cy[(a) * m + b], cx[(a) * m + b + 1], cy[(a) * m + b + 1],
                      cx[(a + 1) * m + b], cy[(a + 1) * m + b], cx[(a + 1) * m + b + 1], cy[(a + 1) * m + b + 1])
                valid += (i1 - i0) * (j1 - j0)
    free(dbuf)
    free(ubuf)
    return valid


cdef inline double _strongest_step(const double* prof, double* g, Py_ssize_t n_r, Py_ssize_t span, double step,
                                   double r_lo, bint rising) noexcept nogil:
    """Radius (ring radii) of a spoke profile's strongest rising (or falling) step, the difference over ``span``
    samples, with a parabolic sub-sample peak; -1 unless the step exceeds 0.3 of the profile's range and that range
    10 gray levels, away from the profile's ends. ``g`` is scratch (``n_r - span``)."""
    cdef Py_ssize_t m = n_r - span, k, kb = 0
    cdef double lo = prof[0], hi = prof[0], spread, best = -1e18, d, gm, g0, gp, den, off
    for k in range(1, n_r):
        lo = min(lo, prof[k])
        hi = max(hi, prof[k])
    spread = hi - lo
    for k in range(m):
        d = prof[k + span] - prof[k]
        g[k] = d if rising else -d
        if g[k] > best:
            best = g[k]
            kb = k
    if not (0 < kb < m - 1 and best > 0.3 * max(spread, 1e-6) and spread > 10):
        return -1.0
    gm = g[kb - 1]
    g0 = g[kb]
    gp = g[kb + 1]
    den = gm - 2 * g0 + gp
    off = 0.5 * (gm - gp) / den if fabs(den) > 1e-9 else 0.0
    off = min(max(off, -1.0), 1.0)
    return r_lo + kb * step + (0.5 * span + off) * step


def radial_edges(const unsigned char[:, ::1] img, const unsigned char[:, ::1] valid, double c, double R, double r_lo,
                 double r_hi, Py_ssize_t rays, Py_ssize_t n_r, bint rising):
    """Strongest radial step per spoke of a canonical patch (see ``Patch.edge``).

    Samples ``n_r`` radii in [r_lo, r_hi] (ring radii) along ``rays`` spokes (bilinear,
    border replicated); a spoke counts if it stays on valid pixels, its step exceeds
    0.3 of its range and the range exceeds 10 gray levels. Returns (angles, radii)
    of the sub-pixel step positions (parabolic peak of the difference over ~1.5 px).
    """
    cdef Py_ssize_t n = img.shape[0], cnt = 0, a, k, xn, yn
    cdef double step = (r_hi - r_lo) / (n_r - 1)
    cdef Py_ssize_t span = max(1, <Py_ssize_t>rint(1.5 / (R * step)))
    out_a_a = np.zeros(rays, np.float64)
    out_r_a = np.zeros(rays, np.float64)
    cdef double[::1] out_a = out_a_a, out_r = out_r_a
    cdef double* prof = <double*>malloc(max(n_r, 1) * sizeof(double))
    cdef double* g = <double*>malloc(max(n_r, 1) * sizeof(double))
    if prof == NULL or g == NULL:
        free(prof)
        free(g)
        raise MemoryError()
    cdef double ang, ca, sa, r, x, y
    cdef bint ok
    cdef Image im = image_of(img)
    with nogil:
        for a in range(rays):
            ang = 2 * M_PI * a / rays
            ca = cos(ang)
            sa = sin(ang)
            ok = True
            for k in range(n_r):
                r = r_lo + k * step
                x = c + R * ca * r
                y = c + R * sa * r
                xn = min(max(<Py_ssize_t>rint(x), 0), n - 1)
                yn = min(max(<Py_ssize_t>rint(y), 0), n - 1)
                if not valid[yn, xn]:
                    ok = False
                    break
                prof[k] = bilinear(im, x, y)
            r = _strongest_step(prof, g, n_r, span, step, r_lo, rising) if ok else -1.0  # -1: off the image, no step
            if r < 0:
                continue
            out_a[cnt] = ang
            out_r[cnt] = r
            cnt += 1
    free(prof)
    free(g)
    return out_a_a[:cnt], out_r_a[:cnt]


cdef inline bint _unit_to_image(const double* G, double x, double y, bint camera, const double* R, double f,
                                const double* K, const double* D, double theta_max, double* u,
                                double* v) noexcept nogil:
    """Unit point (x, y) -(G)-> virtual view (-(R, f)-> ray -(Kannala-Brandt)-> pixel with ``camera``): (u, v, ok)."""
    cdef double q2
    if camera:
        return _project_point(G, x, y, R, f, K, D, theta_max, u, v)
    q2 = G[6] * x + G[7] * y + G[8]
    if q2 <= 0:
        u[0] = 0.0
        v[0] = 0.0
        return False
    u[0] = (G[0] * x + G[1] * y + G[2]) / q2
    v[0] = (G[3] * x + G[4] * y + G[5]) / q2
    return True


def radial_edges_mapped(const unsigned char[:, ::1] gray, mat_t G, bint camera, mat_t R, double f, mat_t K, vec_t D,
                        double theta_max, double res, double r_lo, double r_hi, Py_ssize_t rays, Py_ssize_t n_r,
                        bint rising):
    """``radial_edges`` sampled in the frame itself, without a canonical patch.

    Spoke ``a`` runs over unit points ``r (cos, sin)`` for r in [r_lo, r_hi]; unit points map to the
    virtual view through ``G`` and, with ``camera`` (Kannala-Brandt ``R, f, K, D, theta_max``), on to
    the frame; without, the virtual view is the frame. Each spoke's two ends and middle are mapped
    exactly and the samples between follow the quadratic through them (along a spoke the lens bends
    the image by far less than a pixel from it), read bilinearly from ``gray``. A spoke counts if all
    its samples fall on the frame; steps are found as in ``radial_edges`` with ``res`` px per ring radius.
    Returns the steps' points in the virtual view, (k, 2).
    """
    cdef Py_ssize_t H = gray.shape[0], W = gray.shape[1], cnt = 0, a, k
    cdef double step = (r_hi - r_lo) / (n_r - 1)
    cdef Py_ssize_t span = max(1, <Py_ssize_t>rint(1.5 / (res * step)))
    out_arr = np.zeros((rays, 2), np.float64)
    cdef double[:, ::1] out = out_arr
    cdef double* prof = <double*>malloc(max(n_r, 1) * sizeof(double))
    cdef double* g = <double*>malloc(max(n_r, 1) * sizeof(double))
    if prof == NULL or g == NULL:
        free(prof)
        free(g)
        raise MemoryError()
    cdef double r_mid = 0.5 * (r_lo + r_hi), ang, ca, sa, u0, v0, u1, v1, u2, v2, bu, bv, cu, cv, s, x, y, r, q2
    cdef bint ok0, ok1, ok2, ok
    cdef Image im = image_of(gray)
    cdef double Gp[9]
    cdef double Rp[9]
    cdef double Kp[9]
    cdef double Dp[4]
    if camera:
        _view_and_lens(G, R, K, D, Gp, Rp, Kp, Dp)
    else:
        mat3_c(G, Gp)
    with nogil:
        for a in range(rays):
            ang = 2 * M_PI * a / rays
            ca = cos(ang)
            sa = sin(ang)
            ok0 = _unit_to_image(Gp, ca * r_lo, sa * r_lo, camera, Rp, f, Kp, Dp, theta_max, &u0, &v0)
            ok1 = _unit_to_image(Gp, ca * r_mid, sa * r_mid, camera, Rp, f, Kp, Dp, theta_max, &u1, &v1)
            ok2 = _unit_to_image(Gp, ca * r_hi, sa * r_hi, camera, Rp, f, Kp, Dp, theta_max, &u2, &v2)
            if not (ok0 and ok1 and ok2):
                continue
            # p(s) = p1 + s (p2 - p0) / 2 + s^2 (p2 - 2 p1 + p0) / 2, s in [-1, 1]
            bu = 0.5 * (u2 - u0)
            bv = 0.5 * (v2 - v0)
            cu = 0.5 * (u2 - 2.0 * u1 + u0)
            cv = 0.5 * (v2 - 2.0 * v1 + v0)
            ok = True
            for k in range(n_r):
                s = 2.0 * k / (n_r - 1) - 1.0
                x = u1 + s * (bu + s * cu)
                y = v1 + s * (bv + s * cv)
                if not (-0.5 <= x <= W - 0.5 and -0.5 <= y <= H - 0.5):
                    ok = False
                    break
                prof[k] = bilinear(im, x, y)
            r = _strongest_step(prof, g, n_r, span, step, r_lo, rising) if ok else -1.0  # -1: off the image, no step
            if r < 0:
                continue
            x = ca * r
            y = sa * r
            q2 = G[2, 0] * x + G[2, 1] * y + G[2, 2]
            out[cnt, 0] = (G[0, 0] * x + G[0, 1] * y + G[0, 2]) / q2
            out[cnt, 1] = (G[1, 0] * x + G[1, 1] * y + G[1, 2]) / q2
            cnt += 1
    free(prof)
    free(g)
    return out_arr[:cnt]


cdef void _conic(double cx, double cy, double w, double h, double ang_deg, double[:, ::1] C) noexcept nogil:
    cdef double t = ang_deg * (M_PI / 180.0)
    cdef double c = cos(t), s = sin(t)
    cdef double ia = 4.0 / (w * w), ib = 4.0 / (h * h)
    cdef double a = c * c * ia + s * s * ib
    cdef double b = c * s * (ia - ib)
    cdef double d = s * s * ia + c * c * ib
    cdef double e = -(a * cx + b * cy)
    cdef double f = -(b * cx + d * cy)
    cdef double g = a * cx * cx + 2 * b * cx * cy + d * cy * cy - 1.0
    C[0, 0] = a
    C[0, 1] = b
    C[0, 2] = e
    C[1, 0] = b
    C[1, 1] = d
    C[1, 2] = f
    C[2, 0] = e
    C[2, 1] = f
    C[2, 2] = g


def conic_of(double cx, double cy, double w, double h, double ang_deg, double[:, ::1] C):
    """Symmetric conic matrix (into ``C``, 3x3) of the ellipse ((cx, cy), (w, h), ang) (see ``rectify.conic``)."""
    _conic(cx, cy, w, h, ang_deg, C)


cdef void _cubic_roots(double a, double b, double c, double* r) noexcept nogil:
    """Roots of x^3 + a x^2 + b x + c (Cardano) into ``r``: (re0, re1, re2, im) with ``im`` the imaginary part of the
    pair re1 +- i im (0 when all three are real)."""
    cdef double p = b - a * a / 3.0
    cdef double q = 2.0 * a * a * a / 27.0 - a * b / 3.0 + c
    cdef double sh = -a / 3.0
    cdef double disc = 0.25 * q * q + p * p * p / 27.0
    cdef double sq, u, v, m, arg, phi
    if disc > 0.0:
        sq = sqrt(disc)
        u = cbrt(-0.5 * q + sq)
        v = cbrt(-0.5 * q - sq)
        r[0] = u + v + sh
        r[1] = -0.5 * (u + v) + sh
        r[2] = -0.5 * (u + v) + sh
        r[3] = 0.5 * sqrt(3.0) * fabs(u - v)
        return
    if p >= 0.0:  # p = q = 0: a triple root
        r[0] = r[1] = r[2] = sh
        r[3] = 0.0
        return
    m = 2.0 * sqrt(-p / 3.0)
    arg = min(max(3.0 * q / (p * m), -1.0), 1.0)
    phi = acos(arg) / 3.0
    r[0] = m * cos(phi) + sh
    r[1] = m * cos(phi - 2.0 * M_PI / 3.0) + sh
    r[2] = m * cos(phi - 4.0 * M_PI / 3.0) + sh
    r[3] = 0.0


cdef bint _vanishing_line(const double[:, ::1] C1, const double[:, ::1] C2, double[::1] out) noexcept nogil:
    # adjugate of C2 (symmetric): C2^-1 = adj / det
    cdef double a = C2[0, 0], b = C2[0, 1], e = C2[0, 2]
    cdef double d = C2[1, 1], f = C2[1, 2], g = C2[2, 2]
    cdef double j00 = d * g - f * f
    cdef double j01 = e * f - b * g
    cdef double j02 = b * f - d * e
    cdef double j11 = a * g - e * e
    cdef double j12 = b * e - a * f
    cdef double j22 = a * d - b * b
    cdef double det = a * j00 + b * j01 + e * j02
    cdef double scale = max(fabs(a), fabs(b), fabs(d), fabs(e), fabs(f), fabs(g))
    cdef double inv[3][3]
    cdef double A[3][3]
    cdef double M[3][3]
    cdef double rt[4]
    cdef double tr, minors, detA, big, g0, g1, g2, lam, best, v0, v1, v2, x, y, z, nrm, c0, c1, l0, l1, l2, sc
    cdef int i, j, k, r, s
    if fabs(det) <= 1e-15 * scale * scale * scale:
        return False
    inv[0][0] = j00 / det
    inv[0][1] = j01 / det
    inv[0][2] = j02 / det
    inv[1][0] = j01 / det
    inv[1][1] = j11 / det
    inv[1][2] = j12 / det
    inv[2][0] = j02 / det
    inv[2][1] = j12 / det
    inv[2][2] = j22 / det
    with gil:  # numpy's matmul (BLAS), as the reference outputs computed it: the same bytes
        A_a = np.asarray(<double[:3, :3]>&inv[0][0]) @ np.asarray(C1)
        for i in range(3):
            for j in range(3):
                A[i][j] = A_a[i, j]
    tr = A[0][0] + A[1][1] + A[2][2]
    minors = (A[0][0] * A[1][1] - A[0][1] * A[1][0] + A[0][0] * A[2][2] - A[0][2] * A[2][0]
              + A[1][1] * A[2][2] - A[1][2] * A[2][1])
    detA = (A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) - A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0])
            + A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]))
    _cubic_roots(-tr, minors, -detA, rt)
    big = max(fabs(rt[0]), sqrt(rt[1] * rt[1] + rt[3] * rt[3]), sqrt(rt[2] * rt[2] + rt[3] * rt[3]))
    if rt[3] > 1e-6 * big:
        return False
    # the distinct root: the largest gap to its nearest neighbour
    g0 = min(fabs(rt[0] - rt[1]), fabs(rt[0] - rt[2]))
    g1 = min(fabs(rt[1] - rt[0]), fabs(rt[1] - rt[2]))
    g2 = min(fabs(rt[2] - rt[0]), fabs(rt[2] - rt[1]))
    lam = rt[0] if g0 >= g1 and g0 >= g2 else (rt[1] if g1 >= g2 else rt[2])
    # eigenvector: null vector of A - lam I, the largest cross product of two of its rows
    for i in range(3):
        for j in range(3):
            M[i][j] = A[i][j]
    for k in range(3):
        M[k][k] -= lam
    best = -1.0
    v0 = v1 = v2 = 0.0
    for k in range(3):
        r = 0 if k < 2 else 1
        s = 1 if k == 0 else 2
        x = M[r][1] * M[s][2] - M[r][2] * M[s][1]
        y = M[r][2] * M[s][0] - M[r][0] * M[s][2]
        z = M[r][0] * M[s][1] - M[r][1] * M[s][0]
        nrm = x * x + y * y + z * z
        if nrm > best:
            best = nrm
            v0 = x
            v1 = y
            v2 = z
    nrm = sqrt(best)
    if nrm == 0.0 or fabs(v2) / nrm < 1e-12:
        return False
    c0 = v0 / v2
    c1 = v1 / v2
    l0 = C1[0, 0] * c0 + C1[0, 1] * c1 + C1[0, 2]
    l1 = C1[1, 0] * c0 + C1[1, 1] * c1 + C1[1, 2]
    l2 = C1[2, 0] * c0 + C1[2, 1] * c1 + C1[2, 2]
    sc = l0 * c0 + l1 * c1 + l2
    if fabs(sc) < 1e-12:
        return False
    out[0] = l0 / sc
    out[1] = l1 / sc
    out[2] = l2 / sc
    return True


def vanishing_line(const double[:, ::1] C1, const double[:, ::1] C2, double[::1] out):
    """Polar of the common centre of two concentric circles' images (conics ``C1`` outer, ``C2`` inner) into
    ``out`` (3,), scaled so that it is 1 at the centre; False where there is none.

    The centre is the eigenvector of ``C2^-1 C1`` with the distinct eigenvalue (the other two are
    equal for exact circles); eigenvalues from the characteristic cubic in closed form, rejected when
    two are complex beyond 1e-6 of the largest (the conics are not images of concentric circles).
    """
    return _vanishing_line(C1, C2, out)


cdef bint _send_line_to_infinity(const double[:, ::1] pts, double c0x, double c0y, double s, const double[::1] line,
                                 float[:, ::1] out) noexcept nogil:
    cdef Py_ssize_t k
    cdef double x, y, w
    for k in range(pts.shape[0]):
        x = (pts[k, 0] - c0x) / s
        y = (pts[k, 1] - c0y) / s
        w = line[0] * x + line[1] * y + line[2]
        if w <= 0.0:
            return False
        out[k, 0] = <float>(x / w)
        out[k, 1] = <float>(y / w)
    return True


def send_line_to_infinity(const double[:, ::1] pts, double c0x, double c0y, double s, const double[::1] line,
                          float[:, ::1] out):
    """Points (N, 2) normalised (``(p - c0) / s``) and mapped by the homography ``[[1,0,0],[0,1,0],line]``
    into ``out`` (N, 2 float32); False if any lands on or behind the line (not in front of the plane)."""
    return _send_line_to_infinity(pts, c0x, c0y, s, line, out)


def two_circle_line(const double[::1] e_out, const double[::1] e_in, const double[:, ::1] outer, float[:, ::1] pts):
    """The first half of ``detector._two_circle_frame``: the ring's vanishing line from its outer and inner edge
    ellipses (``e_out``, ``e_in``: (cx, cy, w, h, angle_deg)), conditioned (centred on ``e_out`` and scaled by its
    major semi-axis ``s``), and the outer edge points sent through it into ``pts`` (float32).

    Returns ``(ok, line, s)``; not ok where the conics have no common centre or a point falls behind the line.
    """
    cdef double s = max(e_out[2], e_out[3]) / 2
    cdef double c0x = e_out[0], c0y = e_out[1]
    C1_a = np.zeros((3, 3))
    C2_a = np.zeros((3, 3))
    line_a = np.zeros(3)
    cdef double[:, ::1] C1 = C1_a, C2 = C2_a
    cdef double[::1] line = line_a
    _conic((e_out[0] - c0x) / s, (e_out[1] - c0y) / s, e_out[2] / s, e_out[3] / s, e_out[4], C1)
    _conic((e_in[0] - c0x) / s, (e_in[1] - c0y) / s, e_in[2] / s, e_in[3] / s, e_in[4], C2)
    if not _vanishing_line(C1, C2, line):
        return False, line_a, s
    return _send_line_to_infinity(outer, c0x, c0y, s, line, pts), line_a, s


def two_circle_back(const double[::1] e_r, double c0x, double c0y, double s, const double[::1] line):
    """The second half: ``Tn^-1 H^-1 A(e_r)``, the unit circle -> virtual view homography, from the ellipse ``e_r``
    (cx, cy, w, h, angle_deg) of the edge points sent to the rectified plane. ``Tn^-1 = [[s, 0, c0x], [0, s, c0y],
    [0, 0, 1]]`` undoes the conditioning; ``H^-1 = [[1, 0, 0], [0, 1, 0], [a, b, c]]`` with (a, b, c) = (-l0, -l1, 1) / l2."""
    cdef double a = -line[0] / line[2], b = -line[1] / line[2], c = 1.0 / line[2]
    cdef double back[3][3]
    cdef double A[3][3]
    back[0][0] = s + c0x * a
    back[0][1] = c0x * b
    back[0][2] = c0x * c
    back[1][0] = c0y * a
    back[1][1] = s + c0y * b
    back[1][2] = c0y * c
    back[2][0] = a
    back[2][1] = b
    back[2][2] = c
    cdef double t = e_r[4] * (M_PI / 180.0)
    cdef double co = cos(t), si = sin(t)
    A[0][0] = co * e_r[2] / 2
    A[0][1] = -si * e_r[3] / 2
    A[0][2] = e_r[0]
    A[1][0] = si * e_r[2] / 2
    A[1][1] = co * e_r[3] / 2
    A[1][2] = e_r[1]
    A[2][0] = 0.0
    A[2][1] = 0.0
    A[2][2] = 1.0
    G_a = np.zeros((3, 3))
    cdef double[:, ::1] G = G_a
    cdef int i, j
    for i in range(3):
        for j in range(3):
            G[i, j] = back[i][0] * A[0][j] + back[i][1] * A[1][j] + back[i][2] * A[2][j]
    return G_a


def virtual_from_lut(const double[:, ::1] pts, mat_t R, double f, double[:, ::1] out,
                     unsigned char[::1] miss, const double[::1] table, double inv_step, double fx_inv, double fy_inv,
                     double cx, double cy, double skew):
    """Image pixels (N, 2) -> virtual-view coordinates ``out`` (N, 2): lookup-table ray ``(x, y, 1)``, rotated
    by ``R^T`` (camera -> virtual), ``f * (X, Y) / Z``; NaN where the ray points backwards (Z <= 1e-6).
    Pixels outside the table are flagged in ``miss`` (for the exact inverse) and left NaN; returns their count."""
    cdef long n_miss = 0
    cdef Py_ssize_t i
    cdef double x, y, X, Y, Z
    cdef bint ok
    with nogil:
        for i in range(pts.shape[0]):
            ok = lut_point_c(pts[i, 0], pts[i, 1], &table[0], table.shape[0], inv_step, fx_inv, fy_inv, cx, cy, skew,
                              &x, &y)
            miss[i] = not ok
            if not ok:
                n_miss += 1
                out[i, 0] = NAN
                out[i, 1] = NAN
                continue
            X = x * R[0, 0] + y * R[1, 0] + R[2, 0]
            Y = x * R[0, 1] + y * R[1, 1] + R[2, 1]
            Z = x * R[0, 2] + y * R[1, 2] + R[2, 2]
            if Z > 1e-6:
                out[i, 0] = f * X / Z
                out[i, 1] = f * Y / Z
            else:
                out[i, 0] = NAN
                out[i, 1] = NAN
    return n_miss


def project_patch_points(mat_t M, const double[:, ::1] pts, mat_t R, double f, mat_t K, vec_t D, double theta_max,
                         double[:, ::1] out):
    """Canonical patch points (N, 2) -(M)-> virtual view -(R, f)-> Kannala-Brandt image pixels into ``out``
    (N, 2); NaN where the point is behind the view or beyond the lens' field (``Patch.to_pixels``, compiled)."""
    cdef Py_ssize_t i
    cdef double u, v
    cdef double Mp[9]
    cdef double Rp[9]
    cdef double Kp[9]
    cdef double Dp[4]
    _view_and_lens(M, R, K, D, Mp, Rp, Kp, Dp)
    with nogil:
        for i in range(pts.shape[0]):
            if _project_point(Mp, pts[i, 0], pts[i, 1], Rp, f, Kp, Dp, theta_max, &u, &v):
                out[i, 0] = u
                out[i, 1] = v
            else:
                out[i, 0] = NAN
                out[i, 1] = NAN
