"""The ``bars`` stage: a pattern so close that its ring is mostly out of the frame, found by its cross.

The frames are drawn: the pattern from its spec on a flat board, seen by a pinhole camera through the plane's
homography, so the true centre is the homography's image of the board's centre (closed form)."""

import math

import cv2
import numpy as np
import pytest

import crossdet
import fisheye
from crossdet.detector import bars
from crossdet.detector.params import DetectorParams
from crossdet.detector.proportions import proportions
from crossdet.detector.threshold import pyramid
from tests.detector.drawn import rings_with_strokes

SHAPE = (360, 640)
F = 420.0  # px
K = np.array([[F, 0, 319.5], [0, F, 179.5], [0, 0, 1.0]])


def _rot(tilt_deg: float, yaw_deg: float) -> np.ndarray:
    a, b = math.radians(tilt_deg), math.radians(yaw_deg)
    rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    rz = np.array([[math.cos(b), -math.sin(b), 0], [math.sin(b), math.cos(b), 0], [0, 0, 1]])
    return rx @ rz


def _canonical(spec: fisheye.PatternSpec, *, px_per_m: float, bars_drawn: int = 2, ring: bool = True,
               window: bool = False, half_bar: int = 0) -> np.ndarray:
    """The board seen square-on, ``px_per_m`` px a metre, its centre at the image's centre; ``bars_drawn`` of
    the two bars, the ring or not; ``window``: a window instead, a dark square frame where the ring would be and
    mullions from the middle of each side to the opposite one; ``half_bar`` 1 or -1: the second bar from the
    centre to one tip only, that sign's (three arms)."""
    n = int(round(spec.board_m * px_per_m)) | 1
    img = np.full((n, n), 60, np.uint8)
    c = (n - 1) / 2
    s = px_per_m

    def square(half, value):
        a, b = int(round(c - half * s)), int(round(c + half * s))
        img[a:b + 1, a:b + 1] = value

    square(spec.board_m / 2, 60)
    square(spec.board_m / 2 - spec.frame_m, 235)
    if ring:
        cv2.circle(img, (int(c), int(c)), int(round(spec.ring_outer_m / 2 * s)), 15, -1, cv2.LINE_AA)
        cv2.circle(img, (int(c), int(c)), int(round(spec.ring_inner_m / 2 * s)), 235, -1, cv2.LINE_AA)
    if window:
        square(spec.ring_outer_m / 2, 15)
        square(spec.ring_inner_m / 2, 235)
    for a in ((0.0, 90.0) if window else (45.0, 135.0))[:bars_drawn]:
        t = math.radians(a)
        half = spec.ring_inner_m / 2 + 0.01 if window else spec.bar_length_m / 2  # mullions meet the frame
        d = np.array([math.cos(t), math.sin(t)]) * half * s
        nrm = np.array([-math.sin(t), math.cos(t)]) * spec.bar_width_m / 2 * s
        ends = (0 * d, d) if half_bar == 1 and a in (135.0, 90.0) else \
            (-d, 0 * d) if half_bar == -1 and a in (135.0, 90.0) else (-d, d)
        pts = np.array([c + ends[1] + nrm, c + ends[1] - nrm, c + ends[0] - nrm, c + ends[0] + nrm])
        cv2.fillConvexPoly(img, np.rint(pts * 16).astype(np.int32), 15, cv2.LINE_AA, shift=4)
    return img


def view(spec=fisheye.MBZIRC, *, center=(90.0, 250.0), distance_m=0.8, tilt_deg=20.0, yaw_deg=10.0,
         noise=2.0, seed=0, gain=1.0, **kw):
    """The board at ``distance_m`` along the ray of pixel ``center``, tilted and turned; returns the frame (uint8,
    ground 100 with noise) and the true centre (the homography's image of the board's centre)."""
    px_per_m = 700.0
    canon = _canonical(spec, px_per_m=px_per_m, **kw)
    c = (canon.shape[0] - 1) / 2
    R = _rot(tilt_deg, yaw_deg)
    ray = np.linalg.solve(K, [center[0], center[1], 1.0])
    t = ray / np.linalg.norm(ray) * distance_m
    to_m = np.array([[1 / px_per_m, 0, -c / px_per_m], [0, 1 / px_per_m, -c / px_per_m], [0, 0, 1.0]])
    H = K @ np.column_stack([R[:, 0], R[:, 1], t]) @ to_m
    lit = cv2.warpPerspective(canon, H, SHAPE[::-1], flags=cv2.INTER_AREA, borderValue=100).astype(float)
    seen = cv2.warpPerspective(np.ones_like(canon), H, SHAPE[::-1], flags=cv2.INTER_NEAREST, borderValue=0) > 0
    img = np.where(seen, lit * gain, 100.0) + np.random.default_rng(seed).normal(0, noise, SHAPE)
    p = H @ [c, c, 1.0]
    return np.clip(np.rint(img), 0, 255).astype(np.uint8), (p[0] / p[2], p[1] / p[2])


