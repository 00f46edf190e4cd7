"""Compiled helpers (numba) for the detector's hot loops."""

from __future__ import annotations

import numpy as np
from numba import njit

from fisheye.kernels import kb_project

__all__ = ["patch_map_kb", "patch_map_kb_coarse", "radial_edges", "bar_crossing", "ring_contrast", "annulus_levels", "ellipse_residual"]


@njit(cache=True, nogil=True, inline="always")
def _map_point(M, x, y, R, f, K, D, theta_max, W, H):  # pragma: no cover - compiled
    q2 = M[2, 0] * x + M[2, 1] * y + M[2, 2]
    if q2 <= 0:
        return 0.0, 0.0, False
    vx = (M[0, 0] * x + M[0, 1] * y + M[0, 2]) / q2 / f
    vy = (M[1, 0] * x + M[1, 1] * y + M[1, 2]) / q2 / f
    X = R[0, 0] * vx + R[0, 1] * vy + R[0, 2]
    Y = R[1, 0] * vx + R[1, 1] * vy + R[1, 2]
    Z = R[2, 0] * vx + R[2, 1] * vy + R[2, 2]
    u, v, ok = kb_project(X, Y, Z, K, D, theta_max)
    if not ok or u < -0.5 or v < -0.5 or u > W - 0.5 or v > H - 0.5:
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
def patch_map_kb_coarse(M, step, tol, R, f, K, D, theta_max, W, H, mx, my):  # pragma: no cover - compiled
    """``patch_map_kb`` evaluated on a grid every ``step`` pixels and interpolated bilinearly cell by cell.

    A cell is interpolated when its four nodes are valid and the interpolated map
    is within ``tol`` pixels of the exact one at its centre and edge midpoints
    (where bilinear interpolation errs most); any other cell (the lens' or the frame's edge
    runs through it, or the map bends too much) is evaluated pixel by pixel.
    Same output and return value (the number of valid pixels) as ``patch_map_kb``.
    """
    n = mx.shape[0]
    m = (n - 1 + step - 1) // step + 1
    cx = np.empty((m, m), np.float64)
    cy = np.empty((m, m), np.float64)
    ok_n = np.empty((m, m), np.bool_)
    for i in range(m):
        for j in range(m):
            u, v, ok = _map_point(M, float(j * step), float(i * step), R, f, K, D, theta_max, W, H)
            cx[i, j] = u
            cy[i, j] = v
            ok_n[i, j] = ok
    valid = 0
    for a in range(m - 1):
        i0 = a * step
        i1 = n if a == m - 2 else (a + 1) * step
        for b in range(m - 1):
            j0 = b * step
            j1 = n if b == m - 2 else (b + 1) * step
            smooth = ok_n[a, b] and ok_n[a + 1, b] and ok_n[a, b + 1] and ok_n[a + 1, b + 1]
            # check the centre and the four edge midpoints (a saddle-shaped error cancels at the centre)
            for q in range(5):
                if not smooth:
                    break
                s0 = (0.5, 0.0, 0.5, 1.0, 0.5)[q]
                t0 = (0.5, 0.5, 0.0, 0.5, 1.0)[q]
                u, v, ok = _map_point(M, j0 + t0 * step, i0 + s0 * step, R, f, K, D, theta_max, W, H)
                iu = ((1 - s0) * (1 - t0) * cx[a, b] + (1 - s0) * t0 * cx[a, b + 1]
                      + s0 * (1 - t0) * cx[a + 1, b] + s0 * t0 * cx[a + 1, b + 1])
                iv = ((1 - s0) * (1 - t0) * cy[a, b] + (1 - s0) * t0 * cy[a, b + 1]
                      + s0 * (1 - t0) * cy[a + 1, b] + s0 * t0 * cy[a + 1, b + 1])
                smooth = ok and abs(iu - u) + abs(iv - v) <= tol
            for i in range(i0, min(i1, n)):
                s = (i - i0) / step
                for j in range(j0, min(j1, n)):
                    if smooth:
                        t = (j - j0) / step
                        w00 = (1 - s) * (1 - t)
                        w01 = (1 - s) * t
                        w10 = s * (1 - t)
                        w11 = s * t
                        mx[i, j] = w00 * cx[a, b] + w01 * cx[a, b + 1] + w10 * cx[a + 1, b] + w11 * cx[a + 1, b + 1]
                        my[i, j] = w00 * cy[a, b] + w01 * cy[a, b + 1] + w10 * cy[a + 1, b] + w11 * cy[a + 1, b + 1]
                        valid += 1
                    else:
                        valid += _map_pixel(M, i, j, R, f, K, D, theta_max, W, H, mx, my)
    return valid


