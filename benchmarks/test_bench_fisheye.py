"""LUT undistortion vs OpenCV's iterative ``cv2.fisheye.undistortPoints`` (same group = visible ratio)."""

import cv2
import numpy as np
import pytest

import fisheye

CAM = fisheye.default_camera()
LUT = fisheye.LutUndistorter(CAM)


def _pixels(n):
    rng = np.random.default_rng(0)
    px = rng.uniform([0, 0], [752, 480], (4 * n, 2))
    px = px[CAM.off_axis_deg(px) < 85][:n]
    return np.ascontiguousarray(px)


@pytest.mark.parametrize("n", [1000, 10000, 100000])
@pytest.mark.benchmark(group="undistort-points")
def test_lut(benchmark, n):
    px = _pixels(n)
    LUT(px)  # compile outside the timing
    benchmark(LUT, px)


@pytest.mark.parametrize("n", [1000, 10000, 100000])
@pytest.mark.benchmark(group="undistort-points")
def test_opencv(benchmark, n):
    px = _pixels(n).reshape(-1, 1, 2)
    benchmark(cv2.fisheye.undistortPoints, px, CAM.K, CAM.D)


@pytest.mark.parametrize("n", [10000])
@pytest.mark.benchmark(group="undistort-points")
def test_exact_newton(benchmark, n):
    benchmark(CAM.undistort_points, _pixels(n))


@pytest.mark.benchmark(group="undistort-map")
def test_map_ours(benchmark):
    newK = np.array([[150.0, 0, 376], [0, 150.0, 240], [0, 0, 1]])
    fisheye.init_undistort_map(CAM, newK, (752, 480))
    benchmark(fisheye.init_undistort_map, CAM, newK, (752, 480))


@pytest.mark.benchmark(group="undistort-map")
def test_map_opencv(benchmark):
    newK = np.array([[150.0, 0, 376], [0, 150.0, 240], [0, 0, 1]])
    benchmark(cv2.fisheye.initUndistortRectifyMap, CAM.K, CAM.D, np.eye(3), newK, (752, 480), cv2.CV_32FC1)
