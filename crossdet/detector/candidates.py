"""Stage 2: ring candidates -- hollow contours that are good ellipses."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

import fisheye

from ._candidates_kernels import ellipse_residual, outer_contours
from ._stats import percentile
from .ellipse_fit import fit_ellipse
from .level_ring import level_ring_shape
from .params import DetectorParams

__all__ = ["RingCandidate", "ring_candidates", "find_contours", "fit_residual", "board_blob_candidates",
           "board_hole_candidates", "board_hull_candidates", "bounding_boxes", "ellipse_points"]


@dataclass(frozen=True)
class RingCandidate:
    """A ring found in one pyramid level, in level-0 pixel coordinates."""

    contour: np.ndarray          #: (N, 2) float64, outer boundary in level-0 pixels
    ellipse: tuple               #: cv2.fitEllipse result in level-0 pixels
    residual: float              #: mean |r - 1| of the boundary in the fit's unit-circle frame
    hole_fraction: float         #: hole area / ellipse area
    level: int
    partial: bool = False        #: the ring is cut by the frame border (ellipse fitted to the visible arc)
    edge_cut: bool = False       #: ... by the frame's edge where it runs inside the binary (``frame_edge``)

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
    pts = np.asarray(points).reshape(-1, 2)
    return float(ellipse_residual(pts, float(cx), float(cy), float(w), float(h), float(ang)))


#: ``_partial_ring``: the share of its circumference a cut ring's outer arc must cover when the outline's two longest
#: runs off the border are its outer and inner arcs (a nested, concentric pair, each an ellipse). Close to a
#: perspective camera, with the cross centre in view, a ring can show a quarter of its outer arc
#: (``perspective`` spec: 28 %); a single arc needs 35 % (the radius split) or half (the outer arc alone)
TWO_RUN_MIN_COVERAGE = 0.25


def _partial_ring(pts: np.ndarray, W: int, H: int, params: DetectorParams, max_res: float, *,
                  frame_edge: np.ndarray | None = None):
    """Ellipse of a ring cut by the frame border, from the outer arc of its C-shaped outline, or None.

    The outline of a cut ring runs along the outer edge, the border and back along
    the inner edge: points off the border are split by their radius in a first
    fit, the outer arc is fitted again and must be an ellipse covering at least
    35 % of its circumference, with an inner arc of 0.55-0.92 of its size (0.8 on the pattern; the border cuts
    the inner arc shorter, and a fit to a shorter arc of a squashed ring comes out smaller). A thin ring squashed
    far off-axis defeats the radius split (its two edges are a pixel or two apart in the first fit's
    frame): then the outline's two longest runs off the border are taken for the two arcs (the outer one need cover
    only ``TWO_RUN_MIN_COVERAGE`` of its circumference there), and if the inner one is no arc (the cross joined to
    the ring breaks it up), the longest run alone may be the outer arc: an ellipse of at least 40 points covering
    half its circumference; or either of the two runs, around the other (``_arc_around_cross``,
    ``params.cut_cross_arcs``). ``frame_edge``: a mask of the binary's size, nonzero where the frame's edge runs inside
    it (``ring_candidates``); points on it are on the border too.
    """
    off = (pts[:, 0] > 1) & (pts[:, 1] > 1) & (pts[:, 0] < W - 2) & (pts[:, 1] < H - 2)
    if frame_edge is not None:
        off &= frame_edge[pts[:, 1].astype(np.intp), pts[:, 0].astype(np.intp)] == 0
    split = _split_by_radius(pts[off], params)
    if split is None:
        return None
    got = _ring_arcs(*split, max_res, 0.35, inner_ratio=params.cut_inner_band)
    if got is not None:
        return got
    runs = _longest_off_border_runs(off)
    if len(runs) >= 2 and len(runs[-2]) >= 12:
        # the outer arc is the longer one (on a ring cut by the border, the inner arc is cut shorter)
        got = _ring_arcs(pts[runs[-1]], pts[runs[-2]], max_res, TWO_RUN_MIN_COVERAGE,
                         inner_ratio=params.cut_inner_band)
    if got is None and runs and len(runs[-1]) >= 40:
        got = _ring_arcs(pts[runs[-1]], None, max_res, 0.5, max_axis_ratio=params.max_axis_ratio)
    if got is None and len(runs) >= 2 and params.cut_cross_arcs:
        got = _arc_around_cross(pts[runs[-2]], pts[runs[-1]], max_res, params.max_axis_ratio)
    return got


#: ``_arc_around_cross``: the share of its circumference the outer arc must cover ...
CROSS_ARC_MIN_COVERAGE = 0.4
#: ... and the other run's radii (in the outer arc's unit-circle frame): its 10th percentile under the first value
#: (the bars reach in toward the centre), its 75th over the second (the ring's inner edge, at 0.8 on MBZIRC's)
CROSS_ARC_RADII = (0.5, 0.6)


def _arc_around_cross(a: np.ndarray, b: np.ndarray, max_res: float, max_axis_ratio: float):
    """``(outer arc, ellipse, residual)`` of a small ring cut near its centre whose cross is joined to it, or None.

    The outline's two longest runs off the border (``a``, ``b``) are the ring's outer arc and, inside it, the ring's
    inner edge with the bars' outlines reaching in from it toward the centre: that run can be the longer one, and it
    is no arc (a ring 25 x 10 px squeezed at the bottom edge of a fisheye frame: 24 points outside, 26 inside). Either
    run may be the outer arc: an ellipse covering ``CROSS_ARC_MIN_COVERAGE`` of its circumference, with every point
    of the other run inside it, some of them well inside and most near it (``CROSS_ARC_RADII``). A sliver of
    texture cut by the border has both edges close together and is refused.
    """
    lo, hi = CROSS_ARC_RADII
    for outer, other in ((a, b), (b, a)):
        got = _ring_arcs(outer, None, max_res, CROSS_ARC_MIN_COVERAGE, max_axis_ratio=max_axis_ratio)
        if got is None:
            continue
        rho = _radii(other, got[1])
        if rho.max() < 1.0 and percentile(rho, 10) < lo and percentile(rho, 75) > hi:
            return got
    return None


#: ``_occluded_ring``: the least ring (level-0 px, the outline's box) taken for one broken by something across it,
#: and the share of its circumference its outer arc must cover
OCCLUDED_MIN_PX = 48
OCCLUDED_MIN_COVERAGE = 0.7


def _occluded_ring(pts: np.ndarray, params: DetectorParams, max_res: float):
    """``(outer arc, ellipse, residual)`` of a ring broken where something lies across it, or None.

    Something lighter than the ring across its band (a hand on the board, a strap) leaves a C: the outline runs
    round the outer edge, across the break, and back round the inner edge. Its points are split by their radius
    in a first fit, as a ring cut by the frame's border is (``_partial_ring``); the outer arc, trimmed of what
    lies off it (at 0.3, 0.15 and 0.08 of its radius, refitted each time), must be an ellipse covering
    ``OCCLUDED_MIN_COVERAGE`` of its circumference with the inner arc nested in it (``_ring_arcs``).
    """
    split = _split_by_radius(pts, params)
    if split is None:
        return None
    outer, inner = split
    for tol in (0.3, 0.15, 0.08):
        if len(outer) < 20:
            return None
        e = fit_ellipse(outer)
        if min(e[1]) <= 2:
            return None
        outer = outer[np.abs(_radii(outer, e) - 1.0) < tol]
    return _ring_arcs(outer, inner, max_res, OCCLUDED_MIN_COVERAGE, max_axis_ratio=params.max_axis_ratio,
                      inner_ratio=params.cut_inner_band)


def _split_by_radius(pts: np.ndarray, params: DetectorParams):
    """A C-shaped outline's points split into its outer and inner arcs, ``(outer, inner)``, by their radius in an
    ellipse fitted to them all (above or below the midpoint of the 20th and 80th percentiles); None when there are
    too few points (under three ``min_contour_points``), the fit has no width, or the radii show one edge only
    (spread under 0.4 of the ring's band: the two edges are 0.2 radii apart on MBZIRC's pattern)."""
    if len(pts) < 3 * params.min_contour_points:
        return None
    e_all = fit_ellipse(pts)
    if min(e_all[1]) <= 2:
        return None
    rho = _radii(pts, e_all)
    lo, hi = percentile(rho, 20), percentile(rho, 80)
    if hi - lo < 0.4 * (1.0 - params.proportions.inner):
        return None
    mid = 0.5 * (lo + hi)
    return pts[rho > mid], pts[rho <= mid]


#: ``_quadrant_ring``: the least outline (level-0 px, its box) whose holes are looked at as a ring's quadrants ...
QUADRANT_MIN_PX = 40
#: ... its holes this share of its box or larger (a quadrant of a ring that a shadow joins to its board's frame,
#: about twice the ring's size, is 0.024 of it; a third of one 0.008) ...
QUADRANT_MIN_HOLE = 0.005
#: ... those whose convex hull holds no corner of another's more than this deep, px (quadrants and pieces of them;
#: not the board's white margin, a crescent round the ring between the joins) ...
QUADRANT_INSIDE_PX = 1.0
#: ... two to this many of them (the four quadrants, split by a shadow's arms; a grid's windows are more; one
#: white hole alone is any dark shape's) ...
QUADRANT_MAX_HOLES = 16
#: ... their points beyond this radius in an ellipse fitted to their hull are the ring's inner edge ...
QUADRANT_EDGE_RADIUS = 0.85
#: ... an ellipse round this share of the circumference (36 sectors) ...
QUADRANT_MIN_COVERAGE = 0.6
#: ... with all the holes' points within this radius of it (the quadrants lie inside the ring; a grid's corners
#: stick out of any ellipse fitted to it) ...
QUADRANT_MAX_RADIUS = 1.08
#: ... and filling this share of it (MBZIRC's quadrants: 0.75; the shadow's arms across them take some) ...
QUADRANT_FILL = (0.35, 0.9)
#: ... and unlike the outline's own ellipse, if it is one: centres this share of the ring's size apart, or sizes
#: this share different (else the outline is that ring's)
QUADRANT_SAME = 0.05


def _quadrant_ring(contours, hier, child: int, box_area: float, params: DetectorParams, max_res: float):
    """``(points, ellipse, residual, hole fraction)`` of a ring from the white quadrants inside it, or None.

    A ring joined to something dark outside it (the drone's shadow, its rotor disks reaching from the ring to the
    board's frame; a dark glove on the board) has no outline of its own: its outline is the joined shape's. The
    quadrants between the bars are still holes of that outline, and what bounds them outside is the ring's inner
    edge. Of the outline's holes (``QUADRANT_MIN_HOLE`` of its box, ``box_area``, and 4 px or more), those whose
    convex hull holds no corner of another's (the board's white margin wraps round the others) are taken, two to
    ``QUADRANT_MAX_HOLES``; their points beyond ``QUADRANT_EDGE_RADIUS`` in an ellipse fitted to their hull are
    the inner edge: an ellipse (its residual within ``max_res`` and ``params.max_fit_residual``: a clean curve, not
    a grid's corners) round ``QUADRANT_MIN_COVERAGE`` of it, with all the holes' points within
    ``QUADRANT_MAX_RADIUS`` of it and filling ``QUADRANT_FILL`` of it. The ring is that ellipse over
    ``proportions.inner``.
    """
    holes = []
    min_area = max(4.0, QUADRANT_MIN_HOLE * box_area)
    k = child
    while k >= 0:
        c = contours[k]
        k = hier[k, 0]
        if len(c) < 6:
            continue
        a = cv2.contourArea(c)
        if a >= min_area:
            holes.append((a, c, cv2.convexHull(c)))
    if not 2 <= len(holes) <= 3 * QUADRANT_MAX_HOLES:
        return None
    corners = [h[:, 0, :].astype(np.float64) for _, _, h in holes]
    keep = []
    for i, (a, c, _) in enumerate(holes):
        others = np.concatenate(corners[:i] + corners[i + 1:])
        if not np.any(_depth_inside(corners[i], others) > QUADRANT_INSIDE_PX):
            keep.append((a, c))
    if not 2 <= len(keep) <= QUADRANT_MAX_HOLES:
        return None
    pts = np.concatenate([c[:, 0, :] for _, c in keep]).astype(np.float64)
    hull = cv2.convexHull(pts.astype(np.float32))[:, 0, :].astype(np.float64)
    if len(hull) < 6:
        return None
    e = fit_ellipse(hull)
    if min(e[1]) <= 4 or max(e[1]) > params.max_axis_ratio * min(e[1]):
        return None
    edge = pts[_radii(pts, e) > QUADRANT_EDGE_RADIUS]
    got = _ring_arcs(edge, None, min(max_res, params.max_fit_residual), QUADRANT_MIN_COVERAGE,
                     max_axis_ratio=params.max_axis_ratio)
    if got is None:
        return None
    _, (c, axes, ang), res = got
    if float(_radii(pts, got[1]).max()) > QUADRANT_MAX_RADIUS:
        return None
    fill = sum(a for a, _ in keep) / (np.pi * axes[0] * axes[1] / 4)
    if not QUADRANT_FILL[0] <= fill <= QUADRANT_FILL[1]:
        return None
    inner = params.proportions.inner
    ell = (c, (axes[0] / inner, axes[1] / inner), ang)
    return ellipse_points(ell), ell, res, float(fill * inner**2)


def _depth_inside(hull: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """How deep each of ``pts`` (N, 2) lies inside the convex polygon ``hull`` (M, 2, in order): its least distance
    to the edges' lines, positive inside (``cv2.pointPolygonTest(..., True)`` for the points inside, at once).

    >>> sq = np.array([[0, 0], [4, 0], [4, 4], [0, 4]], float)
    >>> _depth_inside(sq, np.array([[2, 2], [1, 2], [5, 2]], float)).tolist()
    [2.0, 1.0, -1.0]
    """
    a = hull
    e = np.roll(hull, -1, axis=0) - a
    length = np.hypot(e[:, 0], e[:, 1])
    a, e, length = a[length > 0], e[length > 0], length[length > 0]
    if len(a) < 3:
        return np.full(len(pts), -np.inf)
    # twice the signed area: the polygon's turn (image axes or not), so that inside is positive
    turn = np.sign(np.sum(e[:, 0] * a[:, 1] - e[:, 1] * a[:, 0]))
    d = (e[None, :, 0] * (pts[:, None, 1] - a[None, :, 1]) - e[None, :, 1] * (pts[:, None, 0] - a[None, :, 0]))
    return (-turn * d / length[None, :]).min(axis=1)


def _same_ellipse(a, b, tol: float) -> bool:
    """Whether two ellipses have centres and major axes within ``tol`` of the larger major axis."""
    d = max(max(a[1]), max(b[1]))
    return math.dist(a[0], b[0]) <= tol * d and abs(max(a[1]) - max(b[1])) <= tol * d


def _radii(pts: np.ndarray, ell) -> np.ndarray:
    """Each point's radius in the unit-circle frame of ``ell`` (1 on the ellipse)."""
    (cx, cy), (w, h), ang = ell
    t = np.radians(ang)
    c, s = np.cos(t), np.sin(t)
    u = (c * (pts[:, 0] - cx) + s * (pts[:, 1] - cy)) / (w / 2)
    v = (-s * (pts[:, 0] - cx) + c * (pts[:, 1] - cy)) / (h / 2)
    return np.hypot(u, v)


def _border_hollow_ring(cnt, contours, hier, child: int, params: DetectorParams, max_res: float, W: int, H: int):
    """A ring that only touches the border keeps its holes: its outline has no inner arc for ``_partial_ring`` to
    split off, but it is a clean hollow ring. ``(pts, ellipse, residual, hole fraction, cut)``, ``cut`` when its
    ellipse leaves the frame (``_leaves_frame``), or None."""
    cand = _hollow_ring(cnt, contours, hier, child, params, max_res)
    if cand is None:
        return None
    pts, ell, res, frac = cand
    return pts, ell, res, frac, _leaves_frame(ell, W, H)


def _leaves_frame(ell, W: int, H: int, *, share: float = 0.02, n: int = 72) -> bool:
    """Whether more than ``share`` of an ellipse's circumference (``n`` points) lies outside a W x H image."""
    x, y = ellipse_points(ell, n).T
    out = (x < -0.5) | (y < -0.5) | (x > W - 0.5) | (y > H - 0.5)
    return bool(np.count_nonzero(out) > share * n)


def _longest_off_border_runs(off: np.ndarray) -> list[np.ndarray]:
    """Indices of the two longest runs of consecutive ``off`` points along a closed outline (at least one point is
    on the border), shorter first; of runs equally long, the later along the outline counts as longer."""
    n = len(off)
    k = int(np.argmin(off))  # a border point: runs start after it
    r = np.concatenate([[0], np.roll(off, -k).astype(np.int8), [0]])
    d = np.diff(r)
    starts, ends = np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]
    longest = np.argsort(ends - starts, kind="stable")[-2:]
    return [(np.arange(starts[i], ends[i]) + k) % n for i in longest]


