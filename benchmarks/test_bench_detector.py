"""Detector latency: per variant and per stage on fixed rendered frames, with OpenCV's ArUco
(AprilTag 36h11) on the same frames as the reference a user would otherwise pick."""

import cv2
import numpy as np
import pytest

import crossdet
import fisheye
from crossdet.detector.candidates import ring_candidates
from crossdet.detector.verify.guo_hall import guo_hall
from crossdet.detector.threshold import pyramid, threshold

render = pytest.importorskip("render")

CAM = fisheye.default_camera()
FRAMES = {h: render.render(render.SceneParams(height_above_board_m=h, offset_x_m=0.3 * h, seed=1), CAM)[0]
          for h in (1.0, 3.0, 8.0)}
DET = crossdet.Detector(CAM)
DET.warmup()  # as flight code does at start-up: the first frames would otherwise load the compiled kernels
ARUCO = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11),
                                cv2.aruco.DetectorParameters())


@pytest.mark.parametrize("h", list(FRAMES))
@pytest.mark.benchmark(group="detector-frame")
def test_crossdet(benchmark, h):
    found = benchmark(DET.detect, FRAMES[h])
    assert found


@pytest.mark.parametrize("h", list(FRAMES))
@pytest.mark.benchmark(group="detector-frame")
def test_crossdet_with_altitude(benchmark, h):
    found = benchmark(DET.detect, FRAMES[h], altitude_m=h)
    assert found


@pytest.mark.parametrize("h", list(FRAMES))
@pytest.mark.benchmark(group="detector-frame")
def test_crossdet_tracking(benchmark, h):
    """With the frame's own detection as ``roi`` (tracking: the previous frame's detection, nearly the same)."""
    prev = DET.detect(FRAMES[h])[0]
    found = benchmark(DET.detect, FRAMES[h], roi=prev)
    assert found and np.hypot(found[0].center[0] - prev.center[0], found[0].center[1] - prev.center[1]) < 0.5


@pytest.mark.parametrize("h", list(FRAMES))
@pytest.mark.benchmark(group="detector-frame")
def test_aruco_apriltag_reference(benchmark, h):
    benchmark(ARUCO.detectMarkers, FRAMES[h])


@pytest.mark.parametrize("variant", ["closing", "thinning", "lines"])
@pytest.mark.benchmark(group="detector-variant")
def test_forced_variant(benchmark, variant):
    det = crossdet.Detector(CAM, crossdet.DetectorParams(variants=(variant,)))
    found = benchmark(det.detect, FRAMES[3.0])
    assert found and found[0].variant == variant


@pytest.mark.benchmark(group="detector-stage")
def test_stage_threshold(benchmark):
    pyr = pyramid(FRAMES[8.0], 3)
    benchmark(lambda: [threshold(g, DET.params) for g in pyr[1:]])


@pytest.mark.benchmark(group="detector-stage")
def test_stage_candidates(benchmark):
    bins = [(L, threshold(g, DET.params)) for L, g in enumerate(pyramid(FRAMES[8.0], 3)) if L]
    benchmark(lambda: [ring_candidates(b, L, DET.params) for L, b in bins])


def _cross_patch() -> np.ndarray:
    """What the detector thins: the cross inside one canonical patch (57 x 57)."""
    m = np.zeros((57, 57), np.uint8)
    cv2.line(m, (8, 8), (48, 48), 1, 6)
    cv2.line(m, (8, 48), (48, 8), 1, 6)
    return m.astype(bool)


@pytest.mark.benchmark(group="guo-hall")
def test_guo_hall_on_patch(benchmark):
    benchmark(guo_hall, _cross_patch())


@pytest.mark.benchmark(group="guo-hall")
def test_skimage_thin_on_patch(benchmark):
    """The reference: skimage.morphology.thin (same skeleton) on the same patch."""
    from skimage.morphology import thin

    benchmark(thin, _cross_patch())


def _edge_patch() -> np.ndarray:
    """What the lines variant votes with: Canny edges of a ring's cross in its canonical patch (59 x 59, ring
    radius 22 px), inside 0.72 ring radii."""
    m = np.full((59, 59), 230, np.uint8)
    cv2.circle(m, (29, 29), 20, 20, 4)
    cv2.line(m, (13, 13), (45, 45), 20, 4)
    cv2.line(m, (13, 45), (45, 13), 20, 4)
    edges = cv2.Canny(cv2.GaussianBlur(m, (3, 3), 0), 50, 100)
    yy, xx = np.mgrid[:59, :59]
    edges[np.hypot(xx - 29, yy - 29) >= 0.72 * 22] = 0
    return edges


@pytest.mark.benchmark(group="hough-lines")
def test_hough_lines_on_patch(benchmark):
    from crossdet.detector.verify._hough import hough_lines

    benchmark(hough_lines, _edge_patch(), 7)


@pytest.mark.benchmark(group="hough-lines")
def test_opencv_hough_lines_on_patch(benchmark):
    """The reference: cv2.HoughLines (the same lines, tested) on the same edges."""
    benchmark(cv2.HoughLines, _edge_patch(), 1, np.pi / 180, 7)


@pytest.mark.benchmark(group="guo-hall-frame")
def test_guo_hall_whole_frame(benchmark):
    """Why thin only patches: the whole 752 x 480 binary."""
    b = threshold(FRAMES[3.0], DET.params) > 0
    benchmark.pedantic(guo_hall, args=(b,), rounds=3, iterations=1)


