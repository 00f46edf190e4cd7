"""Reading a recorded flight: a ROS 2 bag of 300 rendered frames (sqlite3 and MCAP), read with
``crossdet.recordings.read_frames``, against running the detector on the same 300 frames.

Read the group ``ros2-bag-300`` as a ratio: ``read_*`` over ``detect`` is the reading overhead (the target is
at most 0.2 of the detection time).
"""

import numpy as np
import pytest

import crossdet
import fisheye

pytest.importorskip("rosbags")
render = pytest.importorskip("render")

CAM = fisheye.default_camera()
DET = crossdet.Detector(CAM)
DET.warmup()


@pytest.fixture(scope="module")
def frames():
    """30 rendered frames (3-12 m, the pattern in most), repeated to 300 as a flight's bag would hold them."""
    rng = np.random.default_rng(0)
    base = [render.render(render.SceneParams(height_above_board_m=float(h), offset_x_m=float(x), seed=s), CAM)[0]
            for s, (h, x) in enumerate(zip(rng.uniform(3, 12, 30), rng.uniform(-2, 2, 30)))]
    return [base[k % 30] for k in range(300)]


@pytest.fixture(scope="module", params=["sqlite3", "mcap"])
def bag(request, frames, tmp_path_factory):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    Image, Header, Time = (ts.types[n] for n in ("sensor_msgs/msg/Image", "std_msgs/msg/Header",
                                                  "builtin_interfaces/msg/Time"))
    path = tmp_path_factory.mktemp("bags") / request.param
    plugin = StoragePlugin.MCAP if request.param == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as w:
        c = w.add_connection("/camera/image_raw", Image.__msgtype__, typestore=ts)
        for k, img in enumerate(frames):
            stamp = k * 50_000_000
            msg = Image(header=Header(stamp=Time(sec=stamp // 10**9, nanosec=stamp % 10**9), frame_id="cam"),
                        height=480, width=752, encoding="mono8", is_bigendian=0, step=752, data=img.ravel())
            w.write(c, stamp, ts.serialize_cdr(msg, Image.__msgtype__))
    return request.param, path


def test_read_bag(benchmark, bag):
    from crossdet.recordings import read_frames

    kind, path = bag
    benchmark.group = "ros2-bag-300"
    benchmark.name = f"read_{kind}"
    n = benchmark.pedantic(lambda: sum(1 for _ in read_frames(path)), rounds=3, iterations=1, warmup_rounds=1)
    assert n == 300


def test_detect_300_frames_reference(benchmark, frames):
    benchmark.group = "ros2-bag-300"
    benchmark.pedantic(lambda: [DET.detect(f) for f in frames], rounds=3, iterations=1, warmup_rounds=1)
