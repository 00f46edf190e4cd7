"""Per-point camera functions, compiled, for callers outside the camera classes.

``kb_project(X, Y, Z, K, D, theta_max) -> (u, v, ok)`` projects one camera-frame point
through the Kannala-Brandt model (atan2, valid up to ``theta_max``);
``lut_point(u, v, *LutUndistorter.kernel_args) -> (x, y, ok)`` undistorts one pixel through a
lookup table (normalised coordinates, ``ok`` False outside the table). Compiled (Cython) loops
``cimport fisheye._kernels`` and call ``kb_project_c`` and ``lut_point_c`` instead.
"""

from ._kernels import kb_project, lut_point

__all__ = ["kb_project", "lut_point"]
