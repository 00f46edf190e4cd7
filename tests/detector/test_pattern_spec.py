"""The detector told a pattern's geometry (``Detector(camera, pattern=...)``): its proportions, drawn patterns of
several proportions, rendered thin-pattern frames, frames without a pattern."""

import math

import numpy as np
import pytest

import fisheye
from crossdet import Detector, DetectorParams
from crossdet.detector.proportions import proportions
from crossdet.evaluate import dataset_pattern
from tests.detector.drawn import draw_pattern
from tests.helpers import dataset_frame


# --- the proportions, against the spec's closed forms ------------------------------------------------------------

def test_mbzirc_proportions_are_the_numbers_the_stages_were_written_with():
    p = proportions(fisheye.MBZIRC)
    assert (p.inner, p.bar_half, p.tip, p.board_half, p.stroke) == (0.8, 0.1, 0.76, 1.5, 0.1)
    assert p.ring_band == (0.84, 0.96) and p.inner_disk == 0.74
    # on MBZIRC's pattern every band is the one DetectorParams holds, unchanged
    d = DetectorParams()
    assert p.hole_fraction(d.min_hole_fraction, d.max_hole_fraction) == (d.min_hole_fraction, d.max_hole_fraction)
    assert p.cut_inner_ratio(*d.cut_inner_ratio) == d.cut_inner_ratio
    assert p.bar_width(*d.bar_width_range) == d.bar_width_range
    assert p.board_ring(d.board_ring_ratio) == d.board_ring_ratio
    assert p.ink_scale == 1.0 and p.bar_scale == 1.0 and p.ring_scale == 1.0


@pytest.mark.parametrize("ring_w, bar_w, bar_l, board", [(0.025, 0.025, 0.76, 1.5), (0.05, 0.08, 0.7, 1.4),
                                                          (0.15, 0.12, 0.6, 2.0)])
def test_proportions_follow_the_spec(ring_w, bar_w, bar_l, board):
    spec = fisheye.PatternSpec(ring_width_m=ring_w, bar_width_m=bar_w, bar_length_m=bar_l, board_m=board)
    p = proportions(spec)
    assert p.inner == pytest.approx(1 - 2 * ring_w)
    assert p.bar_half == pytest.approx(bar_w)  # half a bar's width over the ring's radius (0.5 m)
    assert p.tip == pytest.approx(bar_l)
    assert p.board_half == pytest.approx(board)
    assert p.stroke == pytest.approx(ring_w)
    assert p.white_half == pytest.approx((board / 2 - spec.frame_m) / 0.5)
    if p.ink_scale < 0.5:  # little ink: the board's bright blob is its whole white square
        assert p.board_ring(0.68) == pytest.approx(1 / p.white_half)
    else:
        assert p.board_ring(0.68) == pytest.approx(0.68 * 1.5 / board)
    lo, hi = p.ring_band
    assert p.inner < lo < hi < 1.0
    assert p.inner_disk < min(p.tip, p.inner)
    # the ink's share of the disk: the annulus and the two bars' union, by area
    ink = (1 - p.inner ** 2) + (2 * 2 * bar_w * 2 * bar_l - (2 * bar_w) ** 2) / math.pi
    assert p.ink_share == pytest.approx(ink)


def test_pattern_arguments():
    assert DetectorParams(pattern="thin").pattern == fisheye.THIN
    assert DetectorParams(pattern={"ring_width_m": 0.05}).pattern.ring_width_m == 0.05
    assert DetectorParams().ring_diameter_m == 1.0
    assert DetectorParams(pattern=fisheye.PatternSpec(ring_outer_m=0.8, board_m=1.2)).ring_diameter_m == 0.8
    assert Detector(None, pattern="thin").params.pattern == fisheye.THIN
    p = DetectorParams(pattern="thin")
    assert DetectorParams.from_dict(p.to_dict()) == p
    with pytest.raises(ValueError, match="preset"):
        Detector(None, pattern="square")
    with pytest.raises(TypeError, match="pattern"):
        DetectorParams(pattern=5)
    with pytest.raises(TypeError, match="PatternSpec"):
        proportions("thin")


def test_a_set_shows_one_pattern_or_names_it():
    thin, mb = fisheye.THIN.to_dict(), fisheye.MBZIRC.to_dict()
    assert dataset_pattern([("a", {"pattern": thin}), ("b", {"pattern": None})]) == fisheye.THIN
    assert dataset_pattern([("a", {})]) is None
    with pytest.raises(ValueError, match="--pattern"):
        dataset_pattern([("a", {"pattern": thin}), ("b", {"pattern": mb})])


# --- drawn patterns ------------------------------------------------------------------------------------------------

DRAWN = {
    "thin": fisheye.THIN,
    "stroke 5%": fisheye.PatternSpec(ring_width_m=0.05, bar_width_m=0.05),
    "bars wide, ring thin": fisheye.PatternSpec(ring_width_m=0.04, bar_width_m=0.12),
    "ring wide, bars thin": fisheye.PatternSpec(ring_width_m=0.14, bar_width_m=0.04),
    "short bars": fisheye.PatternSpec(ring_width_m=0.05, bar_width_m=0.05, bar_length_m=0.6),
    "mbzirc": fisheye.MBZIRC,
}


@pytest.mark.parametrize("name", list(DRAWN))
@pytest.mark.parametrize("ring_px", [70.0, 160.0])
def test_drawn_patterns_are_found_at_their_centre(name, ring_px):
    spec = DRAWN[name]
    img = draw_pattern(spec, ring_px)
    found = Detector(None, pattern=spec).detect(img)
    assert len(found) == 1, name
    (u, v), truth = found[0].center, np.array((331.3, 236.7)) + 3.5 / 8  # the drawing's pixel-centre offset
    assert math.hypot(u - truth[0], v - truth[1]) < max(1.0, 0.01 * ring_px)
    assert found[0].diameter_px == pytest.approx(ring_px, rel=0.1)


