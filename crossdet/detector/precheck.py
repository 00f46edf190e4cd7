"""Candidate precheck: a cheap ring-contrast test in image pixels, and a small outline snapped onto the ring nearby."""

from __future__ import annotations

import math

import numpy as np

import fisheye
from fisheye.kernels import remap_linear

from ._precheck_kernels import ellipse_ring_score, ring_contrast
from ._rectify_kernels import project_patch_points
from .candidates import RingCandidate, ellipse_points

__all__ = ["ring_precheck", "view_precheck"]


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


#: rings over this many px (major axis): sharp outlines, their centre often off the crossing (perspective)
_LARGE_PX = 40


def _ring_contrast_ok(gray: np.ndarray, ellipse, need: float, *, thin: bool = False) -> bool:
    """Cheap early test in image pixels: dark on the contour's ellipse, brighter just outside (24 spokes; for
    rings up to 40 px the bilinear ``ring_score`` may pass it instead), and, for small rings, a dark centre where
    the bars cross. ``thin``: a ring a pixel or so wide, sampled on both sides of its outline."""
    (cx, cy), (w, h), ang = ellipse
    uc, us = (_THIN_UC, _THIN_US) if thin else (_UC, _US)
    ring_c, centre_c = ring_contrast(gray, float(cx), float(cy), float(w), float(h), float(ang), uc, us)
    # a small ring's nearest-pixel samples are a pixel or so apart: at 10-15 px a shift of the ellipse by a third of
    # a pixel can fail them where the bilinear mean of the ring still shows it
    if ring_c < need and not (max(w, h) <= _LARGE_PX and _smooth_ring_contrast(gray, ellipse) >= need):
        return False
    if max(w, h) > _LARGE_PX:
        return True  # large rings: perspective moves the ellipse centre off the crossing; verified later
    # the bars cross at the centre: it is dark too (a lone ring, a tyre or a blob of noise mostly is not)
    return centre_c >= need


def ring_precheck(gray: np.ndarray, cand: RingCandidate, params, *, small: bool) -> bool:
    """Whether a whole ring's hypothesis is worth its patch, from cheap tests in image pixels: its ring darker than
    the white outside it (``params.small_precheck_contrast`` for the closing band, ``faint_min_contrast`` for a
    thin ring's strokes; over ``_LARGE_PX``, ``large_precheck_contrast``; between, half ``min_contrast``), and over
    20 px (``_LARGE_PX`` for bars thinner than MBZIRC's, a pixel or less below) ``precheck_min_arms`` of the bars'
    arms across its inner disk (``_arm_crossings``)."""
    p, shape = params, params.proportions
    if small:
        need = p.faint_min_contrast if shape.thin_ring else p.small_precheck_contrast
    else:  # a large ring has a sharp outline: its image samples see the ring as the patch will
        need = p.large_precheck_contrast if cand.major_px > _LARGE_PX else 0.5 * p.min_contrast
    if not _ring_contrast_ok(gray, cand.ellipse, need, thin=shape.thin_ring):
        return False
    arms_from = _LARGE_PX if shape.thin_bars else 20
    return not (p.precheck_min_arms and cand.major_px > arms_from
                and _arm_crossings(gray, cand.ellipse) < p.precheck_min_arms)


#: the arms test's samples: the ring (0.9 radii), the white outside it (1.2) and the circle the arms cross (0.6)
_ARM_RADII = (0.9, 1.2, 0.6)
_ARM_SAMPLES = 48


def _arm_crossings(gray: np.ndarray, ellipse, *, r: float = 0.6) -> int:
    """How many dark runs cross the ellipse scaled by ``r`` (0.6 ring radii: the bars' four arms, 0.2 radii wide,
    cross it; a lone ring, a tyre or a dark disk has none or one), dark meaning below the midpoint of the ring
    (0.9 radii) and the white outside it (1.2 radii), medians of 48 samples each (bilinear, in one remap)."""
    (cx, cy), (w, h), ang = ellipse
    pts = np.concatenate([ellipse_points(((cx, cy), (k * w, k * h), ang), _ARM_SAMPLES)
                          for k in (_ARM_RADII[0], _ARM_RADII[1], r)])
    return _dark_runs(*_samples(gray, pts).reshape(3, _ARM_SAMPLES))


