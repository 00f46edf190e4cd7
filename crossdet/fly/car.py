"""The car: drives the figure-8 from a random start and direction at the MBZIRC speed profile."""

from __future__ import annotations

import numpy as np

from .track import Figure8

__all__ = ["Car", "speed_profile"]


def speed_profile(t: float) -> float:
    """15 km/h, 10 km/h after 6 min, 5 km/h after 12 min (m/s)."""
    kmh = 15.0 if t < 360 else 10.0 if t < 720 else 5.0
    return kmh / 3.6


class Car:
    """A car on the track: random start and direction, speed from :func:`speed_profile`."""

    def __init__(self, track: Figure8, rng: np.random.Generator) -> None:
        self.track = track
        self.s = float(rng.uniform(0, track.length))
        self.direction = 1.0 if rng.random() < 0.5 else -1.0
        self.t = 0.0

    def step(self, dt: float) -> None:
        self.s += self.direction * speed_profile(self.t) * dt
        self.t += dt

    @property
    def position(self) -> np.ndarray:
        return self.track.point(self.s)

    @property
    def heading(self) -> float:
        h = self.track.heading(self.s)
        return h if self.direction > 0 else h + np.pi

    @property
    def velocity(self) -> np.ndarray:
        v = speed_profile(self.t)
        return v * np.array([np.cos(self.heading), np.sin(self.heading)])
