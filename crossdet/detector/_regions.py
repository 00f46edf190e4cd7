"""Compiled core of ``threshold.board_rois``: the bright binary's blobs and holes, board-sized ones merged into regions.

The half-resolution bright binary of a frame has about a hundred blobs, most of them noise
specks. ``cv2.findContours`` traced them all (0.15-0.2 ms per frame, the largest single step of
a small ring's frame) only for their boxes and holes; here the blobs are labelled from pixel runs
(8 pixels at a time where they are all dark or all bright) and the holes from the gaps between
runs, in about half the time, with what OpenCV's contours give: the same blobs in the same order,
boxes, specks and hole sizes (tested against ``findContours`` on random and real binaries). Sizing
and merging the board-sized blobs follow (``region_boxes``). ``keep_near_bright`` then denoises a region's
full-resolution binary and keeps it near the board in one pass (OpenCV's box count and dilation were
five calls and two boolean masks, about 60 us a region).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["blob_stats", "region_boxes", "keep_near_bright"]


@njit(cache=True, nogil=True, inline="always")
def _root(parent, x):  # pragma: no cover - compiled
    while parent[x] != x:
        parent[x] = parent[parent[x]]
        x = parent[x]
    return x


@njit(cache=True, nogil=True, inline="always")
def _join(parent, a, b):  # pragma: no cover - compiled
    """Union by the smaller index: a set's root is its first run in raster order."""
    a, b = _root(parent, a), _root(parent, b)
    if a < b:
        parent[b] = a
    elif b < a:
        parent[a] = b