def test_a_ring_without_its_cross_is_not_a_pattern_in_any_proportions():
    for spec in (fisheye.THIN, DRAWN["stroke 5%"]):
        bare = fisheye.PatternSpec(**{**spec.to_dict(), "bar_width_m": 1e-4})  # the bars drawn a hair wide: none
        img = draw_pattern(bare, 120.0)
        assert Detector(None, pattern=spec).detect(img) == []


def test_a_thin_ring_is_found_from_an_outline_a_tenth_too_large():
    """A thin ring's stroke (2.5 % of its diameter) lies outside the ring band of an outline 10 % too large along
    one axis (a coarse level's): its outer edge is found first, then the pattern."""
    from crossdet.detector.candidates import RingCandidate, ellipse_points

    img = draw_pattern(fisheye.THIN, 220.0, angle_deg=17.0, shape=(480, 752), center=(376.0, 240.0))
    det = Detector(None, pattern=fisheye.THIN)
    t = {k: 0.0 for k in ("threshold", "candidates", "verification", "refinement")}
    ell = ((376.0, 240.0), (242.0, 220.0), 30.0)
    d = det.verifier.verify(img, RingCandidate(ellipse_points(ell), ell, 0.02, 0.6, 0), t)
    assert d is not None
    assert math.hypot(d.center[0] - 376.0 - 3.5 / 8, d.center[1] - 240.0 - 3.5 / 8) < 1.0
    # the same outline on the board without the pattern's ink is nothing
    bare = fisheye.PatternSpec(**{**fisheye.THIN.to_dict(), "bar_width_m": 1e-4, "ring_width_m": 1e-4})
    blank = draw_pattern(bare, 220.0, angle_deg=17.0, shape=(480, 752), center=(376.0, 240.0))
    assert det.verifier.verify(blank, RingCandidate(ellipse_points(ell), ell, 0.02, 0.6, 0), t) is None


def test_a_small_thin_pattern_on_an_overexposed_board_is_found():
    """A 16 px thin pattern whose board the exposure clips (gain 1.4: the white at 255, the ring about 11 gray levels
    deep): the clipping cuts the strokes' fitted depth to a fraction of the white, which the pattern model allows on
    a clipped board; the same frame without the cross is still nothing."""
    rng = np.random.default_rng(1)
    img = draw_pattern(fisheye.THIN, 16.0, blur=0.6, noise=0.0).astype(float)
    img = np.clip(img * 1.4 + rng.normal(0, 2, img.shape), 0, 255).astype(np.uint8)
    found = Detector(None, pattern=fisheye.THIN).detect(img)
    assert len(found) == 1 and found[0].variant == "closing"
    assert math.hypot(found[0].center[0] - 331.3 - 3.5 / 8, found[0].center[1] - 236.7 - 3.5 / 8) < 1.0
    bare = fisheye.PatternSpec(**{**fisheye.THIN.to_dict(), "bar_width_m": 1e-4})
    img = draw_pattern(bare, 16.0, blur=0.6, noise=0.0).astype(float)
    img = np.clip(img * 1.4 + rng.normal(0, 2, img.shape), 0, 255).astype(np.uint8)
    assert Detector(None, pattern=fisheye.THIN).detect(img) == []


# --- rendered frames ---------------------------------------------------------------------------------------------

#: thin-pattern frames (tuning seed 40) whose ring is whole and 30-215 px across
THIN_FRAMES = (2, 5, 8, 12, 14, 19, 24, 37)


@pytest.mark.render
@pytest.mark.parametrize("index", THIN_FRAMES)
def test_rendered_thin_patterns_are_found_with_their_spec(index):
    img, label = dataset_frame("thin-pattern", 40, index)
    assert label["pattern_spec"] == fisheye.THIN.to_dict()
    found = Detector(fisheye.default_camera(), pattern=fisheye.THIN).detect(img)
    assert found, label["ring_diameter_px"]
    err = math.hypot(found[0].center[0] - label["center_px"][0], found[0].center[1] - label["center_px"][1])
    assert err < max(1.5, 0.03 * label["ring_diameter_px"])


@pytest.mark.render
def test_told_a_thin_pattern_it_finds_none_where_there_is_none():
    det = Detector(fisheye.default_camera(), pattern="thin")
    for index in range(6):
        img, label = dataset_frame("negatives", 3, index)
        assert not label["has_pattern"]
        assert det.detect(img) == []


@pytest.mark.parametrize("spec", [fisheye.THIN, fisheye.PatternSpec(ring_width_m=0.06, bar_width_m=0.13),
                                  fisheye.PatternSpec(ring_width_m=0.14, bar_width_m=0.03, bar_length_m=0.6),
                                  fisheye.PatternSpec(ring_width_m=0.04, bar_width_m=0.08, board_m=1.9)],
                         ids=["thin", "wide bars", "thin bars", "large board"])
def test_told_another_pattern_adversarial_frames_give_nothing(spec):
    """Every adversarial family (tiled boards with one bar, lone rings, mosaics, ...) with and without a camera:
    no detection and no exception, whatever proportions the detector is told (strokes 1.5-15 % of the ring)."""
    from crossdet.adversarial import FAMILIES, adversarial_frame

    for cam in (None, fisheye.default_camera()):
        det = Detector(cam, pattern=spec)
        for family in FAMILIES:
            assert det.detect(adversarial_frame(family, seed=0)) == [], (family, cam is None)