def _ring_arcs(outer: np.ndarray, inner: np.ndarray | None, max_res: float, min_coverage: float, *,
               max_axis_ratio: float | None = None, inner_ratio: tuple[float, float] = (0.55, 0.92)):
    """``(outer, ellipse, residual)`` if the outer arc of a cut ring is an ellipse covering ``min_coverage`` of its
    circumference and the inner arc (unless None) a nested one ``inner_ratio`` of its size (``params.cut_inner_ratio``),
    else None."""
    if len(outer) < 20 or (inner is not None and len(inner) < 12):
        return None
    e_out = fit_ellipse(outer)
    if min(e_out[1]) <= 2 or (max_axis_ratio is not None and max(e_out[1]) > max_axis_ratio * min(e_out[1])):
        return None
    res = fit_residual(outer, e_out)
    if res > max_res:
        return None
    if inner is not None:
        e_in = fit_ellipse(inner)
        lo, hi = inner_ratio
        if min(e_in[1]) <= 1 or not lo <= max(e_in[1]) / max(e_out[1]) <= hi:
            return None
        if np.hypot(e_in[0][0] - e_out[0][0], e_in[0][1] - e_out[0][1]) > 0.25 * max(e_out[1]) / 2:
            return None
    ang_out = np.arctan2(outer[:, 1] - e_out[0][1], outer[:, 0] - e_out[0][0])
    coverage = np.count_nonzero(np.bincount(np.floor((ang_out + np.pi) / (2 * np.pi) * 36).astype(np.int64))) / 36
    if coverage < min_coverage:
        return None
    return outer, e_out, res


