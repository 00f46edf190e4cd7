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
    centre 5 px below the top edge and a tenth of it out of view. Its board's cut outline is a hypothesis, in whose
    patch the ring is found cut by the frame's edge (``nested``); without that, no board region holds the ring,
    and the coarse levels break it up: the band along the top edge at full resolution finds it."""
    from tests.helpers import dataset_frame

    img, lab = dataset_frame("oblique", 30, 9)
    c = np.array(lab["center_px"])
    assert lab["ring_in_view_fraction"] < 1 and c[1] < 10
    cam = fisheye.default_camera()
    found = crossdet.Detector(cam).detect(img)
    assert len(found) == 1 and np.hypot(*(np.array(found[0].center) - c)) < 1.0
    p = crossdet.DetectorParams().without("nested")
    found = crossdet.Detector(cam, p).detect(img)
    assert found and found[0].stage == "border"
    assert np.hypot(*(np.array(found[0].center) - c)) < 1.0
    without = crossdet.Detector(cam, p.without("border")).detect(img)
    assert not any(np.hypot(*(np.array(d.center) - c)) < 3 for d in without)


def _half_ellipse(cx, cy, a, b, n, *, scale=1.0, lo=0.0, hi=np.pi):
    t = np.linspace(lo, hi, n)
    return np.column_stack([cx + scale * a * np.cos(t), cy - scale * b * np.sin(t)])


def test_an_outer_arc_around_the_bars_is_a_cut_ring_and_a_sliver_is_not():
    """``_arc_around_cross`` on the two runs of a drawn outline, a ring 25 x 10 px cut at its centre by the bottom
    edge: the outer arc (24 points) and, inside it, the inner edge (0.8 of the size) with two bars reaching in to
    0.1 of the radius (26 points, the longer run, no arc). Either order gives the outer ellipse, its centre within
    0.3 px and its axes within 5 %. A sliver of texture (its other edge at 0.85-0.95 of the radius), a run that
    leaves the arc (a point at 1.1) and no run inside it at all give nothing."""
    from crossdet.detector.candidates import _arc_around_cross

    p = crossdet.DetectorParams()
    outer = _half_ellipse(50.0, 40.0, 12.5, 5.0, 24)
    edge = _half_ellipse(50.0, 40.0, 12.5, 5.0, 14, scale=0.8, lo=0.15, hi=np.pi - 0.15)
    bars = np.concatenate([np.linspace(edge[0], [50.0 + 1.2, 40.0 - 0.2], 6), np.linspace(edge[-1], [50.0 - 1.2, 40.0 - 0.2], 6)])
    inner = np.concatenate([edge, bars])
    assert len(inner) > len(outer)
    for a, b in ((outer, inner), (inner, outer)):
        got = _arc_around_cross(a, b, p.max_fit_residual, p.max_axis_ratio)
        assert got is not None
        (x, y), axes, _ = got[1]
        assert np.hypot(x - 50.0, y - 40.0) < 0.3
        assert abs(max(axes) / 25.0 - 1) < 0.05 and abs(min(axes) / 10.0 - 1) < 0.05
    sliver = _half_ellipse(50.0, 40.0, 12.5, 5.0, 26, scale=0.9)
    sliver[::2] = _half_ellipse(50.0, 40.0, 12.5, 5.0, 26, scale=0.85)[::2]
    assert _arc_around_cross(outer, sliver, p.max_fit_residual, p.max_axis_ratio) is None
    leaves = inner.copy()
    leaves[3] = [50.0, 40.0 - 1.1 * 5.0]
    assert _arc_around_cross(outer, leaves, p.max_fit_residual, p.max_axis_ratio) is None
    far = inner + [40.0, 0.0]
    assert _arc_around_cross(outer, far, p.max_fit_residual, p.max_axis_ratio) is None


@pytest.mark.render
@pytest.mark.camera_faces
def test_a_ring_cut_at_its_centre_whose_bars_join_it_is_found_from_its_outer_arc():
    """Frame 84 of the oblique spec's tuning seed as datasets render it now: a ring 25 x 10 px 76 degrees off-axis,
    its centre 2 px above the bottom edge. Its outline's run inside (the inner edge and the bars) is longer than its
    outer arc and no arc itself; the outer arc around it gives the hypothesis, which the ``border`` stage verifies at
    the label. With ``cut_cross_arcs`` off it is missed."""
    from tests.helpers import dataset_camera, dataset_frame

    img, lab = dataset_frame("oblique", 30, 84)
    c = np.array(lab["center_px"])
    assert lab["in_view"] == "partial" and c[1] > 470
    cam = dataset_camera("oblique")
    found = crossdet.Detector(cam).detect(img)
    assert [d.stage for d in found] == ["border"] and np.hypot(*(np.array(found[0].center) - c)) < 1.0
    assert crossdet.Detector(cam, crossdet.DetectorParams(cut_cross_arcs=False)).detect(img) == []
