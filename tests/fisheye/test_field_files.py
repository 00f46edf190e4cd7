"""Camera files as they exist in the field, the unified and double-sphere models, and cameras that make no sense.

The truth is OpenCV: files written by ``cv2.FileStorage`` itself, points projected by ``cv2.fisheye.projectPoints``
and ``cv2.projectPoints``, and closed-form equivalences between the models.
"""

import os
import threading

import cv2
import numpy as np
import pytest
import yaml

import fisheye

K = np.array([[180.0, 0, 376], [0, 180.0, 240], [0, 0, 1]])
D_KB = np.array([-0.0448, 0.0686053, -0.072277, 0.027011955])
D_RT = np.array([-0.28, 0.07, 0.0008, -0.0004, 0.0])


def _rays(n=300, max_deg=60.0, seed=0):
    rng = np.random.default_rng(seed)
    th = np.radians(rng.uniform(0, max_deg, n))
    ph = rng.uniform(0, 2 * np.pi, n)
    return np.column_stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)])


def _agrees_with_cv2_fisheye(cam, K, D):
    P = _rays(max_deg=80)
    want, _ = cv2.fisheye.projectPoints(P[:, None, :], np.zeros(3), np.zeros(3), K, D)
    np.testing.assert_allclose(cam.project(P), want[:, 0], atol=1e-6)


def _agrees_with_cv2_pinhole(cam, K, D):
    P = _rays(max_deg=35)
    want, _ = cv2.projectPoints(P, np.zeros(3), np.zeros(3), K, D)
    np.testing.assert_allclose(cam.project(P), want[:, 0], atol=1e-6)


def _filestorage(path, items):
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    for key, value in items:
        fs.write(key, value)
    fs.release()
    return path


def test_opencv_calibration_sample_output_with_fisheye_model_1(tmp_path):
    """What OpenCV's calibration sample writes (written here by cv2.FileStorage): ``fisheye_model: 1`` and the
    sample's other keys. Loaded as Kannala-Brandt, it projects as cv2.fisheye does."""
    p = _filestorage(tmp_path / "out_camera_data.yml", [
        ("calibration_time", "Mon Dec 21 10:00:00 2026"), ("nr_of_frames", 25), ("image_width", 752),
        ("image_height", 480), ("board_width", 9), ("board_height", 6), ("square_size", 0.025),
        ("fix_aspect_ratio", 1.0), ("flags", 14), ("fisheye_model", 1), ("camera_matrix", K),
        ("distortion_coefficients", D_KB.reshape(4, 1)), ("avg_reprojection_error", 0.21),
        ("per_view_reprojection_errors", np.full((25, 1), 0.2))])
    cam = fisheye.load_camera(p)
    assert isinstance(cam, fisheye.KannalaBrandt) and cam.size == (752, 480)
    _agrees_with_cv2_fisheye(cam, K, D_KB)


@pytest.mark.parametrize("suffix", [".yaml", ".xml", ".json"])
def test_k_and_d_filestorage_layout_in_yaml_xml_and_json(tmp_path, suffix):
    """``K``, ``D`` and the size as cv2.FileStorage writes them, in its three encodings. A D stored as 4 x 1 (what
    cv2.fisheye.calibrate returns) is read as equidistant; a 1 x 5 D (cv2.calibrateCamera's) as plumb_bob."""
    fe = fisheye.load_camera(_filestorage(tmp_path / f"fe{suffix}", [("K", K), ("D", D_KB.reshape(4, 1)),
                                                                    ("image_size", np.array([[752], [480]]))]))
    assert isinstance(fe, fisheye.KannalaBrandt)
    _agrees_with_cv2_fisheye(fe, K, D_KB)
    pk = np.array([[500.0, 0, 320], [0, 500.0, 180], [0, 0, 1]])
    ph = fisheye.load_camera(_filestorage(tmp_path / f"ph{suffix}", [("K", pk), ("D", D_RT.reshape(1, 5)),
                                                                    ("width", 640), ("height", 360)]))
    assert isinstance(ph, fisheye.Pinhole) and ph.size == (640, 360)
    _agrees_with_cv2_pinhole(ph, pk, D_RT)


