"""The ``squeezed`` rescue: a foreshortened ring in the closing band by its minor axis only gets the thinning test.

A ring 36 px long and 22 px across is sorted into the closing band (its minor axis), whose test counts four white
areas between the bars. A dark mark in one quadrant (a shadow's arm, a scratch) splits that area and the count
fails; the skeleton's four arms (``verify.thinning``) do not depend on the quadrants.
"""

import cv2
import numpy as np
import pytest

import crossdet
from crossdet.detector.params import DetectorParams
from tests.detector.drawn import found_only_with

_S, _DIAM, _SQUEEZE = 8, 36.0, 0.62


def _squeezed_ring(*, mark: bool, bars: int = 2, seed: int = 0):
    """A pattern 36 px across drawn at 8x, squeezed to 0.62 of its height, on a gray 90 ground; ``mark``: a dark
    stroke along one quadrant's bisector, splitting its white area in two. Returns the 480 x 640 image and the true centre."""
    big = np.full((160 * _S, 200 * _S), 90, np.uint8)
    cx, cy, R = 100 * _S, 80 * _S, _DIAM * _S / 2
    cv2.rectangle(big, (int(cx - 1.5 * R), int(cy - 1.5 * R)), (int(cx + 1.5 * R), int(cy + 1.5 * R)), 235, -1)
    cv2.circle(big, (cx, cy), int(0.9 * R), 20, int(0.2 * R))
    for a in (20, 110)[:bars]:
        d = 0.76 * R * np.array([np.cos(np.radians(a)), np.sin(np.radians(a))])
        cv2.line(big, (int(cx - d[0]), int(cy - d[1])), (int(cx + d[0]), int(cy + d[1])), 20, int(0.2 * R))
    if mark:  # along the bisector of the quadrant between the bars at 20 and 110 degrees, from the ring inwards
        u = np.array([np.cos(np.radians(65.0)), np.sin(np.radians(65.0))])
        a, b = np.array([cx, cy]) + 0.3 * R * u, np.array([cx, cy]) + 0.85 * R * u
        cv2.line(big, tuple(int(v) for v in a), tuple(int(v) for v in b), 40, int(0.1 * R))
    rows = int(round(160 * _SQUEEZE))
    small = cv2.resize(big, (200, rows), interpolation=cv2.INTER_AREA).astype(np.float64)
    img = np.full((480, 640), 90.0)
    x0, y0 = 220, 190
    img[y0:y0 + rows, x0:x0 + 200] = small
    img += np.random.default_rng(seed).normal(0, 2.0, img.shape)
    centre = (x0 + (cx + 0.5) / _S - 0.5, y0 + (cy + 0.5) * rows / (160 * _S) - 0.5)
    return np.clip(img, 0, 255).astype(np.uint8), centre


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_squeezed_ring_with_a_mark_in_a_quadrant_is_found_by_the_thinning_test(seed):
    img, c = _squeezed_ring(mark=True, seed=seed)
    found = crossdet.Detector(None).detect(img)
    assert len(found) == 1 and np.hypot(found[0].center[0] - c[0], found[0].center[1] - c[1]) < 1.0
    assert found[0].variant == "thinning"
    assert crossdet.Detector(None, DetectorParams().without("squeezed")).detect(img) == []


@pytest.mark.parametrize("seed", [0, 1])
def test_a_squeezed_ring_with_one_bar_is_not_a_pattern(seed):
    img, _ = _squeezed_ring(mark=True, bars=1, seed=seed)
    assert crossdet.Detector(None).detect(img) == []
    img, _ = _squeezed_ring(mark=False, bars=0, seed=seed)
    assert crossdet.Detector(None).detect(img) == []


@pytest.mark.render
@pytest.mark.camera_faces
def test_a_rendered_ring_with_the_drone_s_arm_across_a_quadrant_is_found():
    """Descent held-out seed 1020, frame 73: a ring 35 x 24 px 46 degrees off-axis with the drone's shadow across
    11 % of the pattern, an arm of it inside one quadrant. Its closing test fails; the thinning test finds it."""
    found_only_with("descent", 1020, 73, "squeezed", variant="thinning", within_px=1.0)
