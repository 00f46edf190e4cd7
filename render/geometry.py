"""Poses, the sun, and analytic shadows (drone and car) -- numpy only, no OpenGL."""

from __future__ import annotations

import numpy as np

from .params import SceneParams

__all__ = ["rot_z", "drone_rotation", "mount_rotation", "T_world_body", "T_world_camera", "R_BODY_CAMERA", "sun_direction", "board_center", "CarBox", "DroneShadow",
           "SUN_DIAMETER_RAD", "CAR_SIZE_M"]

SUN_DIAMETER_RAD = np.radians(0.53)
CAR_SIZE_M = (4.2, 1.9)
#: camera frame (OpenCV: x right, y down, z forward) -> drone body (x forward/east at yaw 0, z up): looks down
R_BODY_CAMERA = np.diag([1.0, -1.0, -1.0])


def rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a):
    """Rotation about z by ``a`` radians."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def drone_rotation(p: SceneParams) -> np.ndarray:
    """Body -> world: yaw (about z, counter-clockwise from east), then pitch (y), then roll (x)."""
    return rot_z(np.radians(p.yaw_deg)) @ rot_y(np.radians(p.pitch_deg)) @ rot_x(np.radians(p.roll_deg))


def board_center(p: SceneParams) -> np.ndarray:
    """World position of the board (pattern) centre."""
    return np.array([p.car_x_m, p.car_y_m, p.board_height_m])


def mount_rotation(p: SceneParams) -> np.ndarray:
    """Camera mount error, body frame: yaw (z), then pitch (y), then roll (x)."""
    return rot_z(np.radians(p.mount_yaw_deg)) @ rot_y(np.radians(p.mount_pitch_deg)) @ rot_x(np.radians(p.mount_roll_deg))


def T_world_body(p: SceneParams) -> np.ndarray:
    """4x4 drone body -> world (x forward, y left, z up; the camera sits at the body origin)."""
    T = np.eye(4)
    T[:3, :3] = drone_rotation(p)
    T[:3, 3] = board_center(p) + [p.offset_x_m, p.offset_y_m, p.height_above_board_m]
    return T


def T_world_camera(p: SceneParams) -> np.ndarray:
    """4x4 camera -> world (camera axes as OpenCV), including the mount error."""
    T = T_world_body(p)
    T[:3, :3] = T[:3, :3] @ mount_rotation(p) @ R_BODY_CAMERA
    return T


def sun_direction(p: SceneParams) -> np.ndarray:
    """Unit vector towards the sun (azimuth clockwise from north, elevation above the horizon)."""
    el, az = np.radians(p.sun_elevation_deg), np.radians(p.sun_azimuth_deg)
    return np.array([np.cos(el) * np.sin(az), np.cos(el) * np.cos(az), np.sin(el)])


class CarBox:
    """The car body as an oriented box from the ground to just under the board."""

    def __init__(self, p: SceneParams) -> None:
        self.R = rot_z(np.radians(p.car_heading_deg))
        self.c = np.array([p.car_x_m, p.car_y_m, 0.0])
        self.half = np.array([CAR_SIZE_M[0] / 2, CAR_SIZE_M[1] / 2])
        self.top = p.board_height_m

    def blocks(self, P: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Whether the ray ``P + t s`` (t > 0) hits the box (slab test)."""
        out = np.zeros(len(P), bool)
        if s[2] <= 0:
            return out
        # cheap bound: the shadow lies within the car's footprint swept along the sun direction
        horiz = self.top / s[2] * np.hypot(s[0], s[1])
        near = np.hypot(P[:, 0] - self.c[0], P[:, 1] - self.c[1]) < np.hypot(*self.half) + horiz + 0.1
        if not near.any():
            return out
        idx = np.nonzero(near)[0]
        q = (P[idx] - self.c) @ self.R  # to car frame
        d = self.R.T @ s
        lo = np.array([-self.half[0], -self.half[1], 0.0])
        hi = np.array([self.half[0], self.half[1], self.top])
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (lo - q) / d
            t2 = (hi - q) / d
        tmin = np.nanmax(np.minimum(t1, t2), axis=1)
        tmax = np.nanmin(np.maximum(t1, t2), axis=1)
        out[idx] = tmax >= np.maximum(tmin, 1e-4)
        return out


class DroneShadow:
    """Hexacopter silhouette (body disc, six arms, motors) in the body plane, 8 cm above the camera.

    The silhouette sits above the camera's horizon, so the fisheye (<= 92.5 deg)
    never sees it; it only shades. The shadow is computed analytically: the
    point's sun ray meets the body plane, the signed distance to the silhouette
    is compared with the penumbra the sun's 0.53 deg disc gives at that range.
    """

    def __init__(self, p: SceneParams) -> None:
        T = T_world_camera(p)
        self.R = drone_rotation(p)
        self.n = self.R[:, 2]
        self.o = T[:3, 3] + self.n * 0.08
        half = p.drone_span_m / 2
        ang = np.radians(np.arange(6) * 60.0 + 30.0)
        self.motors = np.column_stack([np.cos(ang), np.sin(ang)]) * half
        self.body_r = 0.11
        self.arm_r = 0.018
        self.motor_r = 0.045
        self.prop_r = 0.0  # spinning propellers are too faint to shade

    def signed_inside(self, q: np.ndarray) -> np.ndarray:
        """Distance inside the silhouette (positive inside), metres, for body-plane points (N, 2)."""
        d = self.body_r - np.hypot(q[:, 0], q[:, 1])
        for m in self.motors:
            t = np.clip((q @ m) / (m @ m), 0.0, 1.0)
            seg = q - t[:, None] * m
            d = np.maximum(d, self.arm_r - np.hypot(seg[:, 0], seg[:, 1]))
            d = np.maximum(d, self.motor_r - np.hypot(q[:, 0] - m[0], q[:, 1] - m[1]))
        return d

    def fraction(self, P: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Fraction of the sun hidden by the drone for world points ``P`` (N, 3), 0..1."""
        denom = s @ self.n
        out = np.zeros(len(P))
        if abs(denom) < 1e-9:
            return out
        t = ((self.o - P) @ self.n) / denom
        front = t > 0
        if not front.any():
            return out
        idx = np.nonzero(front)[0]
        Q = P[idx] + t[idx, None] * s
        q = (Q - self.o) @ self.R[:, :2]
        # cheap bound first: only points whose sun ray passes near the drone need the silhouette
        reach = np.linalg.norm(self.motors[0]) + self.motor_r + t[idx] * SUN_DIAMETER_RAD
        near = np.hypot(q[:, 0], q[:, 1]) < reach
        idx, q = idx[near], q[near]
        inside = self.signed_inside(q)
        w = np.maximum(t[idx] * SUN_DIAMETER_RAD, 1e-4)
        out[idx] = np.clip(0.5 + inside / w, 0.0, 1.0)
        return out
