"""Car state predictor: the estimator's model run forward over the tracker's horizon."""

from __future__ import annotations

import numpy as np

from .estimator import car_model

__all__ = ["predict_track", "predict_on_map"]


def predict_track(state: np.ndarray, horizon: int, dt: float) -> np.ndarray:
    """Positions (horizon, 2) at dt, 2 dt, ... from the current car state."""
    x = np.asarray(state, dtype=np.float64).copy()
    out = np.empty((horizon, 2))
    for k in range(horizon):
        x = car_model(x, dt)
        out[k] = x[:2]
    return out


def predict_on_map(state: np.ndarray, horizon: int, dt: float, track, *, max_offset_m: float = 2.0) -> np.ndarray:
    """Prediction biased by the known track (the paper's arena map): the car keeps its estimated speed
    along the track centre line from its nearest point, in the direction its heading points.
    Falls back to the model when the estimate is farther than ``max_offset_m`` from the track."""
    x = np.asarray(state, dtype=np.float64)
    d = np.linalg.norm(track.points - x[:2], axis=1)
    k = int(np.argmin(d))
    if d[k] > max_offset_m:
        return predict_track(state, horizon, dt)
    s0 = track.s[k]
    h = track.heading(s0)
    direction = 1.0 if np.cos(x[2] - h) >= 0 else -1.0
    offset = x[:2] - track.point(s0)  # keep the car's lateral offset from the centre line
    steps = np.arange(1, horizon + 1) * dt * x[3] * direction
    return np.array([track.point(s0 + ds) for ds in steps]) + offset
