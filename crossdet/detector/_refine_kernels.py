"""Compiled kernels (numba) of the centre refinement: the bars' crossing and their edges."""

from __future__ import annotations

import numpy as np
from numba import njit

from ._rectify_kernels import _bilinear

__all__ = ["bar_crossing", "bar_edge_line", "bar_nodes", "bar_profiles", "edge_line", "edge_pair_midpoints"]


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


@njit(cache=True, nogil=True)
def edge_pair_midpoints(prof, k_lo, k_hi, mid, strength):  # pragma: no cover - compiled
    """Per profile (rows of ``prof``, float64): the strongest falling-then-rising edge pair ``k_lo..k_hi``
    samples apart (central differences), its midpoint in samples into ``mid`` (sub-sample by parabolas; NaN:
    no clear pair, neither edge may be under a quarter of the other) and the pair's strength into ``strength``."""
    P, n = prof.shape
    g = np.empty(n)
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
        best, bi, bj = -1.0, 0, 0
        for i in np.argsort(g[1:n - 1]) + 1:
            f = -g[i]
            if f <= 0.0 or f + rise < best:
                break
            for j in range(i + k_lo, min(i + k_hi, n - 2) + 1):
                if g[j] > 0.0:
                    v = f + g[j]
                    if v > best or (v == best and (i < bi or (i == bi and j < bj))):
                        best, bi, bj = v, i, j
        strength[r] = max(best, 0.0)
        mid[r] = np.nan
        if best <= 0.0:
            continue
        fi, rj = -g[bi], g[bj]
        if min(fi, rj) < 0.25 * max(fi, rj):
            continue
        xi = bi + _vertex(-g[bi - 1], fi, -g[bi + 1])
        xj = bj + _vertex(g[bj - 1], rj, g[bj + 1])
        mid[r] = 0.5 * (xi + xj)


@njit(cache=True, nogil=True, inline="always")
def _vertex(a, b, c):  # pragma: no cover - compiled
    """Offset (-0.5..0.5) of the vertex of the parabola through (-1, a), (0, b), (1, c)."""
    den = a - 2.0 * b + c
    if den >= 0.0:
        return 0.0
    return min(max(0.5 * (a - c) / den, -0.5), 0.5)


