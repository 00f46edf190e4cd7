"""Stage 1: adaptive threshold on an image pyramid (dark marker pixels -> 255)."""

from __future__ import annotations

import math

import cv2
import numpy as np

from .params import DetectorParams

__all__ = ["pyramid", "threshold", "levels_for_altitude"]


def pyramid(gray: np.ndarray, levels: int) -> list[np.ndarray]:
    """``[gray, pyrDown(gray), ...]``; pixel ``x`` of level ``L`` is at ``x * 2**L`` in level 0."""
    out = [gray]
    for _ in range(levels - 1):
        if min(out[-1].shape) < 32:
            break
        out.append(cv2.pyrDown(out[-1]))
    return out


def threshold(gray: np.ndarray, params: DetectorParams, *, prefilter: bool = False) -> np.ndarray:
    """Adaptive mean threshold, inverted: pixels darker than their block mean minus C are 255.

    The block size fixes the widest dark stroke segmented cleanly (about half
    the block); the pyramid level, chosen from the expected pattern size,
    keeps the ring width inside that range. This is the paper's "block size
    depends on the expected pattern size" at a constant per-pixel cost.
    ``prefilter`` adds a 3x3 Gaussian blur (used at full resolution, where
    sensor noise and JPEG texture would otherwise leave thousands of tiny
    contours; coarser levels are already smoothed by ``pyrDown``).
    """
    if prefilter:
        gray = cv2.GaussianBlur(gray, (3, 3), 0)
        return cv2.adaptiveThreshold(gray, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY_INV,
                                     params.fine_block_size, params.fine_offset)
    return cv2.adaptiveThreshold(gray, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY_INV,
                                 params.block_size, params.offset)


def levels_for_altitude(altitude_m: float | None, focal_px: float | None, params: DetectorParams) -> list[int]:
    """Pyramid levels to search: all when the altitude is unknown, else the one or two that fit.

    The ring's width (0.1 of its diameter) should be 1-4 px at the chosen level
    for a block of 11 px.
    """
    if altitude_m is None or focal_px is None:
        return list(range(params.pyramid_levels))
    diam_px = focal_px * params.ring_diameter_m / max(altitude_m, 1e-3)
    width_px = 0.1 * diam_px
    best = math.log2(max(width_px, 1e-6) / 2.5)
    lo = int(np.clip(math.floor(best), 0, params.pyramid_levels - 1))
    hi = int(np.clip(math.ceil(best), 0, params.pyramid_levels - 1))
    return sorted({lo, hi})
