"""locate() against rendered scenes (label board position) and its covariance by Monte Carlo."""

import numpy as np
import pytest

import crossdet
import fisheye
from crossdet.geometry import CameraMount, locate

render = pytest.importorskip("render")
CAM = fisheye.default_camera()


@pytest.mark.parametrize("h, off, roll, pitch", [(5.0, 0.0, 0.0, 0.0), (5.0, 2.0, 8.0, -5.0), (3.0, 3.0, -10.0, 6.0),
                                                 (8.0, 4.0, 5.0, 5.0)])
@pytest.mark.render
def test_locate_rendered(h, off, roll, pitch):
    p = render.SceneParams(height_above_board_m=h, offset_x_m=off, offset_y_m=-0.5 * off, roll_deg=roll, pitch_deg=pitch,
                           yaw_deg=30.0, car_x_m=3.0, car_y_m=-2.0, seed=2)
    img, lab = render.render(p)
    found = crossdet.Detector(CAM).detect(img)
    assert found
    loc = locate(found[0], CAM, lab["T_world_camera"], p.board_height_m)
    err = np.linalg.norm(loc.position - lab["board_center_world"])
    assert err <= 0.02 * max(1.0, h / 5.0)
    loc_s = locate(found[0], CAM, lab["T_world_camera"], p.board_height_m, method="size")
    assert np.linalg.norm(loc_s.position - lab["board_center_world"]) < 0.1 * h


def test_locate_label_center_exact():
    """With the exact label pixel, eq. 8 gives the board centre to numerical precision."""
    p = render.SceneParams(height_above_board_m=5.0, offset_x_m=3.0, roll_deg=7.0)
    from render.geometry import T_world_camera
    from render.labels import project_world

    T = T_world_camera(p)
    c = np.array([p.car_x_m, p.car_y_m, p.board_height_m])
    uv = project_world(CAM, T, c[None])[0]
    loc = locate(uv, CAM, T, p.board_height_m)
    np.testing.assert_allclose(loc.position, c, atol=1e-6)


def test_covariance_monte_carlo():
    rng = np.random.default_rng(0)
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # looking down
    T[:3, 3] = [0.0, 0.0, 6.5]
    uv = np.array([450.0, 300.0])
    sp, sa = 0.7, 0.15
    loc = locate(uv, CAM, T, 1.5, pixel_sigma_px=sp, altitude_sigma_m=sa)
    samples = []
    for _ in range(4000):
        T2 = T.copy()
        T2[2, 3] += rng.normal(0, sa)
        samples.append(locate(uv + rng.normal(0, sp, 2), CAM, T2, 1.5).position)
    emp = np.cov(np.array(samples).T)
    for k in range(3):
        assert emp[k, k] == pytest.approx(loc.covariance[k, k], rel=0.12)
    np.testing.assert_allclose(emp[:2, :2], loc.covariance[:2, :2], atol=0.12 * np.abs(loc.covariance).max())


def test_mount_and_bad_input():
    m = CameraMount.from_angles(roll_deg=1.0, yaw_deg=2.0, time_offset_s=0.03)
    Tb = np.eye(4)
    Tc = m.T_world_camera(Tb)
    assert Tc[:3, 2] @ [0, 0, -1] > 0.99  # still looks down
    with pytest.raises(ValueError):
        CameraMount(rotation=np.ones((3, 3)))
    with pytest.raises(ValueError, match="pixel"):
        locate((np.nan, 1.0), CAM, np.eye(4), 1.5)
    with pytest.raises(ValueError, match="distance_m"):
        locate((376.0, 240.0), CAM, np.eye(4), 1.5, method="size")
    up = np.eye(4)  # camera looking up (+z world): the ray never meets the board
    with pytest.raises(ValueError, match="board plane"):
        locate((376.0, 240.0), CAM, up, 1.5)
