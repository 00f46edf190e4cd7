"""The whole-cross tests every variant shares: white quadrants between the bars, bars that stop at the ring."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ..rectify import Patch
from ..proportions import Proportions
from ._whole_kernels import white_away_from_lines
from .levels import INNER, MBZIRC_PROPORTIONS, PatchLevels, _ang_dist, _grid

__all__ = ["MIN_WHITE_QUADRANTS", "broken_arms", "continued_arms", "dark_margin", "dark_quadrants", "irregular_bars",
           "ring_gaps"]


#: share of the inner disk away from both bars that must be white (about 0.9 on a real pattern; a dark blob
#: inside an outline, e.g. a car's roof around a blank board, skeletonises to crossing lines too, at 0.2-0.45)
MIN_WHITE_QUADRANTS = 0.6  # the default of DetectorParams.min_white_quadrants, for the doctests below


def _quadrants_white(p: Patch, lv: PatchLevels, bars, shape: Proportions = MBZIRC_PROPORTIONS) -> float:
    """Share of the inner disk's valid pixels away from both bar lines (``(rho, theta)``: beyond a bar's width,
    at least 1.5 px) brighter than the ring/board midpoint: the white quadrants of the cross (about 0.9 on a real
    pattern). One compiled pass."""
    (rho1, t1), (rho2, t2) = bars[0], bars[1]
    away = max(0.2 * shape.bar_scale * p.R, min(0.2 * p.R, 1.5))
    white, count = white_away_from_lines(p.img, p.radius, p.valid, shape.inner_disk, float(np.cos(t1)), float(np.sin(t1)), float(rho1),
                                         float(np.cos(t2)), float(np.sin(t2)), float(rho2), away, float(lv.threshold))
    return white / count if count >= 8 else 0.0


#: ``continued_arms``: beyond the ring, these ring radii out (the board's white margin: the ring's outer edge is
#: at 1, the board's edge or dark frame from 1.33)
_BEYOND = (1.06, 1.25)


@lru_cache(maxsize=32)
def _annulus(n: int, R: int, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """The flat indices of an ``n`` x ``n`` patch's pixels ``lo``-``hi`` ring radii (``R`` px) from its centre, and
    their directions from it (read-only)."""
    xs, ys = _grid(n)
    c = (n - 1) / 2.0
    r = np.hypot(xs - c, ys - c) / R
    idx = np.flatnonzero((r > lo) & (r < hi))
    ang = np.arctan2(ys[idx] - c, xs[idx] - c)
    idx.setflags(write=False)
    ang.setflags(write=False)
    return idx, ang


def _in_view(p: Patch, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """``_annulus``' pixels of the patch that are in the frame: flat indices and directions."""
    idx, ang = _annulus(p.n, p.R, lo, hi)
    if p.valid.all():
        return idx, ang
    keep = p.valid.ravel()[idx]
    return idx[keep], ang[keep]


def continued_arms(p: Patch, lv: PatchLevels, angles: tuple[float, float], *, depth: float = 0.4) -> int:
    """How many of the cross's four arms go on beyond the ring.

    A pattern's bars stop at the ring's inner edge, and the board around the ring is white: beyond the ring
    (``_BEYOND`` radii), the sector along each arm is as bright as the sectors between the arms. The dark
    gaps between tiled boards, a line across the board or a cross larger than the ring hypothesised around it
    are darker along the arms. Sectors with fewer than 4 valid pixels (a ring cut by the border) count as
    stopping. ``angles`` are the bars' directions (patch coordinates, radians).
    """
    idx, ang = _in_view(p, *_BEYOND)  # only the annulus' pixels (a tenth of the patch)
    img = p.img.ravel()[idx]
    width = np.radians(12.0)
    n = 0
    for a in angles:
        for arm in (a, a + np.pi):
            dist = _ang_dist(ang, arm)
            on = dist < width
            off = np.abs(dist - np.pi / 4) < width
            if on.sum() < 4 or off.sum() < 4:
                continue
            if float(img[off].mean()) - float(img[on].mean()) > depth * lv.contrast:
                n += 1
    return n