def _samples(gray: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Gray levels (float64) at the points ``pts`` (N, 2): bilinear, edge pixels replicated
    (``fisheye.kernels.remap_linear``), the coordinates rounded to float32 first."""
    xy = np.ascontiguousarray(pts.T, dtype=np.float32)  # rows x and y: two C-contiguous (1, N) maps
    g = np.empty((1, xy.shape[1]), np.uint8)
    remap_linear(gray, xy[0:1], xy[1:2], g, True)
    return g[0].astype(np.float64)


def _view_unit(thin: bool) -> np.ndarray:
    """The unit-circle samples (N, 2) of ``view_precheck``: the image precheck's 24 spokes at each ring radius
    (``_UC``, ``_US``; thin: ``_THIN_UC``, ``_THIN_US``), then the arms test's 48 at each of ``_ARM_RADII``."""
    uc, us = (_THIN_UC, _THIN_US) if thin else (_UC, _US)
    a48 = np.linspace(0, 2 * np.pi, _ARM_SAMPLES, endpoint=False)
    r = np.repeat(_ARM_RADII, a48.size)
    arms = np.column_stack([r * np.tile(np.cos(a48), len(_ARM_RADII)), r * np.tile(np.sin(a48), len(_ARM_RADII))])
    out = np.concatenate([np.column_stack([uc.ravel(), us.ravel()]), arms])
    out.setflags(write=False)
    return out


_VIEW_UNIT = {thin: _view_unit(thin) for thin in (False, True)}


def _median(a: np.ndarray) -> float:
    """The median of a 1-D array of even length (``np.median``'s value, without its overhead)."""
    k = a.size // 2
    q = np.partition(a, (k - 1, k))
    return 0.5 * (q[k - 1] + q[k])


def view_precheck(gray: np.ndarray, view, ell_v, major_px: float, params) -> bool:
    """``ring_precheck`` of a whole ring over ``_LARGE_PX`` whose outline is not an ellipse in the image (a large
    ring bent by the lens near the fisheye's rim, which ``ring_precheck``'s image ellipse would miss): the same
    ring contrast (``params.large_precheck_contrast``; medians over 24 spokes, sampled bilinearly) and arms
    (``precheck_min_arms``), sampled on its ellipse ``ell_v`` in the virtual view ``view`` and mapped back to the
    image. Smaller rings pass (their tests are the patch's)."""
    if major_px <= _LARGE_PX:
        return True
    p = params
    (cx, cy), (w, h), ang = ell_v
    t = math.radians(ang)
    c, s = math.cos(t), math.sin(t)
    unit = _VIEW_UNIT[bool(p.proportions.thin_ring)]
    M = np.array([[c * w / 2, -s * h / 2, cx], [s * w / 2, c * h / 2, cy], [0.0, 0.0, 1.0]])  # unit circle -> ellipse
    cam = getattr(view.geo, "camera", None)
    if view.R is not None and isinstance(cam, fisheye.KannalaBrandt):  # compiled: view -> ray -> lens, one call
        px = np.empty_like(unit)
        project_patch_points(M, unit, view.R, float(view.f), cam.K, cam.D, float(cam.theta_max), px)
    else:
        px = view.to_pixels(unit @ M[:2, :2].T + M[:2, 2])
    g = _samples(gray, px)
    n = _SPOKES.size
    if _median(np.maximum(g[2 * n:3 * n], g[3 * n:4 * n])) - _median(np.minimum(g[:n], g[n:2 * n])) \
            < p.large_precheck_contrast:
        return False
    if not p.precheck_min_arms:
        return True
    return _dark_runs(*g[4 * n:].reshape(3, _ARM_SAMPLES)) >= p.precheck_min_arms


def _dark_runs(ring: np.ndarray, white: np.ndarray, arms: np.ndarray) -> int:
    """The arms test on its samples: how many runs of ``arms`` (a closed circle) are darker than the midpoint of the
    ``ring``'s and the ``white``'s medians (all dark: one)."""
    dark = arms < 0.5 * (_median(ring) + _median(white))
    if dark.all():
        return 1
    return int(np.count_nonzero(dark & ~np.roll(dark, 1)))
