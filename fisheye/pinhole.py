"""Pinhole camera with the plumb_bob / radtan distortion (k1, k2, p1, p2[, k3])."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from . import _radtan
from ._base import CameraModel
from ._validate import as_points, restore_shape

__all__ = ["Pinhole"]

@dataclass(frozen=True, eq=False, repr=False, init=False)
class Pinhole(CameraModel):
    """Perspective camera, OpenCV ``cv2.projectPoints`` distortion model.

    Parameters
    ----------
    K : array_like, shape (3, 3)
        Intrinsic matrix.
    dist : array_like, shape (4,) or (5,), optional
        ``k1, k2, p1, p2[, k3]``; None means no distortion.
    size : (int, int)
        Image (width, height) in pixels.

    Examples
    --------
    >>> import numpy as np
    >>> cam = Pinhole(np.array([[500., 0, 320], [0, 500, 240], [0, 0, 1]]), None, (640, 480))
    >>> cam.project([[0.1, 0.0, 1.0]]).round(6).tolist()
    [[370.0, 240.0]]
    """

    model: str = field(init=False, default="pinhole")

    def __init__(self, K, dist=None, size=None) -> None:
        if size is None:
            raise ValueError("size=(width, height) is required for Pinhole")
        d = np.zeros(5) if dist is None else np.asarray(dist, dtype=np.float64).ravel()
        if d.size == 4:
            d = np.append(d, 0.0)
        if d.size != 5:
            raise ValueError(f"dist must hold 4 or 5 coefficients (k1, k2, p1, p2[, k3]), got {d.size}")
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "D", d)
        object.__setattr__(self, "size", size)
        self.__post_init__()

    @property
    def dist(self) -> np.ndarray:
        """``k1, k2, p1, p2, k3``."""
        return self.D

    @property
    def has_tangential(self) -> bool:
        return bool(self.D[2] != 0 or self.D[3] != 0)

    def _radial(self, r2: np.ndarray) -> np.ndarray:
        k1, k2, _, _, k3 = self.D
        return 1 + r2 * (k1 + r2 * (k2 + r2 * k3))

    def _distort_radius(self, theta: np.ndarray) -> np.ndarray:
        r = np.tan(theta)
        return r * self._radial(r * r)

    @cached_property
    def r_max(self) -> float:
        """Largest undistorted radius up to which the radial distortion is monotonic."""
        k1, k2, _, _, k3 = self.D
        # d/dr [r (1 + k1 r^2 + k2 r^4 + k3 r^6)] in s = r^2: 1 + 3k1 s + 5k2 s^2 + 7k3 s^3
        roots = np.roots([7 * k3, 5 * k2, 3 * k1, 1.0]) if (k1 or k2 or k3) else np.array([])
        real = roots[np.abs(roots.imag) < 1e-12].real if roots.size else roots
        real = real[real > 0] if real.size else real
        return float(np.sqrt(real.min())) if real.size else np.inf

    @cached_property
    def theta_max(self) -> float:
        """Largest off-axis angle (rad, < pi/2) the model maps one-to-one."""
        return float(min(np.arctan(self.r_max), np.pi / 2 - 1e-9))

    def _distort_normalized(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k1, k2, p1, p2, k3 = self.D
        return _radtan.distort(x, y, k1, k2, p1, p2, k3)

    def project(self, points) -> np.ndarray:
        """Camera-frame points (N, 3) -> pixels (N, 2); NaN for ``z <= 0`` or beyond :attr:`theta_max`."""
        pts, lead = as_points(points, 3)
        X, Y, Z = pts.T
        with np.errstate(invalid="ignore", divide="ignore"):
            x, y = X / Z, Y / Z
        xd, yd = self._distort_normalized(x, y)
        out = self._to_pixels(xd, yd)
        bad = (Z <= 0) | (x * x + y * y > self.r_max**2) | ~np.isfinite(out).all(axis=1)
        out[bad] = np.nan
        return restore_shape(out, lead)

    def _undistort_normalized(self, xd: np.ndarray, yd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Newton inverse of the distortion with a 2x2 Jacobian; returns x, y, valid."""
        k1, k2, p1, p2, k3 = self.D
        return _radtan.undistort(xd, yd, k1, k2, p1, p2, k3, r_max=self.r_max)

    def unproject(self, pixels) -> np.ndarray:
        """Pixels (N, 2) -> unit rays (N, 3); NaN rows where the inverse fails or is ambiguous."""
        pts, lead = as_points(pixels, 2, name="pixels")
        xd, yd = self._normalize(pts)
        x, y, ok = self._undistort_normalized(xd, yd)
        rays = np.column_stack([x, y, np.ones_like(x)])
        rays /= np.linalg.norm(rays, axis=1, keepdims=True)
        rays[~ok] = np.nan
        return restore_shape(rays, lead)
