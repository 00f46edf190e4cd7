"""The image shape of a small level ring seen by a camera looking straight down.

A board on a car roof is level; a drone's camera looks roughly straight down. A small circle on a plane
parallel to the image plane images as an ellipse whose shape depends only on where it is in the image:
a pinhole keeps it a circle, a fisheye squeezes it along the radius (about ``sin t cos t / t`` at ``t``
off-axis for an equidistant lens). The shape is the local linear map of the projection: the plane's unit
circle through the Jacobian ``J`` of ``camera.project`` at the ray's point on the plane ``z = 1``, an ellipse
with the eigenvectors of ``J J^T`` as axes. A tilted drone turns the board away from that plane, so the shape
is a hypothesis, not a measurement (the detector tries it beside the shape it measures).
"""

from __future__ import annotations

import numpy as np

import fisheye
from fisheye.kernels import kb_project

__all__ = ["level_ring_shape"]

_STEP = 1e-4  #: finite-difference step on the plane z = 1 (relative to the point's distance from the axis, + 1)


def _project(camera: fisheye.CameraModel, pts: np.ndarray) -> np.ndarray:
    """``camera.project`` of a few points (N, 3); one compiled call a point for a Kannala-Brandt lens (the same
    model, without numpy's per-call overhead on a handful of points)."""
    if not isinstance(camera, fisheye.KannalaBrandt):
        return camera.project(pts)
    K, D, theta_max = camera.K, camera.D, float(camera.theta_max)
    out = np.full((len(pts), 2), np.nan)
    for i, (x, y, z) in enumerate(pts.tolist()):
        u, v, ok = kb_project(x, y, z, K, D, theta_max)
        if ok:
            out[i] = u, v
    return out


def level_ring_shape(camera: fisheye.CameraModel, pixels) -> tuple[np.ndarray, np.ndarray]:
    """Minor/major axis ratio and major-axis direction of a small level ring's image at each pixel.

    Parameters
    ----------
    camera : fisheye.CameraModel
        Any camera model (``project``, ``unproject``).
    pixels : array_like, shape (N, 2)
        Image points (u, v) where the ring's centre is.

    Returns
    -------
    ratio : ndarray, shape (N,)
        Minor over major axis of the ellipse, in (0, 1]; NaN where the pixel does not see the plane in
        front of the camera (90 degrees or more off-axis, or outside the lens' range).
    angle_deg : ndarray, shape (N,)
        Direction of the major axis in the image, degrees in [0, 180) (OpenCV's ellipse angle for
        ``(major, minor)`` axes); NaN where ``ratio`` is.

    Examples
    --------
    >>> import numpy as np, fisheye
    >>> cam = fisheye.Pinhole(np.array([[300., 0, 376], [0, 300, 240], [0, 0, 1]]), None, (752, 480))
    >>> ratio, _ = level_ring_shape(cam, [[600.0, 100.0]])
    >>> round(float(ratio[0]), 6)  # a pinhole images a level circle as a circle
    1.0
    """
    pts = np.asarray(pixels, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"pixels must have shape (N, 2), got {pts.shape}")
    rays = camera.unproject(pts)
    n = len(pts)
    ratio = np.full(n, np.nan)
    angle = np.full(n, np.nan)
    ok = np.isfinite(rays).all(axis=1) & (rays[:, 2] > 1e-6) if n else np.zeros(0, bool)
    if not ok.any():
        return ratio, angle
    X = rays[ok] / rays[ok, 2:3]  # the ray's point on the plane z = 1
    h = _STEP * (1.0 + np.hypot(X[:, 0], X[:, 1]))
    m = len(X)
    probe = np.repeat(X[None], 4, axis=0)  # central differences along x and y, one projection call
    probe[0, :, 0] += h
    probe[1, :, 0] -= h
    probe[2, :, 1] += h
    probe[3, :, 1] -= h
    q = _project(camera, probe.reshape(4 * m, 3)).reshape(4, m, 2)
    Jx = (q[0] - q[1]) / (2 * h[:, None])  # d pixel / d x on the plane
    Jy = (q[2] - q[3]) / (2 * h[:, None])
    # J J^T: the image of the unit circle is the ellipse with these second moments
    a = Jx[:, 0] ** 2 + Jy[:, 0] ** 2
    b = Jx[:, 0] * Jx[:, 1] + Jy[:, 0] * Jy[:, 1]
    c = Jx[:, 1] ** 2 + Jy[:, 1] ** 2
    half, dev = (a + c) / 2, np.hypot((a - c) / 2, b)
    big, small = half + dev, np.maximum(half - dev, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.sqrt(small / big)
    t = np.degrees(0.5 * np.arctan2(2 * b, a - c)) % 180.0
    good = np.isfinite(r) & (r > 0)
    idx = np.flatnonzero(ok)
    ratio[idx[good]] = r[good]
    angle[idx[good]] = t[good]
    return ratio, angle
