"""Decoupled third-order translational dynamics (position, velocity, acceleration; jerk input) with limits."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["DroneLimits", "Drone"]

G = 9.81


@dataclass(frozen=True)
class DroneLimits:
    v_h: float = 8.0   #: horizontal speed, m/s
    v_z: float = 2.5   #: vertical speed, m/s
    a_h: float = 4.0   #: horizontal acceleration, m/s^2
    a_z: float = 2.5
    j: float = 20.0    #: jerk, m/s^3


class Drone:
    """Point-mass multirotor: jerk input, acceleration and velocity clipped to :class:`DroneLimits`."""

    def __init__(self, position, limits: DroneLimits = DroneLimits()) -> None:
        self.p = np.asarray(position, dtype=np.float64).copy()
        self.v = np.zeros(3)
        self.a = np.zeros(3)
        self.lim = limits

    def step(self, jerk: np.ndarray, dt: float) -> None:
        j = np.clip(jerk, -self.lim.j, self.lim.j)
        self.a = self.a + j * dt
        ah = np.linalg.norm(self.a[:2])
        if ah > self.lim.a_h:
            self.a[:2] *= self.lim.a_h / ah
        self.a[2] = np.clip(self.a[2], -self.lim.a_z, self.lim.a_z)
        self.v = self.v + self.a * dt
        vh = np.linalg.norm(self.v[:2])
        if vh > self.lim.v_h:
            self.v[:2] *= self.lim.v_h / vh
        self.v[2] = np.clip(self.v[2], -self.lim.v_z, self.lim.v_z)
        self.p = self.p + self.v * dt

    @property
    def attitude_deg(self) -> tuple[float, float]:
        """(roll, pitch) a multirotor needs for its horizontal acceleration (yaw fixed at 0, body x east)."""
        pitch = np.degrees(np.arctan2(self.a[0], G + self.a[2]))
        roll = -np.degrees(np.arctan2(self.a[1], G + self.a[2]))
        return float(roll), float(pitch)
