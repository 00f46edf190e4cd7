"""Kannala-Brandt (OpenCV ``cv2.fisheye``, "equidistant") camera model.

``theta_d = theta * (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)``, where
``theta`` is the ray's angle to the optical axis and ``theta_d`` the distorted
normalised radius. Unlike ``cv2.fisheye`` the angle is computed with ``atan2``,
so rays beyond 90 deg (``z < 0``) project correctly up to :attr:`theta_max`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ._base import CameraModel
from ._kernels import kb_unproject
from ._validate import as_points, restore_shape

__all__ = ["KannalaBrandt"]

_NEWTON_ITERS = 30
_NEWTON_TOL = 1e-13


@dataclass(frozen=True, eq=False, repr=False)
class KannalaBrandt(CameraModel):
    """Kannala-Brandt fisheye camera.

    Parameters
    ----------
    K : array_like, shape (3, 3)
        Intrinsic matrix; ``K[0, 1]`` is OpenCV's ``alpha * fx`` skew.
    D : array_like, shape (4,)
        ``k1, k2, k3, k4``.
    size : (int, int)
        Image (width, height) in pixels.

    Examples
    --------
    >>> import numpy as np
    >>> cam = KannalaBrandt(np.array([[180., 0, 376], [0, 180, 240], [0, 0, 1]]),
    ...                     [-0.0448, 0.0686053, -0.072277, 0.027011955], (752, 480))
    >>> px = cam.project([[0.0, 0.0, 1.0]])
    >>> px.tolist()
    [[376.0, 240.0]]
    >>> round(cam.fov_deg)
    184
    """

    model: str = field(init=False, default="kannala_brandt")

    def _validate_model(self) -> None:
        if self.D.shape != (4,):
            raise ValueError(f"D must hold 4 coefficients k1..k4 for KannalaBrandt, got {self.D.size}")

    # --- polynomial --------------------------------------------------------------------
    def _distort_radius(self, theta: np.ndarray) -> np.ndarray:
        k1, k2, k3, k4 = self.D
        t2 = theta * theta
        return theta * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))

    def _distort_radius_deriv(self, theta: np.ndarray) -> np.ndarray:
        k1, k2, k3, k4 = self.D
        t2 = theta * theta
        return 1 + t2 * (3 * k1 + t2 * (5 * k2 + t2 * (7 * k3 + t2 * 9 * k4)))

    @cached_property
    def theta_max(self) -> float:
        """Largest angle (rad, <= pi) up to which ``theta_d(theta)`` increases monotonically."""
        k1, k2, k3, k4 = self.D
        # derivative in s = theta^2: 1 + 3k1 s + 5k2 s^2 + 7k3 s^3 + 9k4 s^4
        roots = np.roots([9 * k4, 7 * k3, 5 * k2, 3 * k1, 1.0])
        real = roots[np.abs(roots.imag) < 1e-12].real
        real = real[real > 0]
        limit = float(np.sqrt(real.min())) if real.size else np.pi
        return min(limit, np.pi)

    @cached_property
    def rho_max(self) -> float:
        """Distorted normalised radius at :attr:`theta_max`."""
        return float(self._distort_radius(np.array(self.theta_max)))

    # --- forward -----------------------------------------------------------------------
    def project(self, points) -> np.ndarray:
        """Camera-frame points (N, 3) -> pixels (N, 2).

        Valid for every direction with angle to the optical axis up to
        :attr:`theta_max`, including ``z <= 0``; NaN beyond it.
        """
        pts, lead = as_points(points, 3)
        X, Y, Z = pts.T
        r = np.hypot(X, Y)
        theta = np.arctan2(r, Z)
        rho = self._distort_radius(theta)
        with np.errstate(invalid="ignore", divide="ignore"):
            s = np.where(r > 0, rho / np.where(r > 0, r, 1.0), 0.0)
        x, y = X * s, Y * s
        out = self._to_pixels(x, y)
        bad = (theta > self.theta_max) | ~np.isfinite(theta) | ((r == 0) & (Z <= 0))
        out[bad] = np.nan
        return restore_shape(out, lead)

    # --- inverse -----------------------------------------------------------------------
    def _solve_theta(self, rho: np.ndarray) -> np.ndarray:
        """Newton inverse of ``theta_d(theta) = rho``; NaN where not converged or out of range."""
        theta = np.minimum(rho, self.theta_max)
        done = np.zeros(rho.shape, dtype=bool)
        for _ in range(_NEWTON_ITERS):
            f = self._distort_radius(theta) - rho
            df = self._distort_radius_deriv(theta)
            with np.errstate(divide="ignore", invalid="ignore"):
                step = f / df
            theta = np.where(done, theta, np.clip(theta - step, 0.0, self.theta_max))
            done |= np.abs(step) < _NEWTON_TOL
            if done.all():
                break
        resid = np.abs(self._distort_radius(theta) - rho)
        ok = done & (resid < 1e-9) & (rho <= self.rho_max * (1 + 1e-12))
        return np.where(ok, theta, np.nan)

    def unproject(self, pixels) -> np.ndarray:
        """Pixels (N, 2) -> unit rays (N, 3) in the camera frame; NaN rows where invalid.

        Per point in compiled code; the same Newton iteration as :meth:`_solve_theta`.
        """
        pts, lead = as_points(pixels, 2, name="pixels")
        rays = np.empty((len(pts), 3))
        kb_unproject(pts, rays, self.K, np.asarray(self.D, dtype=np.float64), float(self.theta_max), float(self.rho_max),
                     _NEWTON_ITERS, _NEWTON_TOL)
        return restore_shape(rays, lead)
