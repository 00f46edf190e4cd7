"""A shadow's edge across the pattern: the patch divided by its board's own white, pixel by pixel; glare on it:
the patch stretched between its local ink and white levels.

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

__all__ = ["GLARE_GREY_INK", "GLARE_WHITE", "SHADED_RATIO", "SHADE_DISKS", "is_glared", "is_shaded", "normalized",
           "stretched"]

#: a patch is shaded when the board just outside the ring (1.06-1.3 ring radii) is this many times brighter in its
#: 90th percentile than in its 10th (an evenly lit board: 1.0-1.2; the drone's shadow across it: 2-4)
SHADED_RATIO = 1.6
#: ``normalized``: the closings' disks tried, in strokes across. 2.5: the board's white under a shadow's edge or
#: a broad shadow; 1.6: also under the drone's rotor disks and body, about twice a stroke across on a drone as
#: wide as the ring (the strokes, narrower than the disk, are still taken out of the white)
SHADE_DISKS = (2.5, 1.6)


#: ``is_glared``: the board's white at least this gray level (clipped by the glare) ...
GLARE_WHITE = 245.0
#: ... and the ring's ink this share of the white or more (ink on a board in even light: 0.05-0.3), or the
#: ring's band partly as light as the board (its 90th percentile 0.6 of the contrast above the ink)
GLARE_GREY_INK = 0.35


def is_glared(p: Patch, lv) -> bool:
    """Whether glare lies on the patch: the board clipped white (``GLARE_WHITE``) and the ring's ink grey under it
    (``GLARE_GREY_INK``), or part of the ring's band washed out to the board's white. ``lv``: the patch's
    ``PatchLevels``."""
    if lv.white < GLARE_WHITE:
        return False
    if lv.dark >= GLARE_GREY_INK * lv.white:
        return True
    band = (p.radius > 0.82) & (p.radius < 0.98) & p.valid
    if np.count_nonzero(band) < 16:
        return False
    return float(np.percentile(p.img[band], 90)) >= lv.dark + 0.6 * lv.contrast


def is_shaded(p: Patch) -> bool:
    """Whether the board around the ring is lit unevenly (``SHADED_RATIO``)."""
    sel = (p.radius > 1.06) & (p.radius < 1.3) & p.valid
    if np.count_nonzero(sel) < 16:
        return False
    lo, hi = np.percentile(p.img[sel], (10, 90))
    return hi >= SHADED_RATIO * max(lo, 1.0)


def normalized(p: Patch, shape: Proportions, *, disk: float = SHADE_DISKS[0]) -> Patch:
    """A copy of the patch whose gray levels are divided by the board's local white (a closing with a disk
    ``disk`` strokes wide, then smoothed), scaled so that the brightest white is where it was."""
    stroke = max(2.0 * shape.bar_half, 1.0 - shape.inner) * p.R  # the widest stroke, patch px
    k = 2 * int(0.5 * disk * stroke) + 1  # the widest odd disk within ``disk`` strokes: what is wider stays white
    img = p.img.astype(np.float32)
    fill = float(np.percentile(p.img[p.valid], 90)) if p.valid.any() else 255.0
    img[~p.valid] = fill  # off the frame: board-white, no edge
    white = cv2.morphologyEx(img, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    white = cv2.GaussianBlur(white, (0, 0), 0.25 * k)
    top = float(np.percentile(white[p.valid], 95)) if p.valid.any() else 255.0
    out = copy.copy(p)
    out.img = np.clip(img / np.maximum(white, 1.0) * top, 0, 255).astype(np.uint8)
    return out


def stretched(p: Patch, shape: Proportions) -> Patch:
    """A copy of the patch at one contrast everywhere: each pixel between the ink and the white near it (a grey-level
    erosion with a disk as wide as a quadrant's white, and a closing with one 2.5 strokes wide, both smoothed),
    scaled to 0-255. Glare adds light to the ink and the white alike, and clips the white: divided by the white the
    ink stays grey, between the two local levels it is black again."""
    stroke = max(2.0 * shape.bar_half, 1.0 - shape.inner) * p.R
    k_hi = 2 * int(round(1.25 * stroke)) + 1
    k_lo = 2 * int(round(0.45 * shape.inner * p.R)) + 1  # a quadrant's white, the widest between two strokes
    img = p.img.astype(np.float32)
    fill = float(np.percentile(p.img[p.valid], 90)) if p.valid.any() else 255.0
    img[~p.valid] = fill
    white = cv2.morphologyEx(img, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k_hi, k_hi)))
    ink = cv2.erode(img, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k_lo, k_lo)))
    white = cv2.GaussianBlur(white, (0, 0), 0.25 * k_hi)
    ink = cv2.GaussianBlur(ink, (0, 0), 0.25 * k_lo)
    out = copy.copy(p)
    out.img = np.clip((img - ink) / np.maximum(white - ink, 8.0) * 255.0, 0, 255).astype(np.uint8)
    return out
