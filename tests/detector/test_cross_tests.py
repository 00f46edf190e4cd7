"""The cross tests and the levels behind them, against numpy and OpenCV references."""

import cv2
import numpy as np
import pytest

import crossdet
from crossdet.detector.params import DetectorParams
from tests.detector.drawn import board_pattern, draw_pattern_on


def test_lines_needs_white_quadrants():
    """The lines variant's quadrant test: about all white on a real cross, about none on a dark area."""
    from crossdet.detector.rectify import Patch, ViewGeometry
    from crossdet.detector.verify.levels import PatchLevels
    from crossdet.detector.verify.whole import _quadrants_white

    img = draw_pattern_on(np.full((200, 200), 90, np.uint8), (100, 100), 120)
    view = ViewGeometry(None, None).virtual(np.array([100.0, 100.0]))
    p = Patch(img, view, ((100.0, 100.0), (120.0, 120.0), 0.0), 40)
    lv = PatchLevels(20.0, 235.0, 127.0, 215.0, 1.0)
    # bar centre lines through the patch centre at 45 and 135 deg, as (rho, theta) of their normals
    bars = [(p.c * (np.cos(t) + np.sin(t)), t) for t in (np.radians(135), np.radians(45))]
    assert _quadrants_white(p, lv, bars) > 0.85
    dark = Patch(np.full((200, 200), 30, np.uint8), view, ((100.0, 100.0), (120.0, 120.0), 0.0), 40)
    assert _quadrants_white(dark, lv, bars) == 0.0


@pytest.mark.parametrize("seed", range(3))
def test_a_ring_with_one_bar_is_never_the_pattern(seed):
    """A small pattern is found on a normal and on an overexposed (clipped) board; a ring with one bar (also on a
    clipped board, where the other bar of a real pattern may fade), a ring crossed by a line that goes on over
    the board and a ring alone are never the pattern."""
    import crossdet

    det = crossdet.Detector(None)
    for bars, exposure in ((2, 1.0), (2, 2.5)):
        img, c = board_pattern(bars=bars, exposure=exposure, seed=seed)
        found = det.detect(img)
        assert found, (bars, exposure)
        assert np.hypot(found[0].center[0] - c[0], found[0].center[1] - c[1]) < 0.5
    for kw in (dict(bars=1, exposure=2.5), dict(bars=1, exposure=2.5, line=True), dict(bars=1, exposure=0.7),
               dict(bars=1, exposure=1.0), dict(bars=0, exposure=2.5)):
        img, _ = board_pattern(seed=seed, **kw)
        assert det.detect(img) == [], kw


def test_short_array_order_statistics_are_numpys():
    """The detector's short-array median and percentile give ``np.median``'s and ``np.percentile``'s values exactly:
    odd and even lengths, float64 and (the median) float32, every quantile the detector uses and the ends."""
    from crossdet.detector._stats import median, percentile

    rng = np.random.default_rng(5)
    for n in range(1, 60):
        v = rng.normal(size=n) * 10 ** rng.uniform(-3, 3)
        for arr in (v, v.astype(np.float32)):
            assert median(arr) == float(np.median(arr))
        for q in (0, 20, 50, 80, 90, 100):
            assert percentile(v, q) == float(np.percentile(v, q))
        g = rng.integers(0, 256, n * 50).astype(np.uint8)  # gray levels (a patch's pixels)
        assert percentile(g, 90) == float(np.percentile(g, 90))


@pytest.mark.parametrize("seed", range(4))
def test_patch_levels_are_numpys_order_statistics(seed):
    """The histogram levels of a patch against numpy's median / 85th percentile over the same annuli."""
    from crossdet.detector.rectify import _radius
    from crossdet.detector.verify.levels import INNER, patch_levels

    class _P:  # the three fields patch_levels reads
        pass

    rng = np.random.default_rng(seed)
    for trial in range(25):
        p = _P()
        R = int(rng.integers(6, 30))
        p.n = 2 * int(np.ceil(1.3 * R)) + 1
        p.radius = _radius(p.n, R)
        p.img = np.clip(rng.normal(rng.uniform(60, 200), rng.uniform(1, 40), (p.n, p.n)), 0, 255).astype(np.uint8)
        p.img[(p.radius > 0.8) & (p.radius < 1.0)] //= 3  # a darker ring
        p.valid = np.ones((p.n, p.n), bool) if trial % 2 else rng.uniform(size=(p.n, p.n)) > 0.3
        lv = patch_levels(p)
        pix = p.img[p.valid].astype(float)
        r = p.radius[p.valid]
        ring, out, ins = pix[(r > 0.84) & (r < 0.96)], pix[(r > 1.06) & (r < 1.22)], pix[(r < INNER)]
        dark, white = np.median(ring), min(np.median(out), np.percentile(ins, 85))
        assert lv is not None
        assert (lv.dark, lv.white) == (dark, white)
        assert lv.threshold == 0.5 * (dark + white)
        assert lv.ring_fill == np.mean(ring < 0.5 * (dark + white))


