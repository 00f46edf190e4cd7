"""The cheap prechecks a ring hypothesis gets before its patch: the bars' arms crossing the inner disk."""

import cv2
import numpy as np
import pytest

import crossdet
import fisheye
from crossdet.detector.precheck import _arm_crossings


def _drawn(r: float, *, bars: int = 2, fill: bool = False, angle: float = 0.3, squeeze: float = 1.0):
    """A white board with a black ring of radius ``r`` (0.2 r wide), ``bars`` bars to its inner edge at ``angle``
    (rad; the second at right angles), or a dark disk (``fill``); drawn 4x and area-averaged."""
    ss, n = 4, int(4 * r) + 8
    big = np.full((n * ss, n * ss), 90, np.uint8)
    c = (n * ss // 2, n * ss // 2)
    R, w = r * ss, max(1, int(round(0.2 * r * ss)))
    cv2.rectangle(big, (int(c[0] - 1.5 * R), int(c[1] - 1.5 * R)), (int(c[0] + 1.5 * R), int(c[1] + 1.5 * R)), 225, -1)
    cv2.circle(big, c, int(round(R - w / 2)), 20, -1 if fill else w)
    for k in range(bars):
        a = angle + k * np.pi / 2
        d = 0.8 * R * np.array([np.cos(a), np.sin(a)])
        cv2.line(big, tuple(int(v) for v in np.array(c) - d), tuple(int(v) for v in np.array(c) + d), 20, w)
    img = cv2.resize(big, (n, int(round(n * squeeze))), interpolation=cv2.INTER_AREA)
    centre = (n / 2 - 0.5 + 0.5 / ss, (n / 2 - 0.5 + 0.5 / ss) * squeeze)
    return img, (centre, (2 * r, 2 * r * squeeze), 0.0)


@pytest.mark.parametrize("r", [11.0, 21.0, 30.0, 60.0])
@pytest.mark.parametrize("squeeze", [1.0, 0.5])
def test_the_arms_of_a_cross_cross_the_inner_disk_and_nothing_else_does(r, squeeze):
    img, ell = _drawn(r, squeeze=squeeze)
    assert _arm_crossings(img, ell) == 4
    assert _arm_crossings(*_drawn(r, bars=1, squeeze=squeeze)) == 2  # one bar: two arms
    assert _arm_crossings(*_drawn(r, bars=0, squeeze=squeeze)) == 0  # a lone ring
    assert _arm_crossings(*_drawn(r, bars=0, fill=True, squeeze=squeeze)) == 1  # a dark disk (a tyre)


def test_a_lone_large_ring_is_not_patched():
    """A lone 120 px ring on a board: with the arms precheck its hypotheses are rejected before any patch (work
    counted: no patch is charged); without it (``precheck_min_arms=0``) they are patched, and still no pattern."""
    H, W = 480, 752
    img = np.full((H, W), 90, np.uint8)
    ring, _ = _drawn(60.0, bars=0)
    y0, x0 = (H - ring.shape[0]) // 2, (W - ring.shape[1]) // 2
    img[y0:y0 + ring.shape[0], x0:x0 + ring.shape[1]] = ring
    cam = fisheye.default_camera()
    counts = {}
    for arms in (3, 0):
        det = crossdet.Detector(cam, crossdet.DetectorParams(precheck_min_arms=arms))
        tm: dict = {}
        assert det.detect(img, timings=tm) == []
        counts[arms] = tm["budget"]
    assert counts[3]["verifications"] >= 1
    assert sum(counts[3]["per_stage"].values()) < sum(counts[0]["per_stage"].values())
    # and a drawn pattern of the same size is still found with it
    pat, _ = _drawn(60.0)
    img[y0:y0 + pat.shape[0], x0:x0 + pat.shape[1]] = pat
    assert len(crossdet.Detector(cam).detect(img)) == 1


@pytest.mark.parametrize("bad", [-1, 5, 2.0, True])
def test_bad_arm_counts_are_value_errors_naming_the_field(bad):
    with pytest.raises(ValueError, match="precheck_min_arms"):
        crossdet.DetectorParams(precheck_min_arms=bad)


def _bent(kind: str, *, height_m: float = 0.3, off_axis_deg: float = 75.0, radius_m: float = 0.5):
    """A board flat on the ground seen far off-axis and close by through the default fisheye (nadir camera
    ``height_m`` above the board; the ring's centre ``off_axis_deg`` off the axis; outer radius ``radius_m``, 0.2 of
    it wide): a ring with the cross (``"pattern"``), without (``"lone"``), or a grey one 10 levels darker than the
    board, with the cross (``"faint"``). Each pixel is the board point its ray meets (the camera model's
    ``unproject``), sampled from the board drawn at 5 mm a texel. Returns the image, the virtual view along the
    ring's ray and the ring's ellipse in it (fitted to its outer edge, projected)."""
    from crossdet.detector.ellipse_fit import fit_ellipse
    from crossdet.detector.rectify import ViewGeometry

    cam = fisheye.default_camera()
    H, W = cam.height, cam.width
    x0 = height_m * np.tan(np.radians(off_axis_deg))
    ink = {"pattern": 20, "lone": 20, "faint": 215}[kind]
    mm, n = 0.005, 320  # the board: 1.6 m square, 5 mm a texel
    board = np.full((n, n), 225, np.uint8)
    c, R = n // 2, radius_m / mm
    w = int(round(0.2 * R))
    cv2.circle(board, (c, c), int(round(R - w / 2)), ink, w)
    if kind != "lone":
        for a in (0.3, 0.3 + np.pi / 2):
            d = 0.8 * R * np.array([np.cos(a), np.sin(a)])
            cv2.line(board, tuple(int(v) for v in c - d), tuple(int(v) for v in c + d), ink, w)
    yy, xx = np.mgrid[0:H, 0:W]
    rays = cam.unproject(np.column_stack([xx.ravel(), yy.ravel()]).astype(np.float64))
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(rays[:, 2] > 1e-6, height_m / rays[:, 2], np.nan)
    u = (t * rays[:, 0] - x0) / mm + c
    v = t * rays[:, 1] / mm + c
    maps = np.nan_to_num(np.column_stack([u, v]), nan=-1e6).astype(np.float32).reshape(H, W, 2)
    img = cv2.remap(board, maps[..., 0], maps[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                    borderValue=90)
    a = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    edge = cam.project(np.column_stack([x0 + radius_m * np.cos(a), radius_m * np.sin(a), np.full(a.size, height_m)]))
    view = ViewGeometry(cam, None).virtual(edge.mean(axis=0))
    return img, view, fit_ellipse(view.from_pixels(edge)), edge


def test_a_ring_bent_by_the_lens_is_prechecked_on_its_ellipse_in_the_view():
    """A whole ring whose image outline is not an ellipse skips the image precheck; its ellipse in the virtual view,
    mapped back to the image, carries the same tests: the pattern passes, a lone ring (no arms) and a ring 10 grey
    levels darker than the board fail; 40 px and under they are left to the patch."""
    from crossdet.detector.candidates import fit_residual
    from crossdet.detector.precheck import view_precheck

    p = crossdet.DetectorParams()
    img, view, ell_v, edge = _bent("pattern")
    image_fit = cv2.fitEllipseDirect(edge.astype(np.float32))
    assert fit_residual(edge, image_fit) > p.max_fit_residual  # bent: no ellipse in the image
    major = float(max(image_fit[1]))
    assert major > 40
    assert view_precheck(img, view, ell_v, major, p)
    lone, faint = _bent("lone")[0], _bent("faint")[0]
    assert not view_precheck(lone, view, ell_v, major, p)
    assert not view_precheck(faint, view, ell_v, major, p)
    assert view_precheck(lone, view, ell_v, major, crossdet.DetectorParams(precheck_min_arms=0))
    assert view_precheck(faint, view, ell_v, 40.0, p)


def test_the_view_precheck_maps_the_view_through_the_lens_as_the_view_does():
    """The compiled projection of the precheck's samples equals ``VirtualView.to_pixels`` (the Python model)."""
    from crossdet.detector.precheck import _VIEW_UNIT
    from crossdet.detector._rectify_kernels import project_patch_points
    from crossdet.detector.rectify import ViewGeometry

    cam = fisheye.default_camera()
    geo = ViewGeometry(cam, None)
    rng = np.random.default_rng(3)
    for _ in range(50):
        view = geo.virtual(rng.uniform([0, 0], [cam.width, cam.height]))
        (cx, cy), w, h, t = rng.uniform(-40, 40, 2), *rng.uniform(40, 300, 2), rng.uniform(0, np.pi)
        M = np.array([[np.cos(t) * w / 2, -np.sin(t) * h / 2, cx], [np.sin(t) * w / 2, np.cos(t) * h / 2, cy],
                      [0, 0, 1.0]])
        out = np.empty_like(_VIEW_UNIT[False])
        project_patch_points(M, _VIEW_UNIT[False], view.R, float(view.f), cam.K, cam.D, float(cam.theta_max), out)
        ref = view.to_pixels(_VIEW_UNIT[False] @ M[:2, :2].T + M[:2, 2])
        np.testing.assert_array_equal(np.isfinite(out), np.isfinite(ref))
        np.testing.assert_allclose(out[np.isfinite(ref)], ref[np.isfinite(ref)], atol=1e-8)
