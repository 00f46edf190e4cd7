"""Ring candidates: whole and cut rings, the contour filters, board blobs, short hulls."""

import cv2
import numpy as np
import pytest

import crossdet
from crossdet.detector.candidates import ring_candidates
from crossdet.detector.params import DetectorParams
from tests.detector.drawn import board_pattern


def test_ring_cut_by_border_is_a_partial_candidate():
    img = np.full((200, 300), 255, np.uint8)
    cv2.circle(img, (150, 20), 60, 0, 12)  # a ring whose top runs off the frame
    b = cv2.adaptiveThreshold(img, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY_INV, 31, 10)
    p = DetectorParams()
    assert ring_candidates(b, 0, p) == []
    cands = ring_candidates(b, 0, p, partial=True)
    assert len(cands) == 1 and cands[0].partial
    (cx, cy), (w, h), _ = cands[0].ellipse
    assert abs(cx - 150) < 1.5 and abs(cy - 20) < 1.5 and abs(max(w, h) / 2 - 66) < 2.0


@pytest.mark.parametrize("left, cut", [(1, False), (-3, True)])
def test_a_ring_that_touches_the_border_is_a_candidate_from_its_holes(left, cut):
    """A ring whose outline reaches the frame's edge but stays closed (its holes whole) has no inner arc on its
    outline for the cut-ring fit: the hole test finds it, a cut candidate when its ellipse leaves the frame."""
    R, w = 50, 10
    img = np.full((200, 300), 255, np.uint8)
    cv2.circle(img, (left + R, 100), R - w // 2, 0, w)  # outer edge at x = left
    cv2.line(img, (left + R - 30, 70), (left + R + 30, 130), 0, w)  # the bars keep the ring closed where it is cut
    cv2.line(img, (left + R - 30, 130), (left + R + 30, 70), 0, w)
    b = np.where(img < 128, 255, 0).astype(np.uint8)
    p = DetectorParams()
    assert ring_candidates(b, 0, p) == []  # not whole inside the frame
    cands = ring_candidates(b, 0, p, partial=True)
    assert len(cands) == 1 and cands[0].partial == cut
    (cx, cy), (ew, eh), _ = cands[0].ellipse
    assert abs(cx - (left + R)) < 2.0 and abs(cy - 100) < 1.5 and abs(max(ew, eh) / 2 - R) < 2.5


def test_whole_ring_candidate_and_hole_test():
    img = np.full((200, 300), 255, np.uint8)
    cv2.circle(img, (150, 100), 40, 0, 8)
    cv2.circle(img, (60, 60), 20, 0, -1)  # a solid disc: no hole, not a ring
    b = cv2.adaptiveThreshold(img, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY_INV, 31, 10)
    cands = ring_candidates(b, 0, DetectorParams())
    assert len(cands) == 1
    assert np.hypot(cands[0].ellipse[0][0] - 150, cands[0].ellipse[0][1] - 100) < 1.0


def test_a_hull_of_few_points_is_verified_from_its_ellipse():
    """A small ring's convex hull can have fewer than 8 points (too few for an ellipse fit in the virtual view):
    its image-space ellipse stands in, so the pattern is still verified; on a patternless board it is not."""
    import crossdet
    from crossdet.detector.candidates import RingCandidate

    det = crossdet.Detector(None)
    img, c = board_pattern()
    a = np.linspace(0, 2 * np.pi, 7, endpoint=False)
    hull = np.column_stack([c[0] + 9.0 * np.cos(a), c[1] + 9.0 * np.sin(a)])
    cand = RingCandidate(hull, (c, (18.0, 18.0), 0.0), 0.02, 0.5, 0)
    t = {"verification": 0.0, "refinement": 0.0}
    found = det._verify(img, cand, t)
    assert found is not None and np.hypot(found.center[0] - c[0], found.center[1] - c[1]) < 0.5
    blank, _ = board_pattern(bars=0)
    assert det._verify(blank, cand, t) is None


def test_outer_contour_filter_matches_the_hierarchy_test():
    """The compiled early filter keeps what the numpy test on OpenCV's hierarchy keeps, in order."""
    from crossdet.detector._candidates_kernels import outer_contours

    rng = np.random.default_rng(8)
    for _ in range(30):
        b = (rng.random((60, 80)) < 0.45).astype(np.uint8) * 255
        b = cv2.medianBlur(b, 3)
        contours, hier = cv2.findContours(b, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
        h = hier[0]
        lengths = np.fromiter(map(len, contours), np.int64, len(contours))
        for min_points in (1, 14):
            for holeless in (False, True):
                want = np.nonzero((h[:, 3] < 0) & (lengths >= min_points) & ((h[:, 2] >= 0) | holeless))[0]
                np.testing.assert_array_equal(outer_contours(lengths, h, min_points, holeless), want)


def test_longest_off_border_runs_are_the_two_longest_of_all_runs():
    """The two longest runs of off-border points along a closed outline, as sorting every run by length gives them
    (stable: of equal runs the later one counts as longer), wrapping around the outline's start."""
    from crossdet.detector.candidates import _longest_off_border_runs

    rng = np.random.default_rng(4)
    for _ in range(300):
        n = int(rng.integers(2, 80))
        off = rng.random(n) < rng.uniform(0.3, 0.95)
        off[int(rng.integers(0, n))] = False  # at least one point on the border
        runs, i = [], 0
        k = int(np.argmin(off))
        order = [(k + j) % n for j in range(n)]
        while i < n:  # every run, walking from the first border point
            if off[order[i]]:
                j = i
                while j < n and off[order[j]]:
                    j += 1
                runs.append(np.array(order[i:j]))
                i = j
            else:
                i += 1
        want = sorted(runs, key=len)[-2:]
        got = _longest_off_border_runs(off)
        assert len(got) == len(want)
        for a, b in zip(got, want):
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("angle", [0.0, 20.0, 45.0])
def test_board_blob_candidates_put_the_ring_at_the_clipped_board_and_its_size(angle):
    """A 24 px square board clipped white (255) over a bright roof (200), a faint ring on it: the one solid
    blob within ``blob_margin`` of the region's brightest is the board, and its hypothesis is the ring's circle
    (centre within 0.5 px, diameter within 5% of 0.68 of the side, the closed form of a square's second
    moments). A bright L (not solid), a 4 px speck (too small for a ring of ``min_ring_px``) and a plain clipped
    square (nothing darker than the board where its ring would be) give none."""
    from crossdet.detector.candidates import board_blob_candidates, fit_residual

    img = np.full((120, 160), 200, np.uint8)
    c = np.array([60.3, 58.7])
    side = 24.0
    t = np.radians(angle)
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * side / 2 @ np.array([[np.cos(t), np.sin(t)], [-np.sin(t), np.cos(t)]])
    ss = 8  # drawn supersampled, so the square's edges are area-averaged like a render's
    big = cv2.resize(img, (160 * ss, 120 * ss), interpolation=cv2.INTER_NEAREST)
    cv2.fillConvexPoly(big, np.round(((corners + c + 0.5) * ss)).astype(np.int32), 255)
    cv2.circle(big, tuple(int(v) for v in (c + 0.5) * ss), int(0.3 * side * ss), 235, int(0.07 * side * ss))
    # an L of clipped white (its hull is half empty) and a speck, away from the board
    cv2.rectangle(big, (115 * ss, 10 * ss), (150 * ss, 16 * ss), 255, -1)
    cv2.rectangle(big, (115 * ss, 10 * ss), (121 * ss, 45 * ss), 255, -1)
    cv2.rectangle(big, (130 * ss, 90 * ss), (134 * ss, 94 * ss), 255, -1)
    cv2.rectangle(big, (18 * ss, 84 * ss), (42 * ss, 108 * ss), 255, -1)  # a plain clipped square: no pattern inside
    img = cv2.resize(big, (160, 120), interpolation=cv2.INTER_AREA)
    p = DetectorParams()
    cands = board_blob_candidates(img, (0, 0, 160, 120), p)
    assert len(cands) == 1
    (x, y), (w, h), _ = cands[0].ellipse
    assert np.hypot(x - c[0], y - c[1]) < 0.5
    assert abs(w / (0.68 * side) - 1) < 0.05 and abs(h / (0.68 * side) - 1) < 0.05
    assert cands[0].contour.shape == (32, 2) and fit_residual(cands[0].contour, cands[0].ellipse) < 1e-9  # on it
    # the offset of a region's box carries into frame pixels; an empty box has no blob
    sub = board_blob_candidates(img, (20, 10, 110, 110), p)
    assert len(sub) == 1 and np.allclose(sub[0].ellipse[0], cands[0].ellipse[0], atol=0.3)
    assert board_blob_candidates(img, (50, 50, 50, 60), p) == []


def test_a_squashed_cut_ring_whose_cross_joins_it_is_a_candidate_from_its_outer_arc():
    """A thin ring squashed 3:1 (outer semi-axes 93 x 33 px), cut by the top border, the cross drawn into it: the
    radius split of its outline fails, and the longest run of the outline off the border (the outer arc) gives a
    cut-ring candidate within 2 px of the outer ellipse, its axes within 2% and 8%; without the runs there is none. A dark bar across
    the border makes such a candidate too, and no detection."""
    import crossdet.detector.candidates as C

    b = np.zeros((120, 240), np.uint8)
    cv2.ellipse(b, (120, 8), (90, 30), 0, 0, 360, 255, 6)
    for s in (1, -1):
        cv2.line(b, (50, 8 - s * 22), (190, 8 + s * 22), 255, 6)
    p = DetectorParams()
    got = C.ring_candidates(b, 0, p, partial=True)
    assert len(got) == 1 and got[0].partial
    (x, y), axes, _ = got[0].ellipse
    assert np.hypot(x - 120, y - 8) < 2.0
    assert abs(max(axes) / 186 - 1) < 0.02 and abs(min(axes) / 66 - 1) < 0.08  # the minor axis from half an arc
    saved = C._longest_off_border_runs
    try:
        C._longest_off_border_runs = lambda off: []
        assert C.ring_candidates(b, 0, p, partial=True) == []
    finally:
        C._longest_off_border_runs = saved
    # a dark bar across the border is such an arc too (three sides of a rectangle fit an ellipse this well): a
    # hypothesis only, which the cross verification rejects
    img = np.full((240, 376), 220, np.uint8)
    cv2.rectangle(img, (150, 0), (180, 90), 30, -1)
    assert any(c.partial for c in C.ring_candidates(np.where(img < 128, 255, 0).astype(np.uint8), 0, p, partial=True))
    assert crossdet.Detector(None).detect(img) == []


@pytest.mark.parametrize("mode", [cv2.RETR_CCOMP, cv2.RETR_EXTERNAL])
@pytest.mark.parametrize("approx", [cv2.CHAIN_APPROX_NONE, cv2.CHAIN_APPROX_SIMPLE])
def test_bounding_boxes_are_opencvs_for_thousands_of_outlines(mode, approx):
    from crossdet.detector.candidates import bounding_boxes

    rng = np.random.default_rng(3)
    b = (cv2.GaussianBlur(rng.random((240, 376)).astype(np.float32), (3, 3), 0) > 0.5).astype(np.uint8)
    contours, _ = cv2.findContours(b, mode, approx)
    assert len(contours) > 300
    assert np.array_equal(bounding_boxes(contours), np.array([cv2.boundingRect(c) for c in contours]))
    assert np.array_equal(bounding_boxes(contours[:7]), np.array([cv2.boundingRect(c) for c in contours[:7]]))
    assert bounding_boxes([]).shape == (0, 4)


@pytest.mark.parametrize("axes, angle", [((112, 112), 0), ((112, 80), 30)])
def test_a_ring_cut_by_a_corner_to_a_quarter_of_its_outer_arc_is_a_candidate_from_its_two_arcs(axes, angle):
    """A ring centred near the frame's corner, 25 px wide, shows about 28 % of its outer arc and its inner arc: the
    outline's two runs off the border give a cut candidate within a tenth of the radius of the drawn centre and
    10 % of the drawn outer axes; with the single-arc coverage (0.35) there is none."""
    import crossdet.detector.candidates as C

    b = np.zeros((200, 300), np.uint8)
    cv2.ellipse(b, (4, 195), axes, angle, 0, 360, 255, 25)
    p = DetectorParams()
    got = C.ring_candidates(b, 0, p, partial=True)
    assert len(got) == 1 and got[0].partial
    (x, y), (w, h), _ = got[0].ellipse
    outer = 2 * np.array(axes, float) + 25
    assert np.hypot(x - 4, y - 195) < 0.1 * outer[0] / 2
    assert np.all(np.abs(np.sort([w, h]) / np.sort(outer) - 1) < 0.1)
    assert C.TWO_RUN_MIN_COVERAGE < 0.35
    saved = C.TWO_RUN_MIN_COVERAGE
    try:
        C.TWO_RUN_MIN_COVERAGE = 0.35
        assert C.ring_candidates(b, 0, p, partial=True) == []
    finally:
        C.TWO_RUN_MIN_COVERAGE = saved
