"""The last fallback for tiny rings: ring hypotheses on the hulls of board-sized blobs (``board_hull_candidates``),
with the shape of a level ring under a camera looking straight down (``level_ring_shape``)."""

import cv2
import numpy as np
import pytest

import crossdet
import fisheye
from crossdet.detector.candidates import board_hull_candidates
from crossdet.detector.level_ring import level_ring_shape
from crossdet.detector.params import DetectorParams

from tests.helpers import dataset_frame

K1_K4 = (-0.0448, 0.0686053, -0.072277, 0.027011955)  # PATTERN.md: the project's default lens


def _kb_ratio(theta: np.ndarray) -> np.ndarray:
    """Closed form for a Kannala-Brandt lens with fx = fy: a level circle at ``theta`` off-axis is squeezed along
    the radius by ``(d r / d rho) / (r / rho)``, with ``rho = tan(theta)`` its distance from the axis on the plane
    ``z = 1`` and ``r = theta_d(theta)`` its image radius (``d rho / d theta = 1 / cos^2``)."""
    k1, k2, k3, k4 = K1_K4
    t2 = theta**2
    r = theta * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))
    dr = 1 + t2 * (3 * k1 + t2 * (5 * k2 + t2 * (7 * k3 + t2 * 9 * k4)))
    return (dr * np.cos(theta) ** 2) / (r / np.tan(theta))


def test_level_ring_shape_of_the_default_fisheye_matches_the_closed_form():
    """At 5-85 degrees off-axis in eight directions: the ratio is the closed form's to 1e-5, the major axis is
    tangential (perpendicular to the direction from the principal point) to 0.01 degrees."""
    cam = fisheye.default_camera()
    theta = np.radians(np.array([5.0, 20.0, 40.0, 60.0, 75.0, 85.0]))
    phi = np.radians(np.arange(8) * 45.0 + 10.0)
    T, P = np.meshgrid(theta, phi)
    rays = np.column_stack([np.sin(T.ravel()) * np.cos(P.ravel()), np.sin(T.ravel()) * np.sin(P.ravel()), np.cos(T.ravel())])
    px = cam.project(rays)
    ratio, angle = level_ring_shape(cam, px)
    np.testing.assert_allclose(ratio, _kb_ratio(T.ravel()), rtol=0, atol=1e-5)
    tangential = (np.degrees(P.ravel()) + 90.0) % 180.0
    d = np.abs(angle - tangential) % 180.0
    assert np.all(np.minimum(d, 180.0 - d) < 0.01)
    assert np.all(np.diff(ratio.reshape(T.shape), axis=1) < 0)  # the farther off-axis, the more squeezed


def test_level_ring_shape_is_a_circle_for_a_pinhole_and_the_projected_circle_for_a_distorted_one():
    """A pinhole without distortion images a level circle as a circle (ratio 1). With radial distortion the shape
    is that of a small level circle's projected points fitted by ``cv2.fitEllipse`` (ratio within 1e-3, major axis
    within 0.5 degrees)."""
    K = np.array([[420.0, 0, 320], [0, 420, 240], [0, 0, 1]])
    pts = np.array([[20.0, 30.0], [600.0, 100.0], [320.5, 240.0], [100.0, 400.0]])
    ratio, _ = level_ring_shape(fisheye.Pinhole(K, None, (640, 480)), pts)
    np.testing.assert_allclose(ratio, 1.0, atol=1e-6)

    cam = fisheye.Pinhole(K, [-0.12, 0.02, 0, 0], (640, 480))
    ratio, angle = level_ring_shape(cam, pts)
    phi = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    for (u, v), r, a in zip(pts, ratio, angle):
        d = cam.unproject(np.array([[u, v]]))[0]
        X = d / d[2]
        circle = np.column_stack([X[0] + 1e-3 * np.cos(phi), X[1] + 1e-3 * np.sin(phi), np.ones_like(phi)])
        (_, _), (w, h), t = cv2.fitEllipse(cam.project(circle).astype(np.float32))
        major_dir = t if w >= h else t + 90.0  # cv2's angle is the first axis' direction
        assert abs(min(w, h) / max(w, h) - r) < 1e-3
        dd = abs(major_dir - a) % 180.0
        if r < 0.99:  # a near-circle has no major axis to speak of
            assert min(dd, 180.0 - dd) < 0.5


