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

__all__ = ["thinning_crosses", "verify_thinning"]


#: ``verify_thinning``: the skeleton's strongest distinct lines paired (a drone's shadow adds the lines of its
#: arms, a third of a stroke wide and as dark as the ink under a deep shadow, to the bars')
THINNING_LINES = 4


def _distinct(lines: np.ndarray, R: float, n: int) -> list:
    """The ``n`` strongest lines (``(N, 2)`` rho, theta, strongest first) that are not another stronger one again
    (within 8 degrees and 0.15 ``R`` of it: the Hough transform's neighbouring bins of one line)."""
    out: list = []
    for rho, th in lines:
        if len(out) == n:
            break
        if not any(_angle_deg(th, t) < 8.0 and abs(rho - r) < 0.15 * R for r, t in out):
            out.append((float(rho), float(th)))
    return out


def _angle_deg(a: float, b: float) -> float:
    """The angle between two line directions, degrees in [0, 90]."""
    d = abs(math.degrees(a - b)) % 180
    return min(d, 180 - d)


def _hough_pairs(lines: list, min_sep_deg: float = 55.0):
    """Pairs of the distinct ``lines`` at least ``min_sep_deg`` apart in direction, by the stronger line's rank,
    then the weaker's: the first is the strongest line and the strongest one across it (the paper's pair)."""
    return [(lines[i], lines[j]) for i in range(len(lines)) for j in range(i + 1, len(lines))
            if _angle_deg(lines[i][1], lines[j][1]) >= min_sep_deg]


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
    return next(thinning_crosses(p, lv, params), None)


def thinning_crosses(p: Patch, lv: PatchLevels, params: DetectorParams):
    """Every pair of the skeleton's strongest distinct lines that passes ``verify_thinning``'s tests, as
    ``CrossEvidence``, in the order of ``_hough_pairs`` (the first is ``verify_thinning``'s). Under a drone's shadow
    the first may be an arm of the shadow and a bar, which the whole-cross rules then refuse; the chain's
    ``other_pairs`` judges the others by the rules in turn."""
    dark = (p.img < lv.threshold) & _disk(p, INNER)
    skel = guo_hall(dark)
    if skel.sum() < params.min_line_length * p.R:
        return
    for pair in _hough_pairs(_distinct(hough_lines(skel, int(0.5 * p.R)), p.R, THINNING_LINES)):
        ev = _cross(p, lv, params, skel, pair)
        if ev is not None:
            yield ev


def _cross(p: Patch, lv: PatchLevels, params: DetectorParams, skel: np.ndarray, pair) -> CrossEvidence | None:
    """The evidence of two skeleton lines as the cross's bars, or None."""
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