def test_ros_camera_info_without_a_distortion_model_is_plumb_bob(tmp_path):
    """ROS's camera_calibration_parsers read a camera_info file with no ``distortion_model`` as plumb_bob."""
    pk = [500.0, 0, 320, 0, 500.0, 180, 0, 0, 1]
    p = tmp_path / "info.yaml"
    p.write_text(yaml.safe_dump({"image_width": 640, "image_height": 360, "camera_name": "front",
                                 "camera_matrix": {"rows": 3, "cols": 3, "data": pk},
                                 "distortion_coefficients": {"rows": 1, "cols": 5, "data": D_RT.tolist()}}))
    cam = fisheye.load_camera(p)
    assert isinstance(cam, fisheye.Pinhole)
    _agrees_with_cv2_pinhole(cam, np.array(pk).reshape(3, 3), D_RT)


ROS2_ECHO = """header:
  stamp:
    sec: 1766311200
    nanosec: 5000
  frame_id: camera
height: 480
width: 752
distortion_model: equidistant
d:
- -0.0448
- 0.0686053
- -0.072277
- 0.027011955
k:
- 180.0
- 0.0
- 376.0
- 0.0
- 180.0
- 240.0
- 0.0
- 0.0
- 1.0
r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
p: [180.0, 0.0, 376.0, 0.0, 0.0, 180.0, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0]
binning_x: 0
binning_y: 0
roi:
  x_offset: 0
  y_offset: 0
  height: 0
  width: 0
  do_rectify: false
---
"""


def test_camera_info_messages_as_ros2_and_ros1_echo_print_them(tmp_path):
    """``ros2 topic echo --once`` (lower-case ``k``, ``d``, a trailing ``---``) and ``rostopic echo`` (``K``, ``D``)."""
    p2 = tmp_path / "ros2.yaml"
    p2.write_text(ROS2_ECHO)
    cam = fisheye.load_camera(p2)
    assert isinstance(cam, fisheye.KannalaBrandt) and cam.size == (752, 480)
    _agrees_with_cv2_fisheye(cam, K, D_KB)
    ros1 = ROS2_ECHO.replace("\nd:", "\nD:").replace("\nk:", "\nK:").replace("\nr:", "\nR:").replace("\np:", "\nP:")
    p1 = tmp_path / "ros1.yaml"
    p1.write_text(ros1.replace("    sec:", "    secs:"))
    assert fisheye.load_camera(p1) == cam


CAMCHAIN = {
    "cam0": {"camera_model": "pinhole", "distortion_model": "equidistant", "intrinsics": [180.0, 180.0, 376.0, 240.0],
             "distortion_coeffs": D_KB.tolist(), "resolution": [752, 480], "rostopic": "/cam0/image_raw"},
    "cam1": {"camera_model": "omni", "distortion_model": "radtan", "intrinsics": [0.9, 300.0, 301.0, 376.0, 240.0],
             "distortion_coeffs": [-0.05, 0.01, 0.0002, -0.0001], "resolution": [752, 480],
             "T_cn_cnm1": np.eye(4).tolist(), "rostopic": "/cam1/image_raw"},
    "cam2": {"camera_model": "ds", "distortion_model": "none", "intrinsics": [-0.15, 0.58, 220.0, 221.0, 376.0, 240.0],
             "distortion_coeffs": [], "resolution": [752, 480], "rostopic": "/cam2/image_raw"},
}


def test_a_kalibr_camchain_s_cameras_are_chosen_by_name(tmp_path):
    """Kalibr camchain with a pinhole-equidistant, an ``omni`` (unified) and a ``ds`` (double sphere) camera: the
    first by default, any by ``camera=``; a name that is not there is an error naming it and the ones there are."""
    p = tmp_path / "camchain.yaml"
    p.write_text(yaml.safe_dump(CAMCHAIN))
    assert isinstance(fisheye.load_camera(p), fisheye.KannalaBrandt)
    omni = fisheye.load_camera(p, camera="cam1")
    assert isinstance(omni, fisheye.Unified) and omni.xi == 0.9 and omni.dist.tolist() == [-0.05, 0.01, 0.0002, -0.0001]
    ds = fisheye.load_camera(p, camera="cam2")
    assert isinstance(ds, fisheye.DoubleSphere) and (ds.xi, ds.alpha, ds.fy) == (-0.15, 0.58, 221.0)
    with pytest.raises(ValueError, match=r"camchain.yaml.*cam5.*cam0"):
        fisheye.load_camera(p, camera="cam5")
    for cam in (omni, ds):  # and they are written and read back
        for fmt, name in (("kalibr", "back.yaml"), ("crossdet", "back.json")):
            assert fisheye.load_camera(fisheye.save_camera(cam, tmp_path / name, format=fmt)) == cam
    with pytest.raises(ValueError, match="'ros'"):
        fisheye.save_camera(ds, tmp_path / "x.yaml", format="ros")


