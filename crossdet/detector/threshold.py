"""Stage 1: adaptive threshold on an image pyramid (dark marker pixels -> 255)."""

from __future__ import annotations

import math
from typing import NamedTuple

import cv2
import numpy as np

from ._regions import blob_stats, keep_near_bright, region_boxes
from .params import DetectorParams

__all__ = ["pyramid", "threshold", "fine_threshold", "bright_binary", "bright_blobs", "board_rois", "roof_blobs", "BoardRegion",
           "levels_for_altitude", "nadir_level", "ring_level", "ring_min_px"]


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


def fine_threshold(gray: np.ndarray, params: DetectorParams, *, bright: np.ndarray | None = None,
                   box: tuple[int, int, int, int] | None = None, margin: int = 3) -> np.ndarray:
    """Full-resolution threshold with the small block (paper: 5 px) for rings of 8-30 px.

    Unsmoothed, so a 1 px ring survives; isolated noise pixels (fewer than 3 dark
    pixels in their 3x3 neighbourhood) are removed, since each would be a contour
    of its own -- a one-pixel-wide ring keeps two neighbours along its curve. With ``bright`` (the
    half-resolution board binary) and ``box`` (the region ``gray`` was cut from, full-resolution pixels), only
    dark pixels near the board are kept: within ``margin`` half-resolution pixels of a bright one (the board and
    the dark ring and cross on it, wherever the board shows, even in fragments too small to be a region of their
    own). One compiled pass (``_regions.keep_near_bright``) after OpenCV's threshold.
    """
    b = cv2.adaptiveThreshold(gray, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY_INV,
                              params.fine_block_size, params.fine_offset)
    out = np.empty_like(b)
    if bright is None:
        keep_near_bright(b, b, 0, 0, 0, False, out)
    else:
        keep_near_bright(b, bright, box[1] // 2, box[0] // 2, int(margin), True, out)
    return out


class BoardRegion(NamedTuple):
    """A region around bright board blobs (``board_rois``)."""

    box: tuple[int, int, int, int]  #: (x0, y0, x1, y1), full-resolution pixels
    holed: bool                     #: a blob has a hole (the dark ring and cross inside a white board)
    hole_px: float = 0.0            #: the largest hole's bounding-box side (full-resolution px): the ring's size


def bright_binary(half: np.ndarray, params: DetectorParams) -> np.ndarray:
    """Half-resolution pixels brighter than their ``board_block_size`` block mean by ``board_offset`` (255)."""
    return cv2.adaptiveThreshold(half, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY,
                                 params.board_block_size, -params.board_offset)


def bright_blobs(bright: np.ndarray) -> tuple:
    """Per blob of a binary (8-connected nonzero pixels, in ``cv2.findContours``' order): box, speck, largest
    hole, has a hole (``_regions.blob_stats``; the same as from OpenCV's ``RETR_CCOMP`` contours, tested)."""
    H, W = bright.shape
    if W % 8 == 0:
        b = np.ascontiguousarray(bright, dtype=np.uint8)
    else:  # zero columns up to a multiple of 8: the runs are read 8 pixels at a time
        b = np.zeros((H, W + 8 - W % 8), np.uint8)
        b[:, :W] = bright
    return blob_stats(b, b.view(np.uint64), W)


def split_binary(bright: np.ndarray, boxes: list[tuple[int, int, int, int]]) -> np.ndarray:
    """The board binary inside ``boxes`` (its own pixels, ``(x0, y0, x1, y1)``) opened with a 3 x 3 square,
    zero elsewhere: a lane line or a roof's thin rim that joins a board to other bright things into one blob
    too large for a board region is cut off, and the board is a blob of its own again.

    >>> b = np.zeros((40, 60), np.uint8); b[5:25, 5:25] = 255; b[14, 25:55] = 255  # a board and a line
    >>> s = split_binary(b, [(0, 0, 60, 40)])
    >>> int(s[14, 40]), int(s[14, 10]), int(s.sum() // 255)
    (0, 255, 400)
    """
    out = np.zeros_like(bright)
    for x0, y0, x1, y1 in boxes:
        out[y0:y1, x0:x1] = cv2.morphologyEx(bright[y0:y1, x0:x1], cv2.MORPH_OPEN, _SPLIT_KERNEL,
                                             borderType=cv2.BORDER_CONSTANT, borderValue=0)
    return out


_SPLIT_KERNEL = np.ones((3, 3), np.uint8)
#: ``split_binary``'s boxes: a merged blob's box grown by this many of its pixels on each side
SPLIT_MARGIN = 2


#: ``roof_blobs``: at most this many blobs, largest first ...
ROOF_MAX_BLOBS = 4
#: ... each box grown by this many full-resolution px on each side
ROOF_MARGIN_PX = 8
#: ... and no blob longer than this many times its width (a lane line, a kerb, a car's side in grazing light: a
#: roof with a board on it is about as wide as long)
ROOF_MAX_ELONGATION = 4.0


def roof_blobs(bright: np.ndarray, params: DetectorParams, shape0: tuple[int, int], *,
               blobs: tuple | None = None) -> list[tuple[int, int, int, int]]:
    """Boxes (full-resolution ``(x0, y0, x1, y1)``) of the half-resolution bright binary's blobs too large for a
    board region (longer side over ``params.board_max_px``) and up to ``params.roof_blob_max_px``: a board merged
    with a bright car roof. Largest box first, at most ``ROOF_MAX_BLOBS``. ``blobs``: ``bright_blobs(bright)``,
    if the caller has it already.

    >>> b = np.zeros((120, 200), np.uint8); b[10:60, 10:150] = 255  # a roof
    >>> b[90:95, 10:20] = 255; b[100:104, 30:190] = 255  # a speck, a lane line
    >>> roof_blobs(b, DetectorParams(), (240, 400))
    [(12, 12, 308, 128)]
    """
    bx0, by0, bw, bh = (bright_blobs(bright) if blobs is None else blobs)[:4]
    side = 2 * np.maximum(bw, bh)
    keep = np.flatnonzero((side > params.board_max_px) & (side <= params.roof_blob_max_px)
                           & (np.maximum(bw, bh) <= ROOF_MAX_ELONGATION * np.minimum(bw, bh)))
    keep = keep[np.argsort(-(bw[keep] * bh[keep]), kind="stable")][:ROOF_MAX_BLOBS]
    H, W = shape0
    m = ROOF_MARGIN_PX
    return [(max(0, 2 * int(bx0[i]) - m), max(0, 2 * int(by0[i]) - m), min(W, 2 * int(bx0[i] + bw[i]) + m),
             min(H, 2 * int(by0[i] + bh[i]) + m)) for i in keep]


def board_rois(half: np.ndarray, params: DetectorParams, shape0: tuple[int, int], *,
               size_px: tuple[float, float] | None = None, bright: np.ndarray | None = None,
               large: list | None = None, scale: int = 2, min_hole_px: float = 0.0,
               merged: list | None = None, blobs: tuple | None = None) -> list[BoardRegion]:
    """Regions around small bright boards, most likely first (``BoardRegion``).

    A small pattern sits on a white board that is brighter than its surroundings:
    bright blobs of the half-resolution image (brighter than their 31 px block
    mean by ``board_offset``), compact and of board size, give the regions where
    the full-resolution, small-block threshold runs. This keeps the noisy
    full-resolution contour search off the rest of the frame. Blobs with a hole
    (the dark ring and cross inside a white board: the hole's size is the ring's) come first, then larger ones:
    the detector verifies region by region and can stop at the first pattern.
    ``size_px`` narrows the board sizes (full-resolution px) when the altitude is known;
    ``bright`` reuses ``bright_binary(half, params)``. ``large``, if given, receives the blobs too large
    for a region that have a hole of at least ``board_max_px / 4`` and 0.4-0.95 of the blob's size (a board
    close by, its ring 0.68 of its side: that ring is searched first at its own pyramid level), as
    ``BoardRegion``, largest hole first. ``scale`` is the input's pixel size in full-resolution pixels (2: half
    resolution; 4: quarter); ``min_hole_px`` keeps only blobs whose largest hole is at least that large
    (full-resolution px). ``merged``, if given, receives the boxes (in the input's pixels, grown by
    ``SPLIT_MARGIN``) of the blobs with a hole too large for a region, up to ``params.roof_blob_max_px``: a
    board joined to a bright roof or a lane line (``split_binary`` cuts it off). Regions that overlap or lie
    less than ``params.roi_merge_gap_px`` apart are merged, repeatedly (the pieces of a board that its dark ring
    splits into separate bright blobs in small or grazing views); a merged region keeps the higher priority and
    the larger hole. The sizing and merging are compiled (``_regions.region_boxes``). ``blobs``:
    ``bright_blobs(bright)``, if the caller has it already.
    """
    if bright is None:
        bright = bright_binary(half, params)
    H, W = shape0
    lo, hi = (params.board_min_px, params.board_max_px) if size_px is None else size_px
    if blobs is None:
        blobs = bright_blobs(bright)
    boxes, holed, area, hole, m, lboxes, lhole, n_large = region_boxes(
        *blobs, lo / scale, hi / scale, float(params.board_max_px), int(scale), int(W), int(H),
        float(min_hole_px), large is not None, int(params.roi_merge_gap_px))
    if merged is not None:
        bx0, by0, bw, bh, speck, _, has_hole = blobs
        big = np.maximum(bw, bh)
        keep = np.flatnonzero((speck == 0) & (has_hole != 0) & (big > hi / scale)
                              & (big <= params.roof_blob_max_px / scale))
        h, w = bright.shape
        g = SPLIT_MARGIN
        merged.extend((max(0, int(bx0[i]) - g), max(0, int(by0[i]) - g), min(w, int(bx0[i] + bw[i]) + g),
                       min(h, int(by0[i] + bh[i]) + g)) for i in keep)
    if large is not None:
        large.extend(BoardRegion(tuple(int(v) for v in lboxes[k]), True, float(lhole[k])) for k in range(n_large))
        large.sort(key=lambda r: -r.hole_px)
    # highest priority first ((holed, area), as merged); ties in order
    boxes, holed, area, hole = boxes[:m].tolist(), holed[:m].tolist(), area[:m].tolist(), hole[:m].tolist()
    order = sorted(range(m), key=lambda k: (holed[k], area[k]), reverse=True)
    return [BoardRegion(tuple(boxes[k]), holed[k], hole[k]) for k in order]


_LEVEL_RING_PX = 2.5  #: the stroke width (px) the coarse threshold's block segments best, at a ring's own level


def ring_level(diameter_px: float, params: DetectorParams) -> int:
    """Pyramid level (``0 .. pyramid_levels - 1``) at which a ring ``diameter_px`` across (full resolution)
    is about 2.5 px wide: the coarse threshold's block then segments it cleanly."""
    level = round(math.log2(max(params.proportions.stroke * diameter_px, 1e-6) / _LEVEL_RING_PX))
    return int(min(max(level, 0), params.pyramid_levels - 1))


def ring_min_px(level: int, params: DetectorParams) -> float:
    """The smallest ring diameter (full-resolution px) that ``ring_level`` sends to ``level`` or coarser."""
    return _LEVEL_RING_PX / params.proportions.stroke * 2.0 ** (level - 0.5)


def nadir_level(altitude_m: float | None, focal_px: float | None, params: DetectorParams) -> float | None:
    """Pyramid level (fractional) at which a ring seen at nadir from ``altitude_m`` is ~2.5 px wide; None if unknown."""
    if altitude_m is None or focal_px is None:
        return None
    diam_px = focal_px * params.ring_diameter_m / max(altitude_m, 1e-3)
    return math.log2(max(params.proportions.stroke * diam_px, 1e-6) / _LEVEL_RING_PX)


def levels_for_altitude(altitude_m: float | None, focal_px: float | None, params: DetectorParams) -> list[int]:
    """Pyramid levels to search: all when the altitude is unknown, else the range that fits.

    The ring's width (``params.proportions.stroke`` of its diameter: 0.1 on MBZIRC's pattern) should be 1-4 px at the chosen level
    for a block of 11 px; the estimate is for a ring at nadir, so the two finer levels are
    searched too (rings far off-axis look several times smaller).
    """
    best = nadir_level(altitude_m, focal_px, params)
    if best is None:
        return list(range(params.pyramid_levels))
    # down to two levels finer than the nadir estimate: far off-axis a fisheye shows the ring
    # several times smaller (farther along the ray, foreshortened, radially compressed)
    lo = int(np.clip(math.floor(best) - 2, 0, params.pyramid_levels - 1))
    hi = int(np.clip(math.ceil(best), 0, params.pyramid_levels - 1))
    return list(range(lo, hi + 1))
