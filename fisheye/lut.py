"""The paper's lookup-table undistorter (Baca et al. 2017, sec. III.B, eqs. 4-7)."""

from __future__ import annotations

import numpy as np

from ._base import CameraModel
from ._kernels import forward_map_kb, lut_undistort
from ._validate import as_matrix3, as_points, restore_shape
from .kannala_brandt import KannalaBrandt
from .pinhole import Pinhole

__all__ = ["LutUndistorter", "init_undistort_map", "DEFAULT_LUT_THETA_DEG"]

#: Largest off-axis angle the table covers by default (tan() explodes at 90 deg).
DEFAULT_LUT_THETA_DEG = 89.5


class LutUndistorter:
    """Undistort pixels with a table of ``scale = tan(theta) / theta_d`` over ``theta_d^2``.

    A point costs: two subtractions and multiplications to normalise, the squared
    radius, one table read with linear interpolation and two multiplications --
    no iteration, no square root, no trigonometry (compiled ahead of time, Cython).

    Parameters
    ----------
    camera : CameraModel
        Any of the models; a :class:`Pinhole` or :class:`Unified` must have no
        tangential distortion (``p1 = p2 = 0``), since the table is radial.
    bins : int, optional
        Number of table intervals over the squared distorted radius (default 1000,
        as in the paper).
    theta_max_deg : float, optional
        Largest off-axis angle covered; pixels beyond give NaN. Default 89.5 deg
        or the camera's own :attr:`theta_max`, whichever is smaller.

    Notes
    -----
    Accuracy (measured by the test suite, default camera, 1000 bins): pushing the
    result back through the exact forward model reproduces every pixel with
    off-axis angle < 88 deg to better than 0.02 px (typically ~1e-4 px; the
    error grows as ``tan`` steepens towards 90 deg). Linear interpolation error
    falls with ``bins**-2``.

    Examples
    --------
    >>> from fisheye import default_camera
    >>> lut = LutUndistorter(default_camera())
    >>> lut([[376.0, 240.0]]).tolist()
    [[0.0, 0.0]]
    """

    def __init__(self, camera: CameraModel, *, bins: int = 1000, theta_max_deg: float | None = None) -> None:
        if not isinstance(camera, CameraModel):
            raise TypeError(f"camera must be a fisheye camera model, got {type(camera).__name__}")
        if getattr(camera, "has_tangential", False):
            raise ValueError(f"LutUndistorter needs a radially symmetric model: this {type(camera).__name__} has "
                             "tangential terms p1/p2 != 0; use camera.undistort_points instead")
        if int(bins) != bins or bins < 2:
            raise ValueError(f"bins must be an integer >= 2, got {bins!r}")
        lim = DEFAULT_LUT_THETA_DEG if theta_max_deg is None else float(theta_max_deg)
        if not 0 < lim < 90:
            raise ValueError(f"theta_max_deg must be in (0, 90), got {lim}")
        self.camera = camera
        self.bins = int(bins)
        self.theta_max = min(np.radians(lim), camera.theta_max * (1 - 1e-9))
        # the table spans the smaller of the angular limit and the image's own corners
        corners = np.array([[-0.5, -0.5], [camera.width - 0.5, -0.5], [-0.5, camera.height - 0.5],
                            [camera.width - 0.5, camera.height - 0.5]])
        cx_, cy_ = camera._normalize(corners)
        rho2_img = float(np.max(cx_ * cx_ + cy_ * cy_)) * (1 + 1e-6)
        self.rho2_max = min(float(camera._distort_radius(np.array(self.theta_max)) ** 2), rho2_img)
        self.table = self.build_table(camera, self.bins, self.rho2_max)
        self.table.setflags(write=False)
        K = camera.K
        self._args = (self.bins / self.rho2_max, 1.0 / K[0, 0], 1.0 / K[1, 1], K[0, 2], K[1, 2], K[0, 1])

    @staticmethod
    def build_table(camera: CameraModel, bins: int, rho2_max: float) -> np.ndarray:
        """``scale_k = tan(theta_k) / rho_k`` at ``rho_k^2 = k * rho2_max / bins``, k = 0..bins.

        ``theta_k`` solves the model's exact inverse; ``scale_0`` is the limit
        ``1 / (d theta_d / d theta)(0)`` (1 for Kannala-Brandt and pinhole, ``1 + xi`` for
        the unified and double-sphere models).
        """
        rho2 = np.linspace(0.0, rho2_max, bins + 1)
        rho = np.sqrt(rho2)
        if isinstance(camera, KannalaBrandt):
            theta = camera._solve_theta(rho)
            with np.errstate(invalid="ignore", divide="ignore"):
                scale = np.tan(theta) / rho
        elif isinstance(camera, Pinhole):
            xs, _, _ = camera._undistort_normalized(rho, np.zeros_like(rho))
            with np.errstate(invalid="ignore", divide="ignore"):
                scale = xs / rho
        else:  # any other radial model: the angle of the ray through (rho, 0)
            K = camera.K
            rays = camera.unproject(np.column_stack([K[0, 0] * rho + K[0, 2], np.full_like(rho, K[1, 2])]))
            theta = np.arctan2(np.hypot(rays[:, 0], rays[:, 1]), rays[:, 2])
            with np.errstate(invalid="ignore", divide="ignore"):
                scale = np.tan(theta) / rho
        if isinstance(camera, (KannalaBrandt, Pinhole)):
            scale[0] = 1.0
        else:  # 1 / (d theta_d / d theta)(0)
            scale[0] = 1e-7 / float(camera._distort_radius(np.array(1e-7)))
        if not np.all(np.isfinite(scale)):
            raise ValueError("the camera's inverse did not converge over the table's range")
        return scale

    @property
    def kernel_args(self) -> tuple:
        """``(table, inv_step, fx_inv, fy_inv, cx, cy, skew)``: the arguments after ``(u, v)`` of the compiled
        ``fisheye.kernels.lut_point``, for callers that undistort inside their own compiled loops."""
        return (self.table, *self._args)

    def __call__(self, pixels) -> np.ndarray:
        """Pixels (N, 2) or (N, 1, 2) -> normalised coordinates (N, 2); NaN outside the table."""
        pts, lead = as_points(pixels, 2, name="pixels")
        out = np.empty_like(pts)
        lut_undistort(pts, out, self.table, *self._args)
        return restore_shape(out, lead)

    def __repr__(self) -> str:
        return f"LutUndistorter({self.camera!r}, bins={self.bins}, theta_max_deg={np.degrees(self.theta_max):.2f})"


