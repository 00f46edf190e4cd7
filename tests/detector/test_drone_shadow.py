"""The drone's shadow across the pattern: a hexacopter's silhouette as wide as the ring.

Two parts of the detector meet it. Its rotor disks reach from the ring's band to the board's frame, so the ring has
no outline of its own; the white quadrants inside it, holes of the joined outline, still give the ring
(``candidates._quadrant_ring``, ``quadrant_rings``). And its body and rotor disks, about twice a stroke across,
darken the board between the bars: the patch divided by the board's white under a closing 1.6 strokes wide shows
the board white again (``shade.SHADE_DISKS``). The frames are drawn (``tests/detector/drawn.draw_pattern``, a
drawing the detector was not tuned on) with the shadow of ``benchmarks/drone_shadow.py`` over them; the truth is
where the pattern was drawn.
"""

import math

import cv2
import numpy as np
import pytest

import crossdet
import fisheye
from crossdet.detector import chain
from crossdet.detector.candidates import find_contours, ring_candidates
from crossdet.detector.params import DetectorParams
from crossdet.detector.threshold import threshold
from tests.benchmarks import load_benchmark
from tests.detector.drawn import draw_pattern

CENTER = np.array((331.3, 236.7)) + 3.5 / 8  # draw_pattern's centre, in pixel-centre coordinates
SHADOW = load_benchmark("drone_shadow").drone_shadow


def _shadowed(ring_px: float, *, depth: float, size: float, seed: int, blank: bool = False) -> np.ndarray:
    """A drawn MBZIRC pattern, its ink grey (54 on a board of 225: a printed board in the sun, blurred 1.2 px, noise
    3 gray levels), with a hexacopter's shadow ``size`` ring diameters across over it, centred within 0.3 radii of
    the pattern's centre, taking ``depth`` of the light; ``blank``: the board without its ring and cross."""
    rng = np.random.default_rng(seed)
    img = draw_pattern(fisheye.MBZIRC, ring_px, angle_deg=float(rng.uniform(0, 90)), seed=seed, blur=1.2,
                       noise=4.0).astype(np.float32)
    img = 45.0 + 0.75 * img
    if blank:
        cv2.circle(img, tuple(int(v) for v in CENTER), int(0.52 * ring_px), 240, -1)  # before the ink's grey
    c = CENTER + rng.uniform(-0.3, 0.3, 2) * ring_px / 2
    m = SHADOW(img.shape, c, size * ring_px, float(rng.uniform(0, np.pi)))
    return np.clip(img * (1 - depth * m), 0, 255).astype(np.uint8)


def _found(det, img, ring_px: float) -> bool:
    return any(math.dist(d.center, CENTER) < max(3.0, 0.1 * ring_px) for d in det.detect(img))


def _joined(ring_px: float = 100.0):
    """A ring and cross joined to the board's dark frame by three dark disks on the ring's band (each 0.2 ring
    diameters, with a stalk out to the frame), as the binary of the frame's own threshold; and the ring's truth."""
    img = draw_pattern(fisheye.MBZIRC, ring_px, blur=0.7, seed=4)
    R = ring_px / 2
    for a in (0.4, 2.3, 4.4):
        d = np.array([math.cos(a), math.sin(a)])
        p = CENTER + d * 1.05 * R
        cv2.circle(img, tuple(int(v) for v in p), int(0.2 * R), 60, -1)
        cv2.line(img, tuple(int(v) for v in p), tuple(int(v) for v in CENTER + d * 2.2 * R), 60, int(0.1 * R))
    return img, ring_px


