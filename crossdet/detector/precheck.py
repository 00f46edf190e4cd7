"""Candidate precheck: a cheap ring-contrast test in image pixels, and a small outline snapped onto the ring nearby."""

from __future__ import annotations

import cv2
import numpy as np

from ._precheck_kernels import ellipse_ring_score, ring_contrast
from .candidates import RingCandidate, ellipse_points

__all__ = []




def _snap_shape(gray: np.ndarray, ell, *, turn_deg: float = 8.0, squeeze: float = 0.1):
    """A snapped tiny ellipse's shape fitted to the ring: its axes turned by up to twice ``turn_deg`` degrees
    and its minor axis scaled by up to ``1 +- squeeze`` twice (``DetectorParams.snap_shape_turn_deg``,
    ``snap_shape_squeeze``), where the ring (``_smooth_ring_contrast``)
    is darker against the white outside it. The outline of a ring 8-12 px across is often off in shape by as much
    (a drone tilted away from level turns and squeezes it), and its strokes, a pixel wide, then fall off the
    hypothesis' annulus."""
    best, score = ell, _smooth_ring_contrast(gray, ell)
    for _ in range(2):
        (x, y), (w, h), ang = start = best
        for turn in (-turn_deg, 0.0, turn_deg):
            for f in (1.0 - squeeze, 1.0, 1.0 + squeeze):
                if turn == 0.0 and f == 1.0:
                    continue
                e = ((x, y), (w * f, h) if w <= h else (w, h * f), ang + turn)
                sc = _smooth_ring_contrast(gray, e)
                if sc > score:
                    best, score = e, sc
        if best is start:
            break
    return best


_SNAP_MAX_AXIS_RATIO = 3.0  #: a snapped ring this oblique is not tried (its bars would be a pixel or less)
_SNAP_RATIOS = np.array([0.84, 0.92, 1.0, 1.08, 1.16])  #: sizes tried when snapping an outline onto a ring
_SNAP_COS = np.cos(np.linspace(0, 2 * np.pi, 24, endpoint=False))
_SNAP_SIN = np.sin(np.linspace(0, 2 * np.pi, 24, endpoint=False))
def _scaled(cand: RingCandidate, ratio: float) -> RingCandidate:
    """The candidate's ellipse scaled about its centre by ``ratio``, its outline 32 points on that ellipse."""
    (cx, cy), (w, h), ang = cand.ellipse
    ell = ((cx, cy), (w * ratio, h * ratio), ang)
    return RingCandidate(ellipse_points(ell), ell, cand.residual, cand.hole_fraction, cand.level)


_SPOKES = np.linspace(0, 2 * np.pi, 24, endpoint=False)
_RADII = np.array([0.92, 0.97, 1.12, 1.2])
#: a ring a pixel or so wide (``Proportions.thin_ring``): its outline runs along it, the ring samples straddle it
_THIN_RADII = np.array([0.96, 1.01, 1.12, 1.2])
_UC = np.outer(_RADII, np.cos(_SPOKES))  # (4, 24) unit-circle samples at the four radii
_US = np.outer(_RADII, np.sin(_SPOKES))
_THIN_UC = np.outer(_THIN_RADII, np.cos(_SPOKES))
_THIN_US = np.outer(_THIN_RADII, np.sin(_SPOKES))


def _smooth_ring_contrast(gray, ellipse) -> float:
    """``ring_score`` of the ellipse itself: the mean over 24 spokes, sampled bilinearly."""
    (cx, cy), (w, h), ang = ellipse
    return float(ellipse_ring_score(gray, float(cx), float(cy), float(w), float(h), float(ang), _SNAP_COS, _SNAP_SIN))


def _ring_contrast_ok(gray: np.ndarray, ellipse, need: float, *, thin: bool = False) -> bool:
    """Cheap early test in image pixels: dark on the contour's ellipse, brighter just outside (24 spokes; for
    rings up to 40 px the bilinear ``ring_score`` may pass it instead), and, for small rings, a dark centre where
    the bars cross. ``thin``: a ring a pixel or so wide, sampled on both sides of its outline."""
    (cx, cy), (w, h), ang = ellipse
    uc, us = (_THIN_UC, _THIN_US) if thin else (_UC, _US)
    ring_c, centre_c = ring_contrast(gray, float(cx), float(cy), float(w), float(h), float(ang), uc, us)
    # a small ring's nearest-pixel samples are a pixel or so apart: at 10-15 px a shift of the ellipse by a third of
    # a pixel can fail them where the bilinear mean of the ring still shows it
    if ring_c < need and not (max(w, h) <= 40 and _smooth_ring_contrast(gray, ellipse) >= need):
        return False
    if max(w, h) > 40:
        return True  # large rings: perspective moves the ellipse centre off the crossing; verified later
    # the bars cross at the centre: it is dark too (a lone ring, a tyre or a blob of noise mostly is not)
    return centre_c >= need


_ARM_ANGLES = np.linspace(0, 2 * np.pi, 48, endpoint=False)


def _ellipse_samples(gray: np.ndarray, ellipse, r: float) -> np.ndarray:
    """Gray levels (bilinear) at 48 angles on the ellipse scaled by ``r`` about its centre."""
    (cx, cy), (w, h), ang = ellipse
    t = np.radians(ang)
    c, s = np.cos(t), np.sin(t)
    u, v = r * np.cos(_ARM_ANGLES) * (w / 2), r * np.sin(_ARM_ANGLES) * (h / 2)
    x = (cx + c * u - s * v).astype(np.float32)[None]
    y = (cy + s * u + c * v).astype(np.float32)[None]
    return cv2.remap(gray, x, y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)[0].astype(np.float64)


def _arm_crossings(gray: np.ndarray, ellipse, *, r: float = 0.6) -> int:
    """How many dark runs cross the ellipse scaled by ``r`` (0.6 ring radii: the bars' four arms, 0.2 radii wide,
    cross it; a lone ring, a tyre or a dark disk has none or one), dark meaning below the midpoint of the ring
    (0.9 radii) and the white outside it (1.2 radii), medians of 48 samples each."""
    thr = 0.5 * (np.median(_ellipse_samples(gray, ellipse, 0.9)) + np.median(_ellipse_samples(gray, ellipse, 1.2)))
    dark = _ellipse_samples(gray, ellipse, r) < thr
    if dark.all():
        return 1
    return int(np.count_nonzero(dark & ~np.roll(dark, 1)))