def init_undistort_map(camera: CameraModel, new_K, size) -> tuple[np.ndarray, np.ndarray]:
    """Maps for ``cv2.remap`` from ``camera``'s image to a distortion-free pinhole view.

    Parameters
    ----------
    camera : KannalaBrandt or Pinhole
        The distorted source camera.
    new_K : array_like, shape (3, 3)
        Intrinsics of the undistorted output view.
    size : (int, int)
        Output (width, height).

    Returns
    -------
    map_x, map_y : ndarray of float32, shape (height, width)
        Source pixel for every output pixel; -1 where the output ray falls
        outside the camera's valid range (``cv2.remap`` then uses the border).

    Notes
    -----
    ``remap`` needs the forward direction (undistorted -> distorted), which is
    the closed-form polynomial: it is evaluated per pixel in compiled code, with
    the same validity limit as the lookup table. Equivalent to
    ``cv2.fisheye.initUndistortRectifyMap(K, D, I, new_K, size, CV_32FC1)``.
    """
    nK = as_matrix3(new_K, name="new_K")
    w, h = (int(v) for v in size)
    if w <= 0 or h <= 0:
        raise ValueError(f"size must be positive (width, height), got {size!r}")
    kinv = np.linalg.inv(nK)
    if isinstance(camera, KannalaBrandt):
        mx = np.empty((h, w), np.float32)
        my = np.empty((h, w), np.float32)
        forward_map_kb(mx, my, kinv, camera.K, camera.D, camera.theta_max)
        return mx, my
    if not isinstance(camera, CameraModel):
        raise TypeError(f"camera must be a fisheye camera model, got {type(camera).__name__}")
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    rays = np.stack([u.ravel(), v.ravel(), np.ones(u.size)], axis=1) @ kinv.T
    px = camera.project(rays)
    px[~np.isfinite(px).all(axis=1)] = -1.0
    return (px[:, 0].reshape(h, w).astype(np.float32), px[:, 1].reshape(h, w).astype(np.float32))
