"""Rings the frame's edge cuts inside a resampled patch (``ring_candidates(frame_edge=...)``, the ``nested``
rescue) and the lines variant's bar profiles (``verify.whole.irregular_bars``)."""

import cv2
import numpy as np
import pytest

import crossdet
import fisheye
from crossdet.detector.candidates import ring_candidates
from crossdet.detector.params import DetectorParams
from crossdet.detector.verify.levels import PatchLevels
from crossdet.detector.verify.whole import irregular_bars
from tests.detector.drawn import draw_pattern
from tests.detector.test_ring_rules import _patch


def _cut_ring(c=(60.0, 52.0), r=30.0, w=6):
    """A binary (255: dark) of a ring with an X, and the frame's edge as a patch sees it: a slanted line through
    the ring, beyond which nothing is in view (valid False, binary 0)."""
    S = 8
    big = np.zeros((120 * S, 120 * S), np.uint8)
    cx, cy = int(c[0] * S), int(c[1] * S)
    cv2.circle(big, (cx, cy), int((r - w / 2) * S), 255, w * S)
    for a in (45, 135):
        d = 0.76 * r * S * np.array([np.cos(np.radians(a)), np.sin(np.radians(a))])
        cv2.line(big, (int(cx - d[0]), int(cy - d[1])), (int(cx + d[0]), int(cy + d[1])), 255, w * S)
    b = (cv2.resize(big, (120, 120), interpolation=cv2.INTER_AREA) > 127).astype(np.uint8) * 255
    yy, xx = np.mgrid[0:120, 0:120]
    valid = (yy - c[1]) < 0.25 * (xx - c[0]) + 18.0  # the edge 18 px below the centre, slanted
    b[~valid] = 0
    return b, valid


def test_a_ring_cut_by_the_frame_edge_inside_the_binary_is_a_cut_ring():
    """A ring whose lower part lies beyond the frame's edge, which runs through the binary (as in a patch
    resampled around a ring at the frame's edge): told where that edge is, ``ring_candidates`` returns it as a cut
    ring, its ellipse (fitted to the arc in view) the drawn ring's within 0.1 of its diameter (centre) and 5 % (major
    axis); not told, the same outline, which touches no side of the binary, is no ring (no hole, not cut)."""
    b, valid = _cut_ring()
    p = DetectorParams()
    edge = cv2.dilate((~valid).astype(np.uint8), np.ones((3, 3), np.uint8))
    got = [c for c in ring_candidates(b, 0, p, partial=True, frame_edge=edge) if c.partial]
    assert len(got) == 1 and got[0].edge_cut
    (x, y), (w, h), _ = got[0].ellipse
    assert np.hypot(x - 60.0, y - 52.0) < 6.0
    assert abs(max(w, h) / 60.0 - 1.0) < 0.05
    assert [c for c in ring_candidates(b, 0, p, partial=True) if c.partial] == []
    with pytest.raises(ValueError, match="frame_edge"):
        ring_candidates(b, 0, p, partial=True, frame_edge=edge[:-1])


@pytest.mark.render
@pytest.mark.camera_faces
@pytest.mark.parametrize("seed,index", [(1030, 35), (1030, 75), (777, 183)])
def test_small_rings_cut_at_a_fisheyes_top_and_bottom_edges(seed, index):
    """Rendered ``oblique`` frames (held-out seed 1030; seed 777, not looked at while this was built): a ring
    20 x 8 px, 75 degrees off-axis, whose top or bottom the frame's edge cuts 2 px beyond its centre. Only the
    board's outline (twice the ring) is a hypothesis; in its patch the ring is cut by the frame's edge, which runs
    through the patch. Found at the labelled centre, by the lines variant; without ``nested``, nothing is found."""
    from tests.helpers import dataset_camera, dataset_frame

    img, label = dataset_frame("oblique", seed, index)
    assert label["in_view"] == "partial" and label["ring_diameter_px"] < 25
    cam, alt = dataset_camera("oblique"), label["height_above_board_m"]
    found = crossdet.Detector(cam).detect(img, altitude_m=alt)
    assert len(found) == 1 and found[0].variant == "lines"
    assert np.hypot(*(np.array(found[0].center) - label["center_px"])) < max(3.0, 0.15 * label["ring_diameter_px"])
    assert crossdet.Detector(cam, DetectorParams().without("nested")).detect(img, altitude_m=alt) == []


LV = PatchLevels(20.0, 220.0, 120.0, 200.0, 1.0)