def test_the_quadrants_give_a_ring_joined_to_the_board_s_frame():
    """The joined outline is no ring; from its quadrants the candidate is (on the x1/4 level, where the detector
    looks for rings of 80-160 px): centre within 0.04 ring diameters (a pixel of that level), size within 6 % of
    the drawn ring; without ``quadrant_rings`` no candidate of the ring's size."""
    for D in (80.0, 120.0, 160.0):
        img, _ = _joined(D)
        b = threshold(cv2.pyrDown(cv2.pyrDown(img)), DetectorParams())

        def near(cands):
            return [c for c in cands if math.dist(c.ellipse[0], CENTER) < 0.1 * D and abs(c.major_px / D - 1) < 0.15]

        with_q = near(ring_candidates(b, 2, DetectorParams()))
        without = near(ring_candidates(b, 2, DetectorParams(quadrant_rings=False)))
        assert without == []
        assert len(with_q) == 1
        (x, y), (w, h), _ = with_q[0].ellipse
        assert math.dist((x, y), CENTER) < 0.04 * D and abs(max(w, h) / D - 1) < 0.06


def test_a_clean_ring_gets_no_second_candidate():
    """A ring with its own outline: the quadrants' ellipse is that ring's, and no candidate is added."""
    img = draw_pattern(fisheye.MBZIRC, 100.0, seed=5)
    for level in (0, 1):
        b = threshold(img if level == 0 else cv2.pyrDown(img), DetectorParams())
        assert len(ring_candidates(b, level, DetectorParams())) == \
            len(ring_candidates(b, level, DetectorParams(quadrant_rings=False)))


def test_holes_in_a_grid_are_no_ring():
    """A dark grid of 3 x 3 square windows, walls 6 px (a window, a crate's slats): its holes' hull is a square,
    no ellipse, and no candidate comes of it."""
    img = np.full((240, 320), 230, np.uint8)
    cv2.rectangle(img, (100, 60), (220, 180), 20, -1)
    for i in range(3):
        for j in range(3):
            x, y = 106 + 38 * i, 66 + 38 * j
            cv2.rectangle(img, (x, y), (x + 31, y + 31), 230, -1)
    b = threshold(img, DetectorParams())
    contours, hier = find_contours(b)
    assert hier is not None and (hier[0][:, 3] >= 0).sum() == 9  # the nine windows are holes of one outline
    assert ring_candidates(b, 0, DetectorParams()) == ring_candidates(b, 0, DetectorParams(quadrant_rings=False))


@pytest.fixture(scope="module")
def drawn_frames():
    """Forty drawn frames: rings of 70, 100, 140 and 200 px, a shadow one diameter across taking 75 % of the light."""
    return [(_shadowed(px, depth=0.75, size=1.0, seed=200 + k), px) for px in (70.0, 100.0, 140.0, 200.0)
            for k in range(10)]


def test_a_drone_s_shadow_as_wide_as_the_ring_is_read_through(drawn_frames, monkeypatch):
    """With both parts, 38 of the 40 drawn frames or more are found (40 when last measured); without them, at
    least four fewer (34; the quadrants alone 37, the finer closing alone 36)."""
    on = sum(_found(crossdet.Detector(None), img, px) for img, px in drawn_frames)
    monkeypatch.setattr(chain, "SHADE_DISKS", (2.5,))
    off_det = crossdet.Detector(None, DetectorParams(quadrant_rings=False))
    off = sum(_found(off_det, img, px) for img, px in drawn_frames)
    assert on >= 38 and on - off >= 4


def test_each_part_finds_frames_of_its_own(drawn_frames, monkeypatch):
    """The quadrants alone and the finer closing alone each find frames the other misses."""
    q_only = crossdet.Detector(None)
    monkeypatch.setattr(chain, "SHADE_DISKS", (2.5,))
    a = {k for k, (img, px) in enumerate(drawn_frames) if _found(q_only, img, px)}
    monkeypatch.setattr(chain, "SHADE_DISKS", (2.5, 1.6))
    s_only = crossdet.Detector(None, DetectorParams(quadrant_rings=False))
    b = {k for k, (img, px) in enumerate(drawn_frames) if _found(s_only, img, px)}
    assert a - b and b - a


def test_no_pattern_in_a_shadow_on_a_blank_board():
    """The same shadows on the drawn board without its ring and cross: nothing is found."""
    det = crossdet.Detector(None)
    for k in range(10):
        for px in (70.0, 140.0):
            assert det.detect(_shadowed(px, depth=0.75, size=1.0, seed=300 + k, blank=True)) == []