def _open_ring(pts: np.ndarray, params: DetectorParams, max_res: float):
    """``(ellipse, residual)`` of a thin ring's outline broken somewhere (no hole), or None.

    The outline of a one-pixel curve runs along both its sides; when that curve is an ellipse around at least
    60 % of its circumference (36 sectors of angle about the fitted centre), it is a ring candidate.
    """
    if len(pts) < 12:
        return None
    ell = cv2.fitEllipseDirect(pts.astype(np.float32))
    (ex, ey), (ea, eb), _ = ell
    if min(ea, eb) < 3 or max(ea, eb) / min(ea, eb) > params.max_axis_ratio:
        return None
    res = fit_residual(pts, ell)
    if res > max_res:
        return None
    ang = np.arctan2(pts[:, 1] - ey, pts[:, 0] - ex)
    coverage = np.count_nonzero(np.bincount(np.floor((ang + np.pi) / (2 * np.pi) * 36).astype(np.int64) % 36)) / 36
    if coverage < 0.6:
        return None
    return ell, res


def _hull_ring(cnt: np.ndarray, binary: np.ndarray, params: DetectorParams, max_res: float):
    """Ellipse of a small, broken or merged ring from the convex hull of its dark component, or None.

    At 8-16 px the ring's contour is often open (a gap of one pixel) or merged with
    the cross; the component's convex hull is still the ring's outline. The hull
    must be an ellipse, and 20-75 % of it must be not-dark (the white quadrants).
    """
    hull = cv2.convexHull(cnt)
    if len(hull) < 6:
        return None
    ell = cv2.fitEllipseDirect(hull)
    (ex, ey), (ea, eb), _ = ell
    if min(ea, eb) < 3 or max(ea, eb) / min(ea, eb) > params.max_axis_ratio:
        return None
    hp = hull[:, 0, :].astype(np.float64)
    res = fit_residual(hp, ell)
    if res > max_res:
        return None
    x, y, w, h = cv2.boundingRect(hull)
    mask = np.zeros((h, w), np.uint8)
    cv2.fillConvexPoly(mask, hull[:, 0, :] - [x, y], 255)
    area = cv2.countNonZero(mask)
    dark = cv2.countNonZero(cv2.bitwise_and(binary[y:y + h, x:x + w], mask))
    white = 1.0 - dark / max(area, 1)
    if not 0.2 <= white <= 0.75:
        return None
    return hp, ell, res, white


