"""The compiled Hough transform against ``cv2.HoughLines``, and the parallel-pair search against numpy."""

import cv2
import numpy as np
import pytest

from crossdet.detector.verify._hough import hough_lines, parallel_pairs


def _cv_lines(img, threshold):
    ref = cv2.HoughLines(img, 1, np.pi / 180, threshold)
    return np.zeros((0, 2), np.float32) if ref is None else ref[:, 0]


def _random_image(rng, kind):
    n0, n1 = (int(v) for v in rng.integers(3, 90, 2))
    img = np.zeros((n0, n1), np.uint8)
    if kind == 0:  # scattered points
        img[rng.random((n0, n1)) < rng.uniform(0.01, 0.2)] = 255
        return img
    for _ in range(int(rng.integers(1, 5))):
        p = [int(v) for v in rng.integers(0, max(n0, n1), 4)]
        cv2.line(img, (p[0], p[1]), (p[2], p[3]), 255, int(rng.integers(1, 3)))
    if kind == 2:  # edges of bars, as the lines variant sees them
        img = cv2.Canny(cv2.GaussianBlur(img, (3, 3), 0), 50, 100)
    return img


def test_same_lines_as_opencv_on_random_images():
    rng = np.random.default_rng(5)
    for k in range(600):
        img = _random_image(rng, k % 3)
        threshold = int(rng.integers(1, 30))
        ref, got = _cv_lines(img, threshold), hough_lines(img, threshold)
        assert got.dtype == np.float32 and got.shape == ref.shape, (k, img.shape, threshold)
        np.testing.assert_array_equal(got, ref)


def test_same_lines_as_opencv_on_a_patch_cross():
    img = np.zeros((57, 57), np.uint8)
    cv2.circle(img, (28, 28), 22, 255, 1)
    for a, b in (((8, 8), (48, 48)), ((8, 48), (48, 8)), ((12, 8), (52, 48))):
        cv2.line(img, a, b, 255, 1)
    ref = _cv_lines(img, 7)
    assert len(ref) > 40
    np.testing.assert_array_equal(hough_lines(img, 7), ref)
    np.testing.assert_array_equal(hough_lines(img, 7, max_lines=40), ref[:40])
    np.testing.assert_array_equal(hough_lines(img > 0, 7), ref)  # a bool mask votes like 0/255


def test_more_peaks_than_the_first_buffer_holds():
    rng = np.random.default_rng(1)
    img = (rng.random((150, 150)) < 0.3).astype(np.uint8)
    ref = _cv_lines(img, 1)
    assert len(ref) > 4096
    np.testing.assert_array_equal(hough_lines(img, 1), ref)


def test_32_bit_counts_when_the_voting_pixels_could_overflow_16_bits():
    img = np.zeros((200, 200), np.uint8)
    img[:, :170] = 1  # 34,000 voting pixels: the accumulator falls back to 32-bit counts, with the same lines
    img[5:195, 180] = 1
    ref = _cv_lines(img, 150)
    assert len(ref) and cv2.countNonZero(img) >= 1 << 15
    np.testing.assert_array_equal(hough_lines(img, 150), ref)


def test_a_drawn_line_is_found_where_it_was_drawn():
    img = np.zeros((60, 80), np.uint8)
    img[:, 30] = 1  # the line x = 30: rho 30, theta 0
    (rho, theta), *rest = hough_lines(img, 20)
    assert (rho, theta) == (30.0, 0.0)
    img = np.zeros((60, 80), np.uint8)
    img[17, :] = 1  # y = 17: rho 17, theta pi / 2
    rho, theta = hough_lines(img, 20)[0]
    assert rho == 17.0 and abs(theta - np.pi / 2) < 1e-6


def test_empty_and_bad_input():
    assert hough_lines(np.zeros((20, 30), np.uint8), 5).shape == (0, 2)
    with pytest.raises(TypeError, match="uint8 or bool"):
        hough_lines(np.zeros((20, 30), np.float32), 5)
    with pytest.raises(ValueError, match="2-D"):
        hough_lines(np.zeros((20, 30, 3), np.uint8), 5)


def _numpy_pairs(lines, max_dtheta, lo, hi):
    """The lines variant's pair search as numpy computes it on float32 lines (the formulation it replaced)."""
    i, j = np.triu_indices(len(lines), 1)
    r1, t1 = lines[i, 0], lines[i, 1]
    r2, t2 = lines[j, 0].copy(), lines[j, 1].copy()
    wrap = np.abs(t1 - t2) > np.pi / 2
    t2[wrap] -= np.where(t2[wrap] > t1[wrap], np.pi, -np.pi)
    r2[wrap] = -r2[wrap]
    sep = np.abs(r1 - r2)
    ok = (np.abs(t1 - t2) <= max_dtheta) & (sep >= lo) & (sep <= hi)
    order = np.argsort((i + j)[ok], kind="stable")
    return np.column_stack([((r1 + r2) / 2)[ok][order], ((t1 + t2) / 2)[ok][order]])


def test_parallel_pairs_match_the_numpy_formulation():
    rng = np.random.default_rng(9)
    found = 0
    for k in range(300):
        img = _random_image(rng, 2)
        lines = hough_lines(img, int(rng.integers(3, 12)), max_lines=40)
        # some lines near theta 0 and pi, to cross the wrap
        extra = np.column_stack([rng.uniform(-30, 30, 6), rng.choice([0.0, 0.0175, 3.124, 3.1241], 6)]).astype(np.float32)
        lines = np.concatenate([lines, extra]) if k % 2 else lines
        lo, hi = np.float32(rng.uniform(1, 4)), np.float32(rng.uniform(5, 12))
        ref = _numpy_pairs(lines, np.radians(4), lo, hi)
        got = parallel_pairs(lines, np.radians(4), lo, hi)
        assert got.dtype == np.float32
        np.testing.assert_array_equal(got, ref.reshape(-1, 2))
        found += len(got)
    assert found > 100


def test_parallel_pairs_across_the_wrap():
    lines = np.array([[10.0, 0.01], [-14.0, np.pi - 0.01]], np.float32)  # x = 10 and x = 14 (rho negated at pi)
    (rho, theta), = parallel_pairs(lines, np.radians(4), np.float32(2), np.float32(6))
    assert abs(rho - 12.0) < 1e-5 and abs(theta) < 1e-5
    assert len(parallel_pairs(lines[:1], np.radians(4), np.float32(2), np.float32(6))) == 0


def test_line_support_counts_the_pixels_near_the_line_as_numpy_does():
    from crossdet.detector.verify._hough import line_support

    rng = np.random.default_rng(2)
    for _ in range(200):
        img = rng.random((int(rng.integers(5, 60)), int(rng.integers(5, 60)))) < 0.2
        rho, th = float(rng.uniform(-20, 60)), float(rng.uniform(0, np.pi))
        ys, xs = np.nonzero(img)
        want = int(np.sum(np.abs(xs * np.cos(th) + ys * np.sin(th) - rho) < 1.5))
        assert line_support(img, np.cos(th), np.sin(th), rho, 1.5) == want
    img = np.zeros((20, 20), bool)
    img[:, 7] = True  # the line x = 7, and a parallel one 2 px away that is out of reach
    img[:, 9] = True
    assert line_support(img, 1.0, 0.0, 7.0, 1.5) == 20
