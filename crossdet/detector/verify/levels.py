"""A ring's patch read as ring and board levels, and the sampling grids the cross tests share."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
import numpy as np

from fisheye import MBZIRC

from ..params import DetectorParams
from ..proportions import Proportions, proportions
from ..rectify import Patch, _radius
from ..threshold import threshold
from ._levels_kernels import annulus_levels

__all__ = ["CLIPPED_WHITE", "CrossEvidence", "INNER", "PATCH_RADIUS", "PatchLevels", "faint_floor", "patch_levels"]


#: canonical ring radius (px) per variant
PATCH_RADIUS = {"closing": 14, "thinning": 24, "lines": 22}

INNER = 0.74  # cross tips at 0.76, ring inner edge at 0.80 (in ring radii; ``Proportions.inner_disk``)
MBZIRC_PROPORTIONS = proportions(MBZIRC)


def patch_radius(variant: str, shape: Proportions) -> int:
    """Canonical ring radius (px) of a variant's patch: ``PATCH_RADIUS``, larger for bars narrower than MBZIRC's
    (up to twice, so that a bar spans a pixel or more of the patch)."""
    return int(round(PATCH_RADIUS[variant] * min(2.0, max(1.0, 1.0 / shape.bar_scale))))
@dataclass(frozen=True)
class PatchLevels:
    dark: float
    white: float
    threshold: float
    contrast: float
    ring_fill: float  #: fraction of the ring annulus darker than the threshold


@dataclass(frozen=True)
class CrossEvidence:
    angles: tuple[float, float]  #: bar directions (rad) in patch coordinates
    center: tuple[float, float]  #: first centre estimate, patch pixels (x, y)
    evidence: float
    bars: int = 2                #: bars seen clearly (1: the other faded on a clipped board, ``verify_faint``)
    fitted: bool = False         #: ``center`` is already the fitted crossing (``verify_model``)


def patch_levels(p: Patch, shape: Proportions = MBZIRC_PROPORTIONS) -> PatchLevels | None:
    """Black ring vs white board levels in the patch (the ring sampled in ``shape.ring_band``, the board inside
    within ``shape.inner_disk``); None if there is no ring-on-white."""
    lo, hi = shape.ring_band
    n_ring, n_out, n_in, dark, white_out, white_in, below = annulus_levels(p.img, p.radius, p.valid,
                                                                           shape.inner_disk, lo, hi)
    if n_ring < 8 or n_out < 8 or n_in < 8:
        return None
    white = float(min(white_out, white_in))
    return PatchLevels(float(dark), white, 0.5 * (dark + white), white - float(dark), below / n_ring)


@lru_cache(maxsize=64)
def _unit_disk(n: int, R: int, rmax: float) -> np.ndarray:
    out = _radius(n, R) < rmax
    out.setflags(write=False)
    return out


def _disk(p: Patch, rmax: float) -> np.ndarray:
    """Valid patch pixels within ``rmax`` ring radii of the centre."""
    d = _unit_disk(p.n, p.R, float(rmax))
    return d if p.valid.all() else d & p.valid


@lru_cache(maxsize=8)
def _grid(n: int):
    yy, xx = np.mgrid[0:n, 0:n]
    return xx.ravel().astype(np.float32), yy.ravel().astype(np.float32)


@lru_cache(maxsize=8)
def _grid_angle(n: int) -> np.ndarray:
    """Each pixel's direction (rad) from the centre of an ``n`` x ``n`` patch, raveled (as ``_grid``)."""
    xs, ys = _grid(n)
    c = (n - 1) / 2.0
    out = np.arctan2(ys - c, xs - c)
    out.setflags(write=False)
    return out


def _ang_dist(a: np.ndarray, b: float) -> np.ndarray:
    return np.abs((a - b + np.pi) % (2 * np.pi) - np.pi)


#: a board is clipped (saturated) from this gray level on: there a whole bar may fade
CLIPPED_WHITE = 240.0


def faint_floor(params: DetectorParams, white: float) -> float:
    """The faint test's contrast floor (gray levels) on a board whose white is ``white``: ``params.faint_min_contrast``,
    or ``params.clipped_min_contrast`` on a clipped board (``CLIPPED_WHITE`` or above), whose noise the clipping
    halves."""
    return params.clipped_min_contrast if white >= CLIPPED_WHITE else params.faint_min_contrast
