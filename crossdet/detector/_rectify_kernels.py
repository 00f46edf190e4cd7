"""Compiled kernels (numba) of the rectification: patch maps through the lens, radial edges, the two-circle frame."""

from __future__ import annotations

import numpy as np
from numba import njit

from fisheye.kernels import kb_project, lut_point

__all__ = ["conic_of", "patch_map_kb", "patch_map_kb_coarse", "project_patch_points", "radial_edges", "radial_edges_mapped", "send_line_to_infinity", "two_circle_back", "two_circle_line", "vanishing_line", "virtual_from_lut"]


@njit(cache=True, nogil=True, inline="always")
def _project_point(M, x, y, R, f, K, D, theta_max):  # pragma: no cover - compiled
    """Patch point (x, y) -(M)-> virtual view -(R, f)-> ray -(Kannala-Brandt)-> (u, v, ok); not bounded by the frame."""
    q2 = M[2, 0] * x + M[2, 1] * y + M[2, 2]
    if q2 <= 0:
        return 0.0, 0.0, False
    vx = (M[0, 0] * x + M[0, 1] * y + M[0, 2]) / q2 / f
    vy = (M[1, 0] * x + M[1, 1] * y + M[1, 2]) / q2 / f
    X = R[0, 0] * vx + R[0, 1] * vy + R[0, 2]
    Y = R[1, 0] * vx + R[1, 1] * vy + R[1, 2]
    Z = R[2, 0] * vx + R[2, 1] * vy + R[2, 2]
    return kb_project(X, Y, Z, K, D, theta_max)


@njit(cache=True, nogil=True, inline="always")
def _in_frame(u, v, W, H):  # pragma: no cover - compiled
    return -0.5 <= u <= W - 0.5 and -0.5 <= v <= H - 0.5


@njit(cache=True, nogil=True, inline="always")
def _map_point(M, x, y, R, f, K, D, theta_max, W, H):  # pragma: no cover - compiled
    u, v, ok = _project_point(M, x, y, R, f, K, D, theta_max)
    if not ok or not _in_frame(u, v, W, H):
        return 0.0, 0.0, False
    return u, v, True


@njit(cache=True, nogil=True, inline="always")
def _map_pixel(M, i, j, R, f, K, D, theta_max, W, H, mx, my):  # pragma: no cover - compiled
    """Exact map of patch pixel (i, j) into ``mx, my`` (-10 where invalid); 1 if valid, else 0."""
    u, v, ok = _map_point(M, float(j), float(i), R, f, K, D, theta_max, W, H)
    if ok:
        mx[i, j] = u
        my[i, j] = v
        return 1
    mx[i, j] = -10.0
    my[i, j] = -10.0
    return 0


@njit(cache=True, nogil=True)
def patch_map_kb(M, R, f, K, D, theta_max, W, H, mx, my):  # pragma: no cover - compiled
    """Source pixels of a canonical patch: patch pixel -(M)-> virtual view -(R, f)-> ray -(Kannala-Brandt)-> pixel.

    Writes ``mx, my`` (float32, n x n); -10 where the ray is invalid or falls outside the W x H frame.
    Returns the number of valid pixels.
    """
    n = mx.shape[0]
    valid = 0
    for i in range(n):
        for j in range(n):
            valid += _map_pixel(M, i, j, R, f, K, D, theta_max, W, H, mx, my)
    return valid


@njit(cache=True, nogil=True)
def _node_bends(cx, cy, ok_n, bj, bi):  # pragma: no cover - compiled
    """|second difference| (u plus v) of the node map at each node along j (``bj``) and i (``bi``);
    -1 where a neighbour is missing (grid border, invalid node)."""
    m = cx.shape[0]
    for i in range(m):
        for j in range(m):
            bj[i, j] = -1.0
            bi[i, j] = -1.0
            if not ok_n[i, j]:
                continue
            if 0 < j < m - 1 and ok_n[i, j - 1] and ok_n[i, j + 1]:
                bj[i, j] = abs(cx[i, j - 1] - 2.0 * cx[i, j] + cx[i, j + 1]) + abs(cy[i, j - 1] - 2.0 * cy[i, j] + cy[i, j + 1])
            if 0 < i < m - 1 and ok_n[i - 1, j] and ok_n[i + 1, j]:
                bi[i, j] = abs(cx[i - 1, j] - 2.0 * cx[i, j] + cx[i + 1, j]) + abs(cy[i - 1, j] - 2.0 * cy[i, j] + cy[i + 1, j])


