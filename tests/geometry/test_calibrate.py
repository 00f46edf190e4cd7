"""Mount and time-offset calibration on a rendered flight with a known mis-mounted camera."""

import numpy as np
import pytest

import crossdet
import fisheye
from crossdet.calibrate import FlightLog, calibrate, load_flight_log, save_flight_log

render = pytest.importorskip("render")
from render.geometry import T_world_body  # noqa: E402

CAM = fisheye.default_camera()
TRUE = {"yaw": 2.0, "roll": -1.2, "pitch": 1.5, "tau": 0.03}


def _pose(t):
    """An aggressive flight around the static pattern: circle, yaw, roll/pitch swings."""
    return dict(offset_x_m=2.0 * np.cos(0.8 * t), offset_y_m=2.0 * np.sin(0.8 * t), height_above_board_m=4.5 + 0.5 * np.sin(0.5 * t),
                yaw_deg=20.0 * t, roll_deg=12.0 * np.sin(2 * np.pi * 1.1 * t), pitch_deg=10.0 * np.cos(2 * np.pi * 0.9 * t))


@pytest.fixture(scope="module")
def flight():
    det = crossdet.Detector(CAM)
    base = dict(mount_yaw_deg=TRUE["yaw"], mount_roll_deg=TRUE["roll"], mount_pitch_deg=TRUE["pitch"], seed=1,
                noise=0.005)
    pose_t = np.arange(0.0, 3.2, 0.01)
    Tb = np.array([T_world_body(render.SceneParams(**_pose(t))) for t in pose_t])
    det_t, uv = [], []
    for t in np.arange(0.1, 3.0, 0.1):
        img, lab = render.render(render.SceneParams(**_pose(t + TRUE["tau"]), **base))
        found = det.detect(img)
        if found:
            det_t.append(t)
            uv.append(found[0].center)
    return FlightLog(CAM, [0.0, 0.0, 1.5], pose_t, Tb, det_t, uv)


@pytest.mark.render
def test_recovers_mount_and_time_offset(flight):
    assert len(flight.det_t) >= 25
    cal = calibrate(flight)
    assert abs(cal.yaw_deg - TRUE["yaw"]) < 0.2
    assert abs(cal.roll_deg - TRUE["roll"]) < 0.2
    assert abs(cal.pitch_deg - TRUE["pitch"]) < 0.2
    assert abs(cal.time_offset_s - TRUE["tau"]) < 0.005
    assert cal.rms_px < 1.0
    # the paper's grid (tau = 0) is a start only: the aggressive flight biases it by about its step
    assert abs(cal.grid_best["yaw_deg"] - TRUE["yaw"]) <= 1.0


@pytest.mark.render
def test_log_round_trip_and_cli(flight, tmp_path, capsys):
    import json

    from crossdet.cli import main

    path = save_flight_log(flight, tmp_path / "log.json")
    back = load_flight_log(path)
    np.testing.assert_allclose(back.det_uv, flight.det_uv)
    assert main(["calibrate", str(path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert abs(out["yaw_deg"] - TRUE["yaw"]) < 0.2
    (tmp_path / "bad.json").write_text('{"camera": {}}')
    assert main(["calibrate", str(tmp_path / "bad.json")]) == 2
