"""Compiled (numba) per-point camera functions for other packages' compiled loops.

``kb_project(X, Y, Z, K, D, theta_max) -> (u, v, ok)`` projects one camera-frame point
through the Kannala-Brandt model (atan2, valid up to ``theta_max``); call it from
``@numba.njit`` code.
"""

from ._kernels import kb_project

__all__ = ["kb_project"]
