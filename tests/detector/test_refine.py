"""The sub-pixel centre: the dark-mass crossing and the bars' edges."""

import cv2
import numpy as np
import pytest

import crossdet
from tests.detector.drawn import draw_pattern_on


def _refine_reference(img, valid, radius, R, inner, center, angles, white, contrast, iterations=3):
    """Straight numpy version of the bar-crossing fit (weighted bar centre lines, 2x2 eigen-decomposition)."""
    ys, xs = np.nonzero((radius < inner) & valid)
    xx, yy = xs.astype(np.float64), ys.astype(np.float64)
    wgt = np.clip((white - img[ys, xs].astype(np.float64)) / max(contrast, 1.0), 0.0, 1.0)
    c = np.array(center, dtype=np.float64)
    angles = list(angles)
    spreads = [0.0, 0.0]
    for _ in range(iterations):
        fits = []
        for k, a in enumerate(angles):
            d = np.array([np.cos(a), np.sin(a)])
            along = (xx - c[0]) * d[0] + (yy - c[1]) * d[1]
            perp = -(xx - c[0]) * d[1] + (yy - c[1]) * d[0]
            sel = (np.abs(along) > 0.22 * R) & (np.abs(perp) < 0.22 * R)
            w = wgt[sel]
            if w.sum() < 0.5 * R:
                return None
            px = np.column_stack([xx[sel], yy[sel]])
            m = (px * w[:, None]).sum(0) / w.sum()
            q = px - m
            evals, evecs = np.linalg.eigh((q * w[:, None]).T @ q / w.sum())
            angles[k] = float(np.arctan2(evecs[1, 1], evecs[0, 1]))
            spreads[k] = float(np.sqrt(max(evals[0], 0.0)) / R)
            fits.append((m, evecs[:, 1]))
        (m1, d1), (m2, d2) = fits
        A = np.column_stack([d1, -d2])
        if abs(np.linalg.det(A)) < 1e-3:
            return None
        c = m1 + np.linalg.solve(A, m2 - m1)[0] * d1
    return c, spreads


@pytest.mark.parametrize("seed", range(6))
def test_compiled_bar_crossing_matches_the_numpy_reference(seed):
    from crossdet.detector.rectify import Patch, ViewGeometry
    from crossdet.detector.verify.levels import INNER, CrossEvidence, PatchLevels
    from crossdet.detector.refine import refine_center

    rng = np.random.default_rng(seed)
    c = rng.uniform(90, 110, 2)
    img = draw_pattern_on(np.full((200, 200), 90, np.uint8), tuple(c), rng.uniform(30, 80))
    img = np.clip(img + rng.normal(0, 4, img.shape), 0, 255).astype(np.uint8)
    ell = (tuple(c + rng.normal(0, 1, 2)), (60.0, 55.0), float(rng.uniform(0, 180)))
    p = Patch(img, ViewGeometry(None, None).virtual(np.array(ell[0])), ell, int(rng.choice([16, 28, 40])))
    lv = PatchLevels(20.0, 230.0, 125.0, 210.0, 1.0)
    a = rng.uniform(0, np.pi / 2)
    ev = CrossEvidence((a, a + np.pi / 2), (p.c + rng.normal(0, 1), p.c + rng.normal(0, 1)), 0.9)
    got = refine_center(p, lv, ev)
    ref = _refine_reference(p.img, p.valid, p.radius, p.R, INNER, ev.center, ev.angles, lv.white, lv.contrast)
    assert (got is None) == (ref is None)
    if ref is not None:
        np.testing.assert_allclose(got[0], ref[0], atol=1e-6)
        np.testing.assert_allclose(got[1], ref[1], atol=1e-6)