#: close views whose ring is mostly out of the frame: centre, distance, tilt, yaw
CLOSE = [((90.0, 250.0), 0.8, 20.0, 10.0), ((560.0, 90.0), 0.9, 35.0, -25.0), ((320.0, 60.0), 1.0, 10.0, 70.0),
         ((150.0, 290.0), 0.8, 30.0, 30.0), ((560.0, 200.0), 1.1, 0.0, 0.0), ((70.0, 180.0), 0.9, 30.0, 100.0)]


def _ring_in_view(spec, center, distance_m, tilt, yaw) -> float:
    """The share of the ring's outer circle inside the frame."""
    c = (int(round(spec.board_m * 700.0)) | 1 - 1) / 2
    R = _rot(tilt, yaw)
    ray = np.linalg.solve(K, [center[0], center[1], 1.0])
    t = ray / np.linalg.norm(ray) * distance_m
    a = np.linspace(0, 2 * np.pi, 360, endpoint=False)
    P = np.column_stack([np.cos(a), np.sin(a), np.zeros_like(a)]) * spec.ring_outer_m / 2
    q = (K @ (P @ R.T + t).T).T
    uv = q[:, :2] / q[:, 2:]
    H, W = SHAPE
    return float(((uv[:, 0] >= 0) & (uv[:, 0] < W) & (uv[:, 1] >= 0) & (uv[:, 1] < H)).mean())


@pytest.mark.parametrize("case", CLOSE)
def test_close_views_found_by_their_bars(case):
    center, dist, tilt, yaw = case
    img, truth = view(center=center, distance_m=dist, tilt_deg=tilt, yaw_deg=yaw, seed=len(center) + int(dist * 10))
    assert _ring_in_view(fisheye.MBZIRC, center, dist, tilt, yaw) < 0.75  # mostly out of view: what the stage is for
    found = bars.bar_crosses(pyramid(img, 4), (3,), proportions(fisheye.MBZIRC), window=25, min_range=30,
                             max_points=40)
    assert len(found) == 1
    x = found[0]
    assert math.dist(x.center, truth) < 0.25 * x.width_px  # refined on x1/2: a quarter of a bar width
    assert len(x.inner) >= bars.MIN_RING_POINTS
    # and by the detector, with or without a camera, as the ``bars`` stage when the others find nothing
    for det in (crossdet.Detector(None), crossdet.Detector(fisheye.Pinhole(K, size=SHAPE[::-1]))):
        got = det.detect(img)
        assert len(got) == 1
        if got[0].stage == "bars":
            assert got[0].variant == "bars" and 0.5 <= got[0].score <= 0.8
            assert math.dist(got[0].center, truth) < 0.25 * x.width_px
            assert got[0].distance_m is None and (det.camera is None) == (got[0].ray is None)
            # tracking from it: the next frame's search starts from its region (here the same frame)
            again = det.detect(img, roi=got[0])
            assert len(again) == 1 and math.dist(again[0].center, truth) < 0.25 * x.width_px
            assert got[0].to_dict()["variant"] == "bars"
        else:  # another stage's detection of the cut ring, within the evaluation's tolerance (0.15 diameters)
            assert math.dist(got[0].center, truth) < 0.15 * 10 * x.width_px


def test_the_stage_adds_what_the_others_miss():
    """On the close views, the detector without ``bars`` misses some that the default finds (the stage's reason)."""
    det, without = crossdet.Detector(None), crossdet.Detector(None, DetectorParams().without("bars"))
    gained = 0
    for center, dist, tilt, yaw in CLOSE:
        img, truth = view(center=center, distance_m=dist, tilt_deg=tilt, yaw_deg=yaw)
        hit = [d for d in det.detect(img) if math.dist(d.center, truth) < 10]
        missed = not [d for d in without.detect(img) if math.dist(d.center, truth) < 10]
        gained += bool(hit) and missed
    assert gained >= 2


