"""Unified camera model (Mei; Kalibr's ``omni``) with radial-tangential distortion.

A ray ``X`` is put on the unit sphere, seen from a point ``xi`` above the sphere's centre,
``m = (Xs / (Zs + xi), Ys / (Zs + xi))``; ``m`` is distorted by ``k1, k2, p1, p2`` (as OpenCV's
``cv2.omnidir`` and Kalibr do) and mapped through ``K``. Mei and Rives, "Single view point
omnidirectional camera calibration from planar grids", ICRA 2007.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from . import _radtan
from ._base import CameraModel
from ._validate import as_points, restore_shape

__all__ = ["Unified"]

@dataclass(frozen=True, eq=False, repr=False, init=False)
class Unified(CameraModel):
    """Unified (Mei) camera: ``xi`` and radial-tangential distortion.

    Parameters
    ----------
    K : array_like, shape (3, 3)
        Intrinsic matrix (``gamma1, gamma2, u0, v0`` in Mei's notation).
    xi : float
        Mirror parameter, ``xi >= 0`` (``xi = 0`` is a pinhole camera).
    dist : array_like, shape (4,), optional
        ``k1, k2, p1, p2``; None means no distortion.
    size : (int, int)
        Image (width, height) in pixels.

    Notes
    -----
    ``D`` holds ``(xi, k1, k2, p1, p2)``, the layout of the project's camera files.

    Examples
    --------
    >>> import numpy as np
    >>> cam = Unified(np.array([[400., 0, 376], [0, 400, 240], [0, 0, 1]]), 1.2, None, (752, 480))
    >>> cam.project([[0.0, 0.0, 1.0]]).tolist()
    [[376.0, 240.0]]
    >>> ray = np.array([0.3, -0.2, 0.5]) / np.linalg.norm([0.3, -0.2, 0.5])
    >>> bool(np.allclose(cam.unproject(cam.project(ray[None])), ray))
    True
    """

    model: str = field(init=False, default="unified")

    def __init__(self, K, xi: float, dist=None, size=None) -> None:
        if size is None:
            raise ValueError("size=(width, height) is required for Unified")
        try:
            x = float(xi)
        except (TypeError, ValueError):
            raise TypeError(f"xi must be a real number, got {type(xi).__name__}") from None
        if not np.isfinite(x) or x < 0 or x > 100:
            raise ValueError(f"xi must be in [0, 100], got {xi!r}")
        d = np.zeros(4) if dist is None else np.asarray(dist, dtype=np.float64).ravel()
        if d.size != 4:
            raise ValueError(f"dist must hold 4 coefficients (k1, k2, p1, p2), got {d.size}")
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "D", np.concatenate([[x], d]))
        object.__setattr__(self, "size", size)
        self.__post_init__()

    @property
    def xi(self) -> float:
        return float(self.D[0])

    @property
    def dist(self) -> np.ndarray:
        """``k1, k2, p1, p2``."""
        return self.D[1:]

    @property
    def has_tangential(self) -> bool:
        return bool(self.D[3] != 0 or self.D[4] != 0)

    @cached_property
    def theta_max(self) -> float:
        """Largest off-axis angle (rad) the model maps one-to-one: the sphere's horizon seen from ``xi``
        (``Zs > -min(xi, 1/xi)``), and the radial distortion's monotonic range."""
        xi = self.xi
        lim = np.arccos(-min(xi, 1.0 / xi)) if xi > 0 else np.pi / 2
        m_max = self._m_max
        if np.isfinite(m_max):
            # m = sin t / (cos t + xi) grows with t up to the horizon: solve m(t) = m_max
            t = np.linspace(0.0, lim, 20001)[1:-1]
            m = np.sin(t) / (np.cos(t) + xi)
            over = np.nonzero(m > m_max)[0]
            if over.size:
                lim = float(t[over[0]])
        return float(min(lim, np.pi) * (1 - 1e-9))

    @cached_property
    def _m_max(self) -> float:
        """Largest undistorted radius ``|m|`` up to which the radial distortion increases."""
        k1, k2 = self.D[1], self.D[2]
        roots = np.roots([5 * k2, 3 * k1, 1.0]) if (k1 or k2) else np.array([])
        real = roots[np.abs(roots.imag) < 1e-12].real if roots.size else roots
        real = real[real > 0] if real.size else real
        return float(np.sqrt(real.min())) if real.size else np.inf

    def _distort_normalized(self, x, y):
        return _radtan.distort(x, y, *self.D[1:])

    def _distort_radius(self, theta: np.ndarray) -> np.ndarray:
        theta = np.asarray(theta, dtype=np.float64)
        m = np.sin(theta) / (np.cos(theta) + self.xi)
        return m * (1 + m * m * (self.D[1] + m * m * self.D[2]))

    def project(self, points) -> np.ndarray:
        """Camera-frame points (N, 3) -> pixels (N, 2); NaN beyond :attr:`theta_max`."""
        pts, lead = as_points(points, 3)
        n = np.linalg.norm(pts, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            s = pts / n[:, None]
            den = s[:, 2] + self.xi
            x, y = s[:, 0] / den, s[:, 1] / den
            theta = np.arctan2(np.hypot(pts[:, 0], pts[:, 1]), pts[:, 2])
        xd, yd = self._distort_normalized(x, y)
        out = self._to_pixels(xd, yd)
        bad = ~(theta <= self.theta_max) | (n == 0) | ~np.isfinite(out).all(axis=1)
        out[bad] = np.nan
        return restore_shape(out, lead)

    def _undistort_normalized(self, xd, yd):
        """Newton inverse of the radial-tangential distortion; returns m_x, m_y, valid."""
        return _radtan.undistort(xd, yd, *self.D[1:], r_max=self._m_max)

    def unproject(self, pixels) -> np.ndarray:
        """Pixels (N, 2) -> unit rays (N, 3); NaN rows where the pixel has no ray in the model's range."""
        pts, lead = as_points(pixels, 2, name="pixels")
        xd, yd = self._normalize(pts)
        x, y, ok = self._undistort_normalized(xd, yd)
        xi = self.xi
        r2 = x * x + y * y
        disc = 1 + (1 - xi * xi) * r2
        with np.errstate(invalid="ignore"):
            f = (xi + np.sqrt(disc)) / (1 + r2)
        rays = np.column_stack([f * x, f * y, f - xi])
        with np.errstate(invalid="ignore"):
            theta = np.arctan2(np.hypot(rays[:, 0], rays[:, 1]), rays[:, 2])
        ok &= (disc >= 0) & (theta <= self.theta_max)
        rays[~ok] = np.nan
        return restore_shape(rays, lead)
