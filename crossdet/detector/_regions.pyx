# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True, embedsignature=True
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

import numpy as np

from libc.stdint cimport int32_t, int64_t, uint64_t
from libc.stdlib cimport free, malloc

__all__ = ["blob_stats", "region_boxes", "keep_near_bright"]


cdef inline int32_t _root(int32_t* parent, int32_t x) noexcept nogil:
    while parent[x] != x:
        parent[x] = parent[parent[x]]
        x = parent[x]
    return x


cdef inline void _join(int32_t* parent, int32_t a, int32_t b) noexcept nogil:
    """Union by the smaller index: a set's root is its first run in raster order."""
    a = _root(parent, a)
    b = _root(parent, b)
    if a < b:
        parent[b] = a
    elif b < a:
        parent[a] = b


cdef Py_ssize_t _runs_into(const unsigned char[:, ::1] b, const uint64_t[:, ::1] words, int32_t* rs, int32_t* re,
                           int32_t* ry, Py_ssize_t cap) noexcept nogil:
    """Runs of nonzero pixels into ``rs``, ``re``, ``ry`` (start, end (exclusive), row; raster order); their
    number, or -1 if there are more than ``cap``. ``b`` is as wide as a multiple of 8 (its last column zero if it
    was padded), ``words`` the same pixels as uint64: 8 at a time where they are all 0 or all 255."""
    cdef Py_ssize_t H = b.shape[0], W = b.shape[1], n = 0, y, k, x
    cdef bint inrun, v
    cdef uint64_t wv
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
            if wv == 0xFFFFFFFFFFFFFFFFULL:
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


cdef Py_ssize_t _gaps(const int32_t* rs, const int32_t* re, const int32_t* ry, Py_ssize_t n, Py_ssize_t H,
                      Py_ssize_t W, int32_t* zs, int32_t* ze, int32_t* zy) noexcept nogil:
    """The runs of zero pixels, in raster order, from the nonzero runs (the gaps of each row; room for ``n + H``);
    their number."""
    cdef Py_ssize_t m = 0, k = 0, y, x
    for y in range(H):
        x = 0
        while k < n and ry[k] == y:
            if rs[k] > x:
                zs[m] = x
                ze[m] = rs[k]
                zy[m] = y
                m += 1
            x = re[k]
            k += 1
        if x < W:
            zs[m] = x
            ze[m] = W
            zy[m] = y
            m += 1
    return m


cdef void _label(const int32_t* rs, const int32_t* re, const int32_t* ry, Py_ssize_t n, bint diagonal,
                 int32_t* parent) noexcept nogil:
    """Union-find over runs into ``parent`` (each run's root): runs in adjacent rows that overlap (``diagonal``: or
    touch at a corner, 8-connectivity)."""
    cdef Py_ssize_t lo = 0, k = 0, row_start, p, q, c, i
    cdef int d = 1 if diagonal else 0
    cdef int32_t y
    for i in range(n):
        parent[i] = i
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


