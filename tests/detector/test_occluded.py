"""Rings broken where something lighter lies across them (``occluded_rings``): a hand, a strap on the board.

Something lighter than the ink across the ring's band breaks the ring open: its outline is a C, or, with the
cross joined to the ring on a coarse level, an outline whose quadrants are still holes; neither is a clean hollow
ellipse. ``candidates._occluded_ring`` takes the outer arc from such an outline. The frames are drawn
(``tests/detector/drawn.draw_pattern``), the truth is where the pattern was drawn.

Two occluders: a stroke from outside the board reaching into the ring's band (the rescue was designed on it), and
a hand, a palm beside the ring with three fingers across its band (not looked at while the rescue was built).
"""

import math

import cv2
import numpy as np
import pytest

import crossdet
import fisheye
from crossdet.detector.candidates import ring_candidates
from crossdet.detector.params import DetectorParams
from crossdet.detector.threshold import threshold
from tests.detector.drawn import draw_pattern

CENTER = np.array((331.3, 236.7))


def _stroke(img, R: float, level: int, a: float) -> None:
    """A stroke from 2.2 radii out to 0.85 of the ring's radius, 0.35 radii wide, ending in a round tip."""
    d = np.array([math.cos(a), math.sin(a)])
    p, q = CENTER + d * R * 0.85, CENTER + d * R * 2.2
    cv2.line(img, tuple(int(v) for v in p), tuple(int(v) for v in q), level, max(2, int(0.35 * R)))
    cv2.circle(img, tuple(int(v) for v in p), max(2, int(0.2 * R)), level, -1)


def _hand(img, R: float, level: int, a: float) -> None:
    """A palm 1.5 radii out and three fingers across the ring's band, to 0.7 of its radius."""
    d = np.array([math.cos(a), math.sin(a)])
    palm = CENTER + d * 1.5 * R
    cv2.ellipse(img, tuple(int(v) for v in palm), (int(0.5 * R), int(0.35 * R)), math.degrees(a), 0, 360, level, -1)
    for k in (-1, 0, 1):
        side = np.array([-d[1], d[0]]) * k * 0.18 * R
        tip = CENTER + d * 0.7 * R + side
        cv2.line(img, tuple(int(v) for v in palm + side), tuple(int(v) for v in tip), level, max(2, int(0.1 * R)))


def _frames(occluder, ring_px: float, level: int, n: int, seed: int):
    rng = np.random.default_rng(seed)
    for k in range(n):
        img = draw_pattern(fisheye.MBZIRC, ring_px, angle_deg=float(rng.uniform(0, 90)), seed=seed + k)
        occluder(img, ring_px / 2, level, float(rng.uniform(0, 2 * np.pi)))
        yield img


def _found(det, img, ring_px: float) -> bool:
    return any(math.dist(d.center, CENTER) < max(3.0, 0.1 * ring_px) for d in det.detect(img))


ON = crossdet.Detector(None)
OCCLUDED = crossdet.Detector(None, DetectorParams(quadrant_rings=False))  # the C's outer arc alone
OFF = crossdet.Detector(None, DetectorParams(occluded_rings=False, quadrant_rings=False))


@pytest.mark.parametrize("ring_px", [80.0, 160.0])
def test_a_ring_broken_by_a_light_stroke_is_found(ring_px):
    """The stroke (gray 200 on the board's 240) across the band of an 80 and a 160 px ring: found in 4 of 8 frames
    or more from the C's outer arc (5 and 4 when it was added), 5 or more with the quadrant rings too (6 and 7:
    the stroke joins the ring's pieces to the board's edge, and its quadrants are holes of that outline), in none
    without either."""
    frames = list(_frames(_stroke, ring_px, 200, 8, seed=1))
    assert sum(_found(OCCLUDED, img, ring_px) for img in frames) >= 4
    assert sum(_found(ON, img, ring_px) for img in frames) >= 5
    assert sum(_found(OFF, img, ring_px) for img in frames) == 0


def test_a_hand_across_the_ring_is_found():
    """A light hand (gray 215) over 60 and 120 px rings, the case not tuned on: 16 of 20 frames or more from the
    C's outer arc (17 when it was added), 18 or more with the quadrant rings too (20), 8 or fewer without either
    (7)."""
    frames = [(img, px) for px in (60.0, 120.0) for img in _frames(_hand, px, 215, 10, seed=100)]
    assert sum(_found(OCCLUDED, img, px) for img, px in frames) >= 16
    assert sum(_found(ON, img, px) for img, px in frames) >= 18
    assert sum(_found(OFF, img, px) for img, px in frames) <= 8


def test_a_dark_hand_across_the_ring_and_onto_the_board_is_found():
    """A dark hand or sleeve (gray 40, near the ink's 12) across the ring's band and out over the board: one outline
    with the ring, which ``occluded_rings`` cannot split; the white quadrants inside it give the ring
    (``quadrant_rings``, built for the drone's shadow and not looked at on hands). 60 and 120 px rings: 16 of 20
    frames or more found (19 when it was added), none without it."""
    frames = [(img, px) for px in (60.0, 120.0) for img in _frames(_hand, px, 40, 10, seed=100)]
    assert sum(_found(ON, img, px) for img, px in frames) >= 16
    assert sum(_found(OCCLUDED, img, px) for img, px in frames) == 0


def test_the_candidate_is_the_ring():
    """On the binary of a ring broken open by a stroke (no cross), the candidate's ellipse is the ring's outer
    edge: its centre within a pixel, its size within 5 %; without ``occluded``, or told a ring twice as large, no
    candidate."""
    img = np.full((240, 320), 235, np.uint8)
    c, R = (160, 120), 50
    cv2.circle(img, c, R - 5, 15, 10)  # the band from 0.8 to 1.0 radii
    cv2.line(img, (160, 120 - R - 20), (160, 120 - R + 20), 200, 14)  # across the band at the top
    b = threshold(img, DetectorParams())
    got = ring_candidates(b, 0, DetectorParams(), occluded=2.0 * R)  # the ring size a board hole would say
    assert len(got) == 1
    (x, y), (w, h), _ = got[0].ellipse
    assert math.dist((x, y), c) < 1.0 and abs(max(w, h) / (2 * R) - 1) < 0.05
    assert ring_candidates(b, 0, DetectorParams()) == []
    assert ring_candidates(b, 0, DetectorParams(), occluded=4.0 * R) == []


def test_a_broken_ring_without_its_cross_is_not_the_pattern():
    """A ring broken by a light stroke, no bars, on its board: no detection (the candidate fails verification)."""
    img = draw_pattern(fisheye.MBZIRC, 80.0, seed=3)
    R = 40.0
    inner = int(round(fisheye.MBZIRC.ring_inner_m / fisheye.MBZIRC.ring_outer_m * R))
    cv2.circle(img, tuple(int(v) for v in CENTER), inner - 1, 240, -1)  # the bars painted over with the board's white
    _stroke(img, R, 200, 1.0)
    assert ON.detect(img) == []


def test_param_checked():
    for bad in (1, "yes", None):
        with pytest.raises(ValueError, match="occluded_rings"):
            DetectorParams(occluded_rings=bad)