def test_level_ring_shape_is_nan_where_the_plane_is_not_seen_and_rejects_bad_input():
    cam = fisheye.default_camera()
    edge = np.array([[1.0, 240.0], [376.0, 240.0]])
    assert cam.off_axis_deg(edge[:1])[0] > 90.0  # the default lens sees 92.5 degrees at its left edge
    ratio, angle = level_ring_shape(cam, edge)
    assert np.isnan(ratio[0]) and np.isnan(angle[0]) and abs(ratio[1] - 1.0) < 1e-6
    with pytest.raises(ValueError, match=r"shape \(N, 2\)"):
        level_ring_shape(cam, np.zeros(3))
    r0, a0 = level_ring_shape(cam, np.zeros((0, 2)))
    assert r0.shape == (0,) and a0.shape == (0,)


def _board_binary(c, side, squeeze, ang, *, notch=True, shape=(240, 376)):
    """Half-resolution bright binary (default: the default camera's frame) of a board (a ``side`` x
    ``side * squeeze`` rectangle, half-res px, rotated by ``ang`` degrees, centred on ``c``) with a dark ellipse
    inside, half its sides (a margin solid enough to test the geometry on; rendered boards' margins break up too,
    see the rendered frames below), that breaks through the margin on one side (``notch``): no hole. Drawn 16x
    larger in a window around the board and reduced by area."""
    S, R = 16, 20
    x0, y0 = int(c[0]) - R, int(c[1]) - R
    big = np.zeros((2 * R * S, 2 * R * S), np.uint8)
    ctr = (float((c[0] - x0) * S + S / 2 - 0.5), float((c[1] - y0) * S + S / 2 - 0.5))  # half-res pixel i spans [i, i + 1)
    box = cv2.boxPoints((ctr, (side * S, side * squeeze * S), ang))
    cv2.fillConvexPoly(big, np.round(box).astype(np.int32), 255)
    cv2.ellipse(big, (ctr, (0.5 * side * S, 0.5 * side * squeeze * S), ang), 0, -1)
    if notch:
        t = np.radians(ang)
        end = (int(ctr[0] + np.cos(t) * side * S), int(ctr[1] + np.sin(t) * side * S))
        cv2.line(big, (int(ctr[0]), int(ctr[1])), end, 0, int(0.2 * side * S))
    out = np.zeros(shape, np.uint8)
    out[y0:y0 + 2 * R, x0:x0 + 2 * R] = (cv2.resize(big, (2 * R, 2 * R), interpolation=cv2.INTER_AREA) > 127) * 255
    return out


