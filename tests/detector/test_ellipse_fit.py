"""The compiled ellipse fit against OpenCV's ``cv2.fitEllipse`` and against exact ellipses."""

import cv2
import numpy as np
import pytest

from crossdet.detector.ellipse_fit import fit_ellipse


def _ellipse_points(rng, *, n, a, b, theta, centre, span, noise, integer):
    t = rng.uniform(0, 2 * np.pi) + np.sort(rng.uniform(0, span, n))
    x, y = a * np.cos(t), b * np.sin(t)
    pts = np.column_stack([x * np.cos(theta) - y * np.sin(theta), x * np.sin(theta) + y * np.cos(theta)]) + centre
    pts += rng.normal(0, noise, pts.shape)
    return (np.round(pts) if integer else pts).astype(np.float32)


def _as_array(e):
    (cx, cy), (w, h), ang = e
    return np.array([cx, cy, w, h, ang])


def test_same_ellipse_as_opencv_on_noisy_rings_arcs_and_contours():
    rng = np.random.default_rng(7)
    diffs = []
    for k in range(3000):
        pts = _ellipse_points(rng, n=int(rng.integers(8, 200)), a=rng.uniform(3, 100), b=rng.uniform(3, 100),
                              theta=rng.uniform(0, np.pi), centre=rng.uniform(0, 700, 2), span=rng.uniform(0.5, 2 * np.pi),
                              noise=rng.uniform(0, 1.5), integer=k % 3 == 0)
        ref = cv2.fitEllipse(pts)  # on short arcs the conic can be a hyperbola: OpenCV's angle is 0 then, ours too
        got = _as_array(fit_ellipse(pts))
        d = np.abs(got - _as_array(ref))
        d[4] = min(d[4], 180 - d[4])
        diffs.append(d / np.maximum(1.0, np.abs(_as_array(ref))))
    diffs = np.array(diffs)
    assert np.mean(diffs.max(axis=1) == 0) > 0.99  # float32-identical nearly always
    worst = diffs.max(axis=1)
    assert np.percentile(worst, 99.5) < 1e-4
    assert worst.max() < 1e-2  # the odd ill-conditioned arc: neither solve is exact there


@pytest.mark.parametrize("a, b, theta_deg", [(30.0, 12.0, 0.0), (30.0, 12.0, 37.0), (8.0, 5.0, 115.0), (60.0, 59.0, -20.0)])
def test_exact_ellipse_is_recovered(a, b, theta_deg):
    t = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    th = np.radians(theta_deg)
    x, y = a * np.cos(t), b * np.sin(t)
    pts = np.column_stack([x * np.cos(th) - y * np.sin(th) + 321.5, x * np.sin(th) + y * np.cos(th) + 87.25])
    (cx, cy), (w, h), ang = fit_ellipse(pts)
    assert (cx, cy) == pytest.approx((321.5, 87.25), abs=1e-3)
    assert (w, h) == pytest.approx((2 * b, 2 * a), rel=1e-5)
    # the width (minor) axis points along theta + 90 deg, modulo 180
    assert abs(((ang - (theta_deg + 90)) + 90) % 180 - 90) < 0.01 or abs(a - b) < 2


def test_points_of_shape_n_1_2_and_integer_contours():
    c = cv2.findContours(cv2.ellipse(np.zeros((100, 100), np.uint8), (50, 40), (30, 15), 20, 0, 360, 255, -1),
                         cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)[0][0]
    assert c.shape[1:] == (1, 2) and c.dtype == np.int32
    assert _as_array(fit_ellipse(c)) == pytest.approx(_as_array(cv2.fitEllipse(c)), rel=1e-5)


def test_bad_points_raise_value_error():
    with pytest.raises(ValueError, match="at least 5"):
        fit_ellipse(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="shape"):
        fit_ellipse(np.zeros((10, 3)))


def test_collinear_points_fall_back_to_opencv():
    # the normal equations are singular here; OpenCV's SVD (it perturbs such input slightly) gives a sliver
    # ellipse along the line y = 2x + 1
    pts = np.column_stack([np.arange(20.0), 2 * np.arange(20.0) + 1]).astype(np.float32)
    (cx, cy), (w, h), ang = fit_ellipse(pts)
    assert w < 0.1 * h
    assert cy == pytest.approx(2 * cx + 1, abs=0.1)
    assert ang == pytest.approx(np.degrees(np.arctan2(2, 1)) + 90, abs=0.1)