def _hollow_ring(cnt, contours, hier, child: int, params: DetectorParams, max_res: float):
    """Ellipse of a clean ring: the outer contour is an ellipse with holes of 12-85 % of its area, or None."""
    holes = 0.0
    k = child
    while k >= 0:
        holes += cv2.contourArea(contours[k])
        k = hier[k, 0]
    area = cv2.contourArea(cnt)
    # cheap test first: the polygon's own area stands in for the ellipse's (within 30 %)
    lo, hi = params.hole_band
    if area <= 0 or not 0.7 * lo <= holes / area <= 1.3 * hi:
        return None
    ell = cv2.fitEllipseDirect(cnt)
    (ex, ey), (ea, eb), _ = ell
    if min(ea, eb) <= 2 or max(ea, eb) / max(min(ea, eb), 1e-6) > params.max_axis_ratio:
        return None
    frac = holes / (np.pi * ea * eb / 4)
    if not lo <= frac <= hi:
        return None
    pts = cnt[:, 0, :].astype(np.float64)
    res = fit_residual(pts, ell)
    if res > max_res:
        return None
    return pts, ell, res, float(frac)


def bounding_boxes(contours) -> np.ndarray:
    """``(N, 4)`` int array of ``cv2.boundingRect`` ``(x, y, w, h)`` of each of N outlines, in one pass (a frame of
    look-alikes has thousands)."""
    if len(contours) < 100:  # one call each is quicker for a few
        return np.array([cv2.boundingRect(c) for c in contours], np.int64).reshape(-1, 4)
    lengths = np.fromiter(map(len, contours), np.int64, len(contours))
    pts = np.concatenate(contours).reshape(-1, 2)
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    x0, y0 = np.minimum.reduceat(pts[:, 0], starts), np.minimum.reduceat(pts[:, 1], starts)
    x1, y1 = np.maximum.reduceat(pts[:, 0], starts), np.maximum.reduceat(pts[:, 1], starts)
    return np.column_stack([x0, y0, x1 - x0 + 1, y1 - y0 + 1]).astype(np.int64)


def find_contours(binary: np.ndarray):
    """``(contours, hierarchy)`` of a binary's dark components and their holes (two-level, every point)."""
    return cv2.findContours(binary, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)


def _to_level0(ell, scale: float, ox: float, oy: float):
    """A level-L ellipse of a region binary at ``(ox, oy)`` in level-0 frame pixels."""
    (cx, cy), (w, h), ang = ell
    return ((cx * scale + ox, cy * scale + oy), (w * scale, h * scale), ang)