@pytest.mark.parametrize("side,squeeze,ang", [(7.0, 1.0, 0.0), (8.5, 0.6, 30.0), (10.0, 0.75, 120.0), (7.5, 0.6, 75.0)])
def test_board_hull_candidates_put_the_ring_on_an_open_board(side, squeeze, ang):
    """A board blob open on one side (no hole), at 16 sub-pixel positions: the hull's hypothesis is centred on the
    board, within 1.2 full-res px each time (the binary's pixels are two full-res px wide) and within 0.25 px on
    average (no bias); its axes are 0.68 of the board's sides (each within 20%, on average within 15%: the hull runs
    through the boundary pixels' centres, half a pixel inside an axis-aligned side, less inside an oblique one), its major
    axis along the board's longer side when oblique (each within 15 degrees, on average within 6). Without a camera it is the only
    hypothesis; with one, the level ring's shape at that pixel comes first."""
    from crossdet.detector.candidates import board_hole_candidates

    p = DetectorParams()
    cam = fisheye.default_camera()
    errs, sizes, turns = [], [], []
    for fx in (0.0, 0.25, 0.5, 0.75):
        for fy in (0.1, 0.35, 0.6, 0.85):
            c = np.array([150.0 + fx, 100.0 + fy])  # 0.45 rad off-axis
            half = _board_binary(c, side, squeeze, ang)
            assert board_hole_candidates(half, (0, 0, 752, 480)) == []  # open: the holes fallback has nothing
            got = board_hull_candidates(half, p)
            assert len(got) == 1
            (cx, cy), (w, h), t = got[0].ellipse
            errs.append((cx - (2 * c[0] + 0.5), cy - (2 * c[1] + 0.5)))
            sizes.append((w / (2 * 0.68 * side), h / (2 * 0.68 * side * squeeze)))
            d = (t - ang) % 180
            turns.append(min(d, 180 - d))
            two = board_hull_candidates(half, p, camera=cam)
            assert len(two) == 2 and two[1].ellipse == got[0].ellipse
            r, a = level_ring_shape(cam, np.array([[cx, cy]]))
            (cx2, cy2), (w2, h2), t2 = two[0].ellipse
            assert (cx2, cy2) == (cx, cy) and w2 == w and abs(h2 / w2 - r[0]) < 1e-9 and abs(t2 - a[0]) < 1e-9
    errs, sizes = np.array(errs), np.array(sizes)
    assert np.hypot(*errs.T).max() < 1.2 and np.hypot(*errs.mean(axis=0)) < 0.25
    assert np.abs(sizes - 1).max() < 0.2 and np.all(np.abs(sizes.mean(axis=0) - 1) < 0.15)
    if squeeze < 0.8:
        assert max(turns) < 15 and np.mean(turns) < 6


def test_board_hull_candidates_keep_board_sized_blobs_largest_first():
    """Two boards and three blobs that are not: a speck, a blob too large for a ring under ``model_max_px``, a
    3.3:1 stripe. The larger board first; ``max_blobs`` (or ``params.hull_max_blobs``) keeps that many; 0: none."""
    p = DetectorParams()
    half = _board_binary((20.0, 20.0), 9.0, 1.0, 0.0) | _board_binary((60.0, 30.0), 6.0, 1.0, 0.0)
    cv2.rectangle(half, (100, 10), (101, 11), 255, -1)   # a speck
    cv2.rectangle(half, (90, 60), (103, 73), 255, -1)    # 14 px: its ring would be ~19 px
    cv2.rectangle(half, (20, 70), (29, 72), 255, -1)     # 10 x 3: a stripe (its ring would be under 16 px)
    got = board_hull_candidates(half, p)
    centres = [np.round(c.ellipse[0]) for c in got]
    assert len(got) == 2 and np.allclose(centres[0], (40.5, 40.5), atol=1) and np.allclose(centres[1], (120.5, 60.5), atol=1)
    assert len(board_hull_candidates(half, p, max_blobs=1)) == 1
    from dataclasses import replace
    assert board_hull_candidates(half, p, max_blobs=0) == []
    assert board_hull_candidates(np.zeros((0, 0), np.uint8), p) == []


@pytest.mark.render
@pytest.mark.parametrize("seed,index", [(0, 71), (0, 287), (2, 277), (5, 83), (6, 73), (7, 89)])
def test_small_grey_boards_without_a_hole_are_found_from_their_hulls(seed, index):
    """Rendered frames (the default spec) with a 9-11 px ring on a grey board on a dark car over concrete or sand:
    no board region, no ring outline, no hole in the narrow-block binary. Found within 0.5 px of the labelled centre
    with the hull hypotheses; nothing is found without them (``without("board_hulls")``)."""
    image, label = dataset_frame("default", seed, index)
    assert label["has_pattern"] and 8 <= label["ring_diameter_px"] < 12
    cam = fisheye.default_camera()
    found = crossdet.Detector(cam).detect(image)
    assert len(found) == 1
    assert np.hypot(found[0].center[0] - label["center_px"][0], found[0].center[1] - label["center_px"][1]) < 0.5
    assert crossdet.Detector(cam, DetectorParams().without("board_hulls")).detect(image) == []


def test_hull_max_blobs_is_validated():
    for bad in (-1, 2.5, True, "3"):
        with pytest.raises(ValueError, match="hull_max_blobs"):
            DetectorParams(hull_max_blobs=bad)