@njit(cache=True, nogil=True, inline="always")
def _cell_bends(bj, bi, a, b):  # pragma: no cover - compiled
    """Bend of each edge of cell (a, b) (top, bottom, left, right): the larger second difference at its
    two end nodes; negative where neither end has one."""
    return (max(bj[a, b], bj[a, b + 1]), max(bj[a + 1, b], bj[a + 1, b + 1]),
            max(bi[a, b], bi[a + 1, b]), max(bi[a, b + 1], bi[a + 1, b + 1]))


@njit(cache=True, nogil=True, inline="always")
def _beyond_edge(cx, cy, ok_n, e0, e1, e2, e3, a, b, W, H):  # pragma: no cover - compiled
    """The four nodes of cell (a, b) lie beyond one and the same frame edge, farther than the map can
    bend between them: by more than one pixel plus the largest bend of the cell's edges (``e0..e3``,
    eight times the bilinear error bound)."""
    if not (ok_n[a, b] and ok_n[a + 1, b] and ok_n[a, b + 1] and ok_n[a + 1, b + 1]):
        return False
    if min(e0, e1, e2, e3) < 0.0:
        return False  # a bend unknown (grid border next to a missing node)
    margin = 1.0 + max(e0, e1, e2, e3)
    u0, u1, u2, u3 = cx[a, b], cx[a + 1, b], cx[a, b + 1], cx[a + 1, b + 1]
    v0, v1, v2, v3 = cy[a, b], cy[a + 1, b], cy[a, b + 1], cy[a + 1, b + 1]
    lo_u, hi_u = -0.5 - margin, W - 0.5 + margin
    lo_v, hi_v = -0.5 - margin, H - 0.5 + margin
    return ((u0 < lo_u and u1 < lo_u and u2 < lo_u and u3 < lo_u) or (u0 > hi_u and u1 > hi_u and u2 > hi_u and u3 > hi_u)
            or (v0 < lo_v and v1 < lo_v and v2 < lo_v and v3 < lo_v) or (v0 > hi_v and v1 > hi_v and v2 > hi_v and v3 > hi_v))


@njit(cache=True, nogil=True, inline="always")
def _fill(mx, my, r0, r1, c0, c1, h, u00, v00, u01, v01, u10, v10, u11, v11):  # pragma: no cover - compiled
    """Bilinear fill of rows r0..r1-1, columns c0..c1-1 from the map at (r0, c0), (r0, c0 + h), (r0 + h, c0), (r0 + h, c0 + h)."""
    inv = 1.0 / h
    for i in range(r0, r1):
        k = (i - r0) * inv
        ul = u00 + k * (u10 - u00)
        vl = v00 + k * (v10 - v00)
        sx = (u01 + k * (u11 - u01) - ul) * inv
        sy = (v01 + k * (v11 - v01) - vl) * inv
        for j in range(c0, c1):
            t = j - c0
            mx[i, j] = ul + t * sx
            my[i, j] = vl + t * sy


