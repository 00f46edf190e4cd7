"""The whole-cross rules on the ring and the board's margin (``verify.whole.ring_gaps``, ``dark_margin``)."""

from types import SimpleNamespace

import numpy as np
import pytest

import crossdet
import fisheye
from crossdet.detector.params import DetectorParams
from crossdet.detector.verify.levels import PatchLevels
from crossdet.detector.verify.whole import RING_SECTORS, dark_margin, ring_gaps
from tests.detector.drawn import draw_pattern

LV = PatchLevels(20.0, 220.0, 120.0, 200.0, 1.0)  # ink 20, white 220: the midpoint 120


def _patch(img, R, valid=None):
    n = img.shape[0]
    return SimpleNamespace(img=img, R=R, n=n, c=(n - 1) / 2.0,
                           valid=np.ones((n, n), bool) if valid is None else valid)


def _ring_patch(R=30, extent=1.3):
    """A white patch with MBZIRC's ring (0.8-1.0 radii) of ink, and each pixel's radius and direction."""
    n = 2 * int(np.ceil(extent * R)) + 1
    c = (n - 1) / 2.0
    yy, xx = np.mgrid[0:n, 0:n]
    r = np.hypot(xx - c, yy - c) / R
    a = np.arctan2(yy - c, xx - c)
    img = np.where((r > 0.8) & (r < 1.0), 20, 220).astype(np.uint8)
    return img, r, a


@pytest.mark.parametrize("erased", [0, 1, 2, 5])
def test_ring_gaps_counts_the_sectors_erased(erased):
    """A drawn ring with whole sectors painted white: as many gaps as sectors erased (the sectors' own
    boundaries, from -180 degrees); a quarter of a sector erased is no gap."""
    img, r, a = _ring_patch()
    step = 2 * np.pi / RING_SECTORS
    for k in range(erased):
        img[(a >= -np.pi + (2 * k) * step) & (a < -np.pi + (2 * k + 1) * step)] = 220  # every other sector
    assert ring_gaps(_patch(img, 30), LV) == erased
    img, r, a = _ring_patch()
    img[(a >= 0) & (a < 0.25 * step)] = 220
    assert ring_gaps(_patch(img, 30), LV) == 0