def ring_candidates(binary: np.ndarray, level: int, params: DetectorParams, *,
                    offset: tuple[int, int] = (0, 0), partial: bool = False, hull: bool = False,
                    hollow: bool = True, max_residual: float | None = None, contours=None,
                    work=None, edges: tuple[bool, bool, bool, bool] | None = None,
                    max_px: float | None = None, occluded: float | None = None,
                    frame_edge: np.ndarray | None = None) -> list[RingCandidate]:
    """Outer contours of dark components that are ellipses with a hole of the right size.

    Cheap filters first (contour length, bounding box), then the ellipse fit,
    its residual, and the hole test from the two-level contour hierarchy.
    ``offset`` (level-0 pixels) places a region-of-interest binary in the frame.
    ``partial`` (whole-frame binaries only) also returns rings cut by the frame border;
    ``hull`` (small-ring regions) also tries the convex hull of components up to 40 px
    that are not clean hollow ellipses; for a pattern thinner than MBZIRC's, an outline without a hole that is an
    ellipse all round is a candidate too (``_open_ring``: a ring a pixel wide, broken somewhere); ``hollow=False`` returns those hull candidates only (a second,
    costlier pass after the clean rings of the same binary failed). ``max_residual`` (default ``params.max_fit_residual``)
    loosens the ellipse test in the image for rings of 40 px and more, for lenses that bend a ring's image away from an
    ellipse: the detector then tests the fit again in the undistorted view. ``contours`` reuses
    ``find_contours(binary)`` from an earlier pass over the same binary. ``work`` (the search's ``afford(step)``
    and ``outlines(n)``) is charged each outline tested (``budget.COST``: ``fit``, ``cut_fit`` for one cut by the
    border); once it refuses, the outlines left are not tested. ``edges`` (left, top, right, bottom) says which
    sides of the binary are the frame's edges (default: all): an outline that reaches only the other sides (a
    crop's inside edges) is not a cut ring. ``max_px`` (level-0 px): outlines whose box is larger are not tested.
    ``occluded`` (level-0 px: the ring's size that a board region's hole says): an outline that is not a clean
    hollow ring, ``OCCLUDED_MIN_PX`` or larger and 0.6-1.5 times that size, may be a ring broken where something
    lies across it (a hand on the board): a C, its outer and inner arcs nested ellipses (``_occluded_ring``).
    ``frame_edge`` (uint8, the binary's shape; with ``partial``): nonzero where the frame's edge runs inside the binary
    (a patch resampled from the frame, whose corner lies off the frame): an outline touching it is cut there as by
    the binary's own border.
    """
    if frame_edge is not None and np.shape(frame_edge) != np.shape(binary):
        raise ValueError(f"frame_edge must be a mask of the binary's shape {np.shape(binary)}, got "
                         f"{np.shape(frame_edge)}")
    max_res = params.max_fit_residual if max_residual is None else float(max_residual)
    contours, hier = find_contours(binary) if contours is None else contours
    if hier is None:
        return []
    hier = hier[0]
    scale = float(2**level)
    min_px = params.min_ring_px / scale
    max_box = math.inf if max_px is None else max_px / scale
    out: list[RingCandidate] = []
    H, W = binary.shape
    if not hollow and not hull and not partial:
        return out
    # early filter: outer boundaries (no parent), long enough, with a hole (unless cut rings or hulls are wanted)
    lengths = np.fromiter(map(len, contours), np.int64, len(contours))
    # a ring a pixel or so wide (a pattern thinner than MBZIRC's) is often broken for a pixel: no hole
    thin = params.proportions.thin_ring
    keep = outer_contours(lengths, hier, params.min_contour_points, partial or hull or thin)
    if occluded and not (partial or hull or thin):
        # outlines without a hole too, long enough to be a broken ring OCCLUDED_MIN_PX across (its two arcs):
        # the many short ones of a region's noise are not looked at
        long_ = outer_contours(lengths, hier, max(params.min_contour_points,
                                                  int(2 * max(OCCLUDED_MIN_PX, 0.6 * occluded) / scale)), True)
        keep = np.union1d(keep, long_)
    ox, oy = offset
    arcs: list = []  # a thin ring's pieces (``_arc_rings``)
    for i in keep:
        cnt = contours[i]
        child = hier[i, 2]
        x, y, w, h = cv2.boundingRect(cnt)
        if max(w, h) < min_px or max(w, h) > max_box:
            continue
        inside = x > 1 and y > 1 and x + w < W - 1 and y + h < H - 1
        res_lim = max_res if max(w, h) * scale >= 40 else params.max_fit_residual  # bent: large rings only
        if inside and frame_edge is not None and partial and frame_edge[y:y + h, x:x + w].any() \
                and frame_edge[cnt[:, 0, 1], cnt[:, 0, 0]].any():
            # reaches the frame's edge inside the binary: a cut ring if its arcs say so, and also tested as any
            # other outline (a whole ring that touches the edge)
            if work is not None and not work.afford("cut_fit"):
                break
            got = _partial_ring(cnt[:, 0, :].astype(np.float64), W, H, params, res_lim, frame_edge=frame_edge)
            if got is not None:
                pts, ell, res = got
                out.append(RingCandidate(pts * scale + [ox, oy], _to_level0(ell, scale, ox, oy), res, 0.5, level,
                                         partial=True, edge_cut=True))
        if not inside and not partial:
            continue  # cut by the border, and no cut rings wanted
        if not inside and edges is not None and not ((edges[0] and x <= 1) or (edges[1] and y <= 1)
                                                     or (edges[2] and x + w >= W - 1) or (edges[3] and y + h >= H - 1)):
            continue  # cut by a crop's inside edge only
        broken = bool(occluded) and inside and max(OCCLUDED_MIN_PX, 0.6 * occluded) <= max(w, h) * scale \
            <= 1.5 * occluded
        if work is not None:
            step = "cut_fit" if not inside or broken else "fit" if child >= 0 or thin or (hull and max(w, h) <= 40) \
                else None  # a broken ring's arcs: as many fits as a cut ring's
            if step is not None and not work.afford(step):
                break  # the budget is spent: no more outlines are tested
        if not inside:
            if partial:
                got = _partial_ring(cnt[:, 0, :].astype(np.float64), W, H, params, res_lim)
                if got is not None:
                    pts, ell, res = got
                    out.append(RingCandidate(pts * scale + [ox, oy], _to_level0(ell, scale, ox, oy), res, 0.5, level,
                                             partial=True))
                elif child >= 0:
                    cand = _border_hollow_ring(cnt, contours, hier, child, params, res_lim, W, H)
                    if cand is not None:
                        pts, ell, res, frac, cut = cand
                        out.append(RingCandidate(pts * scale + [ox, oy], _to_level0(ell, scale, ox, oy), res, frac,
                                                 level, partial=cut))
            continue  # cut by the border
        if child >= 0:
            cand = _hollow_ring(cnt, contours, hier, child, params, res_lim)
            if hollow and params.quadrant_rings and max(w, h) * scale >= QUADRANT_MIN_PX \
                    and (work is None or work.afford("fit")):
                # the ring inside a larger dark shape joined to it (its outline, if an ellipse, is that shape's)
                q = _quadrant_ring(contours, hier, child, float(w * h), params, res_lim)
                if q is not None and (cand is None or not _same_ellipse(cand[1], q[1], QUADRANT_SAME)):
                    pts, ell, res, frac = q
                    out.append(RingCandidate(pts * scale + [ox, oy], _to_level0(ell, scale, ox, oy), res, frac, level))
            if cand is not None:
                if hollow:
                    pts, ell, res, frac = cand
                    out.append(RingCandidate(pts * scale + [ox, oy], _to_level0(ell, scale, ox, oy), res, frac, level))
                continue
            broken = broken and not thin  # a ring broken open whose cross joins it: the quadrants still holes
        if broken and hollow:
            got = _occluded_ring(cnt[:, 0, :].astype(np.float64), params, res_lim)
            if got is not None:
                pts, ell, res = got
                out.append(RingCandidate(pts * scale + [ox, oy], _to_level0(ell, scale, ox, oy), res,
                                         params.proportions.inner ** 2, level))
                continue
        if thin and hollow and len(cnt) >= params.min_contour_points:
            got = _open_ring(cnt[:, 0, :].astype(np.float64), params, res_lim)
            if got is not None:
                ell, res = got
                out.append(RingCandidate(cnt[:, 0, :] * scale + [ox, oy], _to_level0(ell, scale, ox, oy), res,
                                         params.proportions.inner ** 2, level))
                continue
            arcs.append((len(cnt), (x, y, x + w, y + h), cnt[:, 0, :].astype(np.float64)))
        if hull and max(w, h) <= 40:
            got = _hull_ring(cnt, binary, params, res_lim)
            if got is not None:
                hp, ell, res, white = got
                out.append(RingCandidate(hp * scale + [ox, oy], _to_level0(ell, scale, ox, oy), res, white, level))
    for pts, ell, res in _arc_rings(arcs, params, max_res):
        out.append(RingCandidate(pts * scale + [ox, oy], _to_level0(ell, scale, ox, oy), res,
                                 params.proportions.inner ** 2, level))
    return out


