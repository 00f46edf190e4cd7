"""Glare on the board (the ``glare`` rescue): the white clipped, the ink grey under the added light.

Glare adds light to the ink and to the white alike, and the white clips: under a strong spot the ring is grey
on white at a third of its contrast, and at the levels' midpoint one side of it reads as board. The patch
stretched between its local ink and white levels (``shade.stretched``) shows the pattern at one contrast again.
The frames are drawn (``tests/detector/drawn.draw_pattern``) with light added: a round spot near the centre (the
rescue was designed on it), and the board's one side lit beyond a soft line (not looked at while it was built).
"""

import math

import numpy as np
import pytest

import crossdet
import fisheye
from crossdet.detector.candidates import RingCandidate, ellipse_points
from crossdet.detector.ellipse_fit import fit_ellipse
from crossdet.detector.params import DetectorParams
from crossdet.detector.shade import stretched
from crossdet.detector.verify.levels import patch_levels, patch_radius
from tests.detector.drawn import draw_pattern

CENTER = np.array((331.3, 236.7))
_YY, _XX = np.mgrid[0:480, 0:640]


def _spot(ring_px: float, amount: float, rng, seed: int) -> np.ndarray:
    """The pattern under a round spot of glare (Gaussian, 0.6 ring diameters wide, ``amount`` of 255 added at its
    middle) 0.3 radii off the centre."""
    img = draw_pattern(fisheye.MBZIRC, ring_px, angle_deg=float(rng.uniform(0, 90)), seed=seed).astype(float)
    a = rng.uniform(0, 2 * np.pi)
    g = CENTER + 0.15 * ring_px * np.array([math.cos(a), math.sin(a)])
    spot = np.exp(-((_XX - g[0]) ** 2 + (_YY - g[1]) ** 2) / (2 * (0.6 * ring_px) ** 2))
    return np.clip(img + amount * 255 * spot, 0, 255).astype(np.uint8)


def _side(ring_px: float, amount: float, rng, seed: int) -> np.ndarray:
    """The pattern with light added beyond a soft line across the board (``amount`` of 255)."""
    img = draw_pattern(fisheye.MBZIRC, ring_px, angle_deg=float(rng.uniform(0, 90)), seed=seed).astype(float)
    a = rng.uniform(0, np.pi)
    d = (_XX - CENTER[0]) * math.cos(a) + (_YY - CENTER[1]) * math.sin(a) - rng.uniform(-0.3, 0.3) * ring_px
    return np.clip(img + amount * 255 / (1 + np.exp(-d / (0.15 * ring_px))), 0, 255).astype(np.uint8)


def _found(det, img, ring_px: float) -> bool:
    return any(math.dist(d.center, CENTER) < max(3.0, 0.1 * ring_px) for d in det.detect(img))


ON = crossdet.Detector(None)
OFF = crossdet.Detector(None, DetectorParams().without("glare"))


@pytest.mark.parametrize("ring_px", [63.0, 100.0])
def test_a_ring_under_a_glare_spot_is_found(ring_px):
    """A spot adding 0.8 of 255: every one of 6 frames found with the rescue, none without it."""
    rng = np.random.default_rng(int(ring_px))
    frames = [_spot(ring_px, 0.8, rng, k) for k in range(6)]
    assert all(_found(ON, img, ring_px) for img in frames)
    assert not any(_found(OFF, img, ring_px) for img in frames)


def test_a_board_lit_on_one_side_is_found():
    """Light added beyond a line across the board (0.85 of 255), 50 and 90 px rings, 20 frames: all found with the
    rescue; 16 without it (measured when it was added: the ``shade`` rescue finds most)."""
    rng = np.random.default_rng(11)
    frames = [(_side(px, 0.85, rng, 50 + k), px) for px in (50.0, 90.0) for k in range(10)]
    with_it = sum(_found(ON, img, px) for img, px in frames)
    without = sum(_found(OFF, img, px) for img, px in frames)
    assert with_it == 20 and without <= 18


def test_stretched_gives_the_ink_back_its_contrast():
    """The patch of a 63 px ring under the spot (from its true ellipse): its ink is grey (over a third of the
    white), and black again in the stretched patch (under a fifth of it)."""
    img = _spot(63.0, 0.8, np.random.default_rng(5), 0)
    ver = ON.verifier
    c = (float(CENTER[0]), float(CENTER[1]))
    view = ver.geometry.virtual(c)
    ell_v = fit_ellipse(view.from_pixels(ellipse_points((c, (63.0, 63.0), 0.0))))
    patch = ver.rectified_patch(img, view, ell_v, patch_radius("thinning", ON.params.proportions))
    lv = patch_levels(patch, ON.params.proportions)
    assert lv.dark >= 0.35 * lv.white
    lv_s = patch_levels(stretched(patch, ON.params.proportions), ON.params.proportions)
    assert lv_s.dark <= 0.2 * lv_s.white
    # the whole chain: verified with the rescue, not without it
    cand = RingCandidate(ellipse_points((c, (63.0, 63.0), 0.0)), (c, (63.0, 63.0), 0.0), 0.0, 0.5, 0)
    t = {"verification": 0.0, "refinement": 0.0}
    assert ver.verify_one(img, cand, t) is not None and OFF.verifier.verify_one(img, cand, t) is None


def test_glare_on_a_board_without_the_pattern_is_nothing():
    """The spot on a board with a ring and no bars, and on a bare board: no detection."""
    import cv2

    rng = np.random.default_rng(2)
    for k in range(4):
        img = _spot(80.0, 0.8, rng, k)
        inner = int(round(fisheye.MBZIRC.ring_inner_m / fisheye.MBZIRC.ring_outer_m * 40.0))
        bare = img.copy()
        cv2.circle(img, tuple(int(v) for v in CENTER), inner - 1, 255, -1)  # the bars painted white
        cv2.circle(bare, tuple(int(v) for v in CENTER), 46, 255, -1)  # ring and bars painted white
        assert ON.detect(img) == [] and ON.detect(bare) == []
