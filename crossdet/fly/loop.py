"""The closed loop: car, sensing, locate, UKF, predictor, MPC, drone; log, summary and a top-down plot."""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

import fisheye

from ..geometry import locate
from .car import Car
from .drone import Drone, DroneLimits
from .estimator import CarEstimator
from .mission import Mission, MissionParams
from .predictor import predict_on_map, predict_track
from .sensing import BOARD_H, RenderSensor, TruthSensor, T_world_camera
from .track import Figure8
from .tracker import AxisMPC

__all__ = ["FlyConfig", "FlyResult", "fly"]


@dataclass(frozen=True)
class FlyConfig:
    seed: int = 0
    detector: str = "truth"       #: "truth" (labels + noise) or "render" (rendered frames + Detector)
    sense_hz: float = 10.0
    sim_dt: float = 0.01
    horizon: int = 25             #: MPC steps
    mpc_dt: float = 0.2
    use_map: bool = True          #: bias the prediction with the known track (as the paper did)
    track_roi: bool = True        #: render mode: the detector looks first around the previous frame's detection
    mission: MissionParams = field(default_factory=MissionParams)
    limits: DroneLimits = field(default_factory=DroneLimits)


@dataclass
class FlyResult:
    landed: bool
    outcome: str
    time_s: float
    error_m: float | None
    seed: int
    detector: str
    frames: int
    detections: int
    detect_ms_median: float | None = None  #: render mode: the detector's median time per frame (ms)

    def to_dict(self) -> dict:
        return asdict(self)


