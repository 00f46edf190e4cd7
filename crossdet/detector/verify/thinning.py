"""The thinning variant (paper, rings of 30-150 px): the Guo-Hall skeleton's two lines crossing at the centre."""

from __future__ import annotations

import math
import numpy as np

from ..params import DetectorParams
from ..rectify import Patch
from ._hough import hough_lines, line_support
from .guo_hall import guo_hall
from .levels import CrossEvidence, INNER, PatchLevels, _disk, _grid
from .whole import _quadrants_white

__all__ = ["verify_thinning"]


def _hough_pairs(lines: np.ndarray, min_sep_deg: float = 55.0):
    """First line and the strongest one at least ``min_sep_deg`` away in direction (``lines``: (N, 2), strongest first)."""
    if len(lines) < 2:
        return None
    rho0, th0 = lines[0]
    for rho, th in lines[1:]:
        d = abs(np.degrees(th - th0)) % 180
        d = min(d, 180 - d)
        if d >= min_sep_deg:
            return (float(rho0), float(th0)), (float(rho), float(th))
    return None


def _intersect(l1, l2):
    """Crossing of two lines ``(rho, theta)`` (``x cos(theta) + y sin(theta) = rho``), None if near parallel."""
    (r1, t1), (r2, t2) = l1, l2
    a, b, c, d = math.cos(t1), math.sin(t1), math.cos(t2), math.sin(t2)
    det = a * d - b * c
    if abs(det) < 1e-6:
        return None
    return np.array([(r1 * d - b * r2) / det, (a * r2 - r1 * c) / det])


def _bar_depth(p: Patch, lv: PatchLevels, pair, x, shape) -> float:
    """The shallower bar's depth below the board's white as a share of the ring's (``lv.contrast``): the median of
    the valid pixels within half a bar's width of its line, 0.3-0.7 of its arm's length from the crossing ``x``."""
    xs, ys = _grid(p.n)  # cached per patch size
    xx, yy = xs - float(x[0]), ys - float(x[1])
    img, valid = p.img.ravel(), p.valid.ravel()
    r = np.hypot(xx, yy) / p.R
    near = valid & (r > 0.3 * shape.tip) & (r < 0.7 * shape.tip)
    half = max(1.0, 0.5 * shape.bar_half * p.R)
    depths = []
    for rho, th in pair:
        c, s_ = math.cos(th), math.sin(th)
        # the line through the crossing: distance from it, (x - x0) cos + (y - y0) sin
        on = near & (np.abs(xx * c + yy * s_) <= half)
        if on.sum() < 6:
            return 0.0
        depths.append((lv.white - float(np.median(img[on]))) / max(lv.contrast, 1.0))
    return min(depths)


def verify_thinning(p: Patch, lv: PatchLevels, params: DetectorParams) -> CrossEvidence | None:
    """Guo-Hall skeleton of the dark pixels inside the ring: its two longest lines cross at the centre, with white
    between them (``params.min_white_quadrants``), and the lines are ink as the ring is: each bar's median at least
    ``params.min_bar_depth`` of the ring's depth below the white (MBZIRC's bars and wider; a grey cross, such as
    the shadow of a drone's arms inside a ring, is not a pattern)."""
    dark = (p.img < lv.threshold) & _disk(p, INNER)
    skel = guo_hall(dark)
    if skel.sum() < params.min_line_length * p.R:
        return None
    pair = _hough_pairs(hough_lines(skel, int(0.5 * p.R)))
    if pair is None:
        return None
    x = _intersect(*pair)
    if x is None or np.hypot(x[0] - p.c, x[1] - p.c) > params.max_center_offset * p.R:
        return None
    support = [line_support(skel, math.cos(th), math.sin(th), rho, 1.5) for rho, th in pair]
    if min(support) < params.min_line_length * p.R:
        return None
    if _quadrants_white(p, lv, pair, params.proportions) < params.min_white_quadrants:
        return None  # the lines are the skeleton of a dark blob, not of two bars on white
    if not params.proportions.thin_bars and _bar_depth(p, lv, pair, x, params.proportions) < params.min_bar_depth:
        return None  # the lines are grey, not ink: the arms of a shadow (the drone's) inside a ring
    # a Hough normal angle th means direction th + 90 deg
    angles = (pair[0][1] + np.pi / 2, pair[1][1] + np.pi / 2)
    frac = min(1.0, sum(support) / (2 * 1.4 * p.R))
    return CrossEvidence(angles, (float(x[0]), float(x[1])), 0.5 + 0.5 * frac)