def test_a_shadowed_close_view_is_found():
    """The tests are ratios: the same view at a third of the light (a shadow over the board) is found too."""
    img, truth = view(gain=0.35, noise=1.0)
    found = bars.bar_crosses(pyramid(img, 4), (3,), proportions(fisheye.MBZIRC), window=25, min_range=30,
                             max_points=40)
    assert len(found) == 1 and math.dist(found[0].center, truth) < 0.25 * found[0].width_px


def test_other_proportions_from_the_spec():
    """Wider, shorter bars (the stage reads the bars' length over width and the ring's from the spec)."""
    spec = fisheye.PatternSpec(bar_width_m=0.16, bar_length_m=0.7, ring_width_m=0.12)
    img, truth = view(spec, center=(500.0, 120.0), distance_m=1.0, tilt_deg=25.0, yaw_deg=-40.0)
    found = bars.bar_crosses(pyramid(img, 4), (3,), proportions(spec), window=25, min_range=30, max_points=40)
    assert len(found) == 1 and math.dist(found[0].center, truth) < 0.25 * found[0].width_px
    assert crossdet.Detector(None, pattern=spec).detect(img)


def _find(img):
    return bars.bar_crosses(pyramid(img, 4), (3,), proportions(fisheye.MBZIRC), window=25, min_range=30,
                            max_points=40)


@pytest.mark.parametrize("seed", [45, 144])
def test_the_ground_between_boards_is_no_quadrant(seed, monkeypatch):
    """Tiled boards with a ring and one bar each (``one_bar_rings``): the gray ground between the boards, at the
    frame's corner, has four "arms" and the boards' edges for a ring, and its quadrants' mean passes for board.
    One of its quadrants is ground (``quadrant_levels``): nothing is found, by the stage or the detector; without
    the per-quadrant test the stage finds that crossing (the false pattern these seeds gave)."""
    from crossdet.adversarial import adversarial_frame

    img = adversarial_frame("one_bar_rings", seed=seed)
    assert _find(img) == []
    for det in (crossdet.Detector(None), crossdet.Detector(fisheye.default_camera())):
        assert det.detect(img) == []
    monkeypatch.setattr(bars, "quadrant_levels", lambda *a: [])
    assert len(_find(img)) == 1


def test_quadrant_levels_on_drawn_quadrants():
    """The lower quartile on each bisector: a plus of 25 on white 220 with one quadrant painted 90 gives 220,
    220, 220 and 90 (in the arms' order), and a bisector out of the frame gives no level."""
    img = np.full((200, 200), 220, np.uint8)
    c = (100.0, 100.0)
    img[100:, 100:] = 90  # the quadrant between the arms at 0 and 90 degrees (image y down)
    img[95:106, :] = 25
    img[:, 95:106] = 25
    angles = [0.0, np.pi / 2, np.pi, 1.5 * np.pi]
    got = bars.quadrant_levels(img, c, angles, 15.0, 30.0)
    assert got == [90.0, 220.0, 220.0, 220.0]
    assert len(bars.quadrant_levels(img[:, :100], (99.0, 100.0), angles, 15.0, 30.0)) == 2


def test_a_shadow_over_one_quadrant_is_found():
    """A shadow taking 40 % of the light over one quadrant's middle (the drone's rotor, say): that quadrant's
    level falls to 0.6 of the others', still far above the bars', and the close view is found. (A shadow deeper
    than about half the light turns the quadrant to ink in the dark binary, and the crossing is no longer one of
    four arms: a limit of the stage's first step, not of its quadrant test.)"""
    img, truth = view(noise=1.0)
    found = _find(img)
    assert len(found) == 1
    x = found[0]
    w = x.width_px
    H, W = img.shape
    inside = [(int(round(x.center[0] + 2.25 * w * np.cos(a))), int(round(x.center[1] + 2.25 * w * np.sin(a))))
              for a in bars._bisectors(x.angles)]
    inside = [(u, v) for u, v in inside if w <= u < W - w and w <= v < H - w]
    assert inside  # a quadrant wholly in view
    shade = np.ones(img.shape, np.float32)
    cv2.circle(shade, inside[0], int(round(0.7 * w)), 0.6, -1)
    dark = np.clip(img * shade, 0, 255).astype(np.uint8)
    c3 = (x.center[0] / 8, x.center[1] / 8)  # the crossing on level 3, where the stage measures
    lit = bars.quadrant_levels(pyramid(img, 4)[3], c3, x.angles, 1.5 * w / 8, 3 * w / 8)
    shaded = bars.quadrant_levels(pyramid(dark, 4)[3], c3, x.angles, 1.5 * w / 8, 3 * w / 8)
    assert min(shaded) < 0.7 * min(lit) and min(shaded) > 2 * float(np.percentile(img[img < 60], 50))
    again = _find(dark)
    assert len(again) == 1 and math.dist(again[0].center, truth) < 0.25 * w