def dark_quadrants(p: Patch, lv: PatchLevels, center, angles: tuple[float, float], *, depth: float = 0.4) -> int:
    """How many of the four quadrants between the bars (0.3-0.65 ring radii from the crossing, over 20 degrees
    from each bar) are not board-white: their mean below the white by more than 0.4 of the ring's contrast.

    A pattern's quadrants are white board (a shadow's edge may darken one); a hypothesis whose "cross" is a
    dark gap or another ring next to it has dark ones. Quadrants with fewer than 4 valid pixels do not count.
    ``center`` is the crossing in patch pixels, ``angles`` the bars' directions.
    """
    xs, ys = _grid(p.n)
    cx, cy = float(center[0]), float(center[1])
    # the pixels that can lie 0.3-0.65 radii from a crossing up to 0.45 radii off the patch centre, then exactly
    near, _ = _annulus(p.n, p.R, 0.0, 1.1)
    r = np.hypot(xs[near] - cx, ys[near] - cy) / p.R
    sel = (r > 0.3) & (r < 0.65) & p.valid.ravel()[near]
    idx = near[sel]
    a = np.arctan2(ys[idx] - cy, xs[idx] - cx)
    img = p.img.ravel()[idx]
    width = np.radians(25.0)  # half-width around the quadrant's middle: over 20 degrees from each bar at 90
    a1, a2 = float(angles[0]), float(angles[1])
    mids = []
    for b1 in (a1, a1 + np.pi):
        for b2 in (a2, a2 + np.pi):
            d = (b2 - b1 + np.pi) % (2 * np.pi) - np.pi
            mids.append(b1 + d / 2)  # halfway between two neighbouring arms
    n = 0
    for m in mids:
        q = _ang_dist(a, m) < width
        if q.sum() >= 4 and lv.white - float(img[q].mean()) > depth * lv.contrast:
            n += 1
    return n


#: ``broken_arms``: each arm in these bins of distance from the crossing (ring radii), within ``_ARM_HALF_WIDTH``
#: of the bar's centre line (the bar is 0.2 wide)
_ARM_BINS = ((0.2, 0.4), (0.4, 0.58), (0.58, 0.72))
_ARM_HALF_WIDTH = 0.08


def broken_arms(p: Patch, lv: PatchLevels, center, angles: tuple[float, float], *, depth: float = 0.3,
                shape: Proportions = MBZIRC_PROPORTIONS) -> int:
    """How many of the cross's four arms are not dark all along, from the crossing to the ring.

    A pattern's bars are ink from the crossing to the ring's inner edge; "bars" read from other edges (the arcs
    of other rings inside or across the ring, the gap between two boards) are dark only where those are. Each
    arm is cut into ``_ARM_BINS`` (within ``_ARM_HALF_WIDTH`` of its line on MBZIRC's bars, scaled to
    ``shape``'s); an arm is broken when one bin with at least 3 valid pixels is less than ``depth`` of the ring's
    contrast darker than the white. Meant for rings large enough that the bar angles are measured to a few
    degrees (the thinning and lines variants). A bar thinner than MBZIRC's (a pixel or two in the patch) is
    missed by an angle a degree or two off: there each arm is looked for within 3 degrees of its angle and 1.5 px
    of its line, and the darker half of that band's pixels counts.
    """
    xs, ys = _grid(p.n)
    dx, dy = (xs - float(center[0])) / p.R, (ys - float(center[1])) / p.R
    disk = (np.abs(dx) < 0.75) & (np.abs(dy) < 0.75) & p.valid.ravel()  # only the pixels the bins can hold
    dx, dy = dx[disk], dy[disk]
    img = p.img.ravel()[disk]
    need = depth * max(lv.contrast, 1.0)
    thin = shape.thin_bars
    half = _ARM_HALF_WIDTH * shape.bar_scale
    if thin:
        half = max(half, 1.5 / p.R)
    turns = _THIN_TURNS if thin else (0.0,)
    n = 0
    for a in angles:
        for sign in (1.0, -1.0):
            if not any(_arm_whole(dx, dy, img, a + turn, sign, half, lv.white, need, thin) for turn in turns):
                n += 1
    return n


