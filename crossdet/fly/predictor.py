"""Car state predictor: the estimator's model run forward over the tracker's horizon."""

from __future__ import annotations

import numpy as np

from .estimator import car_model

__all__ = ["predict_track"]


def predict_track(state: np.ndarray, horizon: int, dt: float) -> np.ndarray:
    """Positions (horizon, 2) at dt, 2 dt, ... from the current car state."""
    x = np.asarray(state, dtype=np.float64).copy()
    out = np.empty((horizon, 2))
    for k in range(horizon):
        x = car_model(x, dt)
        out[k] = x[:2]
    return out