#: ``_arc_rings``: at most this many pieces (the longest) are paired
_MAX_ARCS = 48


def _arc_rings(arcs: list, params: DetectorParams, max_res: float) -> list:
    """Thin rings broken into two pieces: ``(points, ellipse, residual)`` of each pair of outlines (``arcs``:
    ``(length, box, points)``) that together are one ellipse around 60 % of its circumference or more.

    A ring a pixel wide, blurred, is often broken in two places; each piece alone is too short an arc to be
    trusted. Pairs whose joint box is much larger than either piece, or too oblique, are not fitted; each piece
    joins one ring at most, the best-fitting pair first.
    """
    if len(arcs) < 2:
        return []
    arcs = sorted(arcs, key=lambda a: -a[0])[:_MAX_ARCS]
    pairs = []
    for i in range(len(arcs)):
        _, (ax0, ay0, ax1, ay1), pa = arcs[i]
        side_a = max(ax1 - ax0, ay1 - ay0)
        for j in range(i + 1, len(arcs)):
            _, (bx0, by0, bx1, by1), pb = arcs[j]
            uw, uh = max(ax1, bx1) - min(ax0, bx0), max(ay1, by1) - min(ay0, by0)
            side = max(uw, uh)
            if side > 1.6 * max(side_a, bx1 - bx0, by1 - by0) or side > params.max_axis_ratio * min(uw, uh):
                continue
            if side < params.min_ring_px:
                continue
            pts = np.concatenate([pa, pb])
            got = _open_ring(pts, params, max_res)
            if got is not None:
                pairs.append((got[1], i, j, pts, got[0]))
    out, used = [], set()
    for res, i, j, pts, ell in sorted(pairs, key=lambda q: q[0]):
        if i in used or j in used:
            continue
        used.update((i, j))
        out.append((pts, ell, res))
    return out


#: most of a board blob's ring disk that may be as bright as the board (the pattern darkens 55% of it)
_BLOB_MAX_FILL = 0.9

@lru_cache(maxsize=8)
def _unit_circle(n: int) -> np.ndarray:
    """``n`` points (N, 2) evenly spaced on the unit circle (read-only, made once per ``n``)."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    out = np.column_stack([np.cos(a), np.sin(a)])
    out.setflags(write=False)
    return out


def ellipse_points(ell, n: int = 32) -> np.ndarray:
    """``n`` points (N, 2) evenly spaced in angle on the ellipse ``((cx, cy), (w, h), angle_deg)`` (cv2 convention:
    full axes)."""
    (cx, cy), (w, h), ang = ell
    t = np.radians(ang)
    c, s = np.cos(t), np.sin(t)
    unit = _unit_circle(n)
    u, v = unit[:, 0] * (w / 2), unit[:, 1] * (h / 2)
    out = np.empty((n, 2))
    out[:, 0] = cx + c * u - s * v
    out[:, 1] = cy + s * u + c * v
    return out


def _principal_variances(m: dict) -> tuple[float, float, float]:
    """Variances along the principal axes of OpenCV moments ``m`` (major, minor) and the major axis' direction
    (rad): the closed form for a symmetric 2x2."""
    sxx, sxy, syy = m["mu20"] / m["m00"], m["mu11"] / m["m00"], m["mu02"] / m["m00"]
    half, dev = (sxx + syy) / 2, float(np.hypot((sxx - syy) / 2, sxy))
    return half + dev, half - dev, 0.5 * float(np.arctan2(2 * sxy, sxx - syy))


def _hull_board_sides(m: dict) -> tuple[float, float, float]:
    """A board's sides (longer, shorter; in the hull's pixels) and the longer one's direction (rad) from the
    OpenCV moments of its blob's convex hull: a square of side ``s`` has variance ``s**2 / 12`` along each axis,
    and the hull runs through the boundary pixels' centres, half a pixel inside each side."""
    var_major, var_minor, t = _principal_variances(m)
    return float(np.sqrt(12 * var_major) + 1), float(np.sqrt(12 * max(var_minor, 0.0)) + 1), t


