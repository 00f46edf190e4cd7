"""Sensing: the pattern centre in the image, from a rendered frame + the detector, or from the truth + noise."""

from __future__ import annotations

import time

import numpy as np

import fisheye

from ..detector import Detector
from ..geometry import R_BODY_CAMERA_DOWN, rotation_zyx

__all__ = ["T_world_camera", "TruthSensor", "RenderSensor", "drone_rotation"]

BOARD_H = 1.5


def drone_rotation(roll_deg: float, pitch_deg: float, yaw_deg: float = 0.0) -> np.ndarray:
    """Body -> world: yaw (z), pitch (y), roll (x), as the renderer's convention."""
    return rotation_zyx(yaw_deg, pitch_deg, roll_deg)


def T_world_camera(position, roll_deg, pitch_deg) -> np.ndarray:
    """4x4 camera -> world for a drone at ``position`` with this attitude (yaw 0, nominal down-looking mount)."""
    T = np.eye(4)
    T[:3, :3] = drone_rotation(roll_deg, pitch_deg) @ R_BODY_CAMERA_DOWN
    T[:3, 3] = position
    return T


class TruthSensor:
    """Projects the true board centre, adds pixel noise, drops frames; 'visible' if the ring is >= 10 px."""

    def __init__(self, camera: fisheye.CameraModel, rng: np.random.Generator, *, sigma_px: float = 0.5,
                 dropout: float = 0.03) -> None:
        self.camera, self.rng, self.sigma, self.dropout = camera, rng, sigma_px, dropout

    def measure(self, T_wc, car_xy, car_heading, altitude_above_board):
        c = np.array([car_xy[0], car_xy[1], BOARD_H])
        Tcw = np.linalg.inv(T_wc)
        pc = Tcw[:3, :3] @ c + Tcw[:3, 3]
        px = self.camera.project(pc[None])[0]
        if not np.all(np.isfinite(px)) or not self.camera.in_image(px[None])[0]:
            return None
        if self.camera.fx * 1.0 / np.linalg.norm(pc) < 10 or self.rng.random() < self.dropout:
            return None
        return px + self.rng.normal(0, self.sigma, 2)


class RenderSensor:
    """Renders the fisheye frame from the drone pose (one OpenGL context in this process) and runs the detector;
    with ``track``, the detector looks first around the previous frame's detection. ``ms`` collects the detector's
    time per frame."""

    def __init__(self, camera: fisheye.CameraModel, seed: int, *, track: bool = True) -> None:
        import render  # lazy: only this mode needs OpenGL

        self.render = render
        self.camera = camera
        self.detector = Detector(camera)
        self.detector.warmup()
        self.seed = seed
        self.frames = 0
        self.track = track
        self.last = None
        self.ms: list[float] = []

    def measure(self, T_wc, car_xy, car_heading, altitude_above_board, *, drone_xyz=None, roll=0.0, pitch=0.0,
                drone_v=(0.0, 0.0, 0.0), car_v=(0.0, 0.0), exposure_s: float = 0.004):
        if altitude_above_board < 0.15:
            return None
        p = self.render.SceneParams(
            height_above_board_m=float(altitude_above_board), offset_x_m=float(drone_xyz[0] - car_xy[0]),
            offset_y_m=float(drone_xyz[1] - car_xy[1]), roll_deg=float(np.clip(roll, -59, 59)),
            pitch_deg=float(np.clip(pitch, -59, 59)), car_x_m=float(car_xy[0]), car_y_m=float(car_xy[1]),
            car_heading_deg=float(np.degrees(car_heading)), seed=self.seed * 100000 + self.frames,
            exposure_time_s=exposure_s, drone_velocity_mps=tuple(float(v) for v in drone_v),
            car_velocity_mps=tuple(float(v) for v in car_v),
            face_px=384, side_face_px=256)
        self.frames += 1
        img, _ = self.render.render(p, self.camera)
        t0 = time.perf_counter()
        found = self.detector.detect(img, altitude_m=float(altitude_above_board), roi=self.last if self.track else None)
        self.ms.append((time.perf_counter() - t0) * 1e3)
        self.last = found[0] if found else None
        return None if not found else np.array(found[0].center)