@njit(cache=True, nogil=True)
def patch_map_kb_coarse(M, step, tol, tol_patch, R, f, K, D, theta_max, W, H, mx, my):  # pragma: no cover - compiled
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
    n = mx.shape[0]
    m = (n - 1 + step - 1) // step + 1
    cx = np.empty((m, m), np.float64)
    cy = np.empty((m, m), np.float64)
    ok_n = np.empty((m, m), np.bool_)
    inside = np.empty((m, m), np.bool_)
    for i in range(m):
        for j in range(m):
            u, v, ok = _project_point(M, float(j * step), float(i * step), R, f, K, D, theta_max)
            cx[i, j] = u
            cy[i, j] = v
            ok_n[i, j] = ok
            inside[i, j] = ok and _in_frame(u, v, W, H)
    bj = np.empty((m, m), np.float64)
    bi = np.empty((m, m), np.float64)
    _node_bends(cx, cy, ok_n, bj, bi)
    split = step % 2 == 0
    valid = 0
    inv = 1.0 / step
    # split cells' edge midpoints, each shared by two cells: projected once (NaN: not yet)
    hu = np.full((m, m), np.nan)  # midpoint of the grid edge from node (a, b) to (a, b + 1)
    hv = np.empty((m, m))
    hk = np.zeros((m, m), np.bool_)
    vu = np.full((m, m), np.nan)  # midpoint of the grid edge from node (a, b) to (a + 1, b)
    vv = np.empty((m, m))
    vk = np.zeros((m, m), np.bool_)
    for a in range(m - 1):
        i0 = a * step
        i1 = min(n if a == m - 2 else (a + 1) * step, n)
        for b in range(m - 1):
            j0 = b * step
            j1 = min(n if b == m - 2 else (b + 1) * step, n)
            e0, e1, e2, e3 = _cell_bends(bj, bi, a, b)
            if _beyond_edge(cx, cy, ok_n, e0, e1, e2, e3, a, b, W, H):
                # all four nodes well beyond the same frame edge: the whole cell is off the frame
                for i in range(i0, i1):
                    for j in range(j0, j1):
                        mx[i, j] = -10.0
                        my[i, j] = -10.0
                continue
            smooth = inside[a, b] and inside[a + 1, b] and inside[a, b + 1] and inside[a + 1, b + 1]
            lc = 0.0
            if smooth:
                # tolerance: tol image pixels or tol_patch patch pixels (sc image px each), whichever is larger
                sc = (abs(cx[a, b + 1] - cx[a, b]) + abs(cy[a, b + 1] - cy[a, b])
                      + abs(cx[a + 1, b] - cx[a, b]) + abs(cy[a + 1, b] - cy[a, b])) * inv * 0.5
                lc = 8.0 * max(tol, tol_patch * sc)
                smooth = (e0 >= 0.0 and e1 >= 0.0 and e2 >= 0.0 and e3 >= 0.0
                          and e0 <= lc and e1 <= lc and e2 <= lc and e3 <= lc)
            if not smooth and split and lc > 0.0 and max(e0, e1, e2, e3) <= 4.0 * lc:
                # bent, but within the tolerance at half the node spacing (second differences fall
                # with its square): five more exact nodes, four half-size cells
                h = step // 2
                for aa, bb in ((a, b), (a + 1, b)):
                    if np.isnan(hu[aa, bb]):
                        hu[aa, bb], hv[aa, bb], hk[aa, bb] = _map_point(M, float(j0 + h), float(aa * step), R, f, K, D,
                                                                        theta_max, W, H)
                for aa, bb in ((a, b), (a, b + 1)):
                    if np.isnan(vu[aa, bb]):
                        vu[aa, bb], vv[aa, bb], vk[aa, bb] = _map_point(M, float(bb * step), float(i0 + h), R, f, K, D,
                                                                        theta_max, W, H)
                u01, v01, k01 = hu[a, b], hv[a, b], hk[a, b]
                u10, v10, k10 = vu[a, b], vv[a, b], vk[a, b]
                u11, v11, k11 = _map_point(M, float(j0 + h), float(i0 + h), R, f, K, D, theta_max, W, H)
                u12, v12, k12 = vu[a, b + 1], vv[a, b + 1], vk[a, b + 1]
                u21, v21, k21 = hu[a + 1, b], hv[a + 1, b], hk[a + 1, b]
                if k01 and k10 and k11 and k12 and k21:
                    u00, v00 = cx[a, b], cy[a, b]
                    u02, v02 = cx[a, b + 1], cy[a, b + 1]
                    u20, v20 = cx[a + 1, b], cy[a + 1, b]
                    u22, v22 = cx[a + 1, b + 1], cy[a + 1, b + 1]
                    _fill(mx, my, i0, i0 + h, j0, j0 + h, h, u00, v00, u01, v01, u10, v10, u11, v11)
                    _fill(mx, my, i0, i0 + h, j0 + h, j1, h, u01, v01, u02, v02, u11, v11, u12, v12)
                    _fill(mx, my, i0 + h, i1, j0, j0 + h, h, u10, v10, u11, v11, u20, v20, u21, v21)
                    _fill(mx, my, i0 + h, i1, j0 + h, j1, h, u11, v11, u12, v12, u21, v21, u22, v22)
                    valid += (i1 - i0) * (j1 - j0)
                    continue
            if not smooth:
                for i in range(i0, i1):
                    for j in range(j0, j1):
                        valid += _map_pixel(M, i, j, R, f, K, D, theta_max, W, H, mx, my)
                continue
            _fill(mx, my, i0, i1, j0, j1, step, cx[a, b], cy[a, b], cx[a, b + 1], cy[a, b + 1],
                  cx[a + 1, b], cy[a + 1, b], cx[a + 1, b + 1], cy[a + 1, b + 1])
            valid += (i1 - i0) * (j1 - j0)
    return valid


