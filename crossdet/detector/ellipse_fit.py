"""Least-squares ellipse fit: the algorithm of ``cv2.fitEllipse``, compiled, without its per-call overhead.

``cv2.fitEllipse`` (a least-squares conic through the points, then the centre, then
the axes refitted about that centre) costs 20-50 us per call here, mostly in its
SVD solves of 5 and 3 unknowns; the detector fits a few ellipses per candidate.
This module solves the same least-squares problems through their normal
equations (Cholesky) in one compiled pass (``_ellipse_kernels``), and gives the same ellipse to float32
rounding. Point sets too ill-conditioned for the normal equations (nearly
collinear points) go to OpenCV. Where the least-squares conic is a hyperbola (a
short noisy arc: 1-4 % of the detector's fits) OpenCV still returns an ellipse,
with the axes' absolute lengths and the angle left at 0; so does this fit.
"""

from __future__ import annotations

import cv2
import numpy as np

from ._ellipse_kernels import fit_ellipse_kernel

__all__ = ["fit_ellipse"]


def fit_ellipse(points: np.ndarray) -> tuple[tuple[float, float], tuple[float, float], float]:
    """Least-squares ellipse through 2-D points, as ``cv2.fitEllipse`` returns it: ``((cx, cy), (w, h), angle_deg)``.

    Parameters
    ----------
    points : array_like, shape (N, 2) or (N, 1, 2)
        At least 5 points (pixels).

    Returns
    -------
    tuple
        Centre, full axes (width the smaller) and the rotation of the width axis (degrees), with the values
        ``cv2.fitEllipse`` gives to float32 rounding (OpenCV's own fit for ill-conditioned or non-finite points).

    Raises
    ------
    ValueError
        Not an (N, 2) array of at least 5 points.

    Examples
    --------
    >>> t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    >>> (cx, cy), (w, h), ang = fit_ellipse(np.column_stack([50 + 20 * np.cos(t), 40 + 10 * np.sin(t)]))
    >>> round(cx, 3), round(cy, 3), round(w, 3), round(h, 3)
    (50.0, 40.0, 20.0, 40.0)
    """
    pts = np.ascontiguousarray(points, dtype=np.float32)
    if pts.ndim == 3 and pts.shape[1] == 1:
        pts = pts.reshape(-1, 2)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must have shape (N, 2) or (N, 1, 2), got {np.shape(points)}")
    if len(pts) < 5:
        raise ValueError(f"an ellipse needs at least 5 points, got {len(pts)}")
    ok, cx, cy, w, h, ang, swapped = fit_ellipse_kernel(pts)
    if not ok:
        return cv2.fitEllipse(pts)
    return (cx, cy), (w, h), ang if swapped else 0.0
