"""The drone's shadow inside a ring: the ``ink_level`` rescue (the thinning test again on the pixels near the ink's
level, so that the shadow on the board, grey between the ink and the white, is not taken for ink) and the thinning
test's ink rule for the bars (``min_bar_depth``: a grey cross of a shadow's arms inside a ring is not a pattern).

Its cost on frames without the pattern is measured in ``benchmarks/`` (+0.3-0.5 % work on the negatives sets); the
adversarial frames' test (``test_search_bounds``) runs with it on, as with every default rescue.
"""

import cv2
import numpy as np
import pytest

import crossdet
from crossdet.detector.params import DetectorParams
from tests.detector.drawn import draw_pattern_on, found_only_with

_C, _D = (321.4, 238.7), 64.0


def _shadow_in_ring(*, bars: bool, arms: int, grey: float, seed: int = 0):
    """A 64 px pattern on a 96 px board (ink 20, white 235; with ``bars=False`` the ring alone), and inside the ring
    a drone's shadow ``grey`` of the way from the ink to the white: a round body and ``arms`` arms with rotors."""
    img = draw_pattern_on(np.full((480, 640), 90, np.uint8), _C, _D)
    if not bars:
        cv2.circle(img, tuple(int(round(v)) for v in _C), int(0.78 * _D / 2), 235, -1)
    S = 8
    big = cv2.resize(img, None, fx=S, fy=S, interpolation=cv2.INTER_NEAREST)
    cx, cy, R = _C[0] * S + 0.03 * _D * S, _C[1] * S - 0.05 * _D * S, _D * S / 2
    shade = np.zeros(big.shape, np.uint8)
    cv2.circle(shade, (int(cx), int(cy)), int(0.3 * R), 1, -1)
    for k in range(arms):
        a = np.radians(15 + 360 / arms * k)
        tip = (int(cx + 0.62 * R * np.cos(a)), int(cy + 0.62 * R * np.sin(a)))
        cv2.line(shade, (int(cx), int(cy)), tip, 1, int(0.1 * R))
        cv2.circle(shade, tip, int(0.14 * R), 1, -1)
    level = np.uint8(20 + grey * (235 - 20))
    big = np.where((shade > 0) & (big > level), level, big).astype(np.uint8)  # a shadow darkens the white only
    out = cv2.resize(big, (640, 480), interpolation=cv2.INTER_AREA).astype(np.float64)
    out += np.random.default_rng(seed).normal(0, 2.0, out.shape)
    return np.clip(out, 0, 255).astype(np.uint8)


@pytest.mark.parametrize("arms", [4, 6, 8])
@pytest.mark.parametrize("seed", [0, 1])
def test_a_grey_shadow_s_arms_inside_a_ring_are_not_bars(arms, seed):
    img = _shadow_in_ring(bars=False, arms=arms, grey=0.4, seed=seed)
    assert crossdet.Detector(None).detect(img) == []
    # without the bars' ink rule the shadow's arms pass for the cross
    assert crossdet.Detector(None, DetectorParams(min_bar_depth=0.0)).detect(img) != []


@pytest.mark.parametrize("arms", [4, 6])
def test_the_pattern_under_a_grey_shadow_is_still_found(arms):
    img = _shadow_in_ring(bars=True, arms=arms, grey=0.4)
    found = crossdet.Detector(None).detect(img)
    assert len(found) == 1 and np.hypot(found[0].center[0] - _C[0], found[0].center[1] - _C[1]) < 0.15 * _D


def test_ink_level_and_min_bar_depth_are_validated():
    for bad in (0, 0.5, -0.1, True, "0.3", None):
        with pytest.raises(ValueError, match="ink_level"):
            DetectorParams(ink_level=bad)
    for bad in (-0.1, 1.5, True, "0.7", None):
        with pytest.raises(ValueError, match="min_bar_depth"):
            DetectorParams(min_bar_depth=bad)
    assert DetectorParams(ink_level=0.2).ink_level == 0.2 and DetectorParams(min_bar_depth=0.5).min_bar_depth == 0.5


@pytest.mark.render
@pytest.mark.camera_faces
def test_a_rendered_ring_with_the_drone_s_shadow_inside_is_found(monkeypatch):
    """Descent seed 9100, frame 44: a ring 95 x 82 px with the hexacopter's shadow over its centre (13 % of the
    pattern). At the levels' midpoint the shadow is ink and the skeleton branches; nearer the ink it is not. (Without
    ``ink_level`` the ring's white quadrants give another hypothesis that passes, ``quadrant_rings``, and the
    thinning test's other line pairs pass too, ``thinning.THINNING_LINES``: the claim is made without them.)"""
    from crossdet.detector.verify import thinning

    monkeypatch.setattr(thinning, "THINNING_LINES", 2)
    found_only_with("descent", 9100, 44, "ink_level", variant="thinning", within_px=1.5,
                    base=DetectorParams(quadrant_rings=False))
