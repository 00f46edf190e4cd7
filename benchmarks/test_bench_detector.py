"""Detector latency per size band on fixed rendered frames, with OpenCV's ArUco (AprilTag 36h11) as the reference."""

import cv2
import pytest

import crossdet
import fisheye

render = pytest.importorskip("render")

CAM = fisheye.default_camera()
FRAMES = {h: render.render(render.SceneParams(height_above_board_m=h, offset_x_m=0.3 * h, seed=1), CAM)[0]
          for h in (1.0, 3.0, 8.0)}
DET = crossdet.Detector(CAM)


@pytest.mark.parametrize("h", list(FRAMES))
@pytest.mark.benchmark(group="detector-frame")
def test_crossdet(benchmark, h):
    found = benchmark(DET.detect, FRAMES[h])
    assert found


@pytest.mark.parametrize("h", list(FRAMES))
@pytest.mark.benchmark(group="detector-frame")
def test_aruco_apriltag_reference(benchmark, h):
    aruco = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11),
                                    cv2.aruco.DetectorParameters())
    benchmark(aruco.detectMarkers, FRAMES[h])


@pytest.mark.benchmark(group="renderer")
def test_render_frame(benchmark):
    p = render.SceneParams(height_above_board_m=4.0, seed=2)
    benchmark.pedantic(render.render, args=(p, CAM), rounds=5, iterations=1, warmup_rounds=1)