@pytest.mark.parametrize("kw", [{"ring": False}, {"bars_drawn": 1}], ids=["no ring", "one bar"])
def test_parts_of_a_pattern_are_not_one(kw):
    """Two crossing bars without the ring, and one bar in the ring, give nothing."""
    for center, dist, tilt, yaw in CLOSE:
        img, _ = view(center=center, distance_m=dist, tilt_deg=tilt, yaw_deg=yaw, **kw)
        assert bars.bar_crosses(pyramid(img, 4), (3,), proportions(fisheye.MBZIRC), window=25, min_range=30,
                                max_points=40) == []


def test_a_close_window_passes_for_the_pattern():
    """The stage's documented limit: a window's mullions in a square frame mostly out of view pass for the
    pattern on some views (the frame's corner in view passes for the ring's arc). If this starts failing, the
    limit is gone: take it out of ``crossdet.detector.bars``' docstring and the README."""
    passed = 0
    for center, dist, tilt, yaw in CLOSE:
        img, _ = view(center=center, distance_m=dist, tilt_deg=tilt, yaw_deg=yaw, ring=False, window=True)
        passed += bool(bars.bar_crosses(pyramid(img, 4), (3,), proportions(fisheye.MBZIRC), window=25,
                                        min_range=30, max_points=40))
    assert 0 < passed < len(CLOSE)


#: close views whose crossing is 20-40 px from the frame's edge (left, right, top, bottom): an arm leaves the frame
#: at once
EDGE = [((20.0, 150.0), 0.9, 30.0, 30.0), ((600.0, 260.0), 1.0, 15.0, 40.0), ((200.0, 25.0), 1.0, 35.0, 80.0),
        ((450.0, 330.0), 1.0, 35.0, 40.0)]


@pytest.mark.parametrize("case", EDGE)
def test_a_crossing_near_the_edge_with_arms_out_of_view(case):
    """The arm that leaves the frame at once is its opposite's (``bars_edge_arms``); without that the cross is
    not found by its bars."""
    center, dist, tilt, yaw = case
    img, truth = view(center=center, distance_m=dist, tilt_deg=tilt, yaw_deg=yaw, seed=3)
    kw = dict(window=25, min_range=30, max_points=40)
    shape = proportions(fisheye.MBZIRC)
    found = bars.bar_crosses(pyramid(img, 4), (3,), shape, **kw)
    assert len(found) == 1 and math.dist(found[0].center, truth) < 0.25 * found[0].width_px
    H, W = SHAPE
    out = [a for a in found[0].angles  # arms whose bar (3.8 widths to a tip) leaves the frame before its tip
           if not 0 <= truth[0] + 3.8 * found[0].width_px * math.cos(a) < W
           or not 0 <= truth[1] + 3.8 * found[0].width_px * math.sin(a) < H]
    assert len(out) >= 1
    assert bars.bar_crosses(pyramid(img, 4), (3,), shape, edge_arms=False, **kw) == []


def test_the_detector_finds_crossings_near_the_edge():
    """The ``bars`` stage runs only after a cut ring hypothesis failed (``Frame.cut_tried``): the detector finds
    two of the four close views near the edge (the others make no cut hypothesis), one of them by its bars
    alone."""
    det, off = crossdet.Detector(None), crossdet.Detector(None, DetectorParams(bars_edge_arms=False))
    hits, by_bars = 0, 0
    for center, dist, tilt, yaw in EDGE:
        img, truth = view(center=center, distance_m=dist, tilt_deg=tilt, yaw_deg=yaw, seed=3)
        got = [d for d in det.detect(img) if math.dist(d.center, truth) < 15]
        hits += bool(got)
        by_bars += bool(got) and not [d for d in off.detect(img) if math.dist(d.center, truth) < 15]
    assert hits >= 2 and by_bars >= 1


