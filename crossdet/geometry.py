"""From a detection to the pattern's position in the world (paper sec. III.D, eq. 8). numpy only.

Conventions: world x east, y north, z up (metres). Camera axes as OpenCV
(x right, y down, z forward). ``T_world_camera`` is the 4x4 camera -> world
transform (as in the render labels). A :class:`CameraMount` gives the camera's
pose on the drone body (body x forward, y left, z up) and the camera's time offset.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import fisheye

from .detector import Detection

__all__ = ["CameraMount", "Location", "locate", "rotation_zyx", "R_BODY_CAMERA_DOWN"]

#: nominal down-looking camera on a body with z up: camera x = body x, camera y = -body y, camera z = -body z
R_BODY_CAMERA_DOWN = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class CameraMount:
    """Camera on the drone: ``T_body_camera`` = [R | t], and the camera clock offset.

    ``time_offset_s`` is added to an image's timestamp to get the time its pose must be taken at.
    """

    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: np.ndarray = field(default_factory=lambda: R_BODY_CAMERA_DOWN.copy())
    time_offset_s: float = 0.0

    def __post_init__(self) -> None:
        R = np.asarray(self.rotation, dtype=np.float64)
        if R.shape != (3, 3) or not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise ValueError("rotation must be a 3x3 rotation matrix")
        t = np.asarray(self.translation, dtype=np.float64)
        if t.shape != (3,) or not np.all(np.isfinite(t)):
            raise ValueError(f"translation must be 3 finite numbers, got {self.translation!r}")
        object.__setattr__(self, "rotation", R)

    @classmethod
    def from_angles(cls, *, roll_deg: float = 0.0, pitch_deg: float = 0.0, yaw_deg: float = 0.0,
                    translation=(0.0, 0.0, 0.0), time_offset_s: float = 0.0) -> "CameraMount":
        """Down-looking mount rotated by yaw (body z), then pitch (body y), then roll (body x)."""
        return cls(tuple(translation), rotation_zyx(yaw_deg, pitch_deg, roll_deg) @ R_BODY_CAMERA_DOWN, time_offset_s)

    @property
    def T_body_camera(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.rotation
        T[:3, 3] = self.translation
        return T

    def T_world_camera(self, T_world_body) -> np.ndarray:
        return np.asarray(T_world_body, dtype=np.float64) @ self.T_body_camera


def rotation_zyx(yaw_deg, pitch_deg, roll_deg) -> np.ndarray:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` for scalars (3, 3) or arrays of angles (..., 3, 3), degrees.

    The body -> world convention of the renderer and the camera-mount angles.
    """
    y, p, r = (np.radians(np.asarray(a, dtype=np.float64)) for a in (yaw_deg, pitch_deg, roll_deg))
    y, p, r = np.broadcast_arrays(y, p, r)
    cy, sy, cp, sp, cr, sr = np.cos(y), np.sin(y), np.cos(p), np.sin(p), np.cos(r), np.sin(r)
    R = np.empty(y.shape + (3, 3))
    R[..., 0, 0] = cy * cp
    R[..., 0, 1] = cy * sp * sr - sy * cr
    R[..., 0, 2] = cy * sp * cr + sy * sr
    R[..., 1, 0] = sy * cp
    R[..., 1, 1] = sy * sp * sr + cy * cr
    R[..., 1, 2] = sy * sp * cr - cy * sr
    R[..., 2, 0] = -sp
    R[..., 2, 1] = cp * sr
    R[..., 2, 2] = cp * cr
    return R


@dataclass(frozen=True)
class Location:
    """The pattern centre in the world, with its uncertainty."""

    position: np.ndarray    #: (3,) metres, world frame
    covariance: np.ndarray  #: (3, 3) m^2, from pixel and altitude (or size) noise, first order
    method: str             #: "altitude" (eq. 8) or "size" (distance from the ring's apparent size)

    def to_dict(self) -> dict:
        return {"position": self.position.tolist(), "covariance": self.covariance.tolist(), "method": self.method}