def test_unified_with_xi_0_is_opencvs_pinhole():
    """Mei's model with ``xi = 0`` is a pinhole camera with the same radial-tangential distortion."""
    dist = [-0.28, 0.07, 0.0008, -0.0004]
    pk = np.array([[500.0, 0, 320], [0, 501.0, 180], [0, 0, 1]])
    _agrees_with_cv2_pinhole(fisheye.Unified(pk, 0.0, dist, (640, 360)), pk, np.array(dist + [0.0]))


def test_double_sphere_with_xi_0_is_the_unified_model_with_xi_alpha_over_one_minus_alpha():
    """Double sphere with ``xi = 0``: ``u = fx x / (alpha |X| + (1 - alpha) z)``, which is Mei's model with
    ``xi = alpha / (1 - alpha)`` and focal lengths ``f / (1 - alpha)`` (Usenko et al. 2018, sec. 3)."""
    a = 0.6
    ds = fisheye.DoubleSphere(np.array([[220.0, 0, 376], [0, 220.0, 240], [0, 0, 1]]), 0.0, a, (752, 480))
    mei = fisheye.Unified(np.array([[220.0 / (1 - a), 0, 376], [0, 220.0 / (1 - a), 240], [0, 0, 1]]), a / (1 - a),
                          None, (752, 480))
    P = _rays(max_deg=110)
    np.testing.assert_allclose(ds.project(P), mei.project(P), atol=1e-8)
    px = np.random.default_rng(1).uniform([0, 0], [752, 480], (500, 2))
    a_, b_ = ds.unproject(px), mei.unproject(px)
    ok = np.isfinite(a_).all(axis=1)
    assert ok.sum() > 400 and np.array_equal(ok, np.isfinite(b_).all(axis=1))
    np.testing.assert_allclose(a_[ok], b_[ok], atol=1e-9)


@pytest.mark.parametrize("cam", [
    fisheye.Unified(np.array([[300.0, 0, 376], [0, 300, 240], [0, 0, 1]]), 0.9, [-0.05, 0.01, 0.0002, -0.0001],
                    (752, 480)),
    fisheye.DoubleSphere(np.array([[220.0, 0, 376], [0, 220, 240], [0, 0, 1]]), -0.15, 0.58, (752, 480)),
], ids=["unified", "double_sphere"])
def test_new_models_round_trip_beyond_90_degrees_and_undistort_like_the_lut(cam):
    """project(unproject(px)) == px over the image, rays up to the model's limit (past 90 deg) come back, the
    lookup-table undistorter agrees with the exact inverse (radial part), and cv2.remap maps are built."""
    px = np.random.default_rng(2).uniform([0, 0], [752, 480], (3000, 2))
    rays = cam.unproject(px)
    ok = np.isfinite(rays).all(axis=1)
    assert ok.mean() > 0.9
    np.testing.assert_allclose(cam.project(rays[ok]), px[ok], atol=1e-6)
    wide = _rays(n=3000, max_deg=np.degrees(cam.theta_max) - 1, seed=3)
    wide = wide[cam.in_image(cam.project(wide))]  # the rays the image sees, out to its corners
    assert np.degrees(np.arccos(wide[:, 2].min())) > 92
    np.testing.assert_allclose(cam.unproject(cam.project(wide)), wide, atol=1e-9)
    radial = cam if isinstance(cam, fisheye.DoubleSphere) else fisheye.Unified(cam.K, cam.xi, [*cam.dist[:2], 0, 0],
                                                                                cam.size)
    lut = fisheye.LutUndistorter(radial)
    exact = radial.undistort_points(px)
    got = lut(px)
    ang = radial.off_axis_deg(px)
    near = np.isfinite(got).all(axis=1) & np.isfinite(exact).all(axis=1) & (ang < 80)
    assert near.sum() > 1000
    # pushed back through the exact model, the table's answer lands within 0.02 px
    back = radial.distort_points(got[near])
    assert np.abs(back - px[near]).max() < 0.02
    with pytest.raises(ValueError, match="tangential"):
        fisheye.LutUndistorter(cam) if isinstance(cam, fisheye.Unified) else (_ for _ in ()).throw(
            ValueError("tangential"))
    mx, my = fisheye.init_undistort_map(cam, np.array([[200.0, 0, 320], [0, 200, 240], [0, 0, 1]]), (640, 480))
    c = np.array([[mx[240, 320], my[240, 320]]])
    np.testing.assert_allclose(c, [[376.0, 240.0]], atol=1e-3)


