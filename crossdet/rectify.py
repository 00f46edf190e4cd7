"""Canonical patches: the ring mapped to a unit circle, straight bars even under fisheye.

With a camera, contour pixels are undistorted (LUT) onto a virtual pinhole
view looking along the candidate's ray: there the pattern is a perspective
image of a plane, so the cross bars are straight lines. An affine map then
sends the ring's ellipse to the unit circle. Without a camera, the affine map
acts on the image directly (real photos from perspective cameras).
"""

from __future__ import annotations

import cv2
import numpy as np

import fisheye

__all__ = ["ViewGeometry", "Patch"]


def _rotation_to(ray: np.ndarray) -> np.ndarray:
    """Rotation R (virtual -> camera) whose third column is ``ray``."""
    z = ray / np.linalg.norm(ray)
    a = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = a - z * (a @ z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


class ViewGeometry:
    """Maps between image pixels and a virtual perspective view (identity without a camera)."""

    def __init__(self, camera: fisheye.CameraModel | None, lut: fisheye.LutUndistorter | None) -> None:
        self.camera = camera
        self.lut = lut

    def rays(self, pixels: np.ndarray) -> np.ndarray:
        """Camera-frame rays (not normalised) for pixels; NaN rows where invalid."""
        if self.lut is not None:
            und = self.lut(pixels)
            rays = np.column_stack([und, np.ones(len(und))])
            bad = ~np.isfinite(und).all(axis=1)
            if bad.any():
                rays[bad] = self.camera.unproject(pixels[bad])
            return rays
        return self.camera.unproject(pixels)

    def virtual(self, pixels: np.ndarray, center_px) -> "VirtualView":
        return VirtualView(self, np.asarray(center_px, dtype=np.float64))


class VirtualView:
    """A pinhole view (focal = camera fx) looking along the ray of ``center_px``."""

    def __init__(self, geo: ViewGeometry, center_px: np.ndarray) -> None:
        self.geo = geo
        cam = geo.camera
        if cam is None:
            self.R = None
            self.f = 1.0
        else:
            ray = geo.rays(center_px[None, :])[0]
            if not np.all(np.isfinite(ray)):
                raise ValueError("candidate centre outside the camera's valid range")
            self.R = _rotation_to(ray)
            self.f = cam.fx

    def from_pixels(self, pixels: np.ndarray) -> np.ndarray:
        """Image pixels -> virtual view coordinates (pixels at focal ``f``); NaN where invalid."""
        if self.R is None:
            return np.asarray(pixels, dtype=np.float64)
        rays = self.geo.rays(pixels) @ self.R  # camera -> virtual: R^T r, as rows
        with np.errstate(invalid="ignore", divide="ignore"):
            out = self.f * rays[:, :2] / rays[:, 2:3]
        out[~(rays[:, 2] > 1e-6)] = np.nan
        return out

    def to_pixels(self, pts: np.ndarray) -> np.ndarray:
        """Virtual view coordinates -> image pixels."""
        if self.R is None:
            return np.asarray(pts, dtype=np.float64)
        rays = np.column_stack([pts / self.f, np.ones(len(pts))]) @ self.R.T
        return self.geo.camera.project(rays)

    def ray(self, pt: np.ndarray) -> np.ndarray | None:
        if self.R is None:
            return None
        r = self.R @ np.array([pt[0] / self.f, pt[1] / self.f, 1.0])
        return r / np.linalg.norm(r)


class Patch:
    """Gray patch in canonical coordinates: the ring's outer ellipse is the circle of radius ``R`` px.

    Canonical pixel ``(i, j)`` has unit-circle coordinates ``((j - c) / R, (i - c) / R)``
    with ``c = (n - 1) / 2``.
    """

    def __init__(self, gray: np.ndarray, view: VirtualView, ellipse_v, R: int, *, extent: float = 1.3) -> None:
        (ecx, ecy), (w, h), ang = ellipse_v
        t = np.radians(ang)
        c, s = np.cos(t), np.sin(t)
        # unit circle -> virtual: v = e + Rot(ang) diag(w/2, h/2) u
        self.A = np.array([[c * w / 2, -s * h / 2], [s * w / 2, c * h / 2]])
        self.e = np.array([ecx, ecy])
        self.R = int(R)
        self.n = 2 * int(np.ceil(extent * R)) + 1
        self.c = (self.n - 1) / 2.0
        self.view = view
        n = self.n
        if view.R is None:
            # canonical pixel -> unit -> image pixel, all affine
            M = self.A / self.R
            off = self.e - M @ np.array([self.c, self.c])
            self.img = cv2.warpAffine(gray, np.column_stack([M, off]), (n, n),
                                      flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_REPLICATE)
            self.valid = np.ones((n, n), bool)
        else:
            jj, ii = np.meshgrid(np.arange(n, dtype=np.float64), np.arange(n, dtype=np.float64))
            unit = np.column_stack([(jj.ravel() - self.c) / self.R, (ii.ravel() - self.c) / self.R])
            px = view.to_pixels(self.e + unit @ self.A.T)
            ok = np.isfinite(px).all(axis=1)
            px[~ok] = -10
            mx = px[:, 0].reshape(n, n).astype(np.float32)
            my = px[:, 1].reshape(n, n).astype(np.float32)
            self.img = cv2.remap(gray, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            self.valid = ok.reshape(n, n)
        yy, xx = np.mgrid[0:n, 0:n]
        self.radius = np.hypot(xx - self.c, yy - self.c) / self.R  # in ring radii

    def to_unit(self, pts: np.ndarray) -> np.ndarray:
        return (np.asarray(pts, dtype=np.float64) - self.c) / self.R

    def to_pixels(self, pts_patch: np.ndarray) -> np.ndarray:
        """Canonical patch pixel coordinates (x=j, y=i) -> image pixels."""
        unit = self.to_unit(np.atleast_2d(pts_patch))
        return self.view.to_pixels(self.e + unit @ self.A.T)

    def ray(self, pt_patch) -> np.ndarray | None:
        unit = self.to_unit(np.atleast_2d(pt_patch))[0]
        return self.view.ray(self.e + self.A @ unit)
