"""Recorded flights in and out: ROS 1 bags, ROS 2 bags (sqlite3 or MCAP) and video files, read with ``rosbags``
(pure Python, no ROS install) and OpenCV's video reader; rendered sequences written as ROS 2 bags.

Optional extra: ``pip install 'crossdet[ros]'`` (video files need only OpenCV).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

import fisheye

__all__ = ["Frame", "is_recording", "read_frames", "camera_from_info", "write_detections_bag", "export_rosbag",
           "VIDEO_SUFFIXES"]

VIDEO_SUFFIXES = (".mp4", ".avi", ".mkv", ".mov", ".webm", ".m4v")
_BAG_SUFFIXES = (".bag", ".mcap", ".db3")


@dataclass(frozen=True)
class Frame:
    """One image of a recording: its time stamp (ns), the gray image, the camera (from CameraInfo) or None."""

    index: int
    stamp_ns: int
    image: np.ndarray
    camera: fisheye.CameraModel | None


def is_recording(path: str | os.PathLike) -> bool:
    """A ROS bag (a ``.bag``/``.mcap``/``.db3`` file, or a ROS 2 bag folder with ``metadata.yaml``) or a video."""
    p = Path(path)
    if p.is_dir():
        return (p / "metadata.yaml").is_file()
    return p.suffix.lower() in _BAG_SUFFIXES + VIDEO_SUFFIXES


def _need_rosbags():
    try:
        import rosbags  # noqa: F401
    except ImportError:
        raise ImportError("reading and writing ROS bags needs the 'ros' extra: pip install 'crossdet[ros]'") from None


def camera_from_info(msg, *, source: str = "CameraInfo") -> fisheye.CameraModel:
    """A camera from a ``sensor_msgs/CameraInfo`` message (ROS 1 ``K``/``D`` or ROS 2 ``k``/``d`` fields)."""
    get = (lambda a, b: getattr(msg, a) if hasattr(msg, a) else getattr(msg, b))
    data = {"image_width": int(msg.width), "image_height": int(msg.height),
            "distortion_model": msg.distortion_model or "plumb_bob",
            "camera_matrix": {"rows": 3, "cols": 3, "data": [float(v) for v in get("k", "K")]},
            "distortion_coefficients": {"data": [float(v) for v in get("d", "D")]}}
    return fisheye.camera_from_dict(data, source=source)


def _gray(msg, where: str) -> np.ndarray:
    """The gray image of a ``sensor_msgs/Image`` or ``sensor_msgs/CompressedImage``."""
    if hasattr(msg, "format"):  # CompressedImage
        img = cv2.imdecode(np.frombuffer(bytes(msg.data), np.uint8), cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise ValueError(f"{where}: a CompressedImage OpenCV cannot decode ({msg.format!r})")
        return img
    enc = msg.encoding.lower()
    channels = {"mono8": 1, "8uc1": 1, "bgr8": 3, "rgb8": 3, "bgra8": 4, "rgba8": 4}
    if enc not in channels:
        raise ValueError(f"{where}: image encoding {msg.encoding!r} is not supported (8-bit mono, bgr, rgb)")
    n = channels[enc]
    buf = np.frombuffer(bytes(msg.data), np.uint8)
    if buf.size < msg.step * msg.height or msg.step < msg.width * n:
        raise ValueError(f"{where}: image data of {buf.size} bytes for {msg.width} x {msg.height} {enc}")
    img = buf[:msg.step * msg.height].reshape(msg.height, msg.step)[:, :msg.width * n].reshape(msg.height, msg.width, n)
    if n == 1:
        return np.ascontiguousarray(img[..., 0])
    code = {"bgr8": cv2.COLOR_BGR2GRAY, "rgb8": cv2.COLOR_RGB2GRAY, "bgra8": cv2.COLOR_BGRA2GRAY,
            "rgba8": cv2.COLOR_RGBA2GRAY}[enc]
    return cv2.cvtColor(np.ascontiguousarray(img), code)


def _read_video(path: Path) -> Iterator[Frame]:
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        raise ValueError(f"{path}: not a video OpenCV can open")
    fps = cap.get(cv2.CAP_PROP_FPS) or 0.0
    k = 0
    try:
        while True:
            ok, img = cap.read()
            if not ok:
                break
            gray = img if img.ndim == 2 else cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
            stamp = int(round(k * 1e9 / fps)) if fps > 0 else k
            yield Frame(k, stamp, gray, None)
            k += 1
    finally:
        cap.release()
    if k == 0:
        raise ValueError(f"{path}: the video has no frames OpenCV can decode")


def read_frames(path: str | os.PathLike, *, topic: str | None = None,
                camera_topic: str | None = None) -> Iterator[Frame]:
    """The images of a recording, in time order.

    Parameters
    ----------
    path : path
        A ROS 1 bag, a ROS 2 bag (folder, or its ``.db3``/``.mcap`` file), or a video file.
    topic : str, optional
        The image topic (``sensor_msgs/Image`` or ``CompressedImage``); needed when the bag has several.
    camera_topic : str, optional
        A ``sensor_msgs/CameraInfo`` topic: each frame carries the camera of the last CameraInfo before it.

    Raises
    ------
    ValueError
        No such topic, several image topics and no ``topic``, an encoding that is not 8-bit; the message names the
        recording and the topic.
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"recording not found: {p}")
    if p.suffix.lower() in VIDEO_SUFFIXES:
        if topic or camera_topic:
            raise ValueError(f"{p}: a video has no topics (--topic and --camera-topic are for bags)")
        yield from _read_video(p)
        return
    _need_rosbags()
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    bag = p.parent if p.suffix.lower() in (".db3", ".mcap") and (p.parent / "metadata.yaml").is_file() else p
    try:
        reader = AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except Exception as exc:  # rosbags raises its own classes for every kind of bad bag
        raise ValueError(f"{p}: not a ROS bag rosbags can read ({type(exc).__name__}: {exc})") from None
    try:
        images = [c for c in reader.connections
                  if c.msgtype in ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")]
        if topic is not None:
            images = [c for c in images if c.topic == topic]
            if not images:
                have = sorted({c.topic for c in reader.connections})
                raise ValueError(f"{p}: no image topic {topic!r}; the bag has {have}")
        elif len({c.topic for c in images}) != 1:
            have = sorted({c.topic for c in images})
            raise ValueError(f"{p}: {'no image topic' if not have else 'several image topics ' + str(have)}; "
                             f"choose one with --topic")
        infos = []
        if camera_topic is not None:
            infos = [c for c in reader.connections if c.topic == camera_topic]
            if not infos or infos[0].msgtype != "sensor_msgs/msg/CameraInfo":
                raise ValueError(f"{p}: no sensor_msgs/CameraInfo topic {camera_topic!r}")
        camera, k, last_info = None, 0, None
        if infos:  # frames before the first CameraInfo (or stamped with it) use the first CameraInfo
            for conn, _, raw in reader.messages(connections=infos):
                camera = camera_from_info(reader.deserialize(raw, conn.msgtype), source=f"{p}:{camera_topic}")
                last_info = raw
                break
        for conn, stamp, raw in reader.messages(connections=images + infos):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn in infos:
                if last_info != raw:
                    camera = camera_from_info(msg, source=f"{p}:{camera_topic}")
                    last_info = raw
                continue
            yield Frame(k, int(stamp), _gray(msg, f"{p}:{conn.topic} message {k}"), camera)
            k += 1
    finally:
        reader.close()


def _stamp(ts, stamp_ns: int, ros1: bool):
    Time = ts.types["builtin_interfaces/msg/Time"]
    t = Time(sec=int(stamp_ns // 1_000_000_000), nanosec=int(stamp_ns % 1_000_000_000))
    Header = ts.types["std_msgs/msg/Header"]
    return (lambda frame: Header(seq=0, stamp=t, frame_id=frame)) if ros1 else (lambda frame: Header(stamp=t,
                                                                                                         frame_id=frame))


def write_detections_bag(out: str | os.PathLike, results: list[dict], *, poses: dict[int, np.ndarray] | None = None,
                         mcap: bool = False) -> Path:
    """A new ROS 2 bag of detections: ``/crossdet/center_px`` (``geometry_msgs/PointStamped``, the pixel centre in
    ``x``, ``y``) per detection, and with ``poses`` (stamp ns -> 4x4 world-from-camera) ``/crossdet/board``
    (``PointStamped``, the board's position in the world frame from the detection's ray and distance).

    ``results`` are records ``{"stamp_ns", "detections": [Detection.to_dict(), ...]}``. The bag must not exist.
    """
    _need_rosbags()
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    out = Path(out)
    if out.exists():
        raise FileExistsError(f"{out}: exists; detections are written into a new bag")
    ts = get_typestore(Stores.ROS2_HUMBLE)
    Point, PointStamped = ts.types["geometry_msgs/msg/Point"], ts.types["geometry_msgs/msg/PointStamped"]
    plugin = StoragePlugin.MCAP if mcap else StoragePlugin.SQLITE3
    with Writer(out, version=9, storage_plugin=plugin) as w:
        c_px = w.add_connection("/crossdet/center_px", PointStamped.__msgtype__, typestore=ts)
        c_board = w.add_connection("/crossdet/board", PointStamped.__msgtype__, typestore=ts) if poses else None
        for r in results:
            header = _stamp(ts, r["stamp_ns"], False)
            for d in r["detections"]:
                u, v = d["center"]
                msg = PointStamped(header=header("camera"), point=Point(x=float(u), y=float(v), z=0.0))
                w.write(c_px, r["stamp_ns"], ts.serialize_cdr(msg, PointStamped.__msgtype__))
                T = (poses or {}).get(r["stamp_ns"])
                if c_board is not None and T is not None and d.get("ray") and d.get("distance_m"):
                    P = T[:3, :3] @ (np.asarray(d["ray"]) * d["distance_m"]) + T[:3, 3]
                    msg = PointStamped(header=header("world"), point=Point(x=float(P[0]), y=float(P[1]),
                                                                           z=float(P[2])))
                    w.write(c_board, r["stamp_ns"], ts.serialize_cdr(msg, PointStamped.__msgtype__))
    return out


def read_poses(path: str | os.PathLike, topic: str) -> dict[int, np.ndarray]:
    """``geometry_msgs/PoseStamped`` messages of ``topic`` (the camera's pose in the world) by stamp (ns)."""
    _need_rosbags()
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    out = {}
    with AnyReader([Path(path)], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns or conns[0].msgtype != "geometry_msgs/msg/PoseStamped":
            raise ValueError(f"{path}: no geometry_msgs/PoseStamped topic {topic!r}")
        for conn, stamp, raw in reader.messages(connections=conns):
            m = reader.deserialize(raw, conn.msgtype).pose
            q = m.orientation
            T = np.eye(4)
            T[:3, :3] = _quat_to_matrix(q.w, q.x, q.y, q.z)
            T[:3, 3] = (m.position.x, m.position.y, m.position.z)
            out[int(stamp)] = T
    return out


def _quat_to_matrix(w, x, y, z) -> np.ndarray:
    n = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _matrix_to_quat(R: np.ndarray) -> tuple[float, float, float, float]:
    """(w, x, y, z) of a rotation matrix (Shepperd's method)."""
    t = np.trace(R)
    if t > 0:
        s = 2 * np.sqrt(1 + t)
        return 0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s
    i = int(np.argmax(np.diag(R)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2 * np.sqrt(1 + R[i, i] - R[j, j] - R[k, k])
    q = [0.0, 0.0, 0.0, 0.0]
    q[0] = (R[k, j] - R[j, k]) / s
    q[1 + i] = 0.25 * s
    q[1 + j] = (R[j, i] + R[i, j]) / s
    q[1 + k] = (R[k, i] + R[i, k]) / s
    return tuple(float(v) for v in q)


def export_rosbag(dataset: str | os.PathLike, out: str | os.PathLike | None = None, *, rate_hz: float = 10.0,
                  mcap: bool = False) -> Path:
    """A generated dataset (a ``descent`` set, a ``crossdet fly`` run, any sequence) as a new ROS 2 bag.

    Topics: ``/camera/image_raw`` (``sensor_msgs/Image``, mono8), ``/camera/camera_info`` (``CameraInfo`` of the
    dataset's camera, ``equidistant`` or ``plumb_bob``), ``/ground_truth/camera_pose`` (``PoseStamped``, the
    camera's pose in the world, from ``T_world_camera``) and ``/ground_truth/board`` (``PointStamped``, the board's
    centre in the world). Frame ``i`` is stamped ``i / rate_hz`` seconds.
    """
    _need_rosbags()
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from .dataset.generate import read_labels

    dataset = Path(dataset)
    labels = read_labels(dataset)
    if not labels:
        raise FileNotFoundError(f"no labels.jsonl in {dataset}")
    camera = fisheye.load_camera(dataset / "camera.yaml")
    if not isinstance(camera, (fisheye.KannalaBrandt, fisheye.Pinhole)):
        raise ValueError(f"{dataset}: a {camera.model} camera has no CameraInfo distortion model")
    if not (isinstance(rate_hz, (int, float)) and rate_hz > 0):
        raise ValueError(f"rate_hz must be > 0, got {rate_hz!r}")
    out = Path(out) if out else dataset / "rosbag"
    if out.exists():
        raise FileExistsError(f"{out}: exists; the export writes a new bag")
    ts = get_typestore(Stores.ROS2_HUMBLE)
    T_ = ts.types
    Image, Info = T_["sensor_msgs/msg/Image"], T_["sensor_msgs/msg/CameraInfo"]
    Pose, PoseStamped = T_["geometry_msgs/msg/Pose"], T_["geometry_msgs/msg/PoseStamped"]
    Point, Quat, PointStamped = (T_["geometry_msgs/msg/Point"], T_["geometry_msgs/msg/Quaternion"],
                                 T_["geometry_msgs/msg/PointStamped"])
    Roi = T_["sensor_msgs/msg/RegionOfInterest"]
    fisheye_model = isinstance(camera, fisheye.KannalaBrandt)
    P = np.zeros((3, 4))
    P[:, :3] = camera.K
    plugin = StoragePlugin.MCAP if mcap else StoragePlugin.SQLITE3
    with Writer(out, version=9, storage_plugin=plugin) as w:
        c_img = w.add_connection("/camera/image_raw", Image.__msgtype__, typestore=ts)
        c_info = w.add_connection("/camera/camera_info", Info.__msgtype__, typestore=ts)
        c_pose = w.add_connection("/ground_truth/camera_pose", PoseStamped.__msgtype__, typestore=ts)
        c_board = w.add_connection("/ground_truth/board", PointStamped.__msgtype__, typestore=ts)
        for i in sorted(labels):
            rec = labels[i]
            img = cv2.imread(str(dataset / rec["image"]), cv2.IMREAD_GRAYSCALE)
            if img is None:
                raise ValueError(f"{dataset / rec['image']}: not an image OpenCV can decode")
            stamp = int(round(i * 1e9 / rate_hz))
            header = _stamp(ts, stamp, False)
            D = camera.D if fisheye_model else camera.D[:5]
            info = Info(header=header("camera"), height=camera.height, width=camera.width,
                        distortion_model="equidistant" if fisheye_model else "plumb_bob",
                        d=np.asarray(D, float), k=camera.K.ravel().astype(float), r=np.eye(3).ravel(),
                        p=P.ravel(), binning_x=0, binning_y=0,
                        roi=Roi(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False))
            w.write(c_info, stamp, ts.serialize_cdr(info, Info.__msgtype__))
            msg = Image(header=header("camera"), height=img.shape[0], width=img.shape[1], encoding="mono8",
                        is_bigendian=0, step=img.shape[1], data=np.ascontiguousarray(img).ravel())
            w.write(c_img, stamp, ts.serialize_cdr(msg, Image.__msgtype__))
            T = np.asarray(rec["T_world_camera"], float)
            qw, qx, qy, qz = _matrix_to_quat(T[:3, :3])
            pose = PoseStamped(header=header("world"), pose=Pose(
                position=Point(x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
                orientation=Quat(x=qx, y=qy, z=qz, w=qw)))
            w.write(c_pose, stamp, ts.serialize_cdr(pose, PoseStamped.__msgtype__))
            if rec.get("has_pattern") and rec.get("board_center_world") is not None:
                bx, by, bz = (float(v) for v in rec["board_center_world"])
                w.write(c_board, stamp, ts.serialize_cdr(PointStamped(header=header("world"),
                                                                      point=Point(x=bx, y=by, z=bz)),
                                                         PointStamped.__msgtype__))
    return out
