"""Car state estimator: an unscented Kalman filter (filterpy) on the paper's car-like model (eq. 11)."""

from __future__ import annotations

import numpy as np

__all__ = ["CarEstimator", "car_model"]

V_MAX = 6.0
K_MAX = 1 / 12.0


def car_model(x: np.ndarray, dt: float) -> np.ndarray:
    """State (x, y, heading, speed, curvature): x += v cos(phi) dt, y += v sin(phi) dt, phi += K v dt."""
    px, py, phi, v, K = x
    return np.array([px + v * np.cos(phi) * dt, py + v * np.sin(phi) * dt, phi + K * v * dt, v, K])


class CarEstimator:
    """UKF with box constraints on speed and curvature; measurements are board positions (x, y)."""

    def __init__(self, dt: float) -> None:
        from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

        pts = MerweScaledSigmaPoints(5, alpha=0.3, beta=2.0, kappa=0.0)
        self.ukf = UnscentedKalmanFilter(dim_x=5, dim_z=2, dt=dt, fx=car_model, hx=lambda x: x[:2], points=pts)
        self.ukf.Q = np.diag([0.01, 0.01, 0.02, 0.3, 0.002]) * dt
        self.initialised = False
        self.n_updates = 0
        self._first: np.ndarray | None = None
        self._last_t = -np.inf
        self.reset_after_s = 3.0
        self.dt = dt

    def predict(self) -> None:
        if self.initialised:
            self.ukf.predict()
            self._clamp()

    def update(self, z: np.ndarray, R: np.ndarray, t: float) -> None:
        if self.initialised and t - self._last_t > self.reset_after_s:
            self.initialised = False  # the track went cold: start again from fresh measurements
            self._first = None
            self.n_updates = 0
        self._last_t = t
        if not self.initialised:
            if self._first is None or t - self._first[2] > 1.0:
                self._first = np.array([z[0], z[1], t])  # (re)start the two-point initialisation
                return
            dtm = t - self._first[2]
            if dtm < 0.3:
                return
            vel = (z - self._first[:2]) / dtm
            self.ukf.x = np.array([z[0], z[1], np.arctan2(vel[1], vel[0]), min(np.linalg.norm(vel), V_MAX), 0.0])
            self.ukf.P = np.diag([0.5, 0.5, 0.5, 1.0, 0.003])
            self.initialised = True
            return
        self.ukf.update(z, R=R)
        self.n_updates += 1
        self._clamp()

    def _clamp(self) -> None:
        x = self.ukf.x
        if x[3] < 0:  # driving backwards along phi is driving forwards along phi + pi
            x[2] += np.pi
            x[3] = -x[3]
            x[4] = -x[4]
        x[3] = min(x[3], V_MAX)
        x[4] = np.clip(x[4], -K_MAX, K_MAX)

    @property
    def position(self) -> np.ndarray:
        return self.ukf.x[:2].copy()

    @property
    def position_var(self) -> float:
        return float(np.trace(self.ukf.P[:2, :2]))