def _verify_closing_reference(p, lv, params):
    """The closing variant written with OpenCV's morphology and connected components."""
    from crossdet.detector.verify.levels import INNER, _disk

    dark = (p.img < lv.white - 0.3 * lv.contrast).astype(np.uint8)
    dark = cv2.morphologyEx(dark, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3)))
    white = ((dark == 0) & _disk(p, INNER + 0.02)).astype(np.uint8)
    n, _, stats, cents = cv2.connectedComponentsWithStats(white, connectivity=4)
    disk_area = np.pi * (INNER * p.R) ** 2
    big = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] > 0.03 * disk_area]
    if len(big) != 4:
        return None
    areas = stats[big, cv2.CC_STAT_AREA].astype(float)
    if areas.max() / areas.min() > params.max_area_ratio:
        return None
    cc = cents[big] - p.c
    ang = np.sort(np.arctan2(cc[:, 1], cc[:, 0]))
    gaps = np.diff(np.append(ang, ang[0] + 2 * np.pi))
    if np.any(np.abs(np.degrees(gaps) - 90) > 35) or np.any(np.hypot(cc[:, 0], cc[:, 1]) < 0.2 * p.R):
        return None
    mids = ang + gaps / 2
    ys, xs = np.nonzero(dark.astype(bool) & _disk(p, 0.6))
    if xs.size < 4:
        return None
    evidence = float(1.0 - (areas.max() - areas.min()) / areas.max())
    return (float(mids[0]), float(mids[1])), (float(xs.mean()), float(ys.mean())), 0.5 + 0.5 * evidence


@pytest.mark.parametrize("seed", range(3))
def test_compiled_closing_matches_opencv_morphology_and_labelling(seed):
    """Drawn small patterns (ring and X, blurred, noisy, some with a bar missing or a part off the frame) and plain
    noise: the compiled closing variant gives OpenCV's verdict, bar directions and centre."""
    from crossdet.detector.rectify import _radius
    from crossdet.detector.verify.levels import patch_levels
    from crossdet.detector.verify.closing import verify_closing

    class _P:
        pass

    rng = np.random.default_rng(seed)
    params = DetectorParams()
    found = 0
    for trial in range(60):
        p = _P()
        p.R = 14
        p.n = 2 * int(np.ceil(rng.choice([1.3, 1.75]) * p.R)) + 1
        p.c = (p.n - 1) / 2.0
        p.radius = _radius(p.n, p.R)
        img = np.full((p.n, p.n), rng.uniform(150, 250))
        if trial % 6:
            img[(p.radius > 0.8) & (p.radius < 1.0)] = rng.uniform(10, 90)
            yy, xx = np.mgrid[0:p.n, 0:p.n] - p.c
            t = rng.uniform(0, np.pi / 2)
            for k, a in enumerate((t + np.pi / 4, t - np.pi / 4)):
                if k == 1 and trial % 5 == 0:
                    continue  # one bar missing
                d = np.abs(-xx * np.sin(a) + yy * np.cos(a))
                img[(d < 0.1 * p.R) & (p.radius < 0.76)] = rng.uniform(10, 90)
        img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.3, 1.5)) + rng.normal(0, rng.uniform(1, 15), img.shape)
        p.img = np.clip(img, 0, 255).astype(np.uint8)
        p.valid = np.ones((p.n, p.n), bool)
        if trial % 7 == 0:
            p.valid[:, : p.n // 5] = False  # a patch running off the frame
        lv = patch_levels(p)
        if lv is None:
            continue
        got = verify_closing(p, lv, params)
        want = _verify_closing_reference(p, lv, params)
        assert (got is None) == (want is None)
        if got is not None:
            found += 1
            assert got.angles == want[0] and got.center == want[1] and got.evidence == want[2]
    assert found >= 10


@pytest.mark.parametrize("seed", range(3))
def test_compiled_white_quadrants_match_numpy(seed):
    """The share of white pixels away from two lines, compiled, against the same count in numpy."""
    from crossdet.detector.rectify import _radius
    from crossdet.detector.verify.levels import INNER, PatchLevels
    from crossdet.detector.verify.whole import _quadrants_white

    class _P:
        pass

    rng = np.random.default_rng(seed)
    for trial in range(30):
        p = _P()
        p.R = int(rng.integers(14, 30))
        p.n = 2 * int(np.ceil(1.3 * p.R)) + 1
        p.radius = _radius(p.n, p.R)
        p.img = rng.integers(0, 256, (p.n, p.n)).astype(np.uint8)
        p.valid = np.ones((p.n, p.n), bool) if trial % 2 else rng.uniform(size=(p.n, p.n)) > 0.2
        lv = PatchLevels(20.0, 200.0, float(rng.uniform(60, 200)), 180.0, 1.0)
        bars = [(float(rng.uniform(0, p.n)), float(rng.uniform(0, np.pi))) for _ in range(2)]
        yy, xx = np.nonzero((p.radius < INNER) & p.valid)
        far = np.ones(len(xx), bool)
        for rho, th in bars:
            far &= np.abs(xx * np.cos(th) + yy * np.sin(th) - rho) > 0.2 * p.R
        want = float(np.mean(p.img[yy[far], xx[far]] > lv.threshold)) if far.sum() >= 8 else 0.0
        assert _quadrants_white(p, lv, bars) == want
