"""The lines variant (paper, large or cut rings): two pairs of parallel edge lines, one pair per bar."""

from __future__ import annotations

import cv2
import numpy as np

from ..params import DetectorParams
from ..rectify import Patch
from ._hough import hough_lines, parallel_pairs
from .levels import CrossEvidence, INNER, PatchLevels, _disk
from .thinning import _angle_deg, _intersect
from .whole import _quadrants_white

__all__ = ["verify_lines"]


def verify_lines(p: Patch, lv: PatchLevels, params: DetectorParams) -> CrossEvidence | None:
    """Two pairs of parallel edge lines, each pair one bar's borders at the bar width apart."""
    blur = cv2.GaussianBlur(p.img, (3, 3), 0)
    lo = max(5.0, 0.3 * lv.contrast)
    edges = cv2.Canny(blur, lo, 2 * lo)
    edges[~_disk(p, INNER - 0.02)] = 0
    lines = hough_lines(edges, int(0.35 * p.R), max_lines=40)
    wlo, whi = params.bar_width_band
    # every pair of nearly parallel lines at a bar width apart, as the bar's (mid rho, theta), strongest first
    bars = parallel_pairs(lines, np.radians(4), np.float32(wlo * p.R), np.float32(whi * p.R))
    if len(bars) < 2:
        return None
    mid_r, mid_t = bars[:, 0], bars[:, 1]
    first = (float(mid_r[0]), float(mid_t[0]))  # bars as (mid rho, theta), strongest first
    for k in range(1, len(bars)):
        b = (float(mid_r[k]), float(mid_t[k]))
        if _angle_deg(b[1], first[1]) >= params.lines_min_angle_deg:
            x = _intersect(first, b)
            if x is None or np.hypot(x[0] - p.c, x[1] - p.c) > params.max_center_offset * p.R:
                continue
            if _quadrants_white(p, lv, (first, b), params.proportions) < params.min_white_quadrants:
                continue  # dark between the "bars": edges of some dark area, not a cross on a white board
            angles = (first[1] + np.pi / 2, b[1] + np.pi / 2)
            return CrossEvidence(angles, (float(x[0]), float(x[1])), 0.9)
    return None
