"""Camera-mount and time-offset calibration from a flight over a static pattern (paper sec. IV).

Unknowns: the mount's yaw ``alpha`` and its roll/pitch offsets (the paper expresses them as
image shifts ``d_y``, ``d_x`` at ``f = 261`` px: ``angle = atan(d / f)``), and the camera
time offset ``tau`` (an image stamped ``t`` was taken at pose time ``t + tau``).
The paper's grid search (alpha in [-5, 5] deg step 0.5, d_x, d_y in [-50, 50] px step 2)
finds the angles; a 1-D search finds ``tau``; ``scipy.optimize.least_squares`` refines
all four on the reprojection error of the known pattern position.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import fisheye

from .geometry import R_BODY_CAMERA_DOWN, CameraMount, rotation_zyx

__all__ = ["FlightLog", "Calibration", "calibrate", "load_flight_log", "save_flight_log"]

PAPER_F = 261.0


@dataclass
class FlightLog:
    """Timestamped drone poses and pattern detections over a static pattern."""

    camera: fisheye.CameraModel
    pattern_world: np.ndarray   #: (3,) metres
    pose_t: np.ndarray          #: (N,) seconds, increasing
    T_world_body: np.ndarray    #: (N, 4, 4)
    det_t: np.ndarray           #: (M,) image timestamps, seconds
    det_uv: np.ndarray          #: (M, 2) pattern centre pixels

    def __post_init__(self) -> None:
        self.pattern_world = np.asarray(self.pattern_world, float).reshape(3)
        self.pose_t = np.asarray(self.pose_t, float)
        self.T_world_body = np.asarray(self.T_world_body, float)
        self.det_t = np.asarray(self.det_t, float)
        self.det_uv = np.asarray(self.det_uv, float).reshape(-1, 2)
        if self.T_world_body.shape != (len(self.pose_t), 4, 4):
            raise ValueError(f"T_world_body must be (N, 4, 4) matching pose_t, got {self.T_world_body.shape}")
        if len(self.pose_t) < 2 or np.any(np.diff(self.pose_t) <= 0):
            raise ValueError("pose_t must hold at least 2 strictly increasing timestamps")
        if len(self.det_t) != len(self.det_uv) or len(self.det_t) < 8:
            raise ValueError("need at least 8 detections, each with a timestamp and a centre")


@dataclass(frozen=True)
class Calibration:
    yaw_deg: float
    roll_deg: float
    pitch_deg: float
    time_offset_s: float
    rms_px: float
    grid_best: dict

    @property
    def mount(self) -> CameraMount:
        return CameraMount.from_angles(roll_deg=self.roll_deg, pitch_deg=self.pitch_deg, yaw_deg=self.yaw_deg,
                                       time_offset_s=self.time_offset_s)

    def to_dict(self) -> dict:
        return {"yaw_deg": self.yaw_deg, "roll_deg": self.roll_deg, "pitch_deg": self.pitch_deg,
                "time_offset_s": self.time_offset_s, "rms_px": self.rms_px, "grid_best": self.grid_best}


def _scipy(module: str, *names: str):
    """``from scipy.<module> import <names>``, or an ImportError saying which extra installs scipy."""
    import importlib

    try:
        mod = importlib.import_module(f"scipy.{module}")
    except ImportError:
        raise ImportError("crossdet.calibrate needs scipy: pip install 'crossdet[calibrate]'") from None
    return tuple(getattr(mod, n) for n in names)


def _interp_poses(log: FlightLog, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Body rotations (M, 3, 3) and positions (M, 3) at times ``t`` (linear + slerp)."""
    Rotation, Slerp = _scipy("spatial.transform", "Rotation", "Slerp")

    t = np.clip(t, log.pose_t[0], log.pose_t[-1])
    rots = Slerp(log.pose_t, Rotation.from_matrix(log.T_world_body[:, :3, :3]))(t).as_matrix()
    pos = np.column_stack([np.interp(t, log.pose_t, log.T_world_body[:, k, 3]) for k in range(3)])
    return rots, pos


def _mount_R(yaw, pitch, roll) -> np.ndarray:
    """Mount rotations for arrays of angles (deg): (K, 3, 3), down-looking when all are zero."""
    return rotation_zyx(yaw, pitch, roll) @ R_BODY_CAMERA_DOWN


def _body_vectors(log: FlightLog, tau: float) -> np.ndarray:
    """The pattern in body coordinates at every detection (M, 3)."""
    R, t = _interp_poses(log, log.det_t + tau)
    return np.einsum("mji,mj->mi", R, log.pattern_world - t)


def _reproject(log: FlightLog, q_body: np.ndarray, R_bc: np.ndarray) -> np.ndarray:
    """Pixels (..., M, 2) of body vectors ``q_body`` (M, 3) through mount rotations R_bc (..., 3, 3)."""
    pc = np.einsum("...ji,mj->...mi", R_bc, q_body)
    shape = pc.shape
    return log.camera.project(pc.reshape(-1, 3)).reshape(*shape[:-1], 2)