@njit(cache=True, nogil=True, inline="always")
def _bilinear(gray, x, y):  # pragma: no cover - compiled
    """Bilinear sample of ``gray`` at (x, y), clamped to the image (border replicated)."""
    H, W = gray.shape
    x = min(max(x, 0.0), W - 1.0)
    y = min(max(y, 0.0), H - 1.0)
    j0 = min(int(x), W - 2)
    i0 = min(int(y), H - 2)
    fx, fy = x - j0, y - i0
    return ((1 - fy) * ((1 - fx) * gray[i0, j0] + fx * gray[i0, j0 + 1])
            + fy * ((1 - fx) * gray[i0 + 1, j0] + fx * gray[i0 + 1, j0 + 1]))


@njit(cache=True, nogil=True, inline="always")
def _strongest_step(prof, g, span, step, r_lo, rising):  # pragma: no cover - compiled
    """Radius (ring radii) of a spoke profile's strongest rising (or falling) step, the difference over ``span``
    samples, with a parabolic sub-sample peak; -1 unless the step exceeds 0.3 of the profile's range and that range
    10 gray levels, away from the profile's ends. ``g`` is scratch (``len(prof) - span``)."""
    m = len(prof) - span
    spread = prof.max() - prof.min()
    best, kb = -1e18, 0
    for k in range(m):
        d = prof[k + span] - prof[k]
        g[k] = d if rising else -d
        if g[k] > best:
            best, kb = g[k], k
    if not (0 < kb < m - 1 and best > 0.3 * max(spread, 1e-6) and spread > 10):
        return -1.0
    gm, g0, gp = g[kb - 1], g[kb], g[kb + 1]
    den = gm - 2 * g0 + gp
    off = 0.5 * (gm - gp) / den if abs(den) > 1e-9 else 0.0
    off = min(max(off, -1.0), 1.0)
    return r_lo + kb * step + (0.5 * span + off) * step


@njit(cache=True, nogil=True)
def radial_edges(img, valid, c, R, r_lo, r_hi, rays, n_r, rising):  # pragma: no cover - compiled
    """Strongest radial step per spoke of a canonical patch (see ``Patch.edge``).

    Samples ``n_r`` radii in [r_lo, r_hi] (ring radii) along ``rays`` spokes (bilinear,
    border replicated); a spoke counts if it stays on valid pixels, its step exceeds
    0.3 of its range and the range exceeds 10 gray levels. Returns (angles, radii)
    of the sub-pixel step positions (parabolic peak of the difference over ~1.5 px).
    """
    n = img.shape[0]
    step = (r_hi - r_lo) / (n_r - 1)
    span = max(1, int(np.rint(1.5 / (R * step))))
    m = n_r - span
    out_a = np.empty(rays, np.float64)
    out_r = np.empty(rays, np.float64)
    cnt = 0
    prof = np.empty(n_r, np.float64)
    g = np.empty(m, np.float64)
    for a in range(rays):
        ang = 2 * np.pi * a / rays
        ca, sa = np.cos(ang), np.sin(ang)
        ok = True
        for k in range(n_r):
            r = r_lo + k * step
            x = c + R * ca * r
            y = c + R * sa * r
            xn = min(max(int(np.rint(x)), 0), n - 1)
            yn = min(max(int(np.rint(y)), 0), n - 1)
            if not valid[yn, xn]:
                ok = False
                break
            prof[k] = _bilinear(img, x, y)
        r = _strongest_step(prof, g, span, step, r_lo, rising) if ok else -1.0  # -1: spoke off the image, or no step
        if r < 0:
            continue
        out_a[cnt] = ang
        out_r[cnt] = r
        cnt += 1
    return out_a[:cnt], out_r[:cnt]


