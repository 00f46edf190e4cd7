"""A shadow's edge across the pattern: the patch divided by its board's own white, pixel by pixel.

The drone's shadow (or a glare spot) makes one part of the board far darker (or brighter) than the rest, and the
levels of a patch, one dark and one white for the whole ring, then read the shadowed board as ink. The ink's
strokes are narrow (a fifth of the ring's radius on MBZIRC's pattern); a grey-level closing with a disk wider than
them leaves the board without its ink: its white under the light as it falls. The patch divided by that (and
scaled back to the board's brightest white) shows the pattern at one contrast on both sides of the shadow's edge.
"""

from __future__ import annotations

import copy

import cv2
import numpy as np

from .rectify import Patch
from .proportions import Proportions

__all__ = ["SHADED_RATIO", "is_shaded", "normalized"]

#: a patch is shaded when the board just outside the ring (1.06-1.3 ring radii) is this many times brighter in its
#: 90th percentile than in its 10th (an evenly lit board: 1.0-1.2; the drone's shadow across it: 2-4)
SHADED_RATIO = 1.6


def is_shaded(p: Patch) -> bool:
    """Whether the board around the ring is lit unevenly (``SHADED_RATIO``)."""
    sel = (p.radius > 1.06) & (p.radius < 1.3) & p.valid
    if np.count_nonzero(sel) < 16:
        return False
    lo, hi = np.percentile(p.img[sel], (10, 90))
    return hi >= SHADED_RATIO * max(lo, 1.0)


def normalized(p: Patch, shape: Proportions) -> Patch:
    """A copy of the patch whose gray levels are divided by the board's local white (a closing with a disk
    about 2.5 strokes wide, then smoothed), scaled so that the brightest white is where it was."""
    stroke = max(2.0 * shape.bar_half, 1.0 - shape.inner) * p.R  # the widest stroke, patch px
    k = 2 * int(round(1.25 * stroke)) + 1
    img = p.img.astype(np.float32)
    fill = float(np.percentile(p.img[p.valid], 90)) if p.valid.any() else 255.0
    img[~p.valid] = fill  # off the frame: board-white, no edge
    white = cv2.morphologyEx(img, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    white = cv2.GaussianBlur(white, (0, 0), 0.25 * k)
    top = float(np.percentile(white[p.valid], 95)) if p.valid.any() else 255.0
    out = copy.copy(p)
    out.img = np.clip(img / np.maximum(white, 1.0) * top, 0, 255).astype(np.uint8)
    return out