@njit(cache=True, nogil=True)
def ring_contrast(gray, cx, cy, w, h, ang_deg, uc, us):  # pragma: no cover - compiled
    """Median(white just outside) - median(dark on the ring), and white - darkest 3x3 at the centre.

    ``uc, us`` (4, K): unit-circle samples at radii (ring, ring, outside, outside).
    """
    H, W = gray.shape
    t = np.radians(ang_deg)
    c, s = np.cos(t), np.sin(t)
    K = uc.shape[1]
    ring = np.empty(K, np.float64)
    out = np.empty(K, np.float64)
    for k in range(K):
        v = np.empty(4, np.float64)
        for i in range(4):
            x = cx + c * w / 2 * uc[i, k] - s * h / 2 * us[i, k]
            y = cy + s * w / 2 * uc[i, k] + c * h / 2 * us[i, k]
            xi = min(max(int(np.rint(x)), 0), W - 1)
            yi = min(max(int(np.rint(y)), 0), H - 1)
            v[i] = gray[yi, xi]
        ring[k] = min(v[0], v[1])
        out[k] = max(v[2], v[3])
    white = np.median(out)
    xi = int(np.rint(min(max(cx, 1.0), W - 2.0)))
    yi = int(np.rint(min(max(cy, 1.0), H - 2.0)))
    centre = 255.0
    for i in range(yi - 1, yi + 2):
        for j in range(xi - 1, xi + 2):
            centre = min(centre, float(gray[i, j]))
    return white - np.median(ring), white - centre


@njit(cache=True, nogil=True)
def annulus_levels(img, radius, valid, inner):  # pragma: no cover - compiled
    """Ring (0.84-0.96), outside (1.06-1.22) and inner-disk (< ``inner``) statistics of a canonical patch.

    Returns (n_ring, n_out, n_inner, median ring, median outside, 85th percentile inside, ring values).
    """
    n = img.shape[0] * img.shape[1]
    fi = img.ravel()
    fr = radius.ravel()
    fv = valid.ravel()
    ring = np.empty(n, np.float64)
    out = np.empty(n, np.float64)
    ins = np.empty(n, np.float64)
    a = b = c = 0
    for k in range(n):
        if not fv[k]:
            continue
        r = fr[k]
        if 0.84 < r < 0.96:
            ring[a] = fi[k]
            a += 1
        elif 1.06 < r < 1.22:
            out[b] = fi[k]
            b += 1
        elif r < inner:
            ins[c] = fi[k]
            c += 1
    if a < 8 or b < 8 or c < 8:
        return a, b, c, 0.0, 0.0, 0.0, ring[:a]
    return a, b, c, np.median(ring[:a]), np.median(out[:b]), np.percentile(ins[:c], 85.0), ring[:a]