@njit(cache=True, nogil=True)
def edge_line(prof, t, step, k_lo, k_hi, tol, min_points):  # pragma: no cover - compiled
    """A bar's centre line from profiles across it (rows of ``prof`` at along-positions ``t``, samples ``step``
    apart, centred on the first estimate): ``(ok, a, b)`` with the across-offset ``a + b * along``.

    Edge-pair midpoints (``edge_pair_midpoints``) of profiles with at least 0.3 of the strongest pair's
    strength; then Theil-Sen (median of the pairwise slopes: a shadow's edge can take a third of the
    profiles) and least squares over the points within ``max(3 * median residual, tol)`` of it.
    """
    P, n = prof.shape
    mid = np.empty(P)
    strength = np.empty(P)
    edge_pair_midpoints(prof, k_lo, k_hi, mid, strength)
    top = strength.max()
    tt = np.empty(P)
    ss = np.empty(P)
    m = 0
    for r in range(P):
        if np.isfinite(mid[r]) and strength[r] >= 0.3 * top:
            tt[m] = t[r]
            ss[m] = (mid[r] - 0.5 * (n - 1)) * step
            m += 1
    if m < min_points:
        return False, 0.0, 0.0
    slopes = np.empty(m * (m - 1) // 2)
    k = 0
    for i in range(m):
        for j in range(i + 1, m):
            if abs(tt[j] - tt[i]) > 1e-9:
                slopes[k] = (ss[j] - ss[i]) / (tt[j] - tt[i])
                k += 1
    if k == 0:
        return False, 0.0, 0.0
    b = np.median(slopes[:k])
    a = np.median(ss[:m] - b * tt[:m])
    res = np.abs(ss[:m] - a - b * tt[:m])
    lim = max(3.0 * np.median(res), tol)
    sw = st = s_ = stt = sts = 0.0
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


@njit(cache=True, nogil=True)
def bar_profiles(gray, q3, n_s):  # pragma: no cover - compiled
    """Profiles across a bar, sampled bilinearly from ``gray`` (uint8): ``q3`` (P, 3, 2) holds each profile's
    start, middle and end in image pixels; ``n_s`` samples follow the quadratic through them. Returns
    ``(profiles (P, n_s) float64, wholly-in-frame mask (P,))``."""
    H, W = gray.shape
    P = q3.shape[0]
    prof = np.zeros((P, n_s))
    ok = np.ones(P, np.bool_)
    for p in range(P):
        x0, y0, x1, y1, x2, y2 = q3[p, 0, 0], q3[p, 0, 1], q3[p, 1, 0], q3[p, 1, 1], q3[p, 2, 0], q3[p, 2, 1]
        for i in range(n_s):
            u = -1.0 + 2.0 * i / (n_s - 1)
            x = x1 + 0.5 * u * (x2 - x0) + 0.5 * u * u * (x2 - 2.0 * x1 + x0)
            y = y1 + 0.5 * u * (y2 - y0) + 0.5 * u * u * (y2 - 2.0 * y1 + y0)
            if not (x >= 0.0 and y >= 0.0 and x <= W - 1 and y <= H - 1):  # NaN fails too
                ok[p] = False
                break
            prof[p, i] = _bilinear(gray, x, y)
    return prof, ok


@njit(cache=True, nogil=True)
def bar_nodes(cx, cy, dirs, t, across, out):  # pragma: no cover - compiled
    """Profile nodes of ``bar_edges.refine_center_edges``: for bar ``b`` (direction ``dirs[b]``, unit), along-position
    ``t[k]`` and across-offset ``across[m]`` from the crossing ``(cx, cy)``, ``out[b, k, m]`` =
    ``c + t[k] * dir + across[m] * normal`` (normal: the direction turned by +90 deg), in that order of sums."""
    for b in range(dirs.shape[0]):
        dx, dy = dirs[b, 0], dirs[b, 1]
        nx, ny = -dy, dx
        for k in range(t.shape[0]):
            for m in range(across.shape[0]):
                out[b, k, m, 0] = (cx + t[k] * dx) + across[m] * nx
                out[b, k, m, 1] = (cy + t[k] * dy) + across[m] * ny


@njit(cache=True, nogil=True)
def bar_edge_line(gray, q3, t, h, R, min_bar_px, min_points, w_lo, w_hi, max_samples):  # pragma: no cover
    """One bar's edge midline from its profiles (``bar_edges.refine_center_edges``, per bar): ``(status, a, b)``.

    ``q3`` (P, 3, 2) are the profiles' start, middle and end in image pixels (NaN off the image), ``t`` their
    along-positions, ``h`` their half-length (patch px). The bar's width across in the image is the median
    span of the profiles over ``2 h`` patch px times ``0.2 R``; ``status`` is 1 if it is under ``min_bar_px``,
    2 if fewer than ``min_points`` profiles lie in the frame or no edge line is found (``edge_line``), else 0
    with the across-offset ``a + b * along`` of the bar's centre line.
    """
    P = q3.shape[0]
    spans = np.empty(P)
    m = 0
    for p in range(P):
        v = np.hypot(q3[p, 2, 0] - q3[p, 0, 0], q3[p, 2, 1] - q3[p, 0, 1])
        if np.isfinite(v):
            spans[m] = v
            m += 1
    across = 0.0
    if m:
        srt = np.sort(spans[:m])
        across = (srt[m // 2] if m % 2 else (srt[m // 2 - 1] + srt[m // 2]) / 2) / (2 * h)
    if 0.2 * R * across < min_bar_px:
        return 1, 0.0, 0.0
    n_s = int(min(max_samples, 2 * np.ceil(2 * h * across / 2) + 1))  # ~0.5 image px per sample
    prof, keep = bar_profiles(gray, q3, n_s)
    k = 0
    for p in range(P):
        k += keep[p]
    if k < min_points:
        return 2, 0.0, 0.0
    rows = np.empty((k, n_s))
    tk = np.empty(k)
    k = 0
    for p in range(P):
        if keep[p]:
            rows[k] = prof[p]
            tk[k] = t[p]
            k += 1
    step = 2 * h / (n_s - 1)
    good, a, b = edge_line(rows, tk, step, int(np.floor(w_lo * R / step)), int(np.ceil(w_hi * R / step)), 0.01 * R,
                           min_points)
    if not good:
        return 2, 0.0, 0.0
    return 0, a, b