@pytest.mark.benchmark(group="renderer")
def test_render_frame(benchmark):
    p = render.SceneParams(height_above_board_m=4.0, seed=2)
    benchmark.pedantic(render.render, args=(p, CAM), rounds=5, iterations=1, warmup_rounds=1)


def _best_candidate(img):
    """The first candidate (largest ring, best fit) that the detector accepts."""
    from crossdet.detector.search import _group

    cands = []
    for L, g in enumerate(pyramid(img, 3)):
        if L:
            cands += ring_candidates(threshold(g, DET.params), L, DET.params)
    t = {"verification": 0.0, "refinement": 0.0}
    return next(c for grp in _group(cands) for c in grp if DET._verify(img, c, t) is not None)


@pytest.mark.benchmark(group="detector-stage")
def test_stage_verification_and_refinement(benchmark):
    """One candidate from rectified patch to Detection (verification + sub-pixel refinement)."""
    img = FRAMES[3.0]
    cand = _best_candidate(img)
    t = {"verification": 0.0, "refinement": 0.0}
    assert DET._verify(img, cand, t) is not None
    benchmark(DET._verify, img, cand, t)


@pytest.mark.benchmark(group="detector-stage")
def test_stage_refinement(benchmark):
    from crossdet.detector.rectify import Patch
    from crossdet.detector.verify.levels import PATCH_RADIUS, patch_levels
    from crossdet.detector.refine import refine_center
    from crossdet.detector.verify.thinning import verify_thinning

    img = FRAMES[3.0]
    cand = _best_candidate(img)
    view = DET.geometry.virtual(cand.ellipse[0])
    pv = view.from_pixels(cand.contour)
    ell = cv2.fitEllipse(pv[np.isfinite(pv).all(axis=1)].astype(np.float32))
    patch = DET._rectified_patch(img, view, ell, PATCH_RADIUS["thinning"])
    lv = patch_levels(patch)
    ev = verify_thinning(patch, lv, DET.params)
    assert ev is not None and isinstance(patch, Patch)
    benchmark(refine_center, patch, lv, ev)


def _tiny_patch():
    """A 10 px pattern squeezed to 0.65 (a tilted board), drawn at 16x and shrunk, with noise: its patch."""
    from crossdet.detector.rectify import Patch, ViewGeometry

    S, n, R = 16, 40, 5.0
    big = np.full((n * S, n * S), 200, np.uint8)
    c = (n * S) // 2
    cv2.ellipse(big, ((c, c), (2 * 0.9 * R * S, 2 * 0.9 * R * S * 0.65), 20.0), 30, int(0.2 * R * S * 0.8))
    for a in (35.0, 125.0):
        d = 0.76 * R * S * np.array([np.cos(np.radians(a)), 0.65 * np.sin(np.radians(a))])
        cv2.line(big, (int(c - d[0]), int(c - d[1])), (int(c + d[0]), int(c + d[1])), 30, int(0.2 * R * S * 0.8))
    img = cv2.resize(big, (n, n), interpolation=cv2.INTER_AREA).astype(np.float32)
    img = np.clip(img + np.random.default_rng(0).normal(0, 3, img.shape), 0, 255).astype(np.uint8)
    ell = ((n / 2 - 0.5, n / 2 - 0.5), (10.0, 6.5), 20.0)
    return img, Patch(img, ViewGeometry(None, None).virtual(ell[0]), ell, 14, extent=1.75)


@pytest.mark.benchmark(group="small-ring-tests")
@pytest.mark.parametrize("test", ["closing", "faint", "model"])
def test_small_ring_cross_tests(benchmark, test):
    """The three cross tests of a ring under 16 px on its patch: the paper's closing (the reference), the faint
    test and the model fit (``verify_model``, run only when both others fail)."""
    from crossdet.detector.verify.levels import patch_levels
    from crossdet.detector.verify.closing import verify_closing
    from crossdet.detector.verify.faint import verify_faint
    from crossdet.detector.verify.model import verify_model

    img, patch = _tiny_patch()
    lv = patch_levels(patch)
    p = DET.params
    fn = {"closing": lambda: verify_closing(patch, lv, p),
          "faint": lambda: verify_faint(patch, lv, p, scale=2 * patch.R / 10.0),
          "model": lambda: verify_model(img, patch, p, major_px=10.0)}[test]
    fn()
    benchmark(fn)


NO_PATTERN = render.render(render.SceneParams(height_above_board_m=8.0, offset_x_m=2.4, pattern="none",
                                              distractors=("ring", "tyre_marks"), seed=1), CAM)[0]


@pytest.mark.benchmark(group="no-pattern-frame")
@pytest.mark.parametrize("last_resorts", ["all", "without-roof-blobs", "without-board-hulls", "none"])
def test_frame_without_the_pattern(benchmark, last_resorts):
    """A frame without the pattern runs every stage and every fallback: with all of them (the default), without
    the roof blobs, without the board hulls and without any fallback (board and roof blobs, holes, hulls),
    against ArUco on the same frame."""
    off = {"all": (), "without-roof-blobs": ("roof_blobs",), "without-board-hulls": ("board_hulls",),
           "none": ("board_hulls", "board_holes", "board_blobs", "roof_blobs")}[last_resorts]
    from crossdet.detector.params import SEARCH_STAGES

    det = crossdet.Detector(CAM, crossdet.DetectorParams(stages=SEARCH_STAGES).without(*off))
    det.warmup()
    assert benchmark(det.detect, NO_PATTERN) == []


@pytest.mark.benchmark(group="no-pattern-frame")
def test_aruco_on_the_frame_without_the_pattern(benchmark):
    benchmark(ARUCO.detectMarkers, NO_PATTERN)
