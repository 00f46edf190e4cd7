"""The ``split_boards`` stage: a board joined to a bright roof or a lane line into one blob too large for a board
region, cut off again by opening the board binary inside that blob's box.

The binaries are drawn (their blobs known in closed form) and checked against OpenCV's own opening; the
detections against rendered labels."""

import cv2
import numpy as np
import pytest

import crossdet
import fisheye
from crossdet.detector.budget import MAX_VERIFICATION
from crossdet.detector.params import DEFAULT_STAGES, FALLBACKS, STAGE_WORK, DetectorParams
from crossdet.detector.threshold import SPLIT_MARGIN, board_rois, split_binary


def _board_and_line(*, line_px: int = 2) -> np.ndarray:
    """Half-resolution board binary: a 30 px board with a 10 px ring hole, joined at its right edge by a
    ``line_px`` px bright line 110 px long (a lane line): one blob 140 px long, too large for a region."""
    b = np.zeros((120, 200), np.uint8)
    b[40:70, 20:50] = 255
    cv2.circle(b, (35, 55), 5, 0, -1)
    b[54:54 + line_px, 50:160] = 255
    return b


def test_split_binary_is_opencvs_opening_inside_the_boxes_and_zero_outside():
    rng = np.random.default_rng(3)
    b = (rng.random((90, 140)) < 0.55).astype(np.uint8) * 255
    boxes = [(5, 7, 60, 50), (70, 20, 140, 90)]
    got = split_binary(b, boxes)
    k = np.ones((3, 3), np.uint8)
    want = np.zeros_like(b)
    for x0, y0, x1, y1 in boxes:
        crop = np.zeros((y1 - y0 + 2, x1 - x0 + 2), np.uint8)  # a zero frame: nothing outside the box counts
        crop[1:-1, 1:-1] = b[y0:y1, x0:x1]
        eroded = cv2.erode(crop, k, borderType=cv2.BORDER_CONSTANT, borderValue=0)
        want[y0:y1, x0:x1] = cv2.dilate(eroded, k, borderType=cv2.BORDER_CONSTANT, borderValue=0)[1:-1, 1:-1]
    assert np.array_equal(got, want)
    assert not got[:, :5].any() and not got[:7, :70].any()


@pytest.mark.parametrize("line_px", [1, 2])
def test_a_board_joined_to_a_line_is_reported_merged_and_split_into_a_holed_region(line_px):
    p = DetectorParams()
    b = _board_and_line(line_px=line_px)
    merged: list = []
    regs = board_rois(b, p, (240, 400), bright=b, merged=merged)
    board = (40, 80, 100, 140)  # full resolution
    assert not any(r.box[0] <= board[0] and r.box[2] >= board[2] for r in regs)  # too large: no region holds it
    assert merged == [(20 - SPLIT_MARGIN, 40 - SPLIT_MARGIN, 160 + SPLIT_MARGIN, 70 + SPLIT_MARGIN)]
    split = split_binary(b, merged)
    assert not split[54:54 + line_px, 60:160].any()  # the line is gone, the board is whole
    assert split[42:68, 22:48].sum() == b[42:68, 22:48].sum()
    regs = board_rois(b, p, (240, 400), bright=split)
    assert len(regs) == 1 and regs[0].holed
    x0, y0, x1, y1 = regs[0].box
    assert x0 <= board[0] and y0 <= board[1] and x1 >= board[2] and y1 >= board[3] and x1 - x0 < 2 * 60


def test_only_holed_blobs_up_to_the_roof_size_are_reported_merged():
    p = DetectorParams()
    b = _board_and_line()
    b[40:70, 20:50][b[40:70, 20:50] == 0] = 255  # the hole filled: a bright blob with no ring
    merged: list = []
    board_rois(b, p, (240, 400), bright=b, merged=merged)
    assert merged == []
    big = np.zeros((240, 400), np.uint8)
    big[10:230, 10:390] = 255
    big[100:110, 100:110] = 0  # holed, but 760 px long at full resolution: over roof_blob_max_px
    assert 2 * 380 > p.roof_blob_max_px
    board_rois(big, p, (480, 800), bright=big, merged=merged)
    assert merged == []


def test_the_stage_is_a_default_fallback_with_its_own_share():
    assert "split_boards" in DEFAULT_STAGES and "split_boards" in FALLBACKS
    assert dict(DetectorParams().stage_work)["split_boards"] == STAGE_WORK["split_boards"]
    assert "split_boards" not in DetectorParams().without("split_boards").stages


@pytest.mark.render
@pytest.mark.parametrize("spec,seed,index", [("oblique", 30, 10), ("oblique", 1030, 52)])
def test_a_board_merged_with_a_roof_and_a_lane_line_is_found(spec, seed, index):
    """Oblique spec, tuning seed frame 10 and held-out seed frame 52: the board on a bright roof joined to a lane
    line, no board region holding it; ``split_boards`` finds it at the label. Without it, ``roof_blobs`` (after it)
    finds frame 10 by the board's brightest pixels; without both, nothing is found."""
    from tests.helpers import dataset_frame

    img, label = dataset_frame(spec, seed, index)
    cam = fisheye.default_camera()
    t: dict = {}
    found = crossdet.Detector(cam).detect(img, timings=t)
    assert len(found) == 1 and found[0].stage == "split_boards"
    assert np.hypot(*(np.array(found[0].center) - label["center_px"])) < 0.2 * label["ring_diameter_px"]
    assert t["budget"]["per_stage"]["split_boards"] <= STAGE_WORK["split_boards"] + MAX_VERIFICATION
    later = crossdet.Detector(cam, DetectorParams().without("split_boards")).detect(img)
    assert [f.stage for f in later] == (["roof_blobs"] if index == 10 else [])
    assert crossdet.Detector(cam, DetectorParams().without("split_boards", "roof_blobs")).detect(img) == []


@pytest.mark.render
def test_frames_without_the_pattern_stay_empty_and_within_the_stage_share():
    from tests.helpers import dataset_frame

    cam = fisheye.default_camera()
    det = crossdet.Detector(cam)
    spent = []
    for index in range(6):
        img, label = dataset_frame("negatives", 18, index)
        assert not label["has_pattern"]
        t: dict = {}
        assert det.detect(img, timings=t) == []
        spent.append(t["budget"]["per_stage"].get("split_boards", 0))
    assert max(spent) <= STAGE_WORK["split_boards"] + MAX_VERIFICATION