def _drawn_cross(radius: float, *, shadow: bool, size=(480, 752), ss: int = 4):
    """A ring and X cross on a board, drawn 4x supersampled (bars at 30 and 120 deg), the true crossing, and a shadow
    (x0.45) over the white on one side of the 30 deg bar near the crossing when asked."""
    H, W = size
    big = np.full((H * ss, W * ss), 90, np.uint8)
    K = np.array([W * ss // 2 + 1, H * ss // 2 + 3])  # the crossing, 4x pixels (not on a pixel centre)
    r = radius * ss
    b = int(r / 0.68)  # the white board's half side
    cv2.rectangle(big, tuple(int(v) for v in K - b), tuple(int(v) for v in K + b), 230, -1)
    cv2.circle(big, tuple(int(v) for v in K), int(0.9 * r), 25, int(0.2 * r))  # the ring: 0.8-1.0 radii
    for a in np.radians([30.0, 120.0]):
        d = 0.76 * r * np.array([np.cos(a), np.sin(a)])
        cv2.line(big, tuple(int(v) for v in K - d), tuple(int(v) for v in K + d), 25, int(0.2 * r))
    img = cv2.resize(big, (W, H), interpolation=cv2.INTER_AREA)
    truth = (K + 0.5) / ss - 0.5
    if shadow:
        yy, xx = np.mgrid[0:H, 0:W]
        a = np.radians(30.0)
        side = -(xx - truth[0]) * np.sin(a) + (yy - truth[1]) * np.cos(a)  # across the 30 deg bar
        along = (xx - truth[0]) * np.cos(a) + (yy - truth[1]) * np.sin(a)
        m = (side > 0.1 * radius) & (side < 0.3 * radius) & (np.abs(along) < 0.7 * radius)
        img[m] = (img[m] * 0.45).astype(np.uint8)
    return img, truth


@pytest.mark.parametrize("shadow", [False, True])
def test_bar_edges_give_the_crossing_where_a_shadow_pulls_the_dark_mass_fit(shadow):
    """Against the drawn crossing: from a guess 2 px off with bar angles 2 deg off, the bars' edges give the
    centre within 0.1 px, with or without a shadow along one side of a bar; the detector's within 0.15 px.
    Without the edges (``without("edge_refine")``) the shadowed frame's centre is pulled off by more than 1 px."""
    import crossdet
    from crossdet.detector.refine import refine_center_edges
    from crossdet.detector.rectify import Patch, ViewGeometry

    img, truth = _drawn_cross(150.0, shadow=shadow)
    view = ViewGeometry(None, None).virtual(truth)
    patch = Patch(img, view, ((truth[0], truth[1]), (300.0, 300.0), 0.0), 22)
    guess = np.array([patch.c, patch.c]) + np.array([2.0, -1.0]) * 22 / 150  # 2.2 image px off
    got = refine_center_edges(img, patch, guess, (np.radians(32.0), np.radians(118.0)))
    assert got is not None
    assert np.hypot(*(patch.to_pixels(got[None])[0] - truth)) < 0.1
    err = {}
    for e in (0.0, 40.0):
        found = crossdet.Detector(None, (crossdet.DetectorParams() if e else crossdet.DetectorParams().without("edge_refine"))).detect(img)
        assert found
        err[e] = np.hypot(*(np.array(found[0].center) - truth))
    assert err[40.0] < 0.15  # the drawing itself rounds bar ends to a quarter pixel
    if shadow:
        assert err[0.0] > 1.0


def test_bar_edges_leave_narrow_bars_to_the_dark_mass_fit():
    """A 30 px ring's 3 px bars are not resolved: no edge refinement (None)."""
    from crossdet.detector.refine import refine_center_edges
    from crossdet.detector.rectify import Patch, ViewGeometry

    img, truth = _drawn_cross(15.0, shadow=False)
    patch = Patch(img, ViewGeometry(None, None).virtual(truth), ((truth[0], truth[1]), (30.0, 30.0), 0.0), 14)
    assert refine_center_edges(img, patch, (patch.c, patch.c), (np.radians(30.0), np.radians(120.0))) is None


@pytest.mark.parametrize("seed", range(3))
def test_edge_pair_midpoints_against_drawn_profiles(seed):
    """Compiled edge-pair search on area-sampled bars (edges at random sub-sample positions, a 3-tap blur, a
    weaker shadow step beside the bar on half the rows): the midpoint is the bar's centre within 0.05 samples;
    a lone edge (no bar) gives NaN."""
    from crossdet.detector._refine_kernels import edge_pair_midpoints

    rng = np.random.default_rng(seed)
    n, rows = 81, 12
    x = np.arange(n, dtype=np.float64)
    prof = np.empty((rows + 1, n))
    truth = np.empty(rows)
    for r in range(rows):
        lo = rng.uniform(25.0, 35.0)
        hi = lo + rng.uniform(12.0, 20.0)
        cover = np.clip(np.minimum(x + 0.5, hi) - np.maximum(x - 0.5, lo), 0.0, 1.0)  # bar share of each sample
        p = 220.0 - 180.0 * cover
        if r % 2:
            p[x > hi + 6] *= 0.6  # a shadow's edge beside the bar
        prof[r] = np.convolve(np.pad(p, 1, mode="edge"), [0.25, 0.5, 0.25], mode="valid")
        truth[r] = 0.5 * (lo + hi)
    prof[rows] = np.where(x < 40, 220.0, 40.0)  # one falling edge only
    mid, strength = np.empty(rows + 1), np.empty(rows + 1)
    edge_pair_midpoints(prof, 8, 24, mid, strength)
    assert np.abs(mid[:rows] - truth).max() < 0.05
    assert np.isnan(mid[rows])
    assert (strength[:rows] > 100).all()


def test_bar_profile_nodes_match_numpy():
    """The compiled profile nodes are the broadcast ``c + t * dir + across * normal`` they replaced, bit for bit."""
    from crossdet.detector._refine_kernels import bar_nodes

    rng = np.random.default_rng(3)
    for _ in range(20):
        c = rng.uniform(0, 60, 2)
        a = rng.uniform(-np.pi, np.pi, 2)
        dirs = np.column_stack([np.cos(a), np.sin(a)])
        nrms = np.column_stack([-dirs[:, 1], dirs[:, 0]])
        t, across = rng.uniform(-15, 15, 14), np.array([-1.0, 0.0, 1.0]) * rng.uniform(2, 8)
        ref = c + t[None, :, None, None] * dirs[:, None, None, :] + across[None, None, :, None] * nrms[:, None, None, :]
        out = np.empty((2, 14, 3, 2))
        bar_nodes(float(c[0]), float(c[1]), dirs, t, across, out)
        np.testing.assert_array_equal(out, ref)


def _pair_search_reference(prof, k_lo, k_hi):
    """The plain search: every falling edge i, every rising edge j at k_lo..k_hi samples after it; the first
    (i, then j) of the largest sum; its midpoint from the two gradient peaks' parabolas (NaN when one edge is
    under a quarter of the other). Returns (strength, midpoint) per row."""
    def vertex(a, b, c):
        den = a - 2.0 * b + c
        return 0.0 if den >= 0.0 else min(max(0.5 * (a - c) / den, -0.5), 0.5)

    out = []
    for row in prof:
        g = np.zeros(len(row))
        g[1:-1] = 0.5 * (row[2:] - row[:-2])
        best, bi, bj = -1.0, 0, 0
        for i in range(1, len(row) - 1):
            if -g[i] <= 0:
                continue
            for j in range(i + k_lo, min(i + k_hi, len(row) - 2) + 1):
                if g[j] > 0 and -g[i] + g[j] > best:
                    best, bi, bj = -g[i] + g[j], i, j
        mid = np.nan
        if best > 0 and min(-g[bi], g[bj]) >= 0.25 * max(-g[bi], g[bj]):
            mid = 0.5 * ((bi + vertex(-g[bi - 1], -g[bi], -g[bi + 1])) + (bj + vertex(g[bj - 1], g[bj], g[bj + 1])))
        out.append((max(best, 0.0), mid))
    return np.array(out)


@pytest.mark.parametrize("seed", range(3))
def test_edge_pair_search_is_the_plain_search(seed):
    """The pruned search (strongest falling edges first) picks the plain search's pair, ties included: integer
    profiles (many equal sums), noise, several dark bars of different depths."""
    from crossdet.detector._refine_kernels import edge_pair_midpoints

    rng = np.random.default_rng(seed)
    rows, n = 300, 61
    prof = np.full((rows, n), 200.0)
    for r in range(rows):
        for _ in range(int(rng.integers(0, 4))):
            a = int(rng.integers(0, n - 5))
            prof[r, a:a + int(rng.integers(2, 20))] -= rng.integers(10, 150)
        prof[r] += rng.normal(0, rng.choice([0.0, 2.0, 8.0]), n)
        if r % 2:
            prof[r] = np.round(prof[r] / 10) * 10  # coarse steps: equal sums
    mid, strength = np.empty(rows), np.empty(rows)
    edge_pair_midpoints(prof, 4, 18, mid, strength)
    ref = _pair_search_reference(prof, 4, 18)
    np.testing.assert_array_equal(strength, ref[:, 0])
    np.testing.assert_array_equal(mid, ref[:, 1])  # the same pair, to the bit (NaN where the reference has NaN)
    assert np.isfinite(mid).sum() > 100