def test_param_checked():
    for bad in (1, "yes", None):
        with pytest.raises(ValueError, match="quadrant_rings"):
            DetectorParams(quadrant_rings=bad)


def _shadowed_frame(spec: str, seed: int, index: int, center, turn: float, depth: float):
    """Frame ``index`` of a spec's seed, rendered, with the benchmark's shadow one ring diameter across (centred at
    ``center``, turned by ``turn``, taking ``depth`` of the light), and a function telling whether a detector with
    the default lens finds its pattern within the benchmark's tolerance."""
    from tests.helpers import dataset_frame

    image, label = dataset_frame(spec, seed, index)
    D = label["ring_diameter_px"]
    m = SHADOW(image.shape, center, D, turn)
    img = np.clip(image.astype(np.float32) * (1 - depth * m), 0, 255).astype(np.uint8)
    cam = fisheye.default_camera()

    def hit(params):
        return any(math.dist(d.center, label["center_px"]) < max(3.0, 0.15 * D)
                   for d in crossdet.Detector(cam, params).detect(img))

    return hit


def _found_only_with(rescue: str, spec: str, seed: int, index: int, center, turn: float, depth: float) -> None:
    """``_shadowed_frame``'s frame: found by the default detector, not with ``rescue`` off."""
    hit = _shadowed_frame(spec, seed, index, center, turn, depth)
    assert hit(DetectorParams())
    assert not hit(DetectorParams().without(rescue))


@pytest.mark.render
def test_a_cross_failing_the_whole_cross_rules_under_the_shadow_is_judged_lit_again():
    """Descent, held-out seed 1020, frame 7 (a 129 px ring), with the benchmark's shadow one ring diameter across
    taking 40 % of the light: the cross passes its test, but the rotor disks darken the quadrants and the
    whole-cross rules fail on the patch as it is; divided by the board's white they pass (``shade_rules``). The
    frame is held out: the rule was built on the tuning seeds (clutter tuning 66), and this is the one held-out
    frame it finds in the benchmark."""
    _found_only_with("shade_rules", "descent", 1020, 7, (434.7353, 179.6459), 0.69964, 0.4)


@pytest.mark.render
@pytest.mark.camera_faces
def test_a_shadow_s_arm_paired_with_a_bar_gives_way_to_the_bars(monkeypatch):
    """Clutter, held-out seed 1060, frame 10 (a 123 px ring), with the benchmark's shadow one ring diameter across
    taking 75 % of the light: the thinning test's first passing pair of lines is an arm of the shadow and a bar, and
    the whole-cross rules refuse it (the other bar lies in a "quadrant"); the next passing pair, the two bars, passes
    them (``other_pairs``). Held out: the rescue was built on the tuning seeds' misses; this is a held-out frame it
    adds in the benchmark (drawn with the shadows of a run at 0.6 and 0.75 of the light). ``inner_edge`` inside
    outlines that are no ellipse (``chain.INNER_EDGE_MAX_RESIDUAL``) finds it too: it is off for that claim, and
    finds the frame alone."""
    frame = ("clutter", 1060, 10, (352.1686, 250.6352), 0.07927, 0.75)
    assert _shadowed_frame(*frame)(DetectorParams().without("other_pairs"))
    monkeypatch.setattr(chain, "INNER_EDGE_MAX_RESIDUAL", 0.0)
    _found_only_with("other_pairs", *frame)


@pytest.mark.render
@pytest.mark.camera_faces
@pytest.mark.parametrize("index,center,turn,depth", [(38, (309.9561, 267.6659), 1.55062, 0.6),
                                                      (45, (429.6866, 240.2746), 0.87868, 0.75)])