def blob_stats(const unsigned char[:, ::1] b, const uint64_t[:, ::1] words, Py_ssize_t W):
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
    cdef Py_ssize_t H = b.shape[0], cap = 4096, n, m = 0, i, j, nz, y, x, k
    cdef int64_t side
    cdef int32_t r
    # the runs: room for a few thousand first (a frame's bright binary), for every other pixel if that is not enough
    cdef int32_t* runs = <int32_t*>malloc(3 * cap * sizeof(int32_t))
    if runs == NULL:
        raise MemoryError()
    n = _runs_into(b, words, runs, runs + cap, runs + 2 * cap, cap)
    if n < 0:
        free(runs)
        cap = H * ((b.shape[1] + 1) // 2) + 1  # at most every other pixel starts a run
        runs = <int32_t*>malloc(3 * cap * sizeof(int32_t))
        if runs == NULL:
            raise MemoryError()
        n = _runs_into(b, words, runs, runs + cap, runs + 2 * cap, cap)
    cdef int32_t* rs = runs
    cdef int32_t* re = runs + cap
    cdef int32_t* ry = runs + 2 * cap
    # scratch: run roots, blob slots, the gaps (zero runs) and their roots, per-blob and per-hole extents
    cdef Py_ssize_t zcap = n + H
    cdef int32_t* ibuf = <int32_t*>malloc(max(n + 4 * zcap, 1) * sizeof(int32_t))
    cdef int64_t* lbuf = <int64_t*>malloc(max(n + 3 * n + 3 * zcap + H + 1, 1) * sizeof(int64_t))
    cdef unsigned char* edge = <unsigned char*>malloc(max(zcap, 1))
    if ibuf == NULL or lbuf == NULL or edge == NULL:
        free(runs)
        free(ibuf)
        free(lbuf)
        free(edge)
        raise MemoryError()
    cdef int32_t* parent = ibuf
    cdef int32_t* zs = ibuf + n
    cdef int32_t* ze = zs + zcap
    cdef int32_t* zy = ze + zcap
    cdef int32_t* zp = zy + zcap
    cdef int64_t* slot = lbuf  # run root -> blob index (OpenCV's order)
    cdef int64_t* x1 = lbuf + n
    cdef int64_t* y1 = x1 + n
    cdef int64_t* count = y1 + n
    cdef int64_t* hx0 = count + n
    cdef int64_t* hx1 = hx0 + zcap
    cdef int64_t* hy1 = hx1 + zcap
    cdef int64_t* row_first = hy1 + zcap
    with nogil:
        _label(rs, re, ry, n, True, parent)
        for i in range(n - 1, -1, -1):
            slot[i] = -1
            if parent[i] == i:
                slot[i] = m
                m += 1
    x0_a = np.full(m, 1 << 30, np.int64)
    y0_a = np.full(m, 1 << 30, np.int64)
    w_a = np.zeros(m, np.int64)
    h_a = np.zeros(m, np.int64)
    speck_a = np.zeros(m, np.bool_)
    hole_a = np.zeros(m, np.int64)
    holed_a = np.zeros(m, np.bool_)
    cdef int64_t[::1] x0 = x0_a, y0 = y0_a, w = w_a, h = h_a, hole = hole_a
    cdef unsigned char[::1] speck = speck_a.view(np.uint8), holed = holed_a.view(np.uint8)
    with nogil:
        for j in range(m):
            x1[j] = -1
            y1[j] = -1
            count[j] = 0
        for i in range(n):
            j = slot[parent[i]]
            x0[j] = min(x0[j], <int64_t>rs[i])
            x1[j] = max(x1[j], <int64_t>re[i] - 1)
            y0[j] = min(y0[j], <int64_t>ry[i])
            y1[j] = max(y1[j], <int64_t>ry[i])
            count[j] += re[i] - rs[i]
        for j in range(m):
            w[j] = x1[j] - x0[j] + 1
            h[j] = y1[j] - y0[j] + 1
            speck[j] = w[j] == 1 or h[j] == 1 or (w[j] == h[j] and count[j] == w[j])
        # holes: zero runs, 4-connected, not reaching the edge
        nz = _gaps(rs, re, ry, n, H, W, zs, ze, zy)
        _label(zs, ze, zy, nz, False, zp)
        for i in range(nz):
            edge[i] = False
            hx0[i] = 1 << 30
            hx1[i] = -1
            hy1[i] = -1
        for i in range(nz):
            r = zp[i]
            if zy[i] == 0 or zy[i] == H - 1 or zs[i] == 0 or ze[i] == W:
                edge[r] = True
            hx0[r] = min(hx0[r], <int64_t>zs[i])
            hx1[r] = max(hx1[r], <int64_t>ze[i] - 1)
            hy1[r] = max(hy1[r], <int64_t>zy[i])
        # the nonzero run holding the pixel above a hole's first pixel: scanned from the first run of that row
        for y in range(H + 1):
            row_first[y] = n
        for i in range(n - 1, -1, -1):
            row_first[ry[i]] = i
        for y in range(H - 1, -1, -1):
            row_first[y] = min(row_first[y], row_first[y + 1])
        for i in range(nz):
            if zp[i] != i or edge[i]:
                continue
            y = zy[i]  # the hole's first pixel; (x, y - 1) is a pixel of the blob around it
            x = zs[i]
            k = row_first[y - 1]
            while k < n and ry[k] == y - 1 and re[k] <= x:
                k += 1
            j = slot[parent[k]]
            side = max(hx1[i] - hx0[i] + 3, hy1[i] - y + 3)
            hole[j] = max(hole[j], side)
            holed[j] = True
    free(runs)
    free(ibuf)
    free(lbuf)
    free(edge)
    return x0_a, y0_a, w_a, h_a, speck_a, hole_a, holed_a


def region_boxes(const int64_t[::1] bx0, const int64_t[::1] by0, const int64_t[::1] bw, const int64_t[::1] bh,
                 const unsigned char[::1] speck, const int64_t[::1] hole_side, const unsigned char[::1] has_hole,
                 double lo, double hi, double board_max_px, int64_t scale, int64_t W, int64_t H, double min_hole,
                 bint want_large, int64_t gap):
    """Board regions from bright blobs (``blob_stats``), as ``board_rois`` describes them.

    ``lo``, ``hi`` are blob sizes in the input's pixels, ``board_max_px`` the largest board (full-resolution px),
    ``scale`` the input's pixel size in full-resolution pixels, ``W``, ``H`` the full-resolution frame, ``min_hole``
    the least hole (full resolution px; 0: any).

    Returns ``(boxes, holed, area, hole, m, large_boxes, large_hole, n_large)``: the first ``m`` rows of the region
    arrays are the merged regions (boxes overlapping or within ``gap`` px joined, repeatedly; in input order,
    unsorted), each with its best ``(holed, area)`` priority and largest hole; the first ``n_large`` rows of the
    large arrays are the blobs too large for a region whose hole looks like a ring (``want_large`` only).
    """
    cdef Py_ssize_t n = bx0.shape[0], m = 0, n_large = 0, i, r, o, kept, q
    boxes_a = np.zeros((n, 4), np.int64)  # zeros: the rows past m and n_large are returned too
    holed_a = np.zeros(n, np.bool_)
    area_a = np.zeros(n, np.int64)
    hole_px_a = np.zeros(n, np.float64)
    large_boxes_a = np.zeros((n, 4), np.int64)
    large_hole_a = np.zeros(n, np.float64)
    cdef int64_t[:, ::1] boxes = boxes_a, large_boxes = large_boxes_a
    cdef unsigned char[::1] holed = holed_a.view(np.uint8)
    cdef int64_t[::1] area = area_a
    cdef double[::1] hole_px = hole_px_a, large_hole = large_hole_a
    cdef int64_t w, h, big, small, hole, mg
    cdef bint merged, joined
    with nogil:
        for i in range(n):
            if speck[i]:
                continue
            w = bw[i]
            h = bh[i]
            big = max(w, h)
            small = min(w, h)
            if big > 4 * small:
                continue  # too elongated for a board
            hole = hole_side[i]
            if want_large and big > board_max_px / scale:
                if scale * hole >= board_max_px / 4 and 0.4 * big <= hole <= 0.95 * big:  # a ring on a board: 0.68
                    mg = max(w, h) // 10 + 2
                    large_boxes[n_large, 0] = max(<int64_t>0, scale * (bx0[i] - mg))
                    large_boxes[n_large, 1] = max(<int64_t>0, scale * (by0[i] - mg))
                    large_boxes[n_large, 2] = min(W, scale * (bx0[i] + w + mg))
                    large_boxes[n_large, 3] = min(H, scale * (by0[i] + h + mg))
                    large_hole[n_large] = <double>(scale * hole)
                    n_large += 1
            if not (lo <= big <= hi):
                continue
            if min_hole > 0 and scale * hole < min_hole:
                continue
            mg = max(w, h) // 5 + 2
            boxes[m, 0] = max(<int64_t>0, scale * (bx0[i] - mg))
            boxes[m, 1] = max(<int64_t>0, scale * (by0[i] - mg))
            boxes[m, 2] = min(W, scale * (bx0[i] + w + mg))
            boxes[m, 3] = min(H, scale * (by0[i] + h + mg))
            holed[m] = has_hole[i]
            area[m] = w * h
            hole_px[m] = <double>(scale * hole)
            m += 1
        # merge: passes over the regions, each joined into the first kept one it overlaps (within gap), until a
        # pass joins none; a joined region keeps the larger (holed, area) priority and the larger hole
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
                    for q in range(4):
                        boxes[kept, q] = boxes[r, q]
                    holed[kept] = holed[r]
                    area[kept] = area[r]
                    hole_px[kept] = hole_px[r]
                    kept += 1
            m = kept
    return boxes_a, holed_a, area_a, hole_px_a, m, large_boxes_a, large_hole_a, n_large


def keep_near_bright(const unsigned char[:, ::1] b, const unsigned char[:, ::1] bright, Py_ssize_t hy0,
                     Py_ssize_t hx0, Py_ssize_t margin, bint use_bright, unsigned char[:, ::1] out):
    """The fine binary of a region, denoised and kept near the board (``threshold.fine_threshold``,
    the board mask), in one pass: ``out`` is ``b`` (0 / 255) where a dark pixel has at least 3 dark pixels
    in its 3x3 neighbourhood within ``b`` (itself included) and, with ``use_bright``, a bright pixel of the
    half-resolution ``bright`` within ``margin`` of half-resolution pixel ``(hy0 + i // 2, hx0 + j // 2)``
    (``bright`` is only read inside its bounds), else 0."""
    cdef Py_ssize_t h = b.shape[0], w = b.shape[1], hh = (h + 1) // 2, hw = (w + 1) // 2
    cdef Py_ssize_t BH, BW, r0 = 0, r1 = 0, c0 = 0, c1 = 0, y, x, i, j, lo, hi
    cdef bint hit
    cdef int c
    near_a = np.ones((hh, hw), np.uint8)
    cdef unsigned char[:, ::1] near = near_a
    cdef int32_t[::1] pre
    cdef int32_t[:, ::1] across
    if use_bright:
        # any bright pixel within ``margin`` (a square, clipped to ``bright``): prefix counts along rows, then columns
        BH = bright.shape[0]
        BW = bright.shape[1]
        r0 = max(0, hy0 - margin)
        r1 = min(BH, hy0 + hh + margin)
        c0 = max(0, hx0 - margin)
        c1 = min(BW, hx0 + hw + margin)
        pre = np.zeros(c1 - c0 + 1, np.int32)
        across = np.zeros((max(r1 - r0, 0) + 1, hw), np.int32)  # prefix over rows of "bright within margin"
        with nogil:
            for y in range(r0, r1):
                for x in range(c0, c1):
                    pre[x - c0 + 1] = pre[x - c0] + (1 if bright[y, x] else 0)
                for j in range(hw):
                    x = hx0 + j
                    lo = max(c0, x - margin)
                    hi = min(c1, x + margin + 1)
                    hit = hi > lo and pre[hi - c0] > pre[lo - c0]
                    across[y - r0 + 1, j] = across[y - r0, j] + (1 if hit else 0)
            for i in range(hh):
                y = hy0 + i
                lo = max(r0, y - margin)
                hi = min(r1, y + margin + 1)
                for j in range(hw):
                    near[i, j] = hi > lo and across[hi - r0, j] > across[lo - r0, j]
    # 3x3 counts of dark pixels (0 beyond ``b``): row sums of a zero-padded 0/1 copy, then column sums
    d_a = np.zeros((h + 2, w + 2), np.uint8)
    rows_a = np.zeros((h + 2, w), np.uint8)
    keep_a = np.zeros(w, np.uint8)
    cdef unsigned char[:, ::1] d = d_a, rows = rows_a
    cdef unsigned char[::1] keep = keep_a
    with nogil:
        for i in range(h):
            for j in range(w):
                d[i + 1, j + 1] = 1 if b[i, j] else 0
        for i in range(h + 2):
            for j in range(w):
                rows[i, j] = d[i, j] + d[i, j + 1] + d[i, j + 2]
        for i in range(h):
            for j in range(w):
                keep[j] = near[i // 2, j // 2]
            for j in range(w):
                c = rows[i, j] + rows[i + 1, j] + rows[i + 2, j]
                out[i, j] = 255 if (d[i + 1, j + 1] != 0) and (c >= 3) and keep[j] else 0
