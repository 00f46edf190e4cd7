"""Stage 2: ring candidates -- hollow contours that are good ellipses."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .params import DetectorParams

__all__ = ["RingCandidate", "ring_candidates", "fit_residual"]


@dataclass(frozen=True)
class RingCandidate:
    """A ring found in one pyramid level, in level-0 pixel coordinates."""

    contour: np.ndarray          #: (N, 2) float64, outer boundary in level-0 pixels
    ellipse: tuple               #: cv2.fitEllipse result in level-0 pixels
    residual: float              #: mean |r - 1| of the boundary in the fit's unit-circle frame
    hole_fraction: float         #: hole area / ellipse area
    level: int

    @property
    def minor_px(self) -> float:
        return float(min(self.ellipse[1]))

    @property
    def major_px(self) -> float:
        return float(max(self.ellipse[1]))


def fit_residual(points: np.ndarray, ellipse) -> float:
    """Mean radial deviation ``| |A^-1 (p - c)| - 1 |`` of ``points`` from ``ellipse``."""
    (cx, cy), (w, h), ang = ellipse
    if w <= 0 or h <= 0:
        return np.inf
    t = np.radians(ang)
    c, s = np.cos(t), np.sin(t)
    dx, dy = points[:, 0] - cx, points[:, 1] - cy
    u = (c * dx + s * dy) / (w / 2)
    v = (-s * dx + c * dy) / (h / 2)
    return float(np.mean(np.abs(np.hypot(u, v) - 1.0)))


def ring_candidates(binary: np.ndarray, level: int, params: DetectorParams, *,
                    offset: tuple[int, int] = (0, 0)) -> list[RingCandidate]:
    """Outer contours of dark components that are ellipses with a hole of the right size.

    Cheap filters first (contour length, bounding box), then the ellipse fit,
    its residual, and the hole test from the two-level contour hierarchy.
    ``offset`` (level-0 pixels) places a region-of-interest binary in the frame.
    """
    contours, hier = cv2.findContours(binary, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
    if hier is None:
        return []
    hier = hier[0]
    scale = float(2**level)
    min_px = params.min_ring_px / scale
    out: list[RingCandidate] = []
    H, W = binary.shape
    # vectorised early filter: outer boundaries (no parent) with a hole, long enough
    lengths = np.array(list(map(len, contours)), dtype=np.int64)
    keep = np.nonzero((hier[:, 3] < 0) & (hier[:, 2] >= 0) & (lengths >= params.min_contour_points))[0]
    for i in keep:
        cnt = contours[i]
        child = hier[i, 2]
        x, y, w, h = cv2.boundingRect(cnt)
        if max(w, h) < min_px or x <= 0 or y <= 0 or x + w >= W or y + h >= H:
            continue  # too small, or cut by the border (partial views are handled elsewhere)
        pts = cnt[:, 0, :].astype(np.float64)
        ell = cv2.fitEllipse(cnt)
        (ex, ey), (ea, eb), _ = ell
        if min(ea, eb) <= 2 or max(ea, eb) / max(min(ea, eb), 1e-6) > params.max_axis_ratio:
            continue
        res = fit_residual(pts, ell)
        if res > params.max_fit_residual:
            continue
        holes = 0.0
        while child >= 0:
            holes += cv2.contourArea(contours[child])
            child = hier[child, 0]
        frac = holes / (np.pi * ea * eb / 4)
        if not params.min_hole_fraction <= frac <= params.max_hole_fraction:
            continue
        ox, oy = offset
        pts_l0 = pts * scale + [ox, oy]
        e0 = ((ex * scale + ox, ey * scale + oy), (ea * scale, eb * scale), ell[2])
        out.append(RingCandidate(pts_l0, e0, res, float(frac), level))
    return out
