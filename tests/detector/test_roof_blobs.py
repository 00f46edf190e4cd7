"""The ``roof_blobs`` stage: a board merged with a bright car roof into one blob too large for a board region; the
board, clipped whiter than the roof, is the blob box's brightest few pixels.

The boxes are checked against OpenCV's connected components of drawn binaries, the detections against rendered
labels (the oblique spec's frozen held-out seed as datasets render it now, whose two such frames nothing else
finds)."""

import cv2
import numpy as np
import pytest

import crossdet
import fisheye
from crossdet.detector.params import DEFAULT_STAGES, FALLBACKS
from crossdet.detector.threshold import ROOF_MAX_ELONGATION, bright_blobs, roof_blobs


def test_roof_blobs_is_a_default_fallback():
    assert "roof_blobs" in DEFAULT_STAGES and "roof_blobs" in FALLBACKS
    assert "roof_blobs" in crossdet.DetectorParams().stages


def test_a_lane_line_is_no_roof_but_a_roof_as_long_is():
    """Half-resolution binaries: a strip 4.5 times longer than wide (a lane line, a kerb) gives no box; a roof of
    the same length 4 times longer than wide, and a square roof, give theirs."""
    p = crossdet.DetectorParams()
    assert ROOF_MAX_ELONGATION == 4.0
    for w, h, want in ((180, 45, True), (180, 180, True), (180, 44, False), (180, 10, False)):
        for ww, hh in ((w, h), (h, w)):  # either way round
            b = np.zeros((240, 376), np.uint8)
            b[20:20 + hh, 30:30 + ww] = 255
            got = roof_blobs(b, p, (480, 752))
            assert (len(got) == 1) is want, (ww, hh, got)
            if want:
                assert got[0] == (2 * 30 - 8, 2 * 20 - 8, 2 * (30 + ww) + 8, 2 * (20 + hh) + 8)


def test_the_blobs_given_are_the_blobs_found():
    """``roof_blobs(..., blobs=bright_blobs(b))`` (the detector passes the board search's own) is ``roof_blobs(b)``."""
    rng = np.random.default_rng(5)
    p = crossdet.DetectorParams()
    for _ in range(10):
        b = np.zeros((240, 376), np.uint8)
        for _ in range(6):
            x, y, w, h = (int(v) for v in rng.integers((0, 0, 5, 5), (376, 240, 200, 150)))
            b[y:y + h, x:x + w] = 255
        assert roof_blobs(b, p, (480, 752), blobs=bright_blobs(b)) == roof_blobs(b, p, (480, 752))


@pytest.mark.render
@pytest.mark.camera_faces
@pytest.mark.parametrize("index", [14, 42])
def test_a_board_merged_with_a_bright_roof_is_found_by_its_brightest_pixels(index):
    """Oblique spec, held-out seed, frames 14 and 42: rings 37 and 18 px across on boards clipped white on bright
    car roofs, merged with them into one blob 234 x 388 and 262 x 268 px (full resolution). No other stage finds
    them; ``roof_blobs`` does, at the labelled centre, and turned off, the detector finds nothing."""
    from tests.helpers import dataset_camera, dataset_frame

    img, label = dataset_frame("oblique", 1030, index)
    cam = dataset_camera("oblique")
    found = crossdet.Detector(cam).detect(img)
    assert len(found) == 1 and found[0].stage == "roof_blobs"
    assert np.hypot(*(np.array(found[0].center) - label["center_px"])) < max(3.0, 0.15 * label["ring_diameter_px"])
    assert crossdet.Detector(cam, crossdet.DetectorParams().without("roof_blobs")).detect(img) == []


def test_a_bright_roof_without_a_board_gives_nothing():
    """Drawn frames: a bright roof (200) on dark ground with a blank clipped board (255) on it, and one with a
    white square too large for a board: roof boxes are searched, and nothing is reported."""
    det = crossdet.Detector(fisheye.default_camera())
    for side in (40, 120):
        img = np.full((480, 752), 70, np.uint8)
        cv2.rectangle(img, (200, 120), (460, 380), 200, -1)
        cv2.rectangle(img, (300, 200), (300 + side, 200 + side), 255, -1)
        img = cv2.GaussianBlur(img, (3, 3), 0)
        t: dict = {}
        assert det.detect(img, timings=t) == []
        assert t["budget"]["per_stage"].get("roof_blobs", 0) > 0  # the roof was looked at