#: a thin bar's arm is looked for at these turns (rad) from its measured angle
_THIN_TURNS = tuple(float(v) for v in np.radians([0.0, -1.0, 1.0, -2.0, 2.0, -3.0, 3.0]))


def _arm_whole(dx, dy, img, a: float, sign: float, half: float, white: float, need: float, darker_half: bool) -> bool:
    """Whether the arm at angle ``a`` (``sign``: which side of the crossing) is dark in every bin of
    ``_ARM_BINS`` with 3 pixels or more."""
    ca, sa = math.cos(a), math.sin(a)
    t = sign * (dx * ca + dy * sa)
    near = np.abs(-dx * sa + dy * ca) < half
    for lo, hi in _ARM_BINS:
        sel = near & (t > lo) & (t < hi)
        if sel.sum() < 3:
            continue
        v = img[sel]
        if darker_half:
            v = np.sort(v)[:max(2, len(v) // 2)]
        if white - float(v.mean()) < need:
            return False
    return True


#: ``ring_gaps``: the ring's band is judged in this many sectors around the patch centre
RING_SECTORS = 12


@lru_cache(maxsize=32)
def _sectors(n: int, R: int, lo: float, hi: float) -> np.ndarray:
    """Each ``_annulus`` pixel's sector (0 .. ``RING_SECTORS`` - 1, from -180 degrees; read-only)."""
    _, ang = _annulus(n, R, lo, hi)
    out = ((ang + np.pi) * (RING_SECTORS / (2 * np.pi))).astype(np.int64) % RING_SECTORS
    out.setflags(write=False)
    return out


def ring_gaps(p: Patch, lv: PatchLevels, shape: Proportions = MBZIRC_PROPORTIONS) -> int:
    """How many of the ring's ``RING_SECTORS`` sectors (``shape.ring_band``, the ones with 6 valid pixels or
    more) are under half ink: gaps in the ring.

    A pattern's ring is ink all round; so is the part of a cut ring in the frame. An outline hypothesised around
    two touching rings, or across a checkerboard, has its "ring" dark where it crosses their strokes and white
    between them: 2-3 sectors of 12 on the drawn adversarial frames, 0-1 on the rendered and real patterns the
    lines variant finds.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> n, R = 61, 25
    >>> yy, xx = np.mgrid[0:n, 0:n]
    >>> r = np.hypot(xx - 30, yy - 30) / R
    >>> img = np.where((r > 0.8) & (r < 1.0), 20, 220).astype(np.uint8)
    >>> lv = PatchLevels(20.0, 220.0, 120.0, 200.0, 1.0)
    >>> ring_gaps(SimpleNamespace(img=img, R=R, n=n, valid=np.ones((n, n), bool)), lv)
    0
    >>> img[:, 31:] = 220  # the right half of the ring gone
    >>> ring_gaps(SimpleNamespace(img=img, R=R, n=n, valid=np.ones((n, n), bool)), lv)
    6
    """
    idx, _ = _annulus(p.n, p.R, *shape.ring_band)
    sector = _sectors(p.n, p.R, *shape.ring_band)
    if not p.valid.all():
        keep = p.valid.ravel()[idx]
        idx, sector = idx[keep], sector[keep]
    dark = p.img.ravel()[idx] < lv.threshold
    count = np.bincount(sector, minlength=RING_SECTORS)
    ink = np.bincount(sector, weights=dark, minlength=RING_SECTORS)
    return int(np.sum((count >= 6) & (ink < 0.5 * count)))


def dark_margin(p: Patch, lv: PatchLevels) -> float:
    """The share of the board's margin just beyond the ring (``_BEYOND`` radii; its valid pixels) darker than the
    ring/board midpoint: 0-0.14 on the rendered and real patterns, 0.35 on a checkerboard read as one (its
    squares go on beyond the "ring"). 0 when fewer than 8 pixels of the margin are in view."""
    idx, _ = _in_view(p, *_BEYOND)
    if len(idx) < 8:
        return 0.0
    return float(np.mean(p.img.ravel()[idx] < lv.threshold))


#: ``irregular_bars``: each arm's profiles across it at these distances from the crossing (ring radii) ...
_PROFILE_AT = (0.25, 0.4, 0.55, 0.7)
#: ... each this far to either side of the bar's line (ring radii) ...
_PROFILE_HALF = 0.35
#: ... whose dark run nearest the line is centred on it within this (ring radii) and as wide as the bars' median
#: run within this share of it
_RUN_OFFSET, _RUN_WIDTH = 0.1, 0.5


def irregular_bars(p: Patch, lv: PatchLevels, center, angles: tuple[float, float]) -> float:
    """The share of the profiles across the cross's arms (``_PROFILE_AT`` from the crossing, the ones wholly in
    the frame) whose dark run is not the bar's: off its line or not its width (0 when there is no profile).

    A pattern's bar is straight and as wide all along. "Bars" read from the arcs of other rings crossing or
    touching the ring curve away from a straight line and widen where two arcs meet: on the drawn rings that the
    lines variant took for crosses, 0.38-0.88 of the profiles; on the rendered patterns it found, 0.5 at most
    (99 % at 0.33 or under). Each profile (every half pixel, ``_PROFILE_HALF`` ring radii to either side) takes the
    dark run (below ``lv.threshold``) nearest the line, or none; a profile is irregular when that run is centred
    more than ``_RUN_OFFSET`` ring radii off the line or its width is more than ``_RUN_WIDTH`` of the median run's
    away from it.

    >>> from types import SimpleNamespace
    >>> n, R = 61, 25
    >>> yy, xx = np.mgrid[0:n, 0:n]
    >>> img = np.full((n, n), 220, np.uint8)
    >>> img[np.abs(yy - 30) <= 2] = 20; img[np.abs(xx - 30) <= 2] = 20  # two straight bars
    >>> lv = PatchLevels(20.0, 220.0, 120.0, 200.0, 1.0)
    >>> patch = SimpleNamespace(img=img, R=R, n=n, valid=np.ones((n, n), bool))
    >>> irregular_bars(patch, lv, (30.0, 30.0), (0.0, np.pi / 2))
    0.0
    >>> img[:] = 220; img[np.abs(yy - 30) <= 2] = 20
    >>> img[np.abs(np.hypot(xx - 42, yy - 30) - 12) <= 2] = 20  # a small ring touching the line: the other "bar"
    >>> round(irregular_bars(patch, lv, (30.0, 30.0), (0.0, np.pi / 2)), 2)  # its profiles beyond 0.3 radii
    0.38
    """
    step = 0.5 / p.R
    span = np.arange(-_PROFILE_HALF, _PROFILE_HALF + 0.5 * step, step)
    mid = len(span) // 2
    n = p.n
    offs, widths = [], []
    for a in angles:
        ca, sa = math.cos(a), math.sin(a)
        for sign in (1.0, -1.0):
            for t in _PROFILE_AT:
                x = center[0] + (sign * t * ca - span * sa) * p.R
                y = center[1] + (sign * t * sa + span * ca) * p.R
                xi, yi = np.rint(x).astype(np.intp), np.rint(y).astype(np.intp)
                if xi.min() < 0 or yi.min() < 0 or xi.max() >= n or yi.max() >= n or not p.valid[yi, xi].all():
                    continue  # the profile leaves the frame: not judged
                dark = p.img[yi, xi] < lv.threshold
                idx = np.flatnonzero(dark)
                if not len(idx):
                    offs.append(math.inf)
                    widths.append(0.0)
                    continue
                k = int(idx[np.argmin(np.abs(idx - mid))])
                lo = hi = k
                while lo > 0 and dark[lo - 1]:
                    lo -= 1
                while hi < len(dark) - 1 and dark[hi + 1]:
                    hi += 1
                offs.append(abs(0.5 * (span[lo] + span[hi])))
                widths.append(float(span[hi] - span[lo]))
    if not offs:
        return 0.0
    w = np.asarray(widths)
    med = float(np.median(w))
    bad = (np.asarray(offs) > _RUN_OFFSET) | (np.abs(w - med) > _RUN_WIDTH * med)
    return float(np.mean(bad))