@pytest.mark.parametrize("half", [1, -1])
def test_a_half_cross_in_a_ring_is_not_one(half):
    """Three arms in a ring, the fourth missing inside the frame (its ray meets the board's white), give
    nothing on every close view."""
    for center, dist, tilt, yaw in CLOSE:
        img, _ = view(center=center, distance_m=dist, tilt_deg=tilt, yaw_deg=yaw, half_bar=half)
        assert bars.bar_crosses(pyramid(img, 4), (3,), proportions(fisheye.MBZIRC), window=25, min_range=30,
                                max_points=40) == []


def _clutter(seed: int) -> np.ndarray:
    """A drawn clutter frame: odd seeds, rings with a diagonal stroke through them (parts of many patterns);
    even seeds, a dozen dark stripes 10-80 px wide at random on white."""
    rng = np.random.default_rng(1000 + seed)
    if seed % 2:
        return rings_with_strokes(rng)
    img = np.full((480, 752), 220, np.uint8)
    for _ in range(12):
        p0 = (int(rng.integers(-50, 800)), int(rng.integers(-50, 530)))
        p1 = (int(rng.integers(-50, 800)), int(rng.integers(-50, 530)))
        cv2.line(img, p0, p1, int(rng.integers(0, 80)), int(rng.integers(10, 80)))
    return img


#: drawn clutter frames where two strokes of different widths cross with arcs around: a cross by its bars
#: without the width test (found among 400 drawn frames of four kinds)
_UNEQUAL = (41, 53, 78, 94, 314)


def test_bars_of_different_widths_are_not_the_pattern(monkeypatch):
    """Clutter where two dark strokes of different widths cross with arcs of other rings about them: no cross
    with the bars' width test (``MAX_BAR_WIDTH_RATIO``); without it, each passes for the pattern (with the
    per-quadrant test off as well: the ground around some of these strokes fails it too)."""
    kw = dict(window=25, min_range=30, max_points=40)
    shape = proportions(fisheye.MBZIRC)
    pyrs = [pyramid(_clutter(s), 4) for s in _UNEQUAL]
    assert all(bars.bar_crosses(pyr, (3,), shape, **kw) == [] for pyr in pyrs)
    monkeypatch.setattr(bars, "MAX_BAR_WIDTH_RATIO", math.inf)
    monkeypatch.setattr(bars, "quadrant_levels", lambda *a: [])
    assert all(bars.bar_crosses(pyr, (3,), shape, **kw) for pyr in pyrs)


