"""The ``shade`` rescue: a shadow's edge or a glare spot across the pattern, the patch divided by the board's own
white (``crossdet.detector.shade``)."""

import math

import cv2
import numpy as np
import pytest

import fisheye
from crossdet import Detector, DetectorParams
from tests.detector.drawn import draw_pattern

CENTRE = np.array((331.3, 236.7)) + 3.5 / 8  # draw_pattern's centre, in pixel-centre coordinates


def _shadowed(ring_px: float, *, depth: float, normal_deg: float, offset: float) -> np.ndarray:
    """A drawn MBZIRC pattern with the board beyond a straight edge (normal ``normal_deg``, ``offset`` ring
    diameters from the centre) darkened to ``depth`` of its light, the edge 2 px soft."""
    img = draw_pattern(fisheye.MBZIRC, ring_px, blur=0.8, noise=2.0, angle_deg=17).astype(np.float32)
    yy, xx = np.mgrid[0:img.shape[0], 0:img.shape[1]]
    t = math.radians(normal_deg)
    side = (xx - 331) * math.cos(t) + (yy - 236) * math.sin(t) > ring_px * offset
    shade = cv2.GaussianBlur(np.where(side, depth, 1.0).astype(np.float32), (0, 0), 2.0)
    return np.clip(img * shade, 0, 255).astype(np.uint8)


def _hit(found, ring_px) -> bool:
    return bool(found) and math.hypot(*(np.array(found[0].center) - CENTRE)) < max(1.5, 0.02 * ring_px)


@pytest.mark.parametrize("ring_px, depth, normal_deg, offset", [(126.0, 0.3, 60, 0.1), (80.0, 0.5, 60, 0.1),
                                                                (200.0, 0.3, 60, 0.1), (40.0, 0.3, 90, 0.1)])
def test_a_shadow_edge_along_a_bar_is_read_through(ring_px, depth, normal_deg, offset, monkeypatch):
    """The edge runs nearly along a bar (the pattern turned 17 degrees, the edge's normal 60): the whole-patch
    levels read the shadowed board as ink and every cross test fails; the divided patch passes (the 40 px ring is
    also found by the thinning test at the ink's level, ``ink_level``, the other rescue for shadows, and by the
    thinning test's other line pairs, ``thinning.THINNING_LINES``: the misses are asserted with its first pair
    only)."""
    from crossdet.detector.verify import thinning

    img = _shadowed(ring_px, depth=depth, normal_deg=normal_deg, offset=offset)
    with monkeypatch.context() as m:
        m.setattr(thinning, "THINNING_LINES", 2)
        assert not _hit(Detector(None, DetectorParams().without("shade", "ink_level")).detect(img), ring_px)
    found = Detector(None).detect(img)
    assert _hit(found, ring_px)


def test_shade_tells_an_evenly_lit_board_from_a_shadowed_one():
    from crossdet.detector.proportions import proportions
    from crossdet.detector.rectify import Patch, ViewGeometry, ellipse_affine
    from crossdet.detector.shade import is_shaded, normalized

    view = ViewGeometry(None, None).virtual(CENTRE)  # without a camera the view is the image
    G = ellipse_affine(((float(CENTRE[0]), float(CENTRE[1])), (126.0, 126.0), 0.0))
    even = draw_pattern(fisheye.MBZIRC, 126.0, blur=0.8, noise=2.0, angle_deg=17)
    shadowed = _shadowed(126.0, depth=0.3, normal_deg=60, offset=0.1)
    pe = Patch(even, view, G, 22)
    ps = Patch(shadowed, view, G, 22)
    assert not is_shaded(pe) and is_shaded(ps)
    flat = normalized(ps, proportions(fisheye.MBZIRC))
    board = (flat.radius > 1.06) & (flat.radius < 1.3) & flat.valid
    lo, hi = np.percentile(flat.img[board], (10, 90))
    assert hi < 1.25 * lo  # the board at one white on both sides of the edge


def test_a_shadow_over_a_lone_ring_or_a_ring_with_one_bar_is_still_no_pattern():
    det = Detector(None)
    for bars in (0, 1):
        spec = fisheye.PatternSpec(bar_width_m=1e-4) if bars == 0 else fisheye.MBZIRC
        img = draw_pattern(spec, 126.0, blur=0.8, noise=2.0, angle_deg=17).astype(np.float32)
        if bars == 1:  # paint one bar out: a ring with one bar
            cv2.line(img, tuple(int(v) for v in CENTRE + 50 * np.array([math.cos(math.radians(152)),
                                                                         math.sin(math.radians(152))])),
                     tuple(int(v) for v in CENTRE - 50 * np.array([math.cos(math.radians(152)),
                                                                     math.sin(math.radians(152))])), 240, 16)
        yy, xx = np.mgrid[0:img.shape[0], 0:img.shape[1]]
        side = (xx - 331) * 0.5 + (yy - 236) * 0.866 > 12
        img = np.clip(img * np.where(side, 0.35, 1.0), 0, 255).astype(np.uint8)
        assert det.detect(img) == []


def test_the_finer_closing_keeps_a_rotor_s_shadow_out_of_the_ink():
    """A drone's rotor disk, two strokes across, shading a quadrant to 30 % of its light: divided by the white of
    the closing 1.6 strokes across (the widest odd disk within that) the quadrant there is lifted over half the
    board's white (0.57 when written; the thinning test's threshold is about halfway from the ink), its edge
    still grey from the smoothing; under the closing 2.5 strokes across, wider than the disk, it stays at the
    shade's 0.3."""
    from crossdet.detector.proportions import proportions
    from crossdet.detector.rectify import Patch, ViewGeometry, ellipse_affine
    from crossdet.detector.shade import normalized

    D = 126.0
    img = draw_pattern(fisheye.MBZIRC, D, blur=0.8, noise=2.0, angle_deg=17).astype(np.float32)
    a = math.radians(17.0)  # a quadrant's middle: between the bars at 17 + 45 and 17 - 45 degrees
    spot = CENTRE + 0.5 * D / 2 * np.array([math.cos(a), math.sin(a)])
    m = np.zeros(img.shape, np.float32)
    cv2.circle(m, tuple(int(round(v)) for v in spot), int(0.1 * D), 1.0, -1, cv2.LINE_AA)
    shaded = np.clip(img * (1 - 0.7 * cv2.GaussianBlur(m, (0, 0), 1.0)), 0, 255).astype(np.uint8)
    view = ViewGeometry(None, None).virtual(CENTRE)
    patch = Patch(shaded, view, ellipse_affine(((float(CENTRE[0]), float(CENTRE[1])), (D, D), 0.0)), 22)
    shape = proportions(fisheye.MBZIRC)
    yy, xx = np.mgrid[0:patch.n, 0:patch.n]  # the patch: the ring's circle of radius R about (c, c), unturned
    sx, sy = patch.c + 0.5 * patch.R * math.cos(a), patch.c + 0.5 * patch.R * math.sin(a)
    inside = np.hypot(xx - sx, yy - sy) < 0.15 * patch.R
    board = (patch.radius > 1.06) & (patch.radius < 1.3) & patch.valid
    for disk, lo, hi in ((1.6, 0.5, 1.2), (2.5, 0.0, 0.35)):
        flat = normalized(patch, shape, disk=disk)
        level = float(np.median(flat.img[inside])) / float(np.median(flat.img[board]))
        assert lo <= level <= hi, (disk, level)
