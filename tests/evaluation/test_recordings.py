"""Recorded flights: ROS 1 and ROS 2 bags (sqlite3, MCAP) and videos in, detections and rendered sequences out.

The bags the tests read are written here with ``rosbags``' own writers (not with the project's export), and the
bags the project writes are read back with ``rosbags``' reader.
"""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

import fisheye
from crossdet.cli import main

pytest.importorskip("rosbags")
render = pytest.importorskip("render")

from rosbags.highlevel import AnyReader  # noqa: E402
from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import StoragePlugin, Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402
from tests.helpers import ROOT


@pytest.fixture(scope="module")
def frames():
    """Three rendered frames with the pattern in view, and their labels."""
    try:
        render.check_rendering()
    except render.RenderUnavailable as exc:
        pytest.skip(str(exc))
    out = []
    for k, h in enumerate((3.0, 5.0, 7.0)):
        img, lab = render.render(render.SceneParams(height_above_board_m=h, offset_x_m=0.5 * k, seed=11 + k))
        assert lab["center_px"] is not None
        out.append((img, lab))
    return out


def _write_bag(path: Path, frames, *, kind: str, encoding: str = "mono8"):
    """A bag with /cam/image (sensor_msgs/Image) and /cam/info (CameraInfo of the default camera), 10 Hz."""
    ros1 = kind == "ros1"
    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    T = ts.types
    Image, Info, Roi = T["sensor_msgs/msg/Image"], T["sensor_msgs/msg/CameraInfo"], T["sensor_msgs/msg/RegionOfInterest"]
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    cam = fisheye.default_camera()
    ser = ts.serialize_ros1 if ros1 else ts.serialize_cdr
    writer = Writer1(path) if ros1 else Writer2(path, version=9, storage_plugin=(
        StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3))
    with writer as w:
        ci = w.add_connection("/cam/image", Image.__msgtype__, typestore=ts)
        cn = w.add_connection("/cam/info", Info.__msgtype__, typestore=ts)
        for k, (img, _) in enumerate(frames):
            stamp = 1_000_000_000 + k * 100_000_000
            t = Time(sec=stamp // 10**9, nanosec=stamp % 10**9)
            hdr = Header(seq=k, stamp=t, frame_id="cam") if ros1 else Header(stamp=t, frame_id="cam")
            kw = dict(D=np.array(cam.D), K=cam.K.ravel(), R=np.eye(3).ravel(), P=np.zeros(12)) if ros1 else \
                dict(d=np.array(cam.D), k=cam.K.ravel(), r=np.eye(3).ravel(), p=np.zeros(12))
            info = Info(header=hdr, height=480, width=752, distortion_model="equidistant", binning_x=0, binning_y=0,
                        roi=Roi(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False), **kw)
            w.write(cn, stamp, ser(info, Info.__msgtype__))
            data = img if encoding == "mono8" else cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
            msg = Image(header=hdr, height=480, width=752, encoding=encoding, is_bigendian=0,
                        step=data.shape[1] * (1 if data.ndim == 2 else 3), data=np.ascontiguousarray(data).ravel())
            w.write(ci, stamp, ser(msg, Image.__msgtype__))
    return path


@pytest.mark.parametrize("kind, encoding", [("ros1", "mono8"), ("sqlite3", "mono8"), ("mcap", "bgr8")])
def test_detect_reads_a_bag_and_writes_its_detections_into_a_new_bag(tmp_path, capsys, frames, kind, encoding):
    """``crossdet detect BAG --topic --camera-topic``: one JSON line per image with the bag's stamp, the pattern
    within 1 px of each frame's label (the camera from CameraInfo); ``--out-bag`` holds one PointStamped per
    detection with its pixel centre, read back by rosbags."""
    bag = _write_bag(tmp_path / ("flight.bag" if kind == "ros1" else "flight"), frames, kind=kind, encoding=encoding)
    out_bag = tmp_path / "detections"
    assert main(["detect", str(bag), "--topic", "/cam/image", "--camera-topic", "/cam/info",
                 "--out-bag", str(out_bag)]) == 0
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert [r["stamp_ns"] for r in lines] == [1_000_000_000 + k * 100_000_000 for k in range(3)]
    for r, (_, lab) in zip(lines, frames):
        (d,) = r["detections"]
        assert np.hypot(*np.subtract(d["center"], lab["center_px"])) < 1.0
        assert d["distance_m"] is not None  # the CameraInfo made a calibrated camera
    with AnyReader([out_bag]) as reader:
        got = [(stamp, reader.deserialize(raw, c.msgtype).point) for c, stamp, raw in reader.messages()]
    assert [s for s, _ in got] == [r["stamp_ns"] for r in lines]
    for (_, p), r in zip(got, lines):
        assert (p.x, p.y) == tuple(r["detections"][0]["center"])


def test_bad_topics_are_one_line(tmp_path, capsys, frames):
    bag = _write_bag(tmp_path / "b", frames[:1], kind="sqlite3")
    for argv, word in ((["--topic", "/nope"], "/nope"), (["--topic", "/cam/image", "--camera-topic", "/cam/image"],
                                                          "CameraInfo")):
        assert main(["detect", str(bag), *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and word in err[0] and str(bag) in err[0]


@pytest.mark.render
def test_a_rendered_sequence_exports_to_a_bag_that_reads_back(tmp_path, capsys):
    """``crossdet dataset export --format rosbag``: rosbags reads images equal to the dataset's PNGs, CameraInfo
    giving the dataset's camera, and the camera poses and board positions of the labels."""
    try:
        render.check_rendering()
    except render.RenderUnavailable as exc:
        pytest.skip(str(exc))
    from crossdet.recordings import read_frames, read_poses

    ds = tmp_path / "set"
    spec = ROOT / "datasets" / "specs" / "default.toml"
    assert main(["dataset", "generate", str(spec), "--out", str(ds), "--count", "3", "--seed", "2"]) == 0
    assert main(["dataset", "export", str(ds), "--format", "rosbag", "--output", str(tmp_path / "seq")]) == 0
    labels = [json.loads(x) for x in (ds / "labels.jsonl").read_text().splitlines()]
    got = list(read_frames(tmp_path / "seq", topic="/camera/image_raw", camera_topic="/camera/camera_info"))
    assert len(got) == 3
    cam = fisheye.load_camera(ds / "camera.yaml")
    for fr, lab in zip(got, labels):
        assert np.array_equal(fr.image, cv2.imread(str(ds / lab["image"]), cv2.IMREAD_GRAYSCALE))
        assert fr.camera == cam and fr.stamp_ns == lab["index"] * 100_000_000
    poses = read_poses(tmp_path / "seq", "/ground_truth/camera_pose")
    for lab in labels:
        np.testing.assert_allclose(poses[lab["index"] * 100_000_000], lab["T_world_camera"], atol=1e-9)
    with AnyReader([tmp_path / "seq"]) as reader:
        conns = [c for c in reader.connections if c.topic == "/ground_truth/board"]
        boards = [reader.deserialize(raw, c.msgtype).point for c, _, raw in reader.messages(connections=conns)]
    want = [lab["board_center_world"] for lab in labels if lab["has_pattern"]]
    np.testing.assert_allclose([[p.x, p.y, p.z] for p in boards], want, atol=1e-12)
    # the detector on that bag, with the poses: the board's position in the world from each detection
    capsys.readouterr()
    assert main(["detect", str(tmp_path / "seq"), "--topic", "/camera/image_raw", "--camera-topic",
                 "/camera/camera_info", "--pose-topic", "/ground_truth/camera_pose",
                 "--out-bag", str(tmp_path / "det")]) == 0
    found = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    with AnyReader([tmp_path / "det"]) as reader:
        conns = [c for c in reader.connections if c.topic == "/crossdet/board"]
        est = {stamp: reader.deserialize(raw, c.msgtype).point for c, stamp, raw in reader.messages(connections=conns)}
    hits = [(r, lab) for r, lab in zip(found, labels) if r["detections"] and lab["has_pattern"]]
    assert hits and len(est) == len(hits)
    for r, lab in hits:
        p, truth = est[r["stamp_ns"]], np.array(lab["board_center_world"])
        rng = np.linalg.norm(truth - np.array(lab["T_world_camera"])[:3, 3])
        assert np.linalg.norm([p.x - truth[0], p.y - truth[1], p.z - truth[2]]) < 0.05 * rng


def test_detect_reads_a_video(tmp_path, capsys, frames):
    """A video file (written by OpenCV): one line per frame, stamped by the frame rate; the pattern found in each
    (lossy video, so within 2 px)."""
    path = tmp_path / "flight.avi"
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (752, 480), isColor=False)
    if not vw.isOpened():
        pytest.skip("this OpenCV build writes no MJPG video")
    for img, _ in frames:
        vw.write(img)
    vw.release()
    assert main(["detect", str(path), "--camera", str(_camera_file(tmp_path))]) == 0
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert [r["stamp_ns"] for r in lines] == [0, 100_000_000, 200_000_000]
    for r, (_, lab) in zip(lines, frames):
        assert r["detections"] and np.hypot(*np.subtract(r["detections"][0]["center"], lab["center_px"])) < 2.0


def _camera_file(tmp_path):
    return fisheye.save_camera(fisheye.default_camera(), tmp_path / "camera.yaml")
