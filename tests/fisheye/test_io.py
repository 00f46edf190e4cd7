import json

import cv2
import numpy as np
import pytest

import fisheye

PIN = fisheye.Pinhole(np.array([[520.5, 0, 318.25], [0, 515.0, 242.5], [0, 0, 1]]), [-0.28, 0.07, 0.001, -0.0005, 0.01], (640, 480))


@pytest.mark.parametrize("fmt", ["crossdet", "ros", "kalibr", "opencv-yaml", "opencv-json"])
@pytest.mark.parametrize("cam", [fisheye.default_camera(), PIN], ids=["kb", "pinhole"])
def test_round_trip(tmp_path, fmt, cam):
    path = tmp_path / ("cam.json" if "json" in fmt or fmt == "crossdet" else "cam.yaml")
    fisheye.save_camera(cam, path, format=fmt)
    back = fisheye.load_camera(path)
    assert type(back) is type(cam)
    assert back == cam


def test_reads_real_opencv_filestorage(tmp_path):
    """A file written by OpenCV's own cv::FileStorage (YAML and JSON)."""
    cam = fisheye.default_camera()
    for name in ("fs.yaml", "fs.json"):
        fs = cv2.FileStorage(str(tmp_path / name), cv2.FILE_STORAGE_WRITE)
        fs.write("image_width", cam.width)
        fs.write("image_height", cam.height)
        fs.write("camera_matrix", cam.K)
        fs.write("distortion_coefficients", cam.D.reshape(1, 4))
        fs.write("distortion_model", "fisheye")
        fs.release()
        assert fisheye.load_camera(tmp_path / name) == cam


def test_ros_plumb_bob_text(tmp_path):
    text = """image_width: 640
image_height: 480
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [520.5, 0.0, 318.25, 0.0, 515.0, 242.5, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.28, 0.07, 0.001, -0.0005, 0.01]
"""
    p = tmp_path / "ost.yaml"
    p.write_text(text)
    assert fisheye.load_camera(p) == PIN


def _ros(tmp_path, **override):
    info = {"image_width": 752, "image_height": 480,
            "camera_matrix": {"rows": 3, "cols": 3, "data": [180.0, 0, 376, 0, 180.0, 240, 0, 0, 1]},
            "distortion_model": "equidistant",
            "distortion_coefficients": {"rows": 1, "cols": 4, "data": [-0.0448, 0.0686053, -0.072277, 0.027011955]}}
    for k, v in override.items():
        if v is None:
            info.pop(k)
        else:
            info[k] = v
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(info))
    return p


@pytest.mark.parametrize("override, field", [
    ({"camera_matrix": None}, "camera_matrix"),
    ({"distortion_model": None, "fisheye": "yes_please"}, "fisheye"),
    ({"image_width": None}, "image_width"),
    ({"camera_matrix": {"rows": 2, "cols": 3, "data": [1, 0, 0, 0, 1, 0]}}, "camera_matrix"),
    ({"camera_matrix": {"rows": 3, "cols": 3, "data": [float("nan"), 0, 376, 0, 180, 240, 0, 0, 1]}}, "camera_matrix"),
    ({"camera_matrix": {"rows": 3, "cols": 3, "data": [-180, 0, 376, 0, 180, 240, 0, 0, 1]}}, "camera_matrix"),
    ({"camera_matrix": {"rows": 3, "cols": 3, "data": [0, 0, 376, 0, 180, 240, 0, 0, 1]}}, "camera_matrix"),
    ({"distortion_coefficients": {"rows": 1, "cols": 3, "data": [1, 2, 3]}}, "distortion_coefficients"),
    ({"distortion_model": "mystery"}, "distortion_model"),
])
def test_malformed_names_file_and_field(tmp_path, override, field):
    p = _ros(tmp_path, **override)
    with pytest.raises(ValueError) as exc:
        fisheye.load_camera(p)
    msg = str(exc.value)
    assert str(p) in msg and field in msg


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.yaml"):
        fisheye.load_camera(tmp_path / "nope.yaml")


def test_garbage(tmp_path):
    p = tmp_path / "x.yaml"
    p.write_text("key: [unclosed\n")
    with pytest.raises(ValueError, match="malformed YAML"):
        fisheye.load_camera(p)
    p.write_text("- just\n- a list\n")
    with pytest.raises(ValueError, match="mapping"):
        fisheye.load_camera(p)
    p.write_text("foo: 1\n")
    with pytest.raises(ValueError, match="not a known camera format"):
        fisheye.load_camera(p)


def test_kalibr_missing_field(tmp_path):
    p = tmp_path / "camchain.yaml"
    p.write_text("cam0:\n  camera_model: pinhole\n  distortion_model: equidistant\n  distortion_coeffs: [0, 0, 0, 0]\n"
                 "  resolution: [752, 480]\n")
    with pytest.raises(ValueError, match=r"cam0\.intrinsics"):
        fisheye.load_camera(p)


def test_save_unknown_format(tmp_path):
    with pytest.raises(ValueError, match="format"):
        fisheye.save_camera(fisheye.default_camera(), tmp_path / "c.yaml", format="xml")
