"""The ``border`` stage: bands along the frame's edges searched at full resolution for rings the edge cuts."""

import cv2
import numpy as np
import pytest

import crossdet
import fisheye
from crossdet.detector.candidates import find_contours, ring_candidates
from crossdet.detector.search import border_bands


def test_the_bands_follow_the_edges_and_skip_a_fisheyes_black_surround():
    rng = np.random.default_rng(0)
    full = rng.integers(0, 256, (480, 752), dtype=np.uint8)
    assert border_bands(full, 40) == [(0, 0, 752, 40), (0, 440, 752, 480), (0, 40, 40, 440), (712, 40, 752, 440)]
    # a fisheye frame: black beyond its image circle, which the top and bottom edges cut
    circle = np.zeros((480, 752), np.uint8)
    cv2.circle(circle, (376, 240), 300, 255, -1)
    fish = np.where(circle > 0, full, 0).astype(np.uint8)
    assert border_bands(fish, 40) == [(0, 0, 752, 40), (0, 440, 752, 480)]
    assert border_bands(np.zeros((480, 752), np.uint8), 40) == []  # a blank frame has no band worth searching
    assert border_bands(full[:60, :60], 40) == [(0, 0, 60, 30), (0, 30, 60, 60)]  # no deeper than half the frame
    assert border_bands(full[:6, :6], 40) == []


def _ring_binary(shape, centres, r=14.0, w=3):
    """A binary (255: dark) of rings of radius ``r`` with a cross, at ``centres`` (x, y)."""
    b = np.zeros(shape, np.uint8)
    for cx, cy in centres:
        cv2.circle(b, (int(cx), int(cy)), int(r - w / 2), 255, w)
        for a in (0.4, 0.4 + np.pi / 2):
            d = (r - w) * np.array([np.cos(a), np.sin(a)])
            cv2.line(b, (int(cx - d[0]), int(cy - d[1])), (int(cx + d[0]), int(cy + d[1])), 255, w)
    return b


def test_only_the_frames_own_edges_cut_a_ring_in_a_band():
    """A top band: a ring cut by the frame's top edge is a cut-ring candidate, one cut by the band's inside (bottom)
    edge is not when ``edges`` says that side is no frame edge (it is whole in the frame: other stages see it)."""
    p = crossdet.DetectorParams()
    b = _ring_binary((40, 300), [(60, 4), (220, 36)])
    cands = ring_candidates(b, 0, p, partial=True, contours=find_contours(b))
    side = lambda cs: sorted({"top" if c.ellipse[0][0] < 140 else "bottom" for c in cs if c.partial})
    assert side(cands) == ["bottom", "top"]  # both, by default
    top_band = ring_candidates(b, 0, p, partial=True, contours=find_contours(b), edges=(True, True, True, False))
    assert side(top_band) == ["top"]
    small = ring_candidates(b, 0, p, partial=True, contours=find_contours(b), max_px=10.0)
    assert small == []  # outlines larger than max_px are not tested


def test_border_band_px_is_validated():
    for bad in (0, -3, 2.5, True, "40"):
        with pytest.raises(ValueError, match="border_band_px"):
            crossdet.DetectorParams(border_band_px=bad)


@pytest.mark.render
def test_a_squeezed_ring_cut_by_the_top_edge_is_found_by_the_border_stage():
    """Frame 9 of the oblique spec's tuning seed (30): a 30 px ring 75 degrees off-axis, squeezed to 13 px, its
    centre 5 px below the top edge and a tenth of it out of view. No board region holds the cut board, and the
    coarse levels break the ring up; the band along the top edge at full resolution finds it."""
    from tests.helpers import dataset_frame

    img, lab = dataset_frame("oblique", 30, 9)
    c = np.array(lab["center_px"])
    assert lab["ring_in_view_fraction"] < 1 and c[1] < 10
    cam = fisheye.default_camera()
    found = crossdet.Detector(cam).detect(img)
    assert found and found[0].stage == "border"
    assert np.hypot(*(np.array(found[0].center) - c)) < 1.0
    without = crossdet.Detector(cam, crossdet.DetectorParams().without("border")).detect(img)
    assert not any(np.hypot(*(np.array(d.center) - c)) < 3 for d in without)