def test_bar_width_ratio_on_a_drawn_plus():
    """A plus of bars 6 and 12 px wide: the ratio is about 2 (the runs' ends are half-pixel samples); equal
    bars give about 1."""
    for wide, want in ((6, 1.0), (12, 2.0)):
        img = np.full((120, 120), 220, np.uint8)
        cv2.rectangle(img, (57, 10), (62, 110), 20, -1)  # 6 px wide, vertical
        cv2.rectangle(img, (10, 60 - wide // 2), (110, 59 + wide - wide // 2), 20, -1)
        ratio = bars.bar_width_ratio(img, (59.5, 59.5), 6.0, (0.0, math.pi / 2, math.pi, 3 * math.pi / 2),
                                     [45.0] * 4)
        assert ratio is not None and abs(ratio - want) < 0.2


def test_arms_out_of_view_on_drawn_shapes():
    """A plus sign whose crossing is 4 px from the frame's edge: its arm that way is cut at once and taken as
    the opposite's; a T there whose missing arm's ray meets white first is not a cross; nor is a plus on the
    edge itself."""
    b = np.zeros((80, 80), np.uint8)
    cv2.rectangle(b, (37, 10), (42, 70), 1, -1)
    cv2.rectangle(b, (10, 37), (70, 42), 1, -1)
    shape = proportions(fisheye.MBZIRC)
    w = math.sqrt(2) * float(cv2.distanceTransform(b, cv2.DIST_L2, 3)[40, 40])
    top = np.ascontiguousarray(b[36:])  # the crossing at (40, 4): its upper arm is 4 px long in the frame
    got = bars.arms(top, (40.0, 4.0), w, shape)
    assert got is not None
    up = [k for k, a in enumerate(got[0]) if abs(math.degrees(a) - 270) < 5]
    assert len(up) == 1 and got[2][up[0]]  # the arm up, cut by the frame's edge
    assert bars.arms(top, (40.0, 4.0), w, shape, edge_arm=False) is None
    t = b.copy()
    t[10:37, 37:43] = 0  # a T: no arm up, and the ray up meets white one row inside the frame
    assert bars.arms(np.ascontiguousarray(t[35:]), (40.0, 5.0), w, shape) is None
    assert bars.arms(np.ascontiguousarray(b[40:]), (40.0, 0.0), w, shape) is None  # on the edge: left out


def test_four_arms_and_arms_on_drawn_shapes():
    """A plus sign has four arms facing in pairs; an L, a T and a thick stripe do not."""
    b = np.zeros((80, 80), np.uint8)
    cv2.rectangle(b, (37, 10), (42, 70), 1, -1)
    cv2.rectangle(b, (10, 37), (70, 42), 1, -1)
    img = np.where(b > 0, 20, 220).astype(np.uint8)
    shape = proportions(fisheye.MBZIRC)
    dt = cv2.distanceTransform(b, cv2.DIST_L2, 3)
    w = math.sqrt(2) * float(dt[40, 40])
    assert bars.four_arms(b, img, np.array([40]), np.array([40]), np.array([w]))[0]
    got = bars.arms(b, (40.0, 40.0), w, shape)
    assert got is not None
    assert all(min(math.degrees(a) % 90, 90 - math.degrees(a) % 90) < 5 for a in got[0])
    t = b.copy()
    t[10:37, 37:43] = 0  # a T: three arms
    assert not bars.four_arms(t, img, np.array([40]), np.array([40]), np.array([w]))[0]
    assert bars.arms(t, (40.0, 40.0), w, shape) is None
    stripe = np.zeros_like(b)
    stripe[30:50] = 1
    assert not bars.four_arms(stripe, img, np.array([40]), np.array([40]), np.array([w]))[0]


def test_work_is_charged_and_capped():
    """The stage charges its level and each crossing it follows; its share caps it."""
    img, _ = view(ring=False)  # crossings to follow, no pattern: the stage runs to its end
    tm: dict = {}
    crossdet.Detector(None).detect(img, timings=tm)
    from crossdet.detector.budget import COST

    spent = tm["budget"]["per_stage"].get("bars", 0)
    assert spent >= COST["bars_level"] + COST["bars_cross"]
    assert (spent - COST["bars_level"]) % COST["bars_cross"] == 0
    capped = DetectorParams(stage_work=(("bars", COST["bars_level"]),))
    tm = {}
    crossdet.Detector(None, capped).detect(img, timings=tm)
    assert tm["budget"]["per_stage"].get("bars", 0) == COST["bars_level"]


@pytest.mark.parametrize("field, value", [("bars_levels", (5,)), ("bars_levels", [3]), ("bars_window", 24),
                                          ("bars_min_range", -1.0), ("bars_max_points", 0)])
def test_params_checked(field, value):
    with pytest.raises(ValueError, match=field):
        DetectorParams(**{field: value})


@pytest.mark.render
@pytest.mark.camera_faces
@pytest.mark.parametrize("seed,index", [(50, 84), (1050, 91)], ids=["tuning 84", "held-out 91"])
def test_rendered_close_views_with_an_arm_out_of_view(seed, index):
    """Perspective frames 0.6-0.7 m over the board: the crossing 33-57 px from the frame's left edge, its arm that
    way cut at once. Found by its bars with ``bars_edge_arms`` (with the spec's camera and with none), and not
    without. Both frames were looked at while the rule was built; it also finds two frames that were not (seed
    5001 frame 93, seed 9100 frame 89)."""
    from tests.helpers import dataset_camera, dataset_frame

    image, label = dataset_frame("perspective", seed, index)
    cam = dataset_camera("perspective")
    for det in (crossdet.Detector(cam), crossdet.Detector(None)):
        found = det.detect(image)
        assert len(found) == 1 and found[0].variant == "bars"
        assert math.dist(found[0].center, label["center_px"]) < 5.0  # bars 40-50 px wide
    assert crossdet.Detector(cam, DetectorParams(bars_edge_arms=False)).detect(image) == []


def test_edge_arms_param_checked():
    for bad in (1, "yes", None):
        with pytest.raises(ValueError, match="bars_edge_arms"):
            DetectorParams(bars_edge_arms=bad)
