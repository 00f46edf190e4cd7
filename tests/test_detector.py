"""Detector against rendered ground truth, several cameras, and bad input."""

import numpy as np
import pytest

import crossdet
import fisheye

render = pytest.importorskip("render")
from render import SceneParams  # noqa: E402

CAMS = {
    "default": fisheye.default_camera(),
    "long-kb": fisheye.KannalaBrandt(np.array([[260.0, 0, 400], [0, 260.0, 300], [0, 0, 1]]),
                                     [0.02, -0.01, 0.003, -0.0005], (800, 600)),
    "pinhole": fisheye.Pinhole(np.array([[420.0, 0, 320], [0, 420, 240], [0, 0, 1]]), [-0.12, 0.02, 0, 0], (640, 480)),
}


@pytest.mark.parametrize("cam_name", list(CAMS))
@pytest.mark.parametrize("h, off", [(2.0, 0.3), (4.0, 1.0), (6.0, 0.0)])
def test_detects_rendered_pattern(cam_name, h, off):
    cam = CAMS[cam_name]
    img, lab = render.render(SceneParams(height_above_board_m=h, offset_x_m=off, seed=3, roll_deg=4.0), cam)
    found = crossdet.Detector(cam).detect(img)
    assert found, "pattern not found"
    err = np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1])
    assert err < 0.5
    assert found[0].distance_m == pytest.approx(np.linalg.norm([off, 0, h]), rel=0.1)


def test_rejects_distractors_only():
    det = crossdet.Detector(fisheye.default_camera())
    for seed, dist in enumerate([("ring",), ("cross",), ("tyre_marks",), ("board",)]):
        img, _ = render.render(SceneParams(height_above_board_m=3.0, pattern="none", distractors=dist, seed=seed))
        assert det.detect(img) == [], dist


def test_forced_variant_is_used():
    img, lab = render.render(SceneParams(height_above_board_m=3.0))
    found = crossdet.Detector(fisheye.default_camera(), crossdet.DetectorParams(variants=("lines",))).detect(img)
    assert found and found[0].variant == "lines"


@pytest.mark.parametrize("bad, exc", [
    (np.zeros((480, 752), np.float32), TypeError),
    (np.zeros((0, 0), np.uint8), ValueError),
    (np.zeros((480, 752, 2), np.uint8), ValueError),
    (np.zeros((100, 100), np.uint8), ValueError),  # wrong size for the camera
    (np.full((480, 752), np.nan), TypeError),
    ([[1, 2], [3, 4]], TypeError),
])
def test_bad_input(bad, exc):
    with pytest.raises(exc):
        crossdet.Detector(fisheye.default_camera()).detect(bad)


@pytest.mark.parametrize("value", [0, 255])
def test_featureless_frames(value):
    det = crossdet.Detector(fisheye.default_camera())
    assert det.detect(np.full((480, 752), value, np.uint8)) == []
    assert det.detect(np.random.default_rng(0).integers(0, 256, (480, 752, 3), dtype=np.uint8)) == []


def test_bad_altitude_and_params():
    det = crossdet.Detector(None)
    with pytest.raises(ValueError, match="altitude_m"):
        det.detect(np.zeros((100, 100), np.uint8), altitude_m=-1)
    with pytest.raises(ValueError, match="variants"):
        crossdet.DetectorParams(variants=("hough",))
    with pytest.raises(TypeError):
        crossdet.Detector("camera.yaml")


def test_guo_hall_is_skimage_thin():
    from skimage.morphology import thin

    from crossdet.guo_hall import guo_hall

    m = np.zeros((40, 40), bool)
    m[5:35, 18:23] = True
    m[18:23, 5:35] = True
    np.testing.assert_array_equal(guo_hall(m), thin(m))