def test_a_ring_joined_to_its_shadow_s_rotor_disks_is_found_inside_its_outline(index, center, turn, depth):
    """Descent, held-out seed 1020, frames 38 and 45 (137 and 221 px rings), with the benchmark's shadow one ring
    diameter across: rotor disks on the ring's band and the board's margin join them to the ring, whose outline and
    its ellipse are then larger than the ring; the ring's outer edge inside that outline is an ellipse and verifies
    (``inner_edge``). Held out: the rescue was built on the tuning seeds' misses; these two frames are among those
    it adds in the benchmark."""
    _found_only_with("inner_edge", "descent", 1020, index, center, turn, depth)


@pytest.mark.render
@pytest.mark.camera_faces
@pytest.mark.parametrize("spec,seed,index,center,turn,depth", [
    ("descent", 1020, 40, (313.0672, 260.6746), 2.13629, 0.75),
    ("default", 41, 54, (230.6127, 270.8294), 0.57541, 0.6)])
def test_a_ring_joined_to_its_shadow_on_one_side_is_found_inside_its_bent_outline(spec, seed, index, center, turn,
                                                                                   depth, monkeypatch):
    """Descent and default held-out frames (67 and 74 px rings) under the benchmark's shadow one ring diameter
    across: the shadow's body and rotor disks join one side of the ring, and its outline is no ellipse (it fails
    the fit-residual test); searched inside it, the ring's outer edge is one and verifies (``inner_edge`` up to
    ``chain.INNER_EDGE_MAX_RESIDUAL``). Without that, the frame is missed. Held out: the limit was found on a
    thin-pattern frame and set on the benchmark's three seed groups alike; these are two of the frames it adds."""
    hit = _shadowed_frame(spec, seed, index, center, turn, depth)
    assert hit(DetectorParams())
    monkeypatch.setattr(chain, "INNER_EDGE_MAX_RESIDUAL", 0.0)
    assert not hit(DetectorParams())


@pytest.mark.render
@pytest.mark.camera_faces
def test_a_thin_ring_joined_to_the_drone_s_shadow_is_found(monkeypatch):
    """The thin-pattern spec's held-out frame 43 (a 73 px ring, its strokes 2.5 % of it): the rendered drone's
    shadow touches the ring from outside, and the joined outline (1.45 times the ring, residual 0.14) is no
    ellipse. The ring inside it is found and verified; without ``INNER_EDGE_MAX_RESIDUAL`` nothing is."""
    from tests.helpers import dataset_frame

    image, label = dataset_frame("thin-pattern", 1040, 43)
    assert label["drone_shadow"]
    det = crossdet.Detector(fisheye.default_camera(), pattern=fisheye.THIN)
    found = det.detect(image)
    assert len(found) == 1 and math.dist(found[0].center, label["center_px"]) < 0.15 * label["ring_diameter_px"]
    monkeypatch.setattr(chain, "INNER_EDGE_MAX_RESIDUAL", 0.0)
    assert det.detect(image) == []


@pytest.mark.parametrize("bars", [True, False], ids=["pattern", "ring only"])
def test_inner_edge_finds_the_ring_inside_a_larger_outline(bars):
    """``Verifier.inner_edge`` given an outline's ellipse 1.5 times the ring's, centred on it (a drawn 100 px
    pattern): the ring's outer edge inside it is found and the pattern verified at its centre; a drawn ring with no
    cross inside the same ellipse gives nothing."""
    img = draw_pattern(fisheye.MBZIRC, 100.0, angle_deg=30.0, seed=2, blur=1.0, noise=2.0)
    if not bars:
        img = img.copy()
        cv2.circle(img, tuple(int(v) for v in CENTER), int(0.39 * 100), 225, -1)  # the cross painted over
    det = crossdet.Detector(None)
    big = (tuple(CENTER), (150.0, 150.0), 0.0)
    view = det.verifier.geometry.virtual(big[0])
    ell_v = big  # no camera: the virtual view is the frame
    got = det.verifier.inner_edge(img, view, ell_v, {"verification": 0.0, "refinement": 0.0})
    if bars:
        assert got is not None and math.dist(got.center, CENTER) < 1.5
        assert 90 < max(got.ellipse[1]) < 110
    else:
        assert got is None