@njit(cache=True, nogil=True, inline="always")
def _unit_to_image(G, x, y, camera, R, f, K, D, theta_max):  # pragma: no cover - compiled
    """Unit point (x, y) -(G)-> virtual view (-(R, f)-> ray -(Kannala-Brandt)-> pixel with ``camera``): (u, v, ok)."""
    if camera:
        return _project_point(G, x, y, R, f, K, D, theta_max)
    q2 = G[2, 0] * x + G[2, 1] * y + G[2, 2]
    if q2 <= 0:
        return 0.0, 0.0, False
    return (G[0, 0] * x + G[0, 1] * y + G[0, 2]) / q2, (G[1, 0] * x + G[1, 1] * y + G[1, 2]) / q2, True


@njit(cache=True, nogil=True)
def radial_edges_mapped(gray, G, camera, R, f, K, D, theta_max, res, r_lo, r_hi, rays, n_r,
                        rising):  # pragma: no cover - compiled
    """``radial_edges`` sampled in the frame itself, without a canonical patch.

    Spoke ``a`` runs over unit points ``r (cos, sin)`` for r in [r_lo, r_hi]; unit points map to the
    virtual view through ``G`` and, with ``camera`` (Kannala-Brandt ``R, f, K, D, theta_max``), on to
    the frame; without, the virtual view is the frame. Each spoke's two ends and middle are mapped
    exactly and the samples between follow the quadratic through them (along a spoke the lens bends
    the image by far less than a pixel from it), read bilinearly from ``gray``. A spoke counts if all
    its samples fall on the frame; steps are found as in ``radial_edges`` with ``res`` px per ring radius.
    Returns the steps' points in the virtual view, (k, 2).
    """
    H, W = gray.shape
    step = (r_hi - r_lo) / (n_r - 1)
    span = max(1, int(np.rint(1.5 / (res * step))))
    m = n_r - span
    out = np.empty((rays, 2), np.float64)
    cnt = 0
    prof = np.empty(n_r, np.float64)
    g = np.empty(m, np.float64)
    r_mid = 0.5 * (r_lo + r_hi)
    for a in range(rays):
        ang = 2 * np.pi * a / rays
        ca, sa = np.cos(ang), np.sin(ang)
        u0, v0, ok0 = _unit_to_image(G, ca * r_lo, sa * r_lo, camera, R, f, K, D, theta_max)
        u1, v1, ok1 = _unit_to_image(G, ca * r_mid, sa * r_mid, camera, R, f, K, D, theta_max)
        u2, v2, ok2 = _unit_to_image(G, ca * r_hi, sa * r_hi, camera, R, f, K, D, theta_max)
        if not (ok0 and ok1 and ok2):
            continue
        # p(s) = p1 + s (p2 - p0) / 2 + s^2 (p2 - 2 p1 + p0) / 2, s in [-1, 1]
        bu, bv = 0.5 * (u2 - u0), 0.5 * (v2 - v0)
        cu, cv = 0.5 * (u2 - 2.0 * u1 + u0), 0.5 * (v2 - 2.0 * v1 + v0)
        ok = True
        for k in range(n_r):
            s = 2.0 * k / (n_r - 1) - 1.0
            x = u1 + s * (bu + s * cu)
            y = v1 + s * (bv + s * cv)
            if not (-0.5 <= x <= W - 0.5 and -0.5 <= y <= H - 0.5):
                ok = False
                break
            prof[k] = _bilinear(gray, x, y)
        r = _strongest_step(prof, g, span, step, r_lo, rising) if ok else -1.0  # -1: spoke off the image, or no step
        if r < 0:
            continue
        x, y = ca * r, sa * r
        q2 = G[2, 0] * x + G[2, 1] * y + G[2, 2]
        out[cnt, 0] = (G[0, 0] * x + G[0, 1] * y + G[0, 2]) / q2
        out[cnt, 1] = (G[1, 0] * x + G[1, 1] * y + G[1, 2]) / q2
        cnt += 1
    return out[:cnt]


