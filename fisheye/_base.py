"""Common interface of every camera model in :mod:`fisheye`."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._validate import as_matrix3, as_points, restore_shape

__all__ = ["CameraModel", "MIN_SIDE_PX", "MAX_SIDE_PX", "MAX_PIXELS", "FOCAL_RATIO", "MIN_HALF_FOV_DEG"]

MIN_SIDE_PX = 8            #: smallest image side a camera may have
MAX_SIDE_PX = 32768        #: largest image side
MAX_PIXELS = 250_000_000   #: largest image (250 Mpx)
FOCAL_RATIO = (0.01, 1000.0)  #: focal lengths in units of the image's longer side
MIN_HALF_FOV_DEG = 0.1     #: off-axis angle the rays must reach over half the principal point's nearest border


@dataclass(frozen=True, eq=False)
class CameraModel:
    """Intrinsics shared by all models: ``K`` (3x3) and ``size`` = (width, height)."""

    K: np.ndarray
    D: np.ndarray
    size: tuple[int, int]
    model: str = field(init=False, default="")

    def __post_init__(self) -> None:
        object.__setattr__(self, "K", as_matrix3(self.K))
        D = np.array(self.D, dtype=np.float64).ravel()
        if not np.all(np.isfinite(D)):
            raise ValueError(f"D (distortion coefficients) contains NaN or infinite values: {D}")
        object.__setattr__(self, "D", D)
        try:
            w, h = (int(v) for v in self.size)
        except (TypeError, ValueError):
            raise ValueError(f"size must be (width, height), got {self.size!r}") from None
        if any(isinstance(v, (bool, np.bool_)) for v in self.size) or (w, h) != tuple(self.size):
            raise ValueError(f"size must be two integers (width, height), got {self.size!r}")
        if not (MIN_SIDE_PX <= w <= MAX_SIDE_PX and MIN_SIDE_PX <= h <= MAX_SIDE_PX) or w * h > MAX_PIXELS:
            raise ValueError(f"size {w} x {h} is not a camera image: each side must be {MIN_SIDE_PX}-{MAX_SIDE_PX} px "
                             f"and the image at most {MAX_PIXELS / 1e6:g} Mpx")
        object.__setattr__(self, "size", (w, h))
        self._check_intrinsics()
        self._validate_model()
        self.K.setflags(write=False)
        self.D.setflags(write=False)
        self._check_image()

    def _validate_model(self) -> None:
        """Model-specific checks of ``D`` (overridden by the models)."""

    def _check_intrinsics(self) -> None:
        K, (w, h) = self.K, self.size
        if K[1, 0] != 0 or K[2, 0] != 0 or K[2, 1] != 0 or K[2, 2] != 1:
            raise ValueError(f"K must be upper triangular with last row [0, 0, 1], got {K.tolist()}")
        side = max(w, h)
        for name, f in (("fx", K[0, 0]), ("fy", K[1, 1])):
            if not FOCAL_RATIO[0] * side <= f <= FOCAL_RATIO[1] * side:
                raise ValueError(f"K: {name} = {f:g} px is not a focal length for a {w} x {h} image "
                                 f"(expected {FOCAL_RATIO[0]:g}-{FOCAL_RATIO[1]:g} x {side} px)")
        if not (-w <= K[0, 2] <= 2 * w and -h <= K[1, 2] <= 2 * h):
            raise ValueError(f"K: principal point ({K[0, 2]:g}, {K[1, 2]:g}) is far outside the {w} x {h} image")
        if abs(K[0, 1]) > 0.5 * K[0, 0]:
            raise ValueError(f"K: skew K[0, 1] = {K[0, 1]:g} exceeds half of fx = {K[0, 0]:g}")

    def _check_image(self) -> None:
        """The model must map the image one-to-one: along the four half-axes from the principal point to half
        of the nearest border's distance, every pixel has a ray, the rays' off-axis angle increases, and it
        reaches ``MIN_HALF_FOV_DEG`` (so a distortion that folds back, or coefficients that squeeze the whole
        image onto the axis, are refused)."""
        w, h = self.size
        cx = min(max(self.cx, 0.0), w - 1.0)
        cy = min(max(self.cy, 0.0), h - 1.0)
        reach = 0.5 * max(min(cx, w - 1 - cx, cy, h - 1 - cy), 2.0)
        t = np.linspace(0.0, reach, 33)[1:]
        for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            px = np.column_stack([self.cx + dx * t, self.cy + dy * t])
            with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
                ang = np.arccos(np.clip(self.unproject(px)[:, 2], -1.0, 1.0))
            if not np.all(np.isfinite(ang)) or np.any(np.diff(ang) <= 0):
                raise ValueError(f"the {self.model} model with D = {self.D.tolist()} is not one-to-one over the "
                                 f"image: pixels within {reach:.0f} px of the principal point have no ray or fold back")
            if np.degrees(ang[-1]) < MIN_HALF_FOV_DEG:
                raise ValueError(f"the {self.model} model with K = {self.K.tolist()}, D = {self.D.tolist()} sees "
                                 f"only {np.degrees(ang[-1]):.3g} deg within {reach:.0f} px of the principal point")

    # --- intrinsics ---------------------------------------------------------------
    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        return float(self.K[1, 1])

    @property
    def cx(self) -> float:
        return float(self.K[0, 2])

    @property
    def cy(self) -> float:
        return float(self.K[1, 2])

    @property
    def width(self) -> int:
        return self.size[0]

    @property
    def height(self) -> int:
        return self.size[1]

    # --- to be provided by the models ------------------------------------------------
    @property
    def theta_max(self) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def _distort_radius(self, theta: np.ndarray) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def project(self, points) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def unproject(self, pixels) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    # --- shared ------------------------------------------------------------------------
    @property
    def fov_deg(self) -> float:
        """Horizontal field of view through the principal point, in degrees.

        The angle between the rays of the left and right image borders on the
        row of the principal point (each capped at :attr:`theta_max`).
        """
        px = np.array([[0.0, self.cy], [self.width - 1.0, self.cy]])
        rays = self.unproject(px)
        ang = np.arccos(np.clip(rays[:, 2], -1.0, 1.0))
        ang = np.where(np.isfinite(ang), ang, self.theta_max)
        return float(np.degrees(ang.sum()))

    def off_axis_deg(self, pixels) -> np.ndarray:
        """Angle between each pixel's ray and the optical axis, degrees (NaN if invalid)."""
        rays = self.unproject(pixels)
        return np.degrees(np.arccos(np.clip(rays[..., 2], -1.0, 1.0)))

    def undistort_points(self, pixels, *, return_mask: bool = False):
        """Pixels -> normalised pinhole coordinates ``(x/z, y/z)``, like ``cv2.undistortPoints``.

        Parameters
        ----------
        pixels : array_like, shape (N, 2) or (N, 1, 2)
            Distorted pixel coordinates.
        return_mask : bool, optional
            Also return the boolean validity mask.

        Returns
        -------
        ndarray, shape (N, 2)
            Normalised coordinates; NaN where the ray is 90 deg or more off-axis
            or the pixel is outside the model's valid range.
        """
        pts, lead = as_points(pixels, 2, name="pixels")
        rays = self.unproject(pts)
        z = rays[:, 2]
        ok = np.isfinite(z) & (z > 1e-12)
        out = np.full((len(pts), 2), np.nan)
        out[ok] = rays[ok, :2] / z[ok, None]
        out = restore_shape(out, lead)
        return (out, restore_shape(ok[:, None], lead)[..., 0]) if return_mask else out

    def distort_points(self, normalized) -> np.ndarray:
        """Normalised pinhole coordinates (N, 2) -> pixels (N, 2), like ``cv2.fisheye.distortPoints``."""
        pts, lead = as_points(normalized, 2, name="normalized")
        p3 = np.column_stack([pts, np.ones(len(pts))])
        return restore_shape(self.project(p3), lead)

    def in_image(self, pixels, *, margin: float = 0.0) -> np.ndarray:
        """Boolean mask: pixel lies inside the image (pixel centres at integers)."""
        pts, lead = as_points(pixels, 2, name="pixels")
        u, v = pts[:, 0], pts[:, 1]
        ok = (u >= -0.5 + margin) & (v >= -0.5 + margin)
        ok &= (u <= self.width - 0.5 - margin) & (v <= self.height - 0.5 - margin)
        return ok.reshape(lead)

    def to_dict(self) -> dict:
        """Plain-JSON description (the project's own camera format)."""
        return {
            "format": "crossdet-camera",
            "version": 1,
            "model": self.model,
            "width": self.width,
            "height": self.height,
            "K": self.K.tolist(),
            "D": self.D.tolist(),
        }

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, CameraModel):
            return NotImplemented
        return (
            self.model == other.model
            and self.size == other.size
            and np.array_equal(self.K, other.K)
            and np.array_equal(self.D, other.D)
        )

    def __hash__(self) -> int:
        return hash((self.model, self.size, self.K.tobytes(), self.D.tobytes()))

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(fx={self.fx:g}, fy={self.fy:g}, cx={self.cx:g}, cy={self.cy:g}, "
            f"D={np.round(self.D, 6).tolist()}, size={self.size})"
        )

    def _normalize(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels -> distorted normalised coordinates (x, y) (skew-free K)."""
        skew = self.K[0, 1]
        y = (pts[:, 1] - self.cy) / self.fy
        x = (pts[:, 0] - self.cx - skew * y) / self.fx
        return x, y

    def _to_pixels(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        u = self.fx * x + self.K[0, 1] * y + self.cx
        v = self.fy * y + self.cy
        return np.column_stack([u, v])
