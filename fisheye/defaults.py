"""The project's default camera (PATTERN.md: mvBlueFOX-MLC200w + Sunex DSL215)."""

from __future__ import annotations

import numpy as np

from .kannala_brandt import KannalaBrandt

__all__ = ["default_camera", "DEFAULT_D", "DEFAULT_SIZE"]

#: Kannala-Brandt k1..k4 hard-coded in the CTU detector.
DEFAULT_D = (-0.0448, 0.0686053, -0.072277, 0.027011955)
DEFAULT_SIZE = (752, 480)


def default_camera() -> KannalaBrandt:
    """752 x 480, fx = fy = 180, cx = 376, cy = 240, k1..k4 of the CTU detector (~185 deg FOV).

    Examples
    --------
    >>> cam = default_camera()
    >>> cam.size
    (752, 480)
    """
    K = np.array([[180.0, 0.0, 376.0], [0.0, 180.0, 240.0], [0.0, 0.0, 1.0]])
    return KannalaBrandt(K, DEFAULT_D, DEFAULT_SIZE)