def calibrate(log: FlightLog, *, tau_range_s: tuple[float, float] = (-0.1, 0.1), tau_step_s: float = 0.002,
              subsample: int = 60, progress: bool = False) -> Calibration:
    """Estimate the mount yaw/roll/pitch and the camera time offset from ``log``.

    Returns
    -------
    Calibration
        Angles in degrees, offset in seconds, and the final RMS reprojection error (px).
    """
    (least_squares,) = _scipy("optimize", "least_squares")

    M = len(log.det_t)
    idx = np.linspace(0, M - 1, min(subsample, M)).astype(int)
    sub = FlightLog(log.camera, log.pattern_world, log.pose_t, log.T_world_body, log.det_t[idx], log.det_uv[idx])
    # 1) the paper's grid over alpha, d_x, d_y (tau = 0)
    alphas = np.arange(-5.0, 5.0 + 1e-9, 0.5)
    ds = np.arange(-50.0, 50.0 + 1e-9, 2.0)
    q = _body_vectors(sub, 0.0)
    best = (np.inf, 0.0, 0.0, 0.0)
    for a in alphas:
        dx, dy = np.meshgrid(ds, ds, indexing="ij")
        pitch = np.degrees(np.arctan(dx / PAPER_F)).ravel()
        roll = np.degrees(np.arctan(dy / PAPER_F)).ravel()
        R = _mount_R(np.full_like(pitch, a), pitch, roll)
        px = _reproject(sub, q, R)
        err = np.nansum(np.sum((px - sub.det_uv) ** 2, axis=-1), axis=-1)
        err[np.isnan(px).any(axis=(-1, -2))] = np.inf
        k = int(np.argmin(err))
        if err[k] < best[0]:
            best = (float(err[k]), float(a), float(pitch[k]), float(roll[k]))
    _, a0, p0, r0 = best
    grid = {"yaw_deg": a0, "pitch_deg": p0, "roll_deg": r0,
            "d_x_px": float(PAPER_F * np.tan(np.radians(p0))), "d_y_px": float(PAPER_F * np.tan(np.radians(r0)))}
    # 2) time offset on a 1-D grid with the grid angles
    R0 = _mount_R(np.array([a0]), np.array([p0]), np.array([r0]))[0]
    taus = np.arange(tau_range_s[0], tau_range_s[1] + 1e-12, tau_step_s)
    costs = []
    for tau in taus:
        px = _reproject(sub, _body_vectors(sub, tau), R0)
        costs.append(np.nansum((px - sub.det_uv) ** 2))
    tau0 = float(taus[int(np.argmin(costs))])

    # 3) joint least squares on every detection
    def resid(x):
        a, p, r, tau = x
        R = _mount_R(np.array([a]), np.array([p]), np.array([r]))[0]
        px = _reproject(log, _body_vectors(log, tau), R)
        res = (px - log.det_uv).ravel()
        return np.nan_to_num(res, nan=1e3)

    sol = least_squares(resid, [a0, p0, r0, tau0], x_scale=[0.1, 0.1, 0.1, 0.005], method="lm")
    a, p, r, tau = sol.x
    rms = float(np.sqrt(np.mean(sol.fun**2) * 2))
    return Calibration(float(a), float(r), float(p), float(tau), rms, grid)


def save_flight_log(log: FlightLog, path: str | os.PathLike) -> Path:
    """JSON: camera (project format), pattern_world, poses [{t, T_world_body}], detections [{t, center}]."""
    data = {"camera": log.camera.to_dict(), "pattern_world": log.pattern_world.tolist(),
            "poses": [{"t": float(t), "T_world_body": T.tolist()} for t, T in zip(log.pose_t, log.T_world_body)],
            "detections": [{"t": float(t), "center": uv.tolist()} for t, uv in zip(log.det_t, log.det_uv)]}
    p = Path(path)
    p.write_text(json.dumps(data))
    return p


def load_flight_log(path: str | os.PathLike) -> FlightLog:
    """Read a flight log written by :func:`save_flight_log` (errors name the file and the field)."""
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"flight log not found: {p}")
    try:
        data = json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{p}: malformed JSON: {exc}") from None
    for key in ("camera", "pattern_world", "poses", "detections"):
        if key not in data:
            raise ValueError(f"{p}: field '{key}': missing")
    try:
        cam = fisheye.camera_from_dict(data["camera"], source=p)
        poses = data["poses"]
        dets = data["detections"]
        return FlightLog(cam, data["pattern_world"], [x["t"] for x in poses], [x["T_world_body"] for x in poses],
                         [x["t"] for x in dets], [x["center"] for x in dets])
    except (KeyError, TypeError) as exc:
        raise ValueError(f"{p}: malformed poses/detections entry: {exc}") from None
    except ValueError as exc:
        raise ValueError(f"{p}: {exc}") from None