@njit(cache=True, nogil=True)
def conic_of(cx, cy, w, h, ang_deg, C):  # pragma: no cover - compiled
    """Symmetric conic matrix (into ``C``, 3x3) of the ellipse ((cx, cy), (w, h), ang) (see ``rectify.conic``)."""
    t = np.radians(ang_deg)
    c, s = np.cos(t), np.sin(t)
    ia, ib = 4.0 / (w * w), 4.0 / (h * h)
    a = c * c * ia + s * s * ib
    b = c * s * (ia - ib)
    d = s * s * ia + c * c * ib
    e = -(a * cx + b * cy)
    f = -(b * cx + d * cy)
    g = a * cx * cx + 2 * b * cx * cy + d * cy * cy - 1.0
    C[0, 0], C[0, 1], C[0, 2] = a, b, e
    C[1, 0], C[1, 1], C[1, 2] = b, d, f
    C[2, 0], C[2, 1], C[2, 2] = e, f, g


@njit(cache=True, nogil=True)
def _cubic_roots(a, b, c):  # pragma: no cover - compiled
    """Roots of x^3 + a x^2 + b x + c (Cardano): (re0, re1, re2, im) with ``im`` the imaginary part of the
    pair re1 +- i im (0 when all three are real)."""
    p = b - a * a / 3.0
    q = 2.0 * a * a * a / 27.0 - a * b / 3.0 + c
    sh = -a / 3.0
    disc = 0.25 * q * q + p * p * p / 27.0
    if disc > 0.0:
        sq = np.sqrt(disc)
        u = np.cbrt(-0.5 * q + sq)
        v = np.cbrt(-0.5 * q - sq)
        return u + v + sh, -0.5 * (u + v) + sh, -0.5 * (u + v) + sh, 0.5 * np.sqrt(3.0) * abs(u - v)
    if p >= 0.0:  # p = q = 0: a triple root
        return sh, sh, sh, 0.0
    m = 2.0 * np.sqrt(-p / 3.0)
    arg = min(max(3.0 * q / (p * m), -1.0), 1.0)
    phi = np.arccos(arg) / 3.0
    return (m * np.cos(phi) + sh, m * np.cos(phi - 2.0 * np.pi / 3.0) + sh, m * np.cos(phi - 4.0 * np.pi / 3.0) + sh, 0.0)


