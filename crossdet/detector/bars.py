"""The ``bars`` stage: a pattern seen so close that its ring is mostly out of the frame, found from its cross.

A ring cut by the border on a close view can leave too little arc for an outline to fit (a quarter of a ring
2,000 px across in a 640 x 360 frame), while the cross's bars, each about 0.2 ring radii wide, cross in plain
view. On a coarse pyramid level (x1/8, x1/4), where a close pattern's bars are a few pixels wide:

1. the *dark binary*: pixels darker than the middle of their neighbourhood's range, where that range is wide
   enough to be ink on white (``dark_binary``);
2. the *crossings*: local maxima of the binary's distance transform whose value is that of two bars crossing
   (at the crossing the largest dark disk has a radius of ``w / sqrt(2)`` for bars ``w`` wide);
3. the *arms* (``arms``): from a crossing, the dark runs along 72 rays make exactly four arms of a bar pattern's
   length (a bar's half-length over its width, from the pattern's proportions), opposite arms collinear (the
   image of a straight bar is straight, whatever the perspective) and crossing at 40 degrees or more; near the
   frame's edge three arms in view, the fourth the opposite of the one not collinear with another, leaving the
   frame (dark up to its edge);
4. *ink on white*: the bars' gray level at most ``BAR_TO_BOARD`` of the quadrants' between them (a ratio, so a
   shadow or glare across the pattern scales both sides alike), and of each quadrant's in view on its own: the
   lower quartile of its bisector's gray levels (``quadrant_levels``). The four quadrants of a pattern are its
   board's white; the ground between two boards, or beyond one board's edge, taken for a quadrant is not;
5. the *ring*: rays between the arms cross the quadrant's white, then the ring's dark band at about the arms'
   length, as wide as the pattern's ring is for its radius, in at least two quadrants; rays that find something
   else inside the frame count against it (``ring_points``);
6. the *centre*: the crossing of the two bars' axes, fitted to the middle of the bars' dark runs on a finer level
   (``refine_center``); those runs' widths are the bars', the wider at most ``MAX_BAR_WIDTH_RATIO`` times the
   other's (``bar_width_ratio``: two stripes of different widths crossing are not the pattern's bars).

It needs no camera: the tests are projective (straight bars stay straight) and the ratios are loose enough for
the foreshortening of a close, tilted view. A fisheye lens bends the bars a little over a few bar widths, within
the collinearity tolerance.

Limits: bars that cross at 60 degrees or less in the image (a close view tilted 45 degrees) merge around the
crossing on this level and are not followed; and the few ring points in view do not tell a circle from a square:
a window's cross of mullions in its dark frame, seen from so close that most of the frame is out of view, passes
(drawn, ``tests/detector/test_bars.py``). Two bars crossing without a ring, or one bar in a ring, do not. A
crossing at the frame's corner or within a pixel of its edge on this level (8 px at full resolution), or with the
ring in view in only one quadrant, is not found.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .proportions import Proportions

__all__ = ["BAR_TO_BOARD", "BarCross", "arms", "bar_crosses", "bar_samples", "bar_width_ratio", "crossing_points",
           "dark_binary", "four_arms", "quadrant_levels", "refine_center", "ring_ellipse", "ring_points"]

#: rays cast from a crossing
N_RAYS = 72
_ANGLES = np.arange(N_RAYS) * (2.0 * np.pi / N_RAYS)
_COS, _SIN = np.cos(_ANGLES), np.sin(_ANGLES)
#: samples per pixel along a ray
_STEP = 0.5
#: the bars' mean gray level is at most this share of the quadrants' (ink 0.04 on white 0.85 in linear light)
BAR_TO_BOARD = 0.6
#: ... and at least this many gray levels below it
MIN_BAR_DEPTH = 15.0
#: opposite arms collinear within this angle (degrees; a fisheye bends a close bar by a few)
MAX_BEND_DEG = 12.0
#: the two bars cross at this angle or more (degrees; 90 seen square-on)
MIN_CROSS_DEG = 40.0
#: the wider bar at most this many times as wide as the other (``bar_width_ratio``): the bars are printed alike,
#: and a board tilted 60 degrees (the ``perspective`` spec's steepest) foreshortens one bar's width to half the
#: other's at most (1 / cos 60); 10 % more for the measurement
MAX_BAR_WIDTH_RATIO = 2.2
#: arms left out of view: the crossing at least this many bar widths inside the frame
EDGE_MARGIN = 0.25
#: rays per quadrant searched for the ring, at these shares of the quadrant's angle
_RING_RAYS = (0.25, 0.375, 0.5, 0.625, 0.75)
#: rays between the arms that may find something other than the ring inside the frame
MAX_RING_MISSES = 6
#: ring points (inner edge) needed, in at least two quadrants
MIN_RING_POINTS = 4
#: the least and largest crossing disk radius (px, on the level searched; bars 4.2 to 12.7 px wide)
MIN_HALF, MAX_HALF = 3.0, 9.0


@dataclass(frozen=True)
class BarCross:
    """A cross found from its bars, in full-resolution pixels.

    Attributes
    ----------
    center : (float, float)
        The bars' crossing.
    width_px : float
        A bar's width, from the crossing's largest dark disk (``sqrt(2)`` times its radius; up to 40 % more than
        the drawn width on the blurred coarse level, where the corners between the bars fill in).
    angles : tuple of float
        The four arms' directions (radians, image axes, increasing).
    inner, outer : ndarray, shape (N, 2)
        Points found on the ring's inner and outer edges.
    ellipse : ((cx, cy), (w, h), angle_deg) or None
        The ring's outer ellipse (``ring_ellipse``).
    level : int
        The pyramid level it was found on.
    """

    center: tuple[float, float]
    width_px: float
    angles: tuple[float, float, float, float]
    inner: np.ndarray
    outer: np.ndarray
    ellipse: tuple | None
    level: int


def dark_binary(img: np.ndarray, *, window: int, min_range: float) -> np.ndarray:
    """1 where a pixel is darker than the middle of its ``window``-square neighbourhood's range (min to max), at
    most ``BAR_TO_BOARD`` of its brightest (ink, not a darker patch of ground), and that range is at least
    ``min_range`` gray levels (ink beside white), else 0 (uint8)."""
    ker = np.ones((window, window), np.uint8)
    hi = cv2.dilate(img, ker).astype(np.int16)
    lo = cv2.erode(img, ker).astype(np.int16)
    v = img.astype(np.int16)
    return ((2 * v < hi + lo) & (hi - lo >= min_range) & (v <= BAR_TO_BOARD * hi)).astype(np.uint8)


def crossing_points(binary: np.ndarray, img: np.ndarray, *, min_half: float, max_half: float, max_points: int,
                    pad: tuple[np.ndarray, np.ndarray, int] | None = None):
    """The bar crossings' likely centres: the distance transform's local maxima from ``min_half`` to ``max_half``
    px (a crossing's largest dark disk, ``w / sqrt(2)`` for bars ``w`` wide) around which the binary shows four
    dark arcs on circles of 1.6 and 1.3 bar widths (``four_arms``), largest first (ties in raster order), at most
    ``max_points``: ``(points (N, 2), values (N,))``. ``pad``: as ``four_arms`` takes it. Neighbours are all
    kept: the largest disk near a crossing may be a corner's of the bars' blurred edges, and the crossing itself
    the next one."""
    dt = cv2.distanceTransform(binary, cv2.DIST_L2, 3)
    peak = cv2.dilate(dt, np.ones((3, 3), np.uint8))
    ys, xs = np.nonzero((dt >= min_half) & (dt <= max_half) & (dt >= peak))
    vals = dt[ys, xs]
    keep = four_arms(binary, img, xs, ys, np.sqrt(2.0) * vals, pad=pad)
    xs, ys, vals = xs[keep], ys[keep], vals[keep]
    order = np.lexsort((xs, ys, -vals))[:max_points]  # largest first; ties in raster order
    return np.column_stack([xs[order], ys[order]]).astype(float).reshape(-1, 2), vals[order].astype(float)


#: ``four_arms``: samples per circle, and the circles' radii in bar widths
_CIRCLE_N = 36
#: (bars crossing at 60 degrees or less in the image merge on them, and such a view is missed; a third circle at
#: 2 widths, two of three needed, found none more of the rendered perspective frames and cost 70 % more)
_CIRCLE_RADII = (1.6, 1.3)
_CIRCLE_A = np.arange(_CIRCLE_N) * (2.0 * np.pi / _CIRCLE_N)
_CIRCLE_COS, _CIRCLE_SIN = np.cos(_CIRCLE_A)[None, None, :], np.sin(_CIRCLE_A)[None, None, :]
#: ... the largest share of a circle's samples in the frame that may be dark (four arms: 0.32-0.4)
_CIRCLE_MAX_DARK = 0.6
#: ... opposite arcs half a turn apart within this (degrees; ten per sample)
_CIRCLE_FACING_DEG = 30.0


def four_arms(binary: np.ndarray, img: np.ndarray, xs: np.ndarray, ys: np.ndarray, widths: np.ndarray, *,
              pad: tuple[np.ndarray, np.ndarray, int] | None = None) -> np.ndarray:
    """For each point: whether the binary has a cross's four dark arcs on both circles of ``_CIRCLE_RADII`` bar
    widths around it: four, or two to four where the circle leaves the frame (its arms may be outside), covering
    at most ``_CIRCLE_MAX_DARK`` of the circle's samples in the frame, ink on white (``img``'s mean gray level on
    the dark arcs at most ``BAR_TO_BOARD`` of the rest's, and ``MIN_BAR_DEPTH`` below it) and, four in the
    frame, opposite arcs facing each other within ``_CIRCLE_FACING_DEG`` (bool array). ``pad``:
    ``(padded(binary, m), img padded by m, m)`` with ``m`` at least the largest circle's radius, made once."""
    if not len(xs):
        return np.zeros(0, bool)
    if pad is None:
        m = int(math.ceil(max(_CIRCLE_RADII) * float(np.max(widths)))) + 1
        pad = (padded(binary, m), cv2.copyMakeBorder(img, m, m, m, m, cv2.BORDER_CONSTANT, value=0), m)
    pb, pi, m = pad
    r = np.asarray(_CIRCLE_RADII)[None, :, None] * np.asarray(widths, float)[:, None, None]  # (M, circles, 1)
    xi = (np.asarray(xs, np.intp)[:, None, None] + m) + np.rint(r * _CIRCLE_COS).astype(np.intp)
    yi = (np.asarray(ys, np.intp)[:, None, None] + m) + np.rint(r * _CIRCLE_SIN).astype(np.intp)
    v = pb[yi, xi]
    inside = v != _OUTSIDE
    dark = v == 1
    gray = pi[yi, xi].astype(np.int64)
    n_in = inside.sum(axis=2)
    n_dark = dark.sum(axis=2)
    n_white = n_in - n_dark
    bar = (gray * dark).sum(axis=2) / np.maximum(n_dark, 1)
    board = (gray * (inside & ~dark)).sum(axis=2) / np.maximum(n_white, 1)
    ink = (n_dark > 0) & (n_white > 0) & (board - bar >= MIN_BAR_DEPTH) & (bar <= BAR_TO_BOARD * board)
    ends = dark & ~np.roll(dark, -1, axis=2)  # dark arcs: their ends going round
    n_ends = ends.sum(axis=2)
    whole = n_in == _CIRCLE_N
    good = np.where(whole, n_ends == 4, (n_ends >= 2) & (n_ends <= 4)) & (n_dark <= _CIRCLE_MAX_DARK * n_in) & ink
    for i, c in zip(*np.nonzero(good & whole)):
        if good[i].all():  # the other circle passes too (or is checked next): facing arcs
            good[i, c] = _facing(dark[i, c], ends[i, c])
    return good.all(axis=1)


def _facing(dark: np.ndarray, ends: np.ndarray) -> bool:
    """Four dark arcs on a circle of ``_CIRCLE_N`` samples: whether the first and third, second and fourth face
    each other (their middles half a turn apart within ``_CIRCLE_FACING_DEG``)."""
    n = _CIRCLE_N
    stops = np.flatnonzero(ends)
    mids = []
    for e in stops:
        k = 0
        while dark[(e - k - 1) % n] and k < n:
            k += 1
        mids.append((e - k / 2.0) * 360.0 / n)
    mids.sort()
    for i in (0, 1):
        d = (mids[i + 2] - mids[i]) % 360.0
        if abs(d - 180.0) > _CIRCLE_FACING_DEG:
            return False
    return True


#: ``_runs``: the ray offsets (px) for integral centres, per ray length in samples
_OFFSETS: dict = {}
#: the value of the frame's outside in a padded binary
_OUTSIDE = 2


def _offsets(n: int) -> tuple[np.ndarray, np.ndarray]:
    if n not in _OFFSETS:
        r = np.arange(n) * _STEP
        _OFFSETS[n] = (np.rint(_COS[:, None] * r[None]).astype(np.intp),
                       np.rint(_SIN[:, None] * r[None]).astype(np.intp))
    return _OFFSETS[n]


def padded(binary: np.ndarray, margin: int) -> np.ndarray:
    """The binary inside a ``margin`` px border of ``_OUTSIDE`` (rays then need no bounds checks)."""
    return cv2.copyMakeBorder(binary, margin, margin, margin, margin, cv2.BORDER_CONSTANT, value=_OUTSIDE)


def _runs(pad: np.ndarray, margin: int, c, rmax: float):
    """Per ray (``N_RAYS``): the length (px) of the dark run that starts at the integral point ``c`` of a binary
    padded by ``margin`` px (``padded``), and whether it ends at the frame's edge."""
    n = max(1, min(int(math.ceil(rmax / _STEP)), int(margin / _STEP)))
    dx, dy = _offsets(n)
    v = pad[int(c[1]) + margin + dy, int(c[0]) + margin + dx]
    dark = v == 1
    stop = np.where(dark.all(axis=1), n - 1, np.argmin(dark, axis=1))
    return stop * _STEP, v[np.arange(N_RAYS), stop] == _OUTSIDE


def _arm_runs(is_arm: np.ndarray) -> list[tuple[int, int]]:
    """The circular runs of arm rays, as (first, last) ray indices."""
    if is_arm.all() or not is_arm.any():
        return []
    k0 = int(np.argmin(is_arm))  # a ray between arms: the runs start after it
    out, start, prev = [], None, None
    for j in range(1, N_RAYS + 1):
        i = (k0 + j) % N_RAYS
        if is_arm[i]:
            start = i if start is None else start
            prev = i
        elif start is not None:
            out.append((start, prev))
            start = None
    if start is not None:
        out.append((start, prev))
    return out


def arms(binary: np.ndarray, c, width: float, shape: Proportions, *, pad: tuple[np.ndarray, int] | None = None,
         edge_arm: bool = True):
    """The four arms of a cross of bars ``width`` px wide at ``c``: ``(angles, lengths, cut, edge)`` (radians, px,
    the arm reaches the frame's edge; ``edge``: one arm taken as out of view, see below) or None. An arm is a run
    of rays whose dark run is at least 0.58 of the pattern's bar half-length (1.2 bar widths where it leaves the
    frame) and at most its ring's outer radius and half again (a bar merged with the ring on a coarse level);
    opposite arms collinear within ``MAX_BEND_DEG``, the bars crossing at ``MIN_CROSS_DEG`` or more. ``c`` is
    integral (a pixel); ``pad``: ``(padded(binary, margin), margin)`` made once for many points.

    ``edge_arm``: a crossing near the frame's edge may show three arms, two of them one straight bar. The
    fourth is the third's opposite, taken as out of view where the ray that way is dark up to the frame's edge
    (``_edge_arms``). The crossing must then be ``EDGE_MARGIN`` bar widths inside the frame (on the edge itself,
    rays along the edge find any dark band that meets it). A T of dark stripes, whose ray to the missing arm
    meets white, is not a cross."""
    half_len = shape.tip / (2 * shape.bar_half)  # a bar's half-length, in bar widths (3.8 on MBZIRC's)
    reach = 1.0 / (2 * shape.bar_half)  # the ring's outer radius, in bar widths
    rmax = 1.5 * reach * width
    if pad is None:
        m = int(math.ceil(rmax)) + 1
        pad = (padded(binary, m), m)
    length, cut = _runs(pad[0], pad[1], c, rmax)
    is_arm = (length >= 0.58 * half_len * width) | (cut & (length >= 1.2 * width))
    runs = _arm_runs(is_arm)
    if len(runs) > 4:  # single rays along a dark edge
        runs = [g for g in runs if g[0] != g[1]]
    if len(runs) not in ((3, 4) if edge_arm else (4,)):
        return None
    found = []  # (angle, length, cut) per run
    for s, e in runs:
        n = (e - s) % N_RAYS + 1
        mid = (s + (n - 1) // 2) % N_RAYS
        found.append((float((_ANGLES[s] + (n - 1) / 2 * (2 * np.pi / N_RAYS)) % (2 * np.pi)),
                      float(length[mid]), bool(cut[mid])))
    bend = math.radians(MAX_BEND_DEG)
    longest = 1.5 * reach * width - 1
    if len(found) == 4:
        got = _cross(found, bend, longest)
        if got is not None or not edge_arm:
            return None if got is None else (*got, False)
    # three arms, or four of which one leaves the frame where the crossing's own dark reaches the frame's edge
    # (its direction is then that of the dark's last ray): the fourth from its opposite
    H, W = binary.shape
    if min(c[0], c[1], W - 1 - c[0], H - 1 - c[1]) < EDGE_MARGIN * width:
        return None  # a crossing on the frame's edge: rays along it find any dark band that meets the edge
    sets = [found] if len(found) < 4 else [found[:k] + found[k + 1:] for k in range(4) if found[k][2]]
    for seen in sets:
        full = _edge_arms(seen, length, cut, bend)
        got = None if full is None else _cross(full, bend, longest)
        if got is not None:
            return (*got, True)
    return None


def _cross(found: list[tuple[float, float, bool]], bend: float, longest: float):
    """Four arms ``(angle, length, cut)``: ``(angles, lengths, cuts)`` in increasing angle when opposite arms are
    collinear within ``bend`` (radians), the bars cross at ``MIN_CROSS_DEG`` or more, and no arm in view is
    ``longest`` px or more (a dark stripe, not a bar: no end in view); else None."""
    found = sorted(found)
    angles = [f[0] for f in found]
    for k in (0, 1):
        if abs((angles[k + 2] - angles[k]) % (2 * np.pi) - np.pi) > bend:
            return None
    crossing = (angles[1] - angles[0]) % np.pi
    if min(crossing, np.pi - crossing) < math.radians(MIN_CROSS_DEG):
        return None
    if any(L > longest for _, L, k in found if not k):
        return None
    return tuple(angles), [f[1] for f in found], [f[2] for f in found]


def _edge_arms(seen: list[tuple[float, float, bool]], length: np.ndarray, cut: np.ndarray, bend: float):
    """Three arms ``(angle, length, cut)`` in view: the four, the missing one ``(angle, length, True)`` leaving the
    frame at once, or None. Two of the three must be collinear within ``bend`` (radians), the fourth is the
    third's opposite, and the ray nearest it (``length``, ``cut`` per ray, as ``_runs`` gives them) must be dark
    up to the frame's edge."""
    for k in range(3):
        i, j = [m for m in range(3) if m != k]
        if abs((seen[j][0] - seen[i][0]) % (2 * np.pi) - np.pi) <= bend:
            a = (seen[k][0] + np.pi) % (2 * np.pi)
            ray = int(round(a / (2 * np.pi / N_RAYS))) % N_RAYS
            return seen + [(float(a), float(length[ray]), True)] if cut[ray] else None
    return None


def _rays(img: np.ndarray, c, angles, r0: float, r1: float) -> tuple[np.ndarray, np.ndarray]:
    """The gray levels on rays at ``angles`` from ``c``, ``r0`` to ``r1`` px every ``_STEP``: ``(levels, inside)``,
    one row per ray, ``inside`` marking the samples inside the frame (the others are the nearest edge pixel's)."""
    H, W = img.shape
    r = np.arange(r0, r1, _STEP)
    a = np.asarray(angles, float)
    xi = np.rint(c[0] + np.cos(a)[:, None] * r[None]).astype(np.int64)
    yi = np.rint(c[1] + np.sin(a)[:, None] * r[None]).astype(np.int64)
    ok = (xi >= 0) & (xi < W) & (yi >= 0) & (yi < H)
    return img[np.clip(yi, 0, H - 1), np.clip(xi, 0, W - 1)], ok


def _mean_along(img: np.ndarray, c, angles, r0: float, r1: float) -> float | None:
    """Mean gray level on rays at ``angles`` from ``r0`` to ``r1`` px (inside the frame); None if no sample."""
    v, ok = _rays(img, c, angles, r0, r1)
    return float(v[ok].mean()) if ok.any() else None


def quadrant_levels(img: np.ndarray, c, angles, r0: float, r1: float) -> list[float]:
    """The lower quartile of the gray levels on each quadrant's bisector from ``r0`` to ``r1`` px of the crossing
    ``c`` (``angles``: the four arms' directions), for the quadrants with 3 samples or more inside the frame.

    A quadrant of the pattern is its board's white up to the ring, so its quartile is the white's (0.23-0.45 of
    the bars' level on 20 close rendered views, a rendered drone's shadow over one quadrant included); a
    bisector that leaves a board for the ground beside it has the ground's.
    """
    v, ok = _rays(img, c, _bisectors(angles), r0, r1)
    return [float(np.percentile(row[m], 25)) for row, m in zip(v, ok) if np.count_nonzero(m) >= 3]


def _bisectors(angles) -> list[float]:
    return [angles[k] + 0.5 * ((angles[(k + 1) % 4] - angles[k]) % (2 * np.pi)) for k in range(4)]


def ring_points(binary: np.ndarray, c, width: float, angles, lengths, cuts, shape: Proportions):
    """The ring beyond the quadrants: ``(inner, outer)`` edge points (level px) or None.

    Five rays per quadrant (``_RING_RAYS``): past the crossing's dark (and any dark within half a bar width of
    it: its ragged edge on a coarse level), the quadrant's white, then a dark band starting at 0.75 of
    the ring's inner radius to its outer one (an arm merged with the ring on a coarse level reaches its outer
    edge) to 1.6 times its inner radius to the bars' tips, times the length of the quadrant's arms (or of the
    median arm when both are cut), and as wide as the ring is for its inner radius (0.32-2.4 times). A ray that
    meets a band of other proportions, or none before the frame's edge at 1.8 arm lengths or more, is a miss:
    more than ``MAX_RING_MISSES`` of them, fewer than ``MIN_RING_POINTS`` points or fewer than two quadrants
    with one, and it is no ring."""
    H, W = binary.shape
    whole = [L for L, k in zip(lengths, cuts) if not k]
    if not whole:
        return None
    median = float(np.median(whole))
    ratio = shape.inner / shape.tip  # the ring's inner edge over the bars' tips (1.05 on MBZIRC's)
    stroke = (1.0 - shape.inner) / shape.inner  # the ring's width over its inner radius (0.25 on MBZIRC's)
    rmax = 2.2 * ratio * median + (1.0 / (2 * shape.bar_half)) * width
    r = np.arange(0.0, rmax, _STEP)
    inner, outer, misses, quadrants = [], [], 0, 0
    for k in range(4):
        a0, gap = angles[k], (angles[(k + 1) % 4] - angles[k]) % (2 * np.pi)
        ref = [lengths[j] for j in (k, (k + 1) % 4) if not cuts[j]]
        ref_len = float(np.mean(ref)) if ref else median
        found = 0
        for f in _RING_RAYS:
            th = a0 + f * gap
            cs, sn = math.cos(th), math.sin(th)
            xi = np.rint(c[0] + cs * r).astype(np.int64)
            yi = np.rint(c[1] + sn * r).astype(np.int64)
            ins = (xi >= 0) & (xi < W) & (yi >= 0) & (yi < H)
            n_in = len(r) if ins.all() else int(np.argmin(ins))
            v = binary[yi[:n_in], xi[:n_in]] > 0
            j = 0
            while True:  # the crossing's dark, and any dark within half a bar width after it (its ragged edge)
                while j < n_in and v[j]:
                    j += 1
                e = j
                while e < n_in and not v[e]:
                    e += 1
                if e >= n_in or (e - j) * _STEP >= 0.5 * width:
                    break
                j = e
            j2 = e
            while e < n_in and v[e]:
                e += 1
            j3 = e
            if j2 >= n_in:
                if n_in == len(r) or r[n_in - 1] > 1.8 * ref_len:
                    misses += 1  # white far beyond where the ring should be
                continue
            r2 = r[j2]
            if not 0.75 * shape.inner * ref_len <= r2 <= 1.6 * ratio * ref_len:
                misses += 1
                continue
            if j3 < n_in:
                band = (r[j3] - r2) / r2
                if not 0.32 * stroke <= band <= 2.4 * stroke:
                    misses += 1
                    continue
                outer.append((c[0] + cs * r[j3], c[1] + sn * r[j3]))
            inner.append((c[0] + cs * r2, c[1] + sn * r2))
            found += 1
        quadrants += found > 0
    if misses > MAX_RING_MISSES or len(inner) < MIN_RING_POINTS or quadrants < 2:
        return None
    return np.array(inner, float).reshape(-1, 2), np.array(outer, float).reshape(-1, 2)


def ring_ellipse(inner: np.ndarray, outer: np.ndarray, shape: Proportions):
    """The ring's outer ellipse (``cv2.fitEllipse`` convention) fitted to its outer edge points, or to its inner
    ones grown by the pattern's outer-to-inner ratio; None with fewer than 5 points of either."""
    if len(outer) >= 5:
        pts, grow = outer, 1.0
    elif len(inner) >= 5:
        pts, grow = inner, 1.0 / shape.inner
    else:
        return None
    (x, y), (a, b), ang = cv2.fitEllipse(np.asarray(pts, np.float32))
    if not (np.isfinite([x, y, a, b, ang]).all() and min(a, b) > 0):
        return None
    return (float(x), float(y)), (float(a) * grow, float(b) * grow), float(ang)


def _bar_axis(img: np.ndarray, c, angle: float, width: float, reach: float, *, side: float = 1.5):
    """Points on a bar's axis: the middles of its dark run across the arm at 1.2 to ``reach`` px from ``c``, on
    profiles ``side`` bar widths to each side (cut short by the frame's edge), as ``(x, y, run width px)``."""
    H, W = img.shape
    cs, sn = math.cos(angle), math.sin(angle)
    nx, ny = -sn, cs
    span = np.arange(-side * width, side * width + _STEP, _STEP)
    mid = len(span) // 2
    out = []
    for d in np.linspace(1.2 * width, reach, 5):
        xi = np.rint(c[0] + cs * d + nx * span).astype(np.int64)
        yi = np.rint(c[1] + sn * d + ny * span).astype(np.int64)
        inside = (xi >= 0) & (xi < W) & (yi >= 0) & (yi < H)
        if not inside[mid]:
            continue
        lo_i, hi_i = mid, mid
        while lo_i > 0 and inside[lo_i - 1]:
            lo_i -= 1
        while hi_i < len(span) - 1 and inside[hi_i + 1]:
            hi_i += 1
        prof = img[yi[lo_i:hi_i + 1], xi[lo_i:hi_i + 1]].astype(float)
        lo, hi = prof.min(), prof.max()
        if hi - lo < MIN_BAR_DEPTH:
            continue
        dark = prof < 0.5 * (lo + hi)
        k = mid - lo_i
        if not dark[k]:
            continue  # the arm's middle is not on the bar here
        a = b = k
        while a > 0 and dark[a - 1]:
            a -= 1
        while b < len(dark) - 1 and dark[b + 1]:
            b += 1
        if a == 0 or b == len(dark) - 1:
            continue  # the run reaches the profile's end: not this bar's two edges
        m = 0.5 * (span[lo_i + a] + span[lo_i + b])
        out.append((c[0] + cs * d + nx * m, c[1] + sn * d + ny * m, float(span[lo_i + b] - span[lo_i + a]) + _STEP))
    return out


def bar_samples(img: np.ndarray, c, width: float, angles, lengths) -> list[list[tuple[float, float, float]]]:
    """Per bar (arms 0 and 2, arms 1 and 3): the ``(x, y, run width px)`` of the middles of its arms' dark runs on
    ``img`` (``_bar_axis``), what ``refine_center`` and ``bar_width_ratio`` measure."""
    return [[q for j in (k, k + 2) for q in _bar_axis(img, c, angles[j], width, max(1.5 * width, 0.8 * lengths[j]))]
            for k in (0, 1)]


def bar_width_ratio(img: np.ndarray, c, width: float, angles, lengths, *,
                    samples: list | None = None) -> float | None:
    """The wider bar's width over the narrower's (each the median dark run across its two arms, as
    ``refine_center`` samples them on ``img``), or None when a bar has no such run. The pattern's two bars are
    printed alike; measured 1.0-1.44 on the rendered close views, up to 1.9 on drawn views 1 m away tilted 35
    degrees (the bars' far ends are farther away). ``samples``: ``bar_samples(...)`` of the same arguments, if
    the caller has them."""
    bars = []
    for runs in bar_samples(img, c, width, angles, lengths) if samples is None else samples:
        if not runs:
            return None
        bars.append(float(np.median([w for *_, w in runs])))
    return max(bars) / min(bars)


def _fit_line(pts: np.ndarray):
    """Total-least-squares line through points: (point, unit direction)."""
    m = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - m)
    return m, vt[0]


def refine_center(img: np.ndarray, c, width: float, angles, lengths, *,
                  samples: list | None = None) -> tuple[float, float] | None:
    """The crossing of the two bars' axes on ``img`` (its own pixels): each axis a line fitted to the middles of
    its two arms' dark runs; None when an axis has fewer than three points or the crossing is more than a bar
    width from ``c``. ``samples``: ``bar_samples(...)`` of the same arguments, if the caller has them."""
    lines = []
    for runs in bar_samples(img, c, width, angles, lengths) if samples is None else samples:
        if len(runs) < 3:
            return None
        lines.append(_fit_line(np.array([q[:2] for q in runs])))
    (p0, d0), (p1, d1) = lines
    A = np.array([d0, -d1]).T
    if abs(np.linalg.det(A)) < 1e-6:
        return None
    s = np.linalg.solve(A, p1 - p0)
    x = p0 + s[0] * d0
    if math.hypot(x[0] - c[0], x[1] - c[1]) > width:
        return None
    return float(x[0]), float(x[1])


def bar_crosses(pyr: list[np.ndarray], levels, shape: Proportions, *, window: int, min_range: float,
                max_points: int, spend=None, edge_arms: bool = True) -> list[BarCross]:
    """The crosses found from their bars on the pyramid's ``levels`` (coarsest first), in full-resolution px.

    ``spend()``, if given, is asked before each crossing's arms are followed (False stops the search);
    ``window`` and ``min_range`` make the dark binary, ``max_points`` crossings per level are
    followed; ``edge_arms``: a crossing near the frame's edge may show three arms (``arms``'
    ``edge_arm``)."""
    out: list[BarCross] = []
    for L in levels:
        if L >= len(pyr):
            continue
        img = pyr[L]
        binary = dark_binary(img, window=window, min_range=min_range)
        # the circles' padding, small; the arms' (1.5 ring radii of the widest bars looked for) made when needed
        m = int(math.ceil(max(_CIRCLE_RADII) * math.sqrt(2.0) * MAX_HALF)) + 1
        pts, vals = crossing_points(binary, img, min_half=MIN_HALF, max_half=MAX_HALF, max_points=max_points,
                                    pad=(padded(binary, m), cv2.copyMakeBorder(img, m, m, m, m, cv2.BORDER_CONSTANT,
                                                                               value=0), m))
        fine = pyr[max(L - 2, 0)]
        margin = int(math.ceil(1.5 * (1.0 / (2 * shape.bar_half)) * math.sqrt(2.0) * MAX_HALF)) + 1
        pad = (padded(binary, margin), margin) if len(pts) else None
        found: list = []
        for (x, y), v in zip(pts, vals):
            if any((x - fx) ** 2 + (y - fy) ** 2 < 4 * fv * fv for fx, fy, fv in found):
                continue  # a crossing already found
            if spend is not None and not spend():
                return out
            c = (float(x), float(y))
            w = math.sqrt(2.0) * v
            got = arms(binary, c, w, shape, pad=pad, edge_arm=edge_arms)
            if got is None:
                continue
            angles, lengths, cuts, edge = got
            bar = _mean_along(img, c, angles, 0.0, 2.0 * w)
            board = _mean_along(img, c, _bisectors(angles), 1.5 * w, 3.0 * w)
            if bar is None or board is None or board - bar < MIN_BAR_DEPTH or bar > BAR_TO_BOARD * board:
                continue
            if any(bar > BAR_TO_BOARD * q for q in quadrant_levels(img, c, angles, 1.5 * w, 3.0 * w)):
                continue  # a "quadrant" of ground: the bars are the ground between boards
            ring = ring_points(binary, c, w, angles, lengths, cuts, shape)
            if ring is None:
                continue
            s = 2.0 ** L
            k = 2.0 ** min(L, 2)  # the finer level's pixels per coarse one
            fc, fw, fl = (c[0] * k, c[1] * k), w * k, [ln * k for ln in lengths]  # on the finer level
            samples = bar_samples(fine, fc, fw, angles, fl)  # both tests below measure the same runs
            sharp = refine_center(fine, fc, fw, angles, fl, samples=samples)
            if edge and sharp is None:
                continue  # an arm taken as out of view: the bars in view must show both their edges, straight
            ratio = bar_width_ratio(fine, fc, fw, angles, fl, samples=samples)
            if ratio is not None and ratio > MAX_BAR_WIDTH_RATIO:
                continue  # two dark stripes of different widths crossing, not the pattern's two bars
            center = (c[0] * s, c[1] * s) if sharp is None else (sharp[0] * s / k, sharp[1] * s / k)
            found.append((x, y, v))
            inner, outer = ring[0] * s, ring[1] * s
            out.append(BarCross(center, w * s, angles, inner, outer, ring_ellipse(inner, outer, shape), L))
    return out
