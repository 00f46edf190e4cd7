"""The cheap prechecks a ring hypothesis gets before its patch: the bars' arms crossing the inner disk."""

import cv2
import numpy as np
import pytest

import crossdet
import fisheye
from crossdet.detector.precheck import _arm_crossings


def _drawn(r: float, *, bars: int = 2, fill: bool = False, angle: float = 0.3, squeeze: float = 1.0):
    """A white board with a black ring of radius ``r`` (0.2 r wide), ``bars`` bars to its inner edge at ``angle``
    (rad; the second at right angles), or a dark disk (``fill``); drawn 4x and area-averaged."""
    ss, n = 4, int(4 * r) + 8
    big = np.full((n * ss, n * ss), 90, np.uint8)
    c = (n * ss // 2, n * ss // 2)
    R, w = r * ss, max(1, int(round(0.2 * r * ss)))
    cv2.rectangle(big, (int(c[0] - 1.5 * R), int(c[1] - 1.5 * R)), (int(c[0] + 1.5 * R), int(c[1] + 1.5 * R)), 225, -1)
    cv2.circle(big, c, int(round(R - w / 2)), 20, -1 if fill else w)
    for k in range(bars):
        a = angle + k * np.pi / 2
        d = 0.8 * R * np.array([np.cos(a), np.sin(a)])
        cv2.line(big, tuple(int(v) for v in np.array(c) - d), tuple(int(v) for v in np.array(c) + d), 20, w)
    img = cv2.resize(big, (n, int(round(n * squeeze))), interpolation=cv2.INTER_AREA)
    centre = (n / 2 - 0.5 + 0.5 / ss, (n / 2 - 0.5 + 0.5 / ss) * squeeze)
    return img, (centre, (2 * r, 2 * r * squeeze), 0.0)


@pytest.mark.parametrize("r", [11.0, 21.0, 30.0, 60.0])
@pytest.mark.parametrize("squeeze", [1.0, 0.5])
def test_the_arms_of_a_cross_cross_the_inner_disk_and_nothing_else_does(r, squeeze):
    img, ell = _drawn(r, squeeze=squeeze)
    assert _arm_crossings(img, ell) == 4
    assert _arm_crossings(*_drawn(r, bars=1, squeeze=squeeze)) == 2  # one bar: two arms
    assert _arm_crossings(*_drawn(r, bars=0, squeeze=squeeze)) == 0  # a lone ring
    assert _arm_crossings(*_drawn(r, bars=0, fill=True, squeeze=squeeze)) == 1  # a dark disk (a tyre)


def test_a_lone_large_ring_is_not_patched():
    """A lone 120 px ring on a board: with the arms precheck its hypotheses are rejected before any patch (work
    counted: no patch is charged); without it (``precheck_min_arms=0``) they are patched, and still no pattern."""
    H, W = 480, 752
    img = np.full((H, W), 90, np.uint8)
    ring, _ = _drawn(60.0, bars=0)
    y0, x0 = (H - ring.shape[0]) // 2, (W - ring.shape[1]) // 2
    img[y0:y0 + ring.shape[0], x0:x0 + ring.shape[1]] = ring
    cam = fisheye.default_camera()
    counts = {}
    for arms in (3, 0):
        det = crossdet.Detector(cam, crossdet.DetectorParams(precheck_min_arms=arms))
        tm: dict = {}
        assert det.detect(img, timings=tm) == []
        counts[arms] = tm["budget"]
    assert counts[3]["verifications"] >= 1
    assert sum(counts[3]["per_stage"].values()) < sum(counts[0]["per_stage"].values())
    # and a drawn pattern of the same size is still found with it
    pat, _ = _drawn(60.0)
    img[y0:y0 + pat.shape[0], x0:x0 + pat.shape[1]] = pat
    assert len(crossdet.Detector(cam).detect(img)) == 1


@pytest.mark.parametrize("bad", [-1, 5, 2.0, True])
def test_bad_arm_counts_are_value_errors_naming_the_field(bad):
    with pytest.raises(ValueError, match="precheck_min_arms"):
        crossdet.DetectorParams(precheck_min_arms=bad)
