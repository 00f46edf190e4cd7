"""Closed-loop landing on the moving car in simulation (paper sec. V): one module per stage.

track -> car -> (render | truth) sensing -> Detector -> locate -> UKF estimator -> predictor
-> MPC tracker -> drone dynamics, driven by the mission state machine. Needs the ``fly``
extra (filterpy, osqp); the rendered mode also needs ``render``.
"""

from .loop import FlyConfig, FlyResult, fly

__all__ = ["FlyConfig", "FlyResult", "fly"]