def board_blob_candidates(gray: np.ndarray, box: tuple[int, int, int, int], params: DetectorParams, *,
                          quantile: float = 0.99, work=None) -> list[RingCandidate]:
    """Ring hypotheses from the boards themselves: the brightest compact blobs of a region.

    A board clipped white over a bright car roof merges with the roof in the board binary, and its small
    ring, blurred into the white, leaves no ring outline. The board is still the brightest thing there:
    pixels within ``params.blob_margin`` of the region's 99th percentile (at most 250) form blobs; a
    compact one (solid, no more oblique than 3:1) of a board's size for a ring from ``min_ring_px`` to
    twice the closing band gives the board's sides from its convex hull's second moments (a square of side
    ``s`` has variance ``s**2 / 12`` along each axis), and the ring is the ellipse ``board_ring_ratio`` of them
    on the blob's centroid, unless nine tenths of that ellipse are as bright as the board (a plain bright blob: the
    ring and the cross darken over half of it, and a tenth even when blurred into a clipped board). In level-0
    pixels, largest board first. ``work`` (the search's ``afford(step)`` and ``outlines(n)``) is charged a ``fit``
    for each blob of a board's size tested; once it refuses, the blobs left are not tested.
    """
    x0, y0, x1, y1 = box
    crop = gray[y0:y1, x0:x1]
    if crop.size == 0:
        return []
    hist = np.cumsum(cv2.calcHist([np.ascontiguousarray(crop)], [0], None, [256], [0, 256]).ravel())
    p99 = int(np.searchsorted(hist, quantile * hist[-1]))  # the 99th percentile's gray level
    # the pixels at or above the level (an integer image: above the level's ceiling less one), as 0 / 1
    b = cv2.threshold(crop, math.ceil(min(250.0, p99 - params.blob_margin)) - 1, 1, cv2.THRESH_BINARY)[1]
    contours, _ = cv2.findContours(b, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if work is not None:
        work.outlines(len(contours))
    ratio = params.board_ring_band
    lo, hi = params.min_ring_px / ratio, 2 * params.closing_max_px / ratio
    out = []
    # a pattern with less ink than MBZIRC's (thinner strokes) leaves more of the disk as bright as the board
    max_fill = 1.0 - (1.0 - _BLOB_MAX_FILL) * params.proportions.ink_scale
    # the outline of a blob s px across has at least 2 (s - 1) points: shorter ones are specks
    contours = [c for c in contours if len(c) >= 2 * (lo - 1)]
    wh = bounding_boxes(contours)[:, 2:]
    side, short = wh.max(axis=1), wh.min(axis=1)
    for i in np.flatnonzero((side >= lo) & (side <= hi) & (side <= 3 * short)):
        if work is not None and not work.afford("fit"):
            break
        cnt = contours[i]
        hull = cv2.convexHull(cnt)
        m = cv2.moments(hull)
        if m["m00"] <= 0 or cv2.contourArea(cnt) < 0.85 * m["m00"]:
            continue  # not solid: not a board
        side_major, side_minor, t = _hull_board_sides(m)
        if side_minor <= 1:
            continue  # a line of pixels: no width
        a, b_ = side_major / 2 * ratio, side_minor / 2 * ratio  # the ring's semi-axes
        mx, my = m["m10"] / m["m00"], m["m01"] / m["m00"]
        # the ring and cross cover over half the ring's disk: a blob bright over nine tenths of it is no board
        # (drawn in a window around it: the crop may be the whole frame, with hundreds of blobs)
        r = int(np.ceil(max(a, b_))) + 2
        wx0, wy0 = max(int(mx) - r, 0), max(int(my) - r, 0)
        wx1, wy1 = min(int(mx) + r + 2, b.shape[1]), min(int(my) + r + 2, b.shape[0])
        disk = np.zeros((wy1 - wy0, wx1 - wx0), np.uint8)
        cv2.ellipse(disk, ((mx - wx0, my - wy0), (2 * a, 2 * b_), np.degrees(t)), 1, -1)
        n = cv2.countNonZero(disk)
        if n == 0 or cv2.countNonZero(cv2.bitwise_and(b[wy0:wy1, wx0:wx1], disk)) > max_fill * n:
            continue
        ell = ((float(mx + x0), float(my + y0)), (float(2 * a), float(2 * b_)), float(np.degrees(t)))
        out.append(RingCandidate(ellipse_points(ell), ell, 0.0, 0.5, 0))
    out.sort(key=lambda c: -c.major_px)
    return out


#: ``board_hole_candidates``: ring hypotheses from this size (major axis, full-resolution px) ...
_HOLE_RING_PX = (6.0, 24.0)
#: ... the ring's outer edge beyond the hole's (half-resolution px)
HOLE_RING_GROW = 1.0


def board_hole_candidates(bright: np.ndarray, box: tuple[int, int, int, int], *,
                          grow: float = HOLE_RING_GROW, work=None) -> list[RingCandidate]:
    """Ring hypotheses from the holes of a small board's bright blob: the dark ring and cross inside it.

    A grey board a few pixels across on a dark car roof is brighter than the roof but not than the ground
    around the car, and its ring, 8-12 px across, joins the board's edge in the full-resolution binary: no
    outline of its own. In a narrow-block bright binary at half resolution (``bright``) the board is a blob
    and its ring and cross a hole: the hole's second moments give its ellipse (a filled ellipse of semi-axis
    ``a`` has variance ``a**2 / 4`` along it; OpenCV's outline of a hole runs through the centres of the blob's
    pixels around it, half a pixel outside the hole). The ring's outer edge lies ``grow`` half-resolution pixels
    beyond the hole's (default ``HOLE_RING_GROW``: at half resolution the ring's edge blurs into the board's white
    margin by about the blur's width, and the threshold cuts the hole inside it). ``box`` is the region
    (full-resolution px); rings of 6-24 px (full resolution) are kept, as level-0 candidates, largest first. The
    caller snaps and verifies them. ``work`` (the search's ``afford(step)`` and ``outlines(n)``) is charged a
    ``hole_ring`` for each hole measured; once it refuses, the holes left are not.
    """
    x0, y0, x1, y1 = (v // 2 for v in box)
    crop = np.ascontiguousarray(bright[y0:y1, x0:x1])
    if crop.size == 0:
        return []
    contours, hierarchy = cv2.findContours(crop, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
    if work is not None:
        work.outlines(len(contours))
    if hierarchy is None:
        return []
    lo, hi = _HOLE_RING_PX
    out = []
    for cnt, (_, _, _, parent) in zip(contours, hierarchy[0]):
        if parent < 0:
            continue  # an outer outline, not a hole
        if work is not None and not work.afford("hole_ring"):
            break
        m = cv2.moments(cnt)
        if m["m00"] < 2:
            continue
        var_major, var_minor, t = _principal_variances(m)
        a = max(2 * np.sqrt(var_major) - 0.5, 0.5) + grow  # the ring's semi-axes, half-resolution px
        b = max(2 * np.sqrt(max(var_minor, 0.0)) - 0.5, 0.5) + grow
        t = np.degrees(t)
        # half-resolution pixel i covers full-resolution pixels 2i and 2i + 1
        cx, cy = 2 * (m["m10"] / m["m00"] + x0) + 0.5, 2 * (m["m01"] / m["m00"] + y0) + 0.5
        ell = ((float(cx), float(cy)), (float(4 * a), float(4 * b)), float(t))  # full-resolution diameters
        if lo <= 4 * a <= hi:
            out.append(RingCandidate(ellipse_points(ell), ell, 0.0, 0.5, 0))
    out.sort(key=lambda c: -c.major_px)
    return out


#: ``board_hull_candidates``: blobs this large (bounding box' longer side, full-resolution px) may be boards
HULL_BOARD_PX = (8.0, 30.0)


def board_hull_candidates(bright: np.ndarray, params: DetectorParams, *, camera: fisheye.CameraModel | None = None,
                          max_blobs: int | None = None, work=None) -> list[RingCandidate]:
    """Ring hypotheses centred on the board-sized blobs of a narrow-block bright binary at half resolution.

    A grey board a few pixels across on a dark car roof is a blob of such a binary, but its white margin
    is about a pixel wide there: the blob is often open on one side (no hole, ``board_hole_candidates``
    has nothing) while its convex hull still covers the board. The hull's centroid is the board's centre,
    hence the ring's; its second moments give the board's sides (as in ``board_blob_candidates``), and the
    ring is ``params.board_ring_ratio`` of them. Blobs whose bounding box is ``HULL_BOARD_PX``
    (full-resolution px) and no more oblique than 3:1 are boards; the ``max_blobs`` with the largest hulls
    (default ``params.hull_max_blobs``) are kept, and rings from ``params.min_ring_px`` to
    ``params.model_max_px`` (the sizes that leave no outline of their own).

    Each board gives the hull's own ellipse and, with a ``camera``, the shape a level ring has at that
    pixel under a camera looking straight down (``level_ring.level_ring_shape``): at half resolution a
    blob a few pixels across says little about its shape, the lens says more, a tilted drone less.
    In level-0 pixels, largest board first (its hypotheses in that order). The caller snaps and verifies.
    ``work`` (the search's ``afford(step)`` and ``outlines(n)``) is charged a ``fit`` for each board-sized blob
    measured; once it refuses, the blobs left are not.
    """
    n_max = params.hull_max_blobs if max_blobs is None else max_blobs
    if n_max <= 0 or bright.size == 0:
        return []
    contours, _ = cv2.findContours(bright, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if work is not None:
        work.outlines(len(contours))
    if not contours:
        return []
    lo, hi = HULL_BOARD_PX[0] / 2, HULL_BOARD_PX[1] / 2  # half-resolution px
    ratio = params.board_ring_band
    wh = bounding_boxes(contours)[:, 2:]
    side, short = wh.max(axis=1), wh.min(axis=1)
    boards = []
    for i in np.flatnonzero((side >= lo) & (side <= hi) & (side <= 3 * short)):  # a cheap first cut: board-sized boxes
        if work is not None and not work.afford("fit"):
            break
        m = cv2.moments(cv2.convexHull(contours[i]))
        if m["m00"] <= 0:
            continue
        side_major, side_minor, t = _hull_board_sides(m)
        # the ring in full-resolution px (half-resolution pixel i covers full-resolution 2i and 2i + 1)
        major, minor = 2 * side_major * ratio, 2 * side_minor * ratio
        if not params.min_ring_px <= major <= params.model_max_px:
            continue
        boards.append((m["m00"], 2 * m["m10"] / m["m00"] + 0.5, 2 * m["m01"] / m["m00"] + 0.5, major, minor,
                       float(np.degrees(t))))
    boards.sort(key=lambda b: -b[0])
    boards = boards[:n_max]
    if not boards:
        return []
    if camera is not None:
        level = zip(*level_ring_shape(camera, np.array([[b[1], b[2]] for b in boards])))
    else:
        level = ((np.nan, np.nan) for _ in boards)
    out = []
    for (_, cx, cy, major, minor, ang), (r, a) in zip(boards, level):
        ells = [((float(cx), float(cy)), (float(major), float(minor)), ang)]
        if np.isfinite(r):
            ells.insert(0, ((float(cx), float(cy)), (float(major), float(major * r)), float(a)))
        out += [RingCandidate(ellipse_points(e), e, 0.0, 0.5, 0) for e in ells]
    return out