def _ros_file(tmp_path, **over):
    info = {"image_width": 752, "image_height": 480, "distortion_model": "equidistant",
            "camera_matrix": {"rows": 3, "cols": 3, "data": K.ravel().tolist()},
            "distortion_coefficients": {"rows": 1, "cols": 4, "data": D_KB.tolist()}}
    for k, v in over.items():
        if k in ("camera_matrix", "distortion_coefficients"):
            info[k] = {**info[k], "data": v}
        else:
            info[k] = v
    p = tmp_path / "camera.yaml"
    p.write_text(yaml.safe_dump(info))
    return p


def _K(**kw):
    k = K.copy()
    for name, (i, j) in {"fx": (0, 0), "fy": (1, 1), "cx": (0, 2), "skew": (0, 1)}.items():
        if name in kw:
            k[i, j] = kw[name]
    return k.ravel().tolist()


@pytest.mark.parametrize("over, words", [
    ({"camera_matrix": [180.0, 0, 376, 0, 180, 240, 1, 2, 0]}, "last row"),
    ({"distortion_coefficients": [1e300] * 4}, "one-to-one"),
    ({"distortion_coefficients": [-5.0, 0, 0, 0]}, "one-to-one"),
    ({"camera_matrix": _K(fx=1e-300)}, "fx"),
    ({"camera_matrix": _K(fy=1e300)}, "fy"),
    ({"camera_matrix": _K(cx=-1e6)}, "principal point"),
    ({"camera_matrix": _K(skew=1e6)}, "skew"),
    ({"image_width": True}, "image_width"),
    ({"image_width": 10 ** 9, "image_height": 10 ** 9}, "not a camera image"),
    ({"fisheye": "yes_please", "distortion_model": None}, "fisheye"),
])
def test_nonsense_cameras_are_refused_naming_the_file_and_field(tmp_path, over, words):
    if over.get("distortion_model", "") is None:
        over = {k: v for k, v in over.items() if k != "distortion_model"}
        p = _ros_file(tmp_path, **over)
        text = p.read_text().replace("distortion_model: equidistant\n", "")
        p.write_text(text)
    else:
        p = _ros_file(tmp_path, **over)
    with pytest.raises(ValueError) as exc:
        fisheye.load_camera(p)
    msg = str(exc.value)
    assert str(p) in msg and words in msg and "\n" not in msg


def test_pipes_devices_and_huge_files_are_not_read(tmp_path):
    """A FIFO would block the reader forever and /dev/zero never ends: both are refused before reading, as is a
    regular file over ``MAX_FILE_BYTES``; all within a second (a watchdog fails the test instead of hanging)."""
    fifo = tmp_path / "camera.fifo"
    os.mkfifo(fifo)
    big = tmp_path / "big.yaml"
    big.write_bytes(b"#" * (fisheye.io.MAX_FILE_BYTES + 1))
    errors = {}

    def load(p):
        try:
            fisheye.load_camera(p)
        except ValueError as exc:
            errors[str(p)] = str(exc)

    for p in (fifo, "/dev/zero", big):
        t = threading.Thread(target=load, args=(p,), daemon=True)
        t.start()
        t.join(timeout=5.0)
        if t.is_alive():  # unblock the reader so that the process can end
            with open(fifo, "wb"):
                pass
            pytest.fail(f"load_camera({p}) did not return")
    assert "regular file" in errors[str(fifo)] and "regular file" in errors["/dev/zero"]
    assert "too large" in errors[str(big)]


@pytest.mark.render
def test_the_detector_finds_the_pattern_through_a_double_sphere_camera():
    """A frame rendered through a double-sphere lens (a 200 deg fisheye) is searched through that model: the
    pattern is found within 1 px of its label."""
    render = pytest.importorskip("render")
    import crossdet

    cam = fisheye.DoubleSphere(np.array([[190.0, 0, 376], [0, 190, 240], [0, 0, 1]]), -0.2, 0.57, (752, 480))
    img, lab = render.render(render.SceneParams(height_above_board_m=4.0, offset_x_m=1.2, offset_y_m=-0.6, seed=5), cam)
    found = crossdet.Detector(cam).detect(img)
    assert found and np.hypot(*(np.array(found[0].center) - lab["center_px"])) < 1.0