def test_irregular_bars_is_none_on_a_drawn_pattern_and_high_on_arcs():
    """A drawn MBZIRC pattern's patch (ring radius 30 px, bars 0.2 radii wide): no irregular profile, also with
    part of it out of view (those profiles not judged). Two "bars" that are ring arcs (radius 15 px) crossing at
    the centre: most of the profiles are off the line."""
    R, n = 30, 81
    c = (n - 1) / 2.0
    yy, xx = np.mgrid[0:n, 0:n]
    img = np.full((n, n), 220, np.uint8)
    cv2.circle(img, (40, 40), 27, 20, 6)
    for a in (45, 135):
        d = 0.76 * R * np.array([np.cos(np.radians(a)), np.sin(np.radians(a))])
        cv2.line(img, (int(round(c - d[0])), int(round(c - d[1]))), (int(round(c + d[0])), int(round(c + d[1]))),
                 20, 6)
    angles = (np.radians(45), np.radians(135))
    assert irregular_bars(_patch(img, R), LV, (c, c), angles) == 0.0
    valid = xx < 52
    assert irregular_bars(_patch(img, R, valid), LV, (c, c), angles) == 0.0
    arcs = np.full((n, n), 220, np.uint8)
    for k in (-1, 1):  # two circles through the centre, tangent there to the bars' directions
        cv2.circle(arcs, (int(round(c + k * 15 / np.sqrt(2))), int(round(c + k * 15 / np.sqrt(2)))), 15, 20, 6)
        cv2.circle(arcs, (int(round(c - k * 15 / np.sqrt(2))), int(round(c + k * 15 / np.sqrt(2)))), 15, 20, 6)
    assert irregular_bars(_patch(arcs, R), LV, (c, c), angles) > 0.5


#: drawn adversarial frames whose touching rings, cut by the frame's edge inside a patch, the lines variant read
#: as a cut ring's cross: (family, seed, camera, the rules that refuse it; all of them off, it is reported)
ARC_CROSSES = [("many_rings", 610, "fisheye", dict(max_irregular_bars=1.0, edge_cut_max_faults=1)),
               ("many_rings", 345, None, dict(max_irregular_bars=1.0, edge_cut_max_faults=1)),
               ("many_rings", 78, None, dict(edge_cut_max_faults=1)),
               ("many_rings", 1526, "fisheye", dict(edge_cut_max_faults=1))]


@pytest.mark.parametrize("family,seed,camera,off", ARC_CROSSES)
def test_touching_rings_arcs_are_no_bars(family, seed, camera, off):
    """Nothing is found on them; with each rule that refuses it off alone, nothing either; with all of them off,
    the false pattern is reported. ``edge_cut_max_faults``: the cross of a ring found cut by the frame's edge
    inside a patch may have no dark quadrant and no broken arm (these have one of each; the rendered rings that
    path finds, none)."""
    from crossdet.adversarial import adversarial_frame

    img = adversarial_frame(family, seed=seed)
    cam = fisheye.default_camera() if camera else None
    assert crossdet.Detector(cam).detect(img) == []
    for k, v in off.items():
        assert crossdet.Detector(cam, DetectorParams(**{k: v})).detect(img) == [] or len(off) == 1
    assert len(crossdet.Detector(cam, DetectorParams(**off)).detect(img)) == 1


def test_a_drawn_pattern_cut_by_the_border_keeps_its_bars():
    """A drawn 300 px pattern whose centre is 60 px inside the frame's left edge (the lines variant, part of its
    ring and bars out of view) is found within 1 px with the rule on."""
    c = (60.3, 200.6)
    img = draw_pattern(fisheye.MBZIRC, 300.0, center=c)
    found = crossdet.Detector(None).detect(img)
    assert len(found) == 1 and found[0].variant == "lines"
    assert np.hypot(found[0].center[0] - c[0], found[0].center[1] - c[1]) < 1.0


def test_the_options_are_checked():
    for bad in (-0.1, 1.5, True, "0.5", None):
        with pytest.raises(ValueError, match="max_irregular_bars"):
            DetectorParams(max_irregular_bars=bad)
    for bad in (-1, 5, 0.5, True, None):
        with pytest.raises(ValueError, match="edge_cut_max_faults"):
            DetectorParams(edge_cut_max_faults=bad)


@pytest.mark.render
@pytest.mark.camera_faces
@pytest.mark.parametrize("spec,seed,index,center,turn", [("default", 41, 1, (433.5172, 167.4361), 2.01523),
                                                          ("descent", 20, 42, (418.6917, 182.8008), 1.25849)])
def test_bars_beside_a_drone_s_shadow_are_not_judged(spec, seed, index, center, turn, monkeypatch):
    """Rendered frames (default held out, descent tuning: 173 and 237 px rings) under the drone-shadow benchmark's
    shadow one ring diameter across, taking 0.75 of the light: found by the lines variant, on a patch whose board
    round the ring is lit unevenly (``shade.is_shaded``), where the shadow's arms beside the bars widen their dark
    runs: over ``max_irregular_bars`` of the profiles irregular, which is why such a board is not judged."""
    from crossdet.detector import chain
    from crossdet.detector.shade import is_shaded
    from tests.detector.test_drone_shadow import _shadowed_frame

    seen = []
    whole = chain.Verifier._whole

    def spy(self, patch, lv, c_patch, angles, variant, **kw):
        ok = whole(self, patch, lv, c_patch, angles, variant, **kw)
        if ok and variant == "lines":
            seen.append((is_shaded(patch), irregular_bars(patch, lv, c_patch, angles)))
        return ok

    monkeypatch.setattr(chain.Verifier, "_whole", spy)
    assert _shadowed_frame(spec, seed, index, center, turn, 0.75)(DetectorParams())
    assert seen and all(shaded and irr > DetectorParams().max_irregular_bars for shaded, irr in seen)
