"""Per-point camera functions and image sampling, compiled, for callers outside the camera classes.

``kb_project(X, Y, Z, K, D, theta_max) -> (u, v, ok)`` projects one camera-frame point
through the Kannala-Brandt model (atan2, valid up to ``theta_max``);
``lut_point(u, v, *LutUndistorter.kernel_args) -> (x, y, ok)`` undistorts one pixel through a
lookup table (normalised coordinates, ``ok`` False outside the table). Compiled (Cython) loops
``cimport fisheye._kernels`` and call ``kb_project_c`` and ``lut_point_c`` instead.

``remap_linear(img, map_x, map_y, out, replicate)`` samples a ``uint8`` image bilinearly into a preallocated
``out`` (float32 maps, C-contiguous); ``warp_linear(img, M, out, valid) -> count`` samples it at ``M @ (j, i, 1)``
and marks the points that fall on the image. Both use OpenCV 5's arithmetic, whatever OpenCV is installed
(``fisheye.remap_linear`` is the checked, allocating form).
"""

from ._kernels import kb_project, lut_point, remap_linear, warp_linear

__all__ = ["kb_project", "lut_point", "remap_linear", "warp_linear"]