@njit(cache=True, nogil=True)
def _runs_into(b, words, rs, re, ry):  # pragma: no cover - compiled
    """Runs of nonzero pixels into ``rs``, ``re``, ``ry`` (start, end (exclusive), row; raster order); their
    number, or -1 if there are more than the arrays hold. ``b`` is as wide as a multiple of 8 (its last column
    zero if it was padded), ``words`` the same pixels as uint64: 8 at a time where they are all 0 or all 255."""
    H, W = b.shape
    cap = rs.shape[0]
    n = 0
    for y in range(H):
        inrun = False
        for k in range(W // 8):
            wv = words[y, k]
            if wv == 0:
                if inrun:
                    re[n] = 8 * k
                    n += 1
                    inrun = False
                continue
            if wv == 0xFFFFFFFFFFFFFFFF:
                if not inrun:
                    if n == cap:
                        return -1
                    rs[n] = 8 * k
                    ry[n] = y
                    inrun = True
                continue
            for x in range(8 * k, 8 * k + 8):
                v = b[y, x] != 0
                if v != inrun:
                    if v:
                        if n == cap:
                            return -1
                        rs[n] = x
                        ry[n] = y
                    else:
                        re[n] = x
                        n += 1
                    inrun = v
        if inrun:
            re[n] = W
            n += 1
    return n


@njit(cache=True, nogil=True)
def _runs(b, words):  # pragma: no cover - compiled
    """``(starts, ends, rows)`` of the nonzero runs (``_runs_into``); room for a few thousand first (a frame's
    bright binary), for every other pixel if that is not enough."""
    H, W = b.shape
    runs = np.empty((3, 4096), np.int32)
    n = _runs_into(b, words, runs[0], runs[1], runs[2])
    if n < 0:
        runs = np.empty((3, H * ((W + 1) // 2) + 1), np.int32)  # at most every other pixel starts a run
        n = _runs_into(b, words, runs[0], runs[1], runs[2])
    return runs[0, :n], runs[1, :n], runs[2, :n]


@njit(cache=True, nogil=True)
def _gaps(rs, re, ry, H, W):  # pragma: no cover - compiled
    """The runs of zero pixels, in raster order, from the nonzero runs (the gaps of each row)."""
    n = rs.shape[0]
    cap = n + H
    zs = np.empty(cap, np.int32)
    ze = np.empty(cap, np.int32)
    zy = np.empty(cap, np.int32)
    m = 0
    k = 0
    for y in range(H):
        x = 0
        while k < n and ry[k] == y:
            if rs[k] > x:
                zs[m], ze[m], zy[m] = x, rs[k], y
                m += 1
            x = re[k]
            k += 1
        if x < W:
            zs[m], ze[m], zy[m] = x, W, y
            m += 1
    return zs[:m], ze[:m], zy[:m]


@njit(cache=True, nogil=True)
def _label(rs, re, ry, diagonal):  # pragma: no cover - compiled
    """Union-find over runs: runs in adjacent rows that overlap (``diagonal``: or touch at a corner, 8-connectivity)."""
    n = rs.shape[0]
    parent = np.arange(n).astype(np.int32)
    d = 1 if diagonal else 0
    lo = 0  # first run of the previous row that may still touch
    k = 0
    while k < n:
        y = ry[k]
        row_start = k
        while k < n and ry[k] == y:
            k += 1
        # runs row_start..k-1 of row y against the previous row's runs lo..row_start-1 (if that row is y - 1)
        if row_start > 0 and ry[row_start - 1] == y - 1:
            p = lo
            for c in range(row_start, k):
                while p < row_start and re[p] + d <= rs[c]:
                    p += 1
                q = p
                while q < row_start and rs[q] < re[c] + d:
                    _join(parent, q, c)
                    q += 1
        lo = row_start
    for i in range(n):
        parent[i] = _root(parent, i)
    return parent


@njit(cache=True, nogil=True)
def blob_stats(b, words, W):  # pragma: no cover - compiled
    """What ``cv2.findContours(b, RETR_CCOMP, CHAIN_APPROX_SIMPLE)`` tells ``region_boxes``, from runs.

    The blobs are the 8-connected components of nonzero pixels, in the order of the contours OpenCV lists
    (descending raster order of each blob's first pixel). Per blob: bounding box ``(x0, y0, w, h)``, whether its
    outline is a speck (a contour of fewer than 3 points: one pixel, or a one-pixel line along a row, a column
    or a diagonal), its largest hole's bounding-box side (a hole's contour runs through the blob's pixels around
    it: the hole's own box and a pixel on each side) and whether it has a hole. Holes are the 4-connected
    components of zero pixels that do not reach the image's edge; a hole belongs to the blob of the pixel
    above its first pixel.
    ``b`` is the binary, ``W`` wide, padded with zero columns to a multiple of 8; ``words`` the same as uint64.
    """
    H = b.shape[0]
    rs, re, ry = _runs(b, words)
    parent = _label(rs, re, ry, True)
    n = rs.shape[0]
    slot = np.full(n, -1, np.int64)  # run root -> blob index (OpenCV's order)
    m = 0
    for i in range(n - 1, -1, -1):
        if parent[i] == i:
            slot[i] = m
            m += 1
    x0 = np.full(m, 1 << 30, np.int64)
    y0 = np.full(m, 1 << 30, np.int64)
    x1 = np.full(m, -1, np.int64)
    y1 = np.full(m, -1, np.int64)
    count = np.zeros(m, np.int64)
    for i in range(n):
        j = slot[parent[i]]
        x0[j] = min(x0[j], rs[i])
        x1[j] = max(x1[j], re[i] - 1)
        y0[j] = min(y0[j], ry[i])
        y1[j] = max(y1[j], ry[i])
        count[j] += re[i] - rs[i]
    w = x1 - x0 + 1
    h = y1 - y0 + 1
    speck = np.zeros(m, np.bool_)
    for j in range(m):
        speck[j] = w[j] == 1 or h[j] == 1 or (w[j] == h[j] and count[j] == w[j])
    hole = np.zeros(m, np.int64)
    holed = np.zeros(m, np.bool_)
    # holes: zero runs, 4-connected, not reaching the edge
    zs, ze, zy = _gaps(rs, re, ry, H, W)
    zp = _label(zs, ze, zy, False)
    nz = zs.shape[0]
    edge = np.zeros(nz, np.bool_)
    hx0 = np.full(nz, 1 << 30, np.int64)
    hx1 = np.full(nz, -1, np.int64)
    hy1 = np.full(nz, -1, np.int64)
    for i in range(nz):
        r = zp[i]
        if zy[i] == 0 or zy[i] == H - 1 or zs[i] == 0 or ze[i] == W:
            edge[r] = True
        hx0[r] = min(hx0[r], zs[i])
        hx1[r] = max(hx1[r], ze[i] - 1)
        hy1[r] = max(hy1[r], zy[i])
    # the nonzero run holding the pixel above a hole's first pixel: scanned from the first run of that row
    row_first = np.full(H + 1, n, np.int64)
    for i in range(n - 1, -1, -1):
        row_first[ry[i]] = i
    for y in range(H - 1, -1, -1):
        row_first[y] = min(row_first[y], row_first[y + 1])
    for i in range(nz):
        if zp[i] != i or edge[i]:
            continue
        y, x = zy[i], zs[i]  # the hole's first pixel; (x, y - 1) is a pixel of the blob around it
        k = row_first[y - 1]
        while k < n and ry[k] == y - 1 and re[k] <= x:
            k += 1
        j = slot[parent[k]]
        side = max(hx1[i] - hx0[i] + 3, hy1[i] - y + 3)
        hole[j] = max(hole[j], side)
        holed[j] = True
    return x0, y0, w, h, speck, hole, holed


@njit(cache=True, nogil=True)
def region_boxes(bx0, by0, bw, bh, speck, hole_side, has_hole, lo, hi, board_max_px, scale, W, H, min_hole,
                 want_large, gap):  # pragma: no cover - compiled
    """Board regions from bright blobs (``blob_stats``), as ``board_rois`` describes them.

    ``lo``, ``hi`` are blob sizes in the input's pixels, ``board_max_px`` the largest board (full-resolution px),
    ``scale`` the input's pixel size in full-resolution pixels, ``W``, ``H`` the full-resolution frame, ``min_hole``
    the least hole (full resolution px; 0: any).

    Returns ``(boxes, holed, area, hole, m, large_boxes, large_hole, n_large)``: the first ``m`` rows of the region
    arrays are the merged regions (boxes overlapping or within ``gap`` px joined, repeatedly; in input order,
    unsorted), each with its best ``(holed, area)`` priority and largest hole; the first ``n_large`` rows of the
    large arrays are the blobs too large for a region whose hole looks like a ring (``want_large`` only).
    """
    n = bx0.shape[0]
    boxes = np.zeros((n, 4), np.int64)  # zeros: the rows past m and n_large are returned too
    holed = np.zeros(n, np.bool_)
    area = np.zeros(n, np.int64)
    hole_px = np.zeros(n, np.float64)
    large_boxes = np.zeros((n, 4), np.int64)
    large_hole = np.zeros(n, np.float64)
    m = 0
    n_large = 0
    for i in range(n):
        if speck[i]:
            continue
        w, h = bw[i], bh[i]
        big, small = max(w, h), min(w, h)
        if big > 4 * small:
            continue  # too elongated for a board
        hole = hole_side[i]
        if want_large and big > board_max_px / scale:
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
        if min_hole > 0 and scale * hole < min_hole:
            continue
        mg = max(w, h) // 5 + 2
        boxes[m, 0] = max(0, scale * (bx0[i] - mg))
        boxes[m, 1] = max(0, scale * (by0[i] - mg))
        boxes[m, 2] = min(W, scale * (bx0[i] + w + mg))
        boxes[m, 3] = min(H, scale * (by0[i] + h + mg))
        holed[m] = has_hole[i]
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


@njit(cache=True, nogil=True)
def keep_near_bright(b, bright, hy0, hx0, margin, use_bright, out):  # pragma: no cover - compiled
    """The fine binary of a region, denoised and kept near the board (``threshold.fine_threshold``,
    the board mask), in one pass: ``out`` is ``b`` (0 / 255) where a dark pixel has at least 3 dark pixels
    in its 3x3 neighbourhood within ``b`` (itself included) and, with ``use_bright``, a bright pixel of the
    half-resolution ``bright`` within ``margin`` of half-resolution pixel ``(hy0 + i // 2, hx0 + j // 2)``
    (``bright`` is only read inside its bounds), else 0."""
    h, w = b.shape
    hh, hw = (h + 1) // 2, (w + 1) // 2
    near = np.ones((hh, hw), np.bool_)
    if use_bright:
        # any bright pixel within ``margin`` (a square, clipped to ``bright``): prefix counts along rows, then columns
        BH, BW = bright.shape
        r0, r1 = max(0, hy0 - margin), min(BH, hy0 + hh + margin)
        c0, c1 = max(0, hx0 - margin), min(BW, hx0 + hw + margin)
        pre = np.zeros(c1 - c0 + 1, np.int32)
        across = np.zeros((max(r1 - r0, 0) + 1, hw), np.int32)  # prefix over rows of "bright within margin"
        for y in range(r0, r1):
            for x in range(c0, c1):
                pre[x - c0 + 1] = pre[x - c0] + (1 if bright[y, x] else 0)
            for j in range(hw):
                x = hx0 + j
                lo, hi = max(c0, x - margin), min(c1, x + margin + 1)
                hit = hi > lo and pre[hi - c0] > pre[lo - c0]
                across[y - r0 + 1, j] = across[y - r0, j] + (1 if hit else 0)
        for i in range(hh):
            y = hy0 + i
            lo, hi = max(r0, y - margin), min(r1, y + margin + 1)
            for j in range(hw):
                near[i, j] = hi > lo and across[hi - r0, j] > across[lo - r0, j]
    # 3x3 counts of dark pixels (0 beyond ``b``): row sums of a zero-padded 0/1 copy, then column sums
    d = np.zeros((h + 2, w + 2), np.uint8)
    for i in range(h):
        for j in range(w):
            d[i + 1, j + 1] = 1 if b[i, j] else 0
    rows = np.empty((h + 2, w), np.uint8)
    for i in range(h + 2):
        for j in range(w):
            rows[i, j] = d[i, j] + d[i, j + 1] + d[i, j + 2]
    keep = np.empty(w, np.bool_)
    for i in range(h):
        for j in range(w):
            keep[j] = near[i // 2, j // 2]
        for j in range(w):
            c = rows[i, j] + rows[i + 1, j] + rows[i + 2, j]
            out[i, j] = 255 if (d[i + 1, j + 1] != 0) & (c >= 3) & keep[j] else 0