@njit(cache=True, nogil=True)
def vanishing_line(C1, C2, out):  # pragma: no cover - compiled
    """Polar of the common centre of two concentric circles' images (conics ``C1`` outer, ``C2`` inner) into
    ``out`` (3,), scaled so that it is 1 at the centre; False where there is none.

    The centre is the eigenvector of ``C2^-1 C1`` with the distinct eigenvalue (the other two are
    equal for exact circles); eigenvalues from the characteristic cubic in closed form, rejected when
    two are complex beyond 1e-6 of the largest (the conics are not images of concentric circles).
    """
    # adjugate of C2 (symmetric): C2^-1 = adj / det
    a, b, e = C2[0, 0], C2[0, 1], C2[0, 2]
    d, f, g = C2[1, 1], C2[1, 2], C2[2, 2]
    j00 = d * g - f * f
    j01 = e * f - b * g
    j02 = b * f - d * e
    j11 = a * g - e * e
    j12 = b * e - a * f
    j22 = a * d - b * b
    det = a * j00 + b * j01 + e * j02
    scale = max(abs(a), abs(b), abs(d), abs(e), abs(f), abs(g))
    if abs(det) <= 1e-15 * scale * scale * scale:
        return False
    inv = np.empty((3, 3))
    inv[0, 0], inv[0, 1], inv[0, 2] = j00 / det, j01 / det, j02 / det
    inv[1, 0], inv[1, 1], inv[1, 2] = j01 / det, j11 / det, j12 / det
    inv[2, 0], inv[2, 1], inv[2, 2] = j02 / det, j12 / det, j22 / det
    A = inv @ C1
    tr = A[0, 0] + A[1, 1] + A[2, 2]
    minors = (A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0] + A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]
              + A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1])
    detA = (A[0, 0] * (A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]) - A[0, 1] * (A[1, 0] * A[2, 2] - A[1, 2] * A[2, 0])
            + A[0, 2] * (A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]))
    r0, r1, r2, im = _cubic_roots(-tr, minors, -detA)
    big = max(abs(r0), np.sqrt(r1 * r1 + im * im), np.sqrt(r2 * r2 + im * im))
    if im > 1e-6 * big:
        return False
    # the distinct root: the largest gap to its nearest neighbour
    g0 = min(abs(r0 - r1), abs(r0 - r2))
    g1 = min(abs(r1 - r0), abs(r1 - r2))
    g2 = min(abs(r2 - r0), abs(r2 - r1))
    lam = r0 if g0 >= g1 and g0 >= g2 else (r1 if g1 >= g2 else r2)
    # eigenvector: null vector of A - lam I, the largest cross product of two of its rows
    M = A.copy()
    for k in range(3):
        M[k, k] -= lam
    best = -1.0
    v0 = v1 = v2 = 0.0
    for r, s in ((0, 1), (0, 2), (1, 2)):
        x = M[r, 1] * M[s, 2] - M[r, 2] * M[s, 1]
        y = M[r, 2] * M[s, 0] - M[r, 0] * M[s, 2]
        z = M[r, 0] * M[s, 1] - M[r, 1] * M[s, 0]
        nrm = x * x + y * y + z * z
        if nrm > best:
            best, v0, v1, v2 = nrm, x, y, z
    nrm = np.sqrt(best)
    if nrm == 0.0 or abs(v2) / nrm < 1e-12:
        return False
    c0, c1 = v0 / v2, v1 / v2
    l0 = C1[0, 0] * c0 + C1[0, 1] * c1 + C1[0, 2]
    l1 = C1[1, 0] * c0 + C1[1, 1] * c1 + C1[1, 2]
    l2 = C1[2, 0] * c0 + C1[2, 1] * c1 + C1[2, 2]
    sc = l0 * c0 + l1 * c1 + l2
    if abs(sc) < 1e-12:
        return False
    out[0], out[1], out[2] = l0 / sc, l1 / sc, l2 / sc
    return True


@njit(cache=True, nogil=True)
def two_circle_line(e_out, e_in, outer, pts):  # pragma: no cover - compiled
    """The first half of ``detector._two_circle_frame``: the ring's vanishing line from its outer and inner edge
    ellipses (``e_out``, ``e_in``: (cx, cy, w, h, angle_deg)), conditioned (centred on ``e_out`` and scaled by its
    major semi-axis ``s``), and the outer edge points sent through it into ``pts`` (float32).

    Returns ``(ok, line, s)``; not ok where the conics have no common centre or a point falls behind the line.
    """
    s = max(e_out[2], e_out[3]) / 2
    c0x, c0y = e_out[0], e_out[1]
    C1 = np.empty((3, 3))
    C2 = np.empty((3, 3))
    line = np.empty(3)
    conic_of((e_out[0] - c0x) / s, (e_out[1] - c0y) / s, e_out[2] / s, e_out[3] / s, e_out[4], C1)
    conic_of((e_in[0] - c0x) / s, (e_in[1] - c0y) / s, e_in[2] / s, e_in[3] / s, e_in[4], C2)
    if not vanishing_line(C1, C2, line):
        return False, line, s
    return send_line_to_infinity(outer, c0x, c0y, s, line, pts), line, s


