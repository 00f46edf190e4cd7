"""Double Sphere camera model (Usenko, Demmel and Cremers, 3DV 2018; Kalibr's ``ds``).

A ray is projected through two unit spheres ``xi`` apart and then onto a plane blended by
``alpha``; projection and unprojection are both closed forms.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ._base import CameraModel
from ._validate import as_points, restore_shape

__all__ = ["DoubleSphere"]


@dataclass(frozen=True, eq=False, repr=False, init=False)
class DoubleSphere(CameraModel):
    """Double Sphere camera.

    Parameters
    ----------
    K : array_like, shape (3, 3)
        Intrinsic matrix.
    xi : float
        Distance between the two spheres' centres, in [-1, 1].
    alpha : float
        Blend between the plane and the second sphere, in [0, 1).
    size : (int, int)
        Image (width, height) in pixels.

    Notes
    -----
    ``D`` holds ``(xi, alpha)``, the layout of the project's camera files.

    Examples
    --------
    >>> import numpy as np
    >>> cam = DoubleSphere(np.array([[250., 0, 376], [0, 250, 240], [0, 0, 1]]), -0.2, 0.6, (752, 480))
    >>> cam.project([[0.0, 0.0, 1.0]]).tolist()
    [[376.0, 240.0]]
    >>> ray = np.array([0.9, 0.1, -0.1]) / np.linalg.norm([0.9, 0.1, -0.1])  # 96 deg off the axis
    >>> bool(np.allclose(cam.unproject(cam.project(ray[None])), ray))
    True
    """

    model: str = field(init=False, default="double_sphere")

    def __init__(self, K, xi: float, alpha: float, size=None) -> None:
        if size is None:
            raise ValueError("size=(width, height) is required for DoubleSphere")
        vals = []
        for name, v, lo, hi in (("xi", xi, -1.0, 1.0), ("alpha", alpha, 0.0, 1.0)):
            try:
                f = float(v)
            except (TypeError, ValueError):
                raise TypeError(f"{name} must be a real number, got {type(v).__name__}") from None
            if not (np.isfinite(f) and lo <= f <= hi) or (name == "alpha" and f >= 1.0):
                raise ValueError(f"{name} must be in [{lo:g}, {hi:g}{')' if name == 'alpha' else ']'}, got {v!r}")
            vals.append(f)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "D", np.array(vals))
        object.__setattr__(self, "size", size)
        self.__post_init__()

    @property
    def xi(self) -> float:
        return float(self.D[0])

    @property
    def alpha(self) -> float:
        return float(self.D[1])

    has_tangential = False

    @cached_property
    def theta_max(self) -> float:
        """Largest off-axis angle (rad) with a projection: ``z > -w2 |X|`` (Usenko et al., eq. 43)."""
        xi, a = self.xi, self.alpha
        w1 = a / (1 - a) if a <= 0.5 else (1 - a) / a
        w2 = (w1 + xi) / np.sqrt(2 * w1 * xi + xi * xi + 1)
        return float(np.arccos(np.clip(-w2, -1.0, 1.0)) * (1 - 1e-9))

    def _distort_radius(self, theta: np.ndarray) -> np.ndarray:
        theta = np.asarray(theta, dtype=np.float64)
        x, z = np.sin(theta), np.cos(theta)
        xi, a = self.xi, self.alpha
        d2 = np.sqrt(x * x + (xi + z) ** 2)
        return x / (a * d2 + (1 - a) * (xi + z))

    def project(self, points) -> np.ndarray:
        """Camera-frame points (N, 3) -> pixels (N, 2); NaN beyond :attr:`theta_max`."""
        pts, lead = as_points(points, 3)
        X, Y, Z = pts.T
        xi, a = self.xi, self.alpha
        d1 = np.sqrt(X * X + Y * Y + Z * Z)
        zz = xi * d1 + Z
        d2 = np.sqrt(X * X + Y * Y + zz * zz)
        den = a * d2 + (1 - a) * zz
        with np.errstate(invalid="ignore", divide="ignore"):
            out = self._to_pixels(X / den, Y / den)
            theta = np.arctan2(np.hypot(X, Y), Z)
        bad = ~(theta <= self.theta_max) | (d1 == 0) | ~np.isfinite(out).all(axis=1)
        out[bad] = np.nan
        return restore_shape(out, lead)

    def unproject(self, pixels) -> np.ndarray:
        """Pixels (N, 2) -> unit rays (N, 3); NaN rows outside the model's image (Usenko et al., eqs. 47-50)."""
        pts, lead = as_points(pixels, 2, name="pixels")
        mx, my = self._normalize(pts)
        xi, a = self.xi, self.alpha
        r2 = mx * mx + my * my
        ok = np.full(r2.shape, True) if a <= 0.5 else r2 <= 1.0 / (2 * a - 1)
        with np.errstate(invalid="ignore", divide="ignore"):
            mz = (1 - a * a * r2) / (a * np.sqrt(1 - (2 * a - 1) * r2) + 1 - a)
            f = (mz * xi + np.sqrt(mz * mz + (1 - xi * xi) * r2)) / (mz * mz + r2)
        rays = np.column_stack([f * mx, f * my, f * mz - xi])
        with np.errstate(invalid="ignore"):
            rays /= np.linalg.norm(rays, axis=1, keepdims=True)
            theta = np.arctan2(np.hypot(rays[:, 0], rays[:, 1]), rays[:, 2])
        ok &= np.isfinite(rays).all(axis=1) & (theta <= self.theta_max)
        rays[~ok] = np.nan
        return restore_shape(rays, lead)