def _point(uv, camera, T, board_height_m, altitude_m, distance_m, method):
    ray = camera.unproject(np.asarray(uv, dtype=np.float64)[None, :])[0]
    if not np.all(np.isfinite(ray)):
        raise ValueError(f"pixel {tuple(uv)} is outside the camera's valid range")
    d = T[:3, :3] @ ray
    cam = T[:3, 3].copy()
    if method == "altitude":
        if altitude_m is not None:
            cam[2] = altitude_m  # rangefinder altitude above the ground replaces the pose's z
        if d[2] >= -1e-9:
            raise ValueError("the ray through the pixel does not go down to the board plane")
        return cam + d * (board_height_m - cam[2]) / d[2]
    return cam + d / np.linalg.norm(d) * distance_m


def locate(pixel, camera: fisheye.CameraModel, T_world_camera, board_height_m: float, *,
           method: str = "altitude", altitude_m: float | None = None, distance_m: float | None = None,
           pixel_sigma_px: float = 0.5, altitude_sigma_m: float = 0.1, distance_sigma_rel: float = 0.03) -> Location:
    """World position of the pattern centre seen at ``pixel``.

    Parameters
    ----------
    pixel : (u, v) or Detection
        The centre in the image (a Detection also supplies ``distance_m``).
    camera : fisheye.CameraModel
    T_world_camera : array_like (4, 4)
        Camera -> world at the image time.
    board_height_m : float
        Height of the board above the ground (1.5 m on the MBZIRC car).
    method : {"altitude", "size"}
        ``"altitude"``: the ray scaled to the board plane, ``lan = cam + d (high - alt) / d_z``
        (paper eq. 8), with ``alt`` the camera height (``altitude_m`` if given, else from the pose).
        ``"size"``: ``cam + d * distance`` with the distance from the ring's apparent size
        (the paper's remedy for rangefinder altitudes that can be 1 m off).
    altitude_m, distance_m : float, optional
    pixel_sigma_px, altitude_sigma_m, distance_sigma_rel : float
        Measurement noise (1 sigma) propagated to ``covariance`` to first order.

    Returns
    -------
    Location
    """
    if method not in ("altitude", "size"):
        raise ValueError(f"method must be 'altitude' or 'size', got {method!r}")
    if isinstance(pixel, Detection):
        if distance_m is None:
            distance_m = pixel.distance_m
        pixel = pixel.center
    uv = np.asarray(pixel, dtype=np.float64)
    if uv.shape != (2,) or not np.all(np.isfinite(uv)):
        raise ValueError(f"pixel must be (u, v) finite, got {pixel!r}")
    T = np.asarray(T_world_camera, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError("T_world_camera must be a finite 4x4 matrix")
    if method == "size" and (distance_m is None or not distance_m > 0):
        raise ValueError("method='size' needs a positive distance_m (or a Detection that has one)")
    alt = altitude_m
    p0 = _point(uv, camera, T, board_height_m, alt, distance_m, method)
    # first-order covariance: numeric Jacobian w.r.t. (u, v, altitude or distance)
    eps = 1e-3
    J = np.zeros((3, 3))
    for k in range(2):
        duv = np.zeros(2)
        duv[k] = eps
        J[:, k] = (_point(uv + duv, camera, T, board_height_m, alt, distance_m, method)
                   - _point(uv - duv, camera, T, board_height_m, alt, distance_m, method)) / (2 * eps)
    if method == "altitude":
        a0 = T[2, 3] if alt is None else alt
        J[:, 2] = (_point(uv, camera, T, board_height_m, a0 + eps, None, method)
                   - _point(uv, camera, T, board_height_m, a0 - eps, None, method)) / (2 * eps)
        s3 = altitude_sigma_m
    else:
        J[:, 2] = (_point(uv, camera, T, board_height_m, None, distance_m + eps, method)
                   - _point(uv, camera, T, board_height_m, None, distance_m - eps, method)) / (2 * eps)
        s3 = distance_sigma_rel * distance_m
    S = np.diag([pixel_sigma_px**2, pixel_sigma_px**2, s3**2])
    return Location(p0, J @ S @ J.T, method)