def test_other_pairs_are_every_passing_pair_in_order():
    """``thinning_crosses``: its first is ``verify_thinning``'s evidence; on a drawn clean pattern's patch every
    passing pair is the bars (lines of the bars' two edges among the four strongest): the same crossing within a
    pixel and a half, every direction within 6 degrees of the first pair's or at right angles to it."""
    from crossdet.detector.candidates import ellipse_points
    from crossdet.detector.ellipse_fit import fit_ellipse
    from crossdet.detector.verify.levels import patch_levels
    from crossdet.detector.verify.thinning import thinning_crosses, verify_thinning

    img = draw_pattern(fisheye.MBZIRC, 100.0, angle_deg=20.0, seed=1, blur=1.0, noise=2.0)
    det = crossdet.Detector(None)
    got = det.detect(img)
    assert len(got) == 1 and got[0].variant == "thinning"
    ver = det.verifier
    ell = got[0].ellipse
    view = ver.geometry.virtual(ell[0])
    pts = view.from_pixels(ellipse_points(ell))
    patch = ver.rectified_patch(img, view, fit_ellipse(pts), 24)
    lv = patch_levels(patch, det.params.proportions)
    all_ = list(thinning_crosses(patch, lv, det.params))
    first = verify_thinning(patch, lv, det.params)
    assert all_ and first is not None and np.allclose(all_[0].angles, first.angles)
    for ev in all_:
        assert math.dist(ev.center, all_[0].center) < 1.5
        for a in ev.angles:  # the drawn bars are at right angles
            d = (math.degrees(a) - math.degrees(all_[0].angles[0])) % 90
            assert min(d, 90 - d) < 6.0


def test_the_skeleton_s_lines_are_paired_beyond_the_two_strongest(drawn_frames, monkeypatch):
    """The shadow's arms, as dark as the ink under it, add lines to the thinning test's skeleton, and the strongest
    two may be an arm and a bar: the bars are looked for among the four strongest distinct lines
    (``thinning.THINNING_LINES``). Paired from the two strongest alone, 32 of the 40 drawn frames or fewer are
    found (31 when measured; 40 with four)."""
    from crossdet.detector.verify import thinning

    monkeypatch.setattr(thinning, "THINNING_LINES", 2)
    det = crossdet.Detector(None)
    assert sum(_found(det, img, px) for img, px in drawn_frames) <= 32


def test_the_first_pair_is_the_strongest_line_and_the_strongest_across_it():
    """``_hough_pairs``: of distinct lines (strongest first), pairs at least 55 degrees apart, by the stronger line's
    rank, then the weaker's (the first: the strongest line and the strongest across it); a line 8 degrees or less
    and 0.15 radii from a stronger one is that line again."""
    from crossdet.detector.verify.thinning import _distinct, _hough_pairs

    lines = np.array([[10.0, 0.0], [10.5, 0.05], [3.0, 1.6], [20.0, 0.3], [5.0, 2.4]], np.float32)
    d = _distinct(lines, 20.0, 4)
    assert [round(t, 2) for _, t in d] == [0.0, 1.6, 0.3, 2.4]  # 0.05 is the first line again
    pairs = _hough_pairs(d)
    # directions 0, 92, 17 and 138 degrees: 0-17 and 0-138 (43 apart) and 92-138 (46) are too close
    assert [(round(a[1], 2), round(b[1], 2)) for a, b in pairs] == [(0.0, 1.6), (1.6, 0.3), (0.3, 2.4)]
    # 0 and 30 degrees are too close to 0 for a pair, 140 and 30 are not: the strongest line's pair comes first
    d = [(0.0, 0.0), (0.0, math.radians(140)), (0.0, math.radians(30)), (0.0, math.radians(90))]
    assert [(round(math.degrees(a[1])), round(math.degrees(b[1]))) for a, b in _hough_pairs(d)] == \
        [(0, 90), (140, 30), (30, 90)]
