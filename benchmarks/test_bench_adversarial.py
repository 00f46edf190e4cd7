"""The detector's cost bound: drawn adversarial frames (``crossdet.adversarial``) and rendered frames without
the pattern, each against OpenCV's ArUco (AprilTag 36h11) on the same frame in the same run.

Read the groups as ratios: ``adversarial-<family>`` holds our detector and ArUco on that family's frame;
``no-pattern-rendered`` the same on a rendered frame without the pattern.
"""

import cv2
import pytest

import crossdet
import fisheye
from crossdet.adversarial import FAMILIES, adversarial_frame

CAM = fisheye.default_camera()
DET = crossdet.Detector(CAM)
DET.warmup()
ARUCO = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11),
                                cv2.aruco.DetectorParameters())
FRAMES = {f: adversarial_frame(f, seed=0) for f in sorted(FAMILIES)}


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_adversarial_crossdet(benchmark, family):
    benchmark.group = f"adversarial-{family}"
    found = benchmark.pedantic(DET.detect, args=(FRAMES[family],), rounds=5, iterations=1, warmup_rounds=1)
    assert found == []


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_adversarial_aruco_reference(benchmark, family):
    benchmark.group = f"adversarial-{family}"
    benchmark.pedantic(ARUCO.detectMarkers, args=(FRAMES[family],), rounds=5, iterations=1, warmup_rounds=1)


@pytest.fixture(scope="module")
def no_pattern():
    render = pytest.importorskip("render")
    return [render.render(render.SceneParams(height_above_board_m=h, offset_x_m=0.3 * h, pattern="none",
                                             distractors=("ring", "tyre_marks"), seed=s), CAM)[0]
            for s, h in enumerate((3.0, 6.0, 10.0))]


@pytest.mark.benchmark(group="no-pattern-rendered")
def test_no_pattern_crossdet(benchmark, no_pattern):
    benchmark(lambda: [DET.detect(f) for f in no_pattern])


@pytest.mark.benchmark(group="no-pattern-rendered")
def test_no_pattern_aruco_reference(benchmark, no_pattern):
    benchmark(lambda: [ARUCO.detectMarkers(f) for f in no_pattern])
