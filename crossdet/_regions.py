"""Compiled core of ``threshold.board_rois``: board-sized bright blobs from their contours, merged into regions.

The half-resolution bright binary of a frame has about a hundred contours, most of them
noise; sizing them, looking into their holes and merging the few board-sized ones was a
Python loop costing as much as ``cv2.findContours`` itself. Here it is one pass over all
contours' points (integer arithmetic: the same boxes, holes and areas as OpenCV's
``boundingRect`` and ``contourArea``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["region_boxes"]


@njit(cache=True, nogil=True)
def region_boxes(pts, starts, lengths, hier, lo, hi, board_max_px, scale, W, H, min_hole, want_large,
                 gap):  # pragma: no cover - compiled
    """Board regions from contours (``cv2.findContours(..., RETR_CCOMP)``), as ``board_rois`` describes them.

    ``pts`` (N, 2) are all contours' points, contour ``i`` at ``starts[i]`` with ``lengths[i]`` points; ``hier``
    (n, 4) their hierarchy. ``lo``, ``hi`` are blob sizes in the input's pixels, ``board_max_px`` the largest board
    (full-resolution px), ``scale`` the input's pixel size in full-resolution pixels, ``W``, ``H`` the full-resolution frame, ``min_hole`` the least hole (full
    resolution px; 0: any).

    Returns ``(boxes, holed, area, hole, m, large_boxes, large_hole, n_large)``: the first ``m`` rows of the region
    arrays are the merged regions (boxes overlapping or within ``gap`` px joined, repeatedly; in input order,
    unsorted), each with its best ``(holed, area)`` priority and largest hole; the first ``n_large`` rows of the
    large arrays are the blobs too large for a region whose hole looks like a ring (``want_large`` only).
    """
    n = starts.shape[0]
    bx0 = np.empty(n, np.int64)
    by0 = np.empty(n, np.int64)
    bw = np.empty(n, np.int64)
    bh = np.empty(n, np.int64)
    for i in range(n):
        s = starts[i]
        x0 = x1 = pts[s, 0]
        y0 = y1 = pts[s, 1]
        for k in range(s + 1, s + lengths[i]):
            x, y = pts[k, 0], pts[k, 1]
            x0, x1 = min(x0, x), max(x1, x)
            y0, y1 = min(y0, y), max(y1, y)
        bx0[i], by0[i], bw[i], bh[i] = x0, y0, x1 - x0 + 1, y1 - y0 + 1
    boxes = np.empty((n, 4), np.int64)
    holed = np.zeros(n, np.bool_)
    area = np.empty(n, np.int64)
    hole_px = np.empty(n, np.float64)
    large_boxes = np.empty((n, 4), np.int64)
    large_hole = np.empty(n, np.float64)
    m = 0
    n_large = 0
    for i in range(n):
        if hier[i, 3] >= 0 or lengths[i] < 3:
            continue  # a hole, or a speck
        w, h = bw[i], bh[i]
        big, small = max(w, h), min(w, h)
        if big > 4 * small:
            continue  # too elongated for a board
        if want_large and big > board_max_px / scale:
            hole = 0
            c = hier[i, 2]
            while c >= 0:
                hole = max(hole, bw[c], bh[c])
                c = hier[c, 0]
            if scale * hole >= board_max_px / 4 and 0.4 * big <= hole <= 0.95 * big:  # a ring on a board: 0.68
                mg = max(w, h) // 10 + 2
                large_boxes[n_large, 0] = max(0, scale * (bx0[i] - mg))
                large_boxes[n_large, 1] = max(0, scale * (by0[i] - mg))
                large_boxes[n_large, 2] = min(W, scale * (bx0[i] + w + mg))
                large_boxes[n_large, 3] = min(H, scale * (by0[i] + h + mg))
                large_hole[n_large] = float(scale * hole)
                n_large += 1
        if not (lo <= big <= hi):
            continue
        is_holed = False
        hole = 0
        c = hier[i, 2]
        while c >= 0:
            # cv2.contourArea: the shoelace sum over the closed polygon
            s, L = starts[c], lengths[c]
            a2 = 0.0
            px, py = float(pts[s + L - 1, 0]), float(pts[s + L - 1, 1])
            for k in range(s, s + L):
                x, y = float(pts[k, 0]), float(pts[k, 1])
                a2 += px * y - py * x
                px, py = x, y
            if abs(a2 * 0.5) > 0.5:
                is_holed = True
                hole = max(hole, bw[c], bh[c])
            c = hier[c, 0]
        if min_hole > 0 and scale * hole < min_hole:
            continue
        mg = max(w, h) // 5 + 2
        boxes[m, 0] = max(0, scale * (bx0[i] - mg))
        boxes[m, 1] = max(0, scale * (by0[i] - mg))
        boxes[m, 2] = min(W, scale * (bx0[i] + w + mg))
        boxes[m, 3] = min(H, scale * (by0[i] + h + mg))
        holed[m] = is_holed
        area[m] = w * h
        hole_px[m] = float(scale * hole)
        m += 1
    # merge: passes over the regions, each joined into the first kept one it overlaps (within gap), until a pass
    # joins none; a joined region keeps the larger (holed, area) priority and the larger hole
    merged = True
    while merged:
        merged = False
        kept = 0
        for r in range(m):
            joined = False
            for o in range(kept):
                if (boxes[r, 0] < boxes[o, 2] + gap and boxes[o, 0] < boxes[r, 2] + gap
                        and boxes[r, 1] < boxes[o, 3] + gap and boxes[o, 1] < boxes[r, 3] + gap):
                    boxes[o, 0] = min(boxes[o, 0], boxes[r, 0])
                    boxes[o, 1] = min(boxes[o, 1], boxes[r, 1])
                    boxes[o, 2] = max(boxes[o, 2], boxes[r, 2])
                    boxes[o, 3] = max(boxes[o, 3], boxes[r, 3])
                    if holed[r] > holed[o] or (holed[r] == holed[o] and area[r] > area[o]):
                        holed[o] = holed[r]
                        area[o] = area[r]
                    hole_px[o] = max(hole_px[o], hole_px[r])
                    merged = True
                    joined = True
                    break
            if not joined:
                boxes[kept] = boxes[r]
                holed[kept] = holed[r]
                area[kept] = area[r]
                hole_px[kept] = hole_px[r]
                kept += 1
        m = kept
    return boxes, holed, area, hole_px, m, large_boxes, large_hole, n_large