def test_ring_gaps_judges_only_the_sectors_in_view():
    """A ring cut by the frame's edge: the sectors out of view are not gaps, the ones in view are judged."""
    img, r, a = _ring_patch()
    valid = np.ones(img.shape, bool)
    valid[:, img.shape[1] // 2 + 1:] = False  # the right half out of the frame
    assert ring_gaps(_patch(img, 30, valid), LV) == 0
    img[(a > 2.0) & (a < 2.6)] = 220  # a gap of 34 degrees in the half in view
    assert ring_gaps(_patch(img, 30, valid), LV) >= 1


def test_dark_margin_is_the_share_of_ink_beyond_the_ring():
    """The margin band (1.06-1.25 radii): none of it ink around a drawn ring on white; half of it when the band's
    pixels above the centre are painted ink (the share of its pixel count, within 2 %)."""
    img, r, a = _ring_patch()
    assert dark_margin(_patch(img, 30), LV) == 0.0
    band = (r > 1.06) & (r < 1.25)
    img[band & (a < 0)] = 20
    want = np.sum(band & (a < 0)) / np.sum(band)
    assert abs(dark_margin(_patch(img, 30), LV) - want) < 0.02
    assert 0.45 < want < 0.55


#: false patterns the detector gave on drawn adversarial frames before these rules (lines, thinning, closing):
#: (family, seed, camera, the rules that now refuse it switched off; ``irregular_bars`` refuses checkerboard 51 too)
FALSE_PATTERNS = [
    ("many_rings", 39, "fisheye", dict(max_ring_gaps=12)),
    ("many_rings", 133, "fisheye", dict(max_ring_gaps=12)),
    ("checkerboard", 51, None, dict(max_ring_gaps=12, max_dark_margin=1.0, max_irregular_bars=1.0)),
    ("checkerboard", 139, "fisheye", dict(max_dark_margin=1.0)),
    ("one_bar_tiles", 213, "fisheye", dict(max_dark_margin_closing=1.0)),
    ("one_bar_tiles", 330, "fisheye", dict(max_dark_margin_closing=1.0)),
]


@pytest.mark.parametrize("family,seed,camera,off", FALSE_PATTERNS)
def test_touching_rings_and_checkerboards_are_no_pattern(family, seed, camera, off):
    """Two rings touching (their strokes crossing read as a cut ring's cross, the "ring" an outline around both),
    checkerboards (the squares go on beyond the "ring") and tiled small boards with one bar each (a "ring" around
    several, the grey ground between them its margin; the closing variant): nothing is found; with the rule that
    refuses them switched off, the false pattern is reported."""
    from crossdet.adversarial import adversarial_frame

    img = adversarial_frame(family, seed=seed)
    cam = fisheye.default_camera() if camera else None
    assert crossdet.Detector(cam).detect(img) == []
    assert len(crossdet.Detector(cam, DetectorParams(**off)).detect(img)) == 1


def _gapped(spec, a0: float, width: float, ring_px: float, center=(331.3, 236.7)) -> np.ndarray:
    """``draw_pattern``'s pattern with its ring painted board-white over ``width`` degrees from ``a0``."""
    img = draw_pattern(spec, ring_px, center=center)
    yy, xx = np.mgrid[0:img.shape[0], 0:img.shape[1]]
    r = np.hypot(xx - center[0], yy - center[1])
    a = np.degrees(np.arctan2(yy - center[1], xx - center[0]))
    outer = ring_px / 2
    inner = outer * spec.ring_inner_m / spec.ring_outer_m
    img[(r > inner - 1.5) & (r < outer + 1.5) & ((a - a0) % 360 < width)] = 240
    return img


@pytest.mark.parametrize("a0", [0.0, 100.0, 200.0])
def test_a_gap_in_the_ring(a0):
    """A drawn 220 px pattern (the lines variant) whose ring has a gap: 30 degrees of it missing (an occluder,
    glare), it is found within 0.5 px; 60 degrees missing, it is refused (by ``ring_gaps`` alone at two of the three
    places: without it, it is found there). The thinning variant does not judge gaps (a drone's shadow across the
    ring reads as 3 on rendered frames): a 120 px pattern with 60 degrees missing is found there. Nor is a thin
    ring's: THIN's 220 px pattern with 90 degrees missing is found."""
    c = (331.3, 236.7)
    det = crossdet.Detector(None)

    def one(found):
        return len(found) == 1 and np.hypot(found[0].center[0] - c[0], found[0].center[1] - c[1]) < 0.5

    found = det.detect(_gapped(fisheye.MBZIRC, a0, 30.0, 220.0))
    assert one(found) and found[0].variant == "lines"
    img = _gapped(fisheye.MBZIRC, a0, 60.0, 220.0)
    assert det.detect(img) == []
    if a0 != 200.0:  # there the other rules refuse it as well
        assert len(crossdet.Detector(None, DetectorParams(max_ring_gaps=12)).detect(img)) == 1
        found = det.detect(_gapped(fisheye.MBZIRC, a0, 60.0, 120.0))
        assert one(found) and found[0].variant == "thinning"
    assert one(crossdet.Detector(None, pattern=fisheye.THIN).detect(_gapped(fisheye.THIN, a0, 90.0, 220.0)))


def test_the_rules_options_are_checked():
    for bad in (dict(max_ring_gaps=13), dict(max_ring_gaps=-1), dict(max_ring_gaps=1.5),
                dict(max_dark_margin=1.5), dict(max_dark_margin=True), dict(max_dark_margin="0.2"),
                dict(max_dark_margin_closing=-0.1), dict(max_dark_margin_closing=None)):
        with pytest.raises(ValueError, match=next(iter(bad))):
            DetectorParams(**bad)