@njit(cache=True, nogil=True)
def two_circle_back(e_r, c0x, c0y, s, line):  # pragma: no cover - compiled
    """The second half: ``Tn^-1 H^-1 A(e_r)``, the unit circle -> virtual view homography, from the ellipse ``e_r``
    (cx, cy, w, h, angle_deg) of the edge points sent to the rectified plane. ``Tn^-1 = [[s, 0, c0x], [0, s, c0y],
    [0, 0, 1]]`` undoes the conditioning; ``H^-1 = [[1, 0, 0], [0, 1, 0], [a, b, c]]`` with (a, b, c) = (-l0, -l1, 1) / l2."""
    a, b, c = -line[0] / line[2], -line[1] / line[2], 1.0 / line[2]
    back = np.array([[s + c0x * a, c0x * b, c0x * c], [c0y * a, s + c0y * b, c0y * c], [a, b, c]])
    t = np.radians(e_r[4])
    co, si = np.cos(t), np.sin(t)
    A = np.array([[co * e_r[2] / 2, -si * e_r[3] / 2, e_r[0]], [si * e_r[2] / 2, co * e_r[3] / 2, e_r[1]], [0.0, 0.0, 1.0]])
    G = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            G[i, j] = back[i, 0] * A[0, j] + back[i, 1] * A[1, j] + back[i, 2] * A[2, j]
    return G


@njit(cache=True, nogil=True)
def send_line_to_infinity(pts, c0x, c0y, s, line, out):  # pragma: no cover - compiled
    """Points (N, 2) normalised (``(p - c0) / s``) and mapped by the homography ``[[1,0,0],[0,1,0],line]``
    into ``out`` (N, 2 float32); False if any lands on or behind the line (not in front of the plane)."""
    for k in range(pts.shape[0]):
        x = (pts[k, 0] - c0x) / s
        y = (pts[k, 1] - c0y) / s
        w = line[0] * x + line[1] * y + line[2]
        if w <= 0.0:
            return False
        out[k, 0] = x / w
        out[k, 1] = y / w
    return True


@njit(cache=True, nogil=True)
def virtual_from_lut(pts, R, f, out, miss, table, inv_step, fx_inv, fy_inv, cx, cy, skew):  # pragma: no cover
    """Image pixels (N, 2) -> virtual-view coordinates ``out`` (N, 2): lookup-table ray ``(x, y, 1)``, rotated
    by ``R^T`` (camera -> virtual), ``f * (X, Y) / Z``; NaN where the ray points backwards (Z <= 1e-6).
    Pixels outside the table are flagged in ``miss`` (for the exact inverse) and left NaN; returns their count."""
    n_miss = 0
    for i in range(pts.shape[0]):
        x, y, ok = lut_point(pts[i, 0], pts[i, 1], table, inv_step, fx_inv, fy_inv, cx, cy, skew)
        miss[i] = not ok
        if not ok:
            n_miss += 1
            out[i, 0] = np.nan
            out[i, 1] = np.nan
            continue
        X = x * R[0, 0] + y * R[1, 0] + R[2, 0]
        Y = x * R[0, 1] + y * R[1, 1] + R[2, 1]
        Z = x * R[0, 2] + y * R[1, 2] + R[2, 2]
        if Z > 1e-6:
            out[i, 0] = f * X / Z
            out[i, 1] = f * Y / Z
        else:
            out[i, 0] = np.nan
            out[i, 1] = np.nan
    return n_miss


@njit(cache=True, nogil=True)
def project_patch_points(M, pts, R, f, K, D, theta_max, out):  # pragma: no cover - compiled
    """Canonical patch points (N, 2) -(M)-> virtual view -(R, f)-> Kannala-Brandt image pixels into ``out``
    (N, 2); NaN where the point is behind the view or beyond the lens' field (``Patch.to_pixels``, compiled)."""
    for i in range(pts.shape[0]):
        u, v, ok = _project_point(M, pts[i, 0], pts[i, 1], R, f, K, D, theta_max)
        if ok:
            out[i, 0], out[i, 1] = u, v
        else:
            out[i, 0], out[i, 1] = np.nan, np.nan