@njit(cache=True, nogil=True)
def ellipse_residual(pts, cx, cy, w, h, ang_deg):  # pragma: no cover - compiled
    """Mean ``| |A^-1 (p - c)| - 1 |`` of points (N, 2) from the ellipse ((cx, cy), (w, h), ang)."""
    t = np.radians(ang_deg)
    c, s = np.cos(t), np.sin(t)
    acc = 0.0
    n = pts.shape[0]
    for k in range(n):
        dx = pts[k, 0] - cx
        dy = pts[k, 1] - cy
        u = (c * dx + s * dy) / (w / 2)
        v = (-s * dx + c * dy) / (h / 2)
        acc += abs(np.sqrt(u * u + v * v) - 1.0)
    return acc / max(n, 1)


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
        lo, hi = 1e18, -1e18
        for k in range(n_r):
            r = r_lo + k * step
            x = c + R * ca * r
            y = c + R * sa * r
            xn = min(max(int(np.rint(x)), 0), n - 1)
            yn = min(max(int(np.rint(y)), 0), n - 1)
            if not valid[yn, xn]:
                ok = False
                break
            x = min(max(x, 0.0), n - 1.0)
            y = min(max(y, 0.0), n - 1.0)
            x0 = min(int(x), n - 2)
            y0 = min(int(y), n - 2)
            fx, fy = x - x0, y - y0
            v = ((1 - fx) * (1 - fy) * img[y0, x0] + fx * (1 - fy) * img[y0, x0 + 1]
                 + (1 - fx) * fy * img[y0 + 1, x0] + fx * fy * img[y0 + 1, x0 + 1])
            prof[k] = v
            lo = min(lo, v)
            hi = max(hi, v)
        if not ok:
            continue
        best, kb = -1e18, 0
        for k in range(m):
            d = prof[k + span] - prof[k]
            g[k] = d if rising else -d
            if g[k] > best:
                best, kb = g[k], k
        spread = hi - lo
        if not (0 < kb < m - 1 and best > 0.3 * max(spread, 1e-6) and spread > 10):
            continue
        gm, g0, gp = g[kb - 1], g[kb], g[kb + 1]
        den = gm - 2 * g0 + gp
        off = 0.5 * (gm - gp) / den if abs(den) > 1e-9 else 0.0
        off = min(max(off, -1.0), 1.0)
        out_a[cnt] = ang
        out_r[cnt] = r_lo + kb * step + (0.5 * span + off) * step
        cnt += 1
    return out_a[:cnt], out_r[:cnt]


@njit(cache=True, nogil=True)
def bar_crossing(img, radius, valid, inner, cx, cy, a1, a2, white, contrast, R, iterations):  # pragma: no cover
    """Intersection of the two bar centre lines fitted to dark-pixel weights (see ``verify.refine_center``).

    Returns (ok, x, y, spread1, spread2); spreads are the bars' weighted perpendicular
    standard deviations in ring radii.
    """
    n = img.shape[0]
    angles = np.array([a1, a2])
    spreads = np.zeros(2)
    mx = np.zeros(2)
    my = np.zeros(2)
    dx = np.zeros(2)
    dy = np.zeros(2)
    scale = 1.0 / max(contrast, 1.0)
    for _ in range(iterations):
        for k in range(2):
            ca, sa = np.cos(angles[k]), np.sin(angles[k])
            sw = sx = sy = sxx = sxy = syy = 0.0  # one pass: weighted moments of the bar's pixels
            for i in range(n):
                for j in range(n):
                    if not valid[i, j] or radius[i, j] >= inner:
                        continue
                    rx, ry = j - cx, i - cy
                    along = rx * ca + ry * sa
                    perp = -rx * sa + ry * ca
                    if abs(along) <= 0.22 * R or abs(perp) >= 0.22 * R:
                        continue
                    w = min(max((white - img[i, j]) * scale, 0.0), 1.0)
                    sw += w
                    sx += w * j
                    sy += w * i
                    sxx += w * j * j
                    sxy += w * j * i
                    syy += w * i * i
            if sw < 0.5 * R:
                return False, 0.0, 0.0, 0.0, 0.0
            m0, m1 = sx / sw, sy / sw
            cxx = sxx / sw - m0 * m0
            cxy = sxy / sw - m0 * m1
            cyy = syy / sw - m1 * m1
            half = 0.5 * (cxx - cyy)
            root = np.sqrt(half * half + cxy * cxy)
            lam1 = 0.5 * (cxx + cyy) + root
            lam2 = 0.5 * (cxx + cyy) - root
            if abs(cxy) > 1e-12:
                ex, ey = lam1 - cyy, cxy
            elif cxx >= cyy:
                ex, ey = 1.0, 0.0
            else:
                ex, ey = 0.0, 1.0
            nrm = np.sqrt(ex * ex + ey * ey)
            ex, ey = ex / nrm, ey / nrm
            angles[k] = np.arctan2(ey, ex)
            spreads[k] = np.sqrt(max(lam2, 0.0)) / R
            mx[k], my[k], dx[k], dy[k] = m0, m1, ex, ey
        det = dx[0] * (-dy[1]) - (-dx[1]) * dy[0]
        if abs(det) < 1e-3:
            return False, 0.0, 0.0, 0.0, 0.0
        bx, by = mx[1] - mx[0], my[1] - my[0]
        t = (bx * (-dy[1]) - (-dx[1]) * by) / det
        cx, cy = mx[0] + t * dx[0], my[0] + t * dy[0]
    return True, cx, cy, spreads[0], spreads[1]