def fly(config: FlyConfig = FlyConfig(), *, out: str | os.PathLike | None = None,
        camera: fisheye.CameraModel | None = None) -> FlyResult:
    """Fly one mission; with ``out``, write ``log.jsonl``, ``summary.json`` and ``tracks.png`` there."""
    if config.detector not in ("truth", "render"):
        raise ValueError(f"detector must be 'truth' or 'render', got {config.detector!r}")
    rng = np.random.default_rng(config.seed)
    cam = camera or fisheye.default_camera()
    track = Figure8()
    car = Car(track, rng)
    drone = Drone([0.0, 0.0, config.mission.search_alt_m], config.limits)
    sensor = TruthSensor(cam, rng) if config.detector == "truth" else RenderSensor(cam, config.seed, track=config.track_roi)
    est = CarEstimator(1.0 / config.sense_hz)
    mission = Mission(config.mission)
    lim = config.limits
    mpc = [AxisMPC(horizon=config.horizon, dt=config.mpc_dt, v_max=lim.v_h / np.sqrt(2) * 1.3, a_max=lim.a_h / np.sqrt(2) * 1.3,
                   j_max=lim.j) for _ in range(2)]
    mpc.append(AxisMPC(horizon=config.horizon, dt=config.mpc_dt, v_max=lim.v_z, a_max=lim.a_z, j_max=lim.j, q_v=0.5))
    steps_per_sense = int(round(1.0 / config.sense_hz / config.sim_dt))
    log, t, last_meas, frames, dets = [], 0.0, -1e9, 0, 0
    jerk = np.zeros(3)
    track_xy, car_xy_log = [], []
    while mission.result is None:
        # ---- sensing + estimation at sense_hz
        roll, pitch = drone.attitude_deg
        T = T_world_camera(drone.p, roll, pitch)
        alt_board = drone.p[2] - BOARD_H
        frames += 1
        if config.detector == "render":
            px = sensor.measure(T, car.position, car.heading, alt_board, drone_xyz=drone.p, roll=roll, pitch=pitch,
                                drone_v=drone.v, car_v=car.velocity)
        else:
            px = sensor.measure(T, car.position, car.heading, alt_board)
        est.predict()
        meas = None
        if px is not None:
            try:
                loc = locate(px, cam, T, BOARD_H, altitude_m=drone.p[2] + rng.normal(0, 0.05), pixel_sigma_px=0.7,
                             altitude_sigma_m=0.1)
                meas = loc.position[:2]
                est.update(meas, loc.covariance[:2, :2] + np.eye(2) * 0.02**2, t)
                last_meas = t
                dets += 1
            except ValueError:
                meas = None
        est_ok = est.initialised and est.n_updates >= 3 and est.position_var < 1.0
        est_xy = est.position if est.initialised else None
        z_ref, vz_lim = mission.update(t, drone.p, est_ok, est_xy, last_meas, BOARD_H, car.position, car.heading)
        # ---- reference: the predicted car track (or the arena centre while searching)
        N = config.horizon
        if mission.mode == "search" or not est.initialised:
            ref_xy = np.zeros((N, 2))
            ref_v = np.zeros((N, 2))
        else:
            ref_xy = (predict_on_map(est.ukf.x, N, config.mpc_dt, track) if config.use_map
                      else predict_track(est.ukf.x, N, config.mpc_dt))
            ref_v = np.gradient(ref_xy, config.mpc_dt, axis=0)
        ref_z = np.full(N, z_ref)
        for k in range(2):
            jerk[k] = mpc[k].solve(np.array([drone.p[k], drone.v[k], drone.a[k]]), ref_xy[:, k], ref_v[:, k])
        jerk[2] = mpc[2].solve(np.array([drone.p[2], drone.v[2], drone.a[2]]), ref_z, np.zeros(N), v_max=vz_lim)
        log.append({"t": round(t, 3), "mode": mission.mode, "drone": drone.p.round(4).tolist(),
                    "drone_v": drone.v.round(4).tolist(), "car": car.position.round(4).tolist(),
                    "car_heading": round(car.heading, 4), "measurement": None if meas is None else meas.round(4).tolist(),
                    "estimate": None if est_xy is None else est_xy.round(4).tolist(),
                    "estimate_state": None if not est.initialised else est.ukf.x.round(4).tolist(),
                    "car_speed": round(float(np.linalg.norm(car.velocity)), 4), "jerk": jerk.round(3).tolist()})
        track_xy.append(drone.p.copy())
        car_xy_log.append(car.position)
        # ---- dynamics at sim_dt until the next frame
        for _ in range(steps_per_sense):
            drone.step(jerk, config.sim_dt)
            car.step(config.sim_dt)
            t += config.sim_dt
            if drone.p[2] <= BOARD_H + 0.02 and mission.mode == "land":
                mission.update(t, drone.p, est_ok, est_xy, last_meas, BOARD_H, car.position, car.heading)
                break
            if mission.result is not None:
                break
    error = None
    if mission.result in ("landed", "missed"):
        error = float(np.linalg.norm(drone.p[:2] - car.position))
    ms = getattr(sensor, "ms", None)
    res = FlyResult(mission.result == "landed", mission.result, round(t, 2), error, config.seed, config.detector, frames, dets,
                    round(float(np.median(ms)), 3) if ms else None)
    if out is not None:
        _write(Path(out), log, res, np.array(track_xy), np.array(car_xy_log), track)
    return res


def _write(out: Path, log, res: FlyResult, drone_xy, car_xy, track: Figure8) -> None:
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "log.jsonl", "w") as f:
        for rec in log:
            f.write(json.dumps(rec) + "\n")
    (out / "summary.json").write_text(json.dumps(res.to_dict(), indent=2) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 6))
    ax.plot(track.points[:, 0], track.points[:, 1], color="0.8", lw=6, label="track")
    ax.plot(car_xy[:, 0], car_xy[:, 1], "b-", label="car")
    ax.plot(drone_xy[:, 0], drone_xy[:, 1], "r-", label="drone")
    ax.plot(drone_xy[-1, 0], drone_xy[-1, 1], "kx", ms=10, label=f"{res.outcome} at {res.time_s:.1f} s")
    ax.set_xlim(-45, 45)
    ax.set_ylim(-30, 30)
    ax.set_aspect("equal")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.legend(loc="upper right")
    ax.set_title(f"crossdet fly seed {res.seed} ({res.detector})")
    fig.tight_layout()
    fig.savefig(out / "tracks.png", dpi=90)
    plt.close(fig)
