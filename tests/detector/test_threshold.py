"""Thresholds and board regions: masks, merging, pyramid levels from the altitude, the board-first search."""

import cv2
import numpy as np
import pytest

import crossdet
import fisheye
from crossdet.detector.candidates import ring_candidates
from crossdet.detector.params import DetectorParams
from tests.detector.drawn import small_ring_found


@pytest.mark.render
@pytest.mark.parametrize("seed,index", [(0, 206)])
def test_a_board_merged_with_a_bright_roof_is_the_roof_blob_s_brightest_pixels(seed, index):
    """A rendered frame of the default spec: a 9.5 px ring on a board clipped white on a bright car roof. Board and
    roof make one bright blob too large for a board region, and the ring leaves no outline. The roof-blob
    fallback takes the blob's brightest 60 px for the board and finds the ring within 0.5 px; with it off, the
    frame is lost."""
    from crossdet.detector.params import SEARCH_STAGES
    from crossdet.detector.threshold import bright_binary, pyramid, roof_blobs

    from tests.helpers import dataset_frame

    image = small_ring_found("default", seed, index, DetectorParams(stages=SEARCH_STAGES))
    (cx, cy) = dataset_frame("default", seed, index)[1]["center_px"]
    p = DetectorParams()
    boxes = roof_blobs(bright_binary(pyramid(image, 2)[1], p), p, image.shape)
    assert any(x0 < cx < x1 and y0 < cy < y1 for x0, y0, x1, y1 in boxes)  # the ring is inside a roof blob
    found = crossdet.Detector(fisheye.default_camera()).detect(image)
    assert [f.stage for f in found] == ["roof_blobs"] and np.hypot(found[0].center[0] - cx, found[0].center[1] - cy) < 0.5
    assert crossdet.Detector(fisheye.default_camera(), p.without("roof_blobs")).detect(image) == []


@pytest.mark.render
@pytest.mark.parametrize("seed,index", [(20, 161), (26, 261)])
def test_a_large_ring_joined_to_the_drone_s_shadow_is_a_clean_contour_at_one_eighth_resolution(seed, index):
    """Rendered frames of the default spec: a whole 182 px / 236 px ring 0.6-0.85 m below the camera, the drone's
    shadow touching it. At x1/4 (level 2) the ring's contour runs into the shadow and no candidate of the ring's
    size is left; at x1/8 (level 3) the ring is a clean contour, fitted to within 10% of its labelled diameter. The
    default search (``pyramid_levels=4``) finds the pattern within 0.5 px. Down to x1/4 only, the board region's
    search finds it too (frame 261): cut by the region's edge, the ring's outline keeps its outer and inner arcs
    (``candidates.TWO_RUN_MIN_COVERAGE``); without that, it is missed, unless the ring's outer edge is searched
    inside the outline joined to the shadow (``inner_edge``, which was built on drawn shadows and finds this
    rendered one). The outlines' claims are made without ``quadrant_rings`` (at x1/8 the ring's white quadrants give
    a second candidate of about its size)."""
    from crossdet.detector.candidates import ring_candidates
    from crossdet.detector.threshold import pyramid, threshold

    from tests.helpers import dataset_frame

    image, label = dataset_frame("default", seed, index)
    d = label["ring_diameter_px"]
    assert label["in_view"] == "full" and 150 < d < 250 and label["shadow_on_pattern"] > 0
    p = DetectorParams(quadrant_rings=False)
    pyr = pyramid(image, 4)

    def ring_sized(L):
        return [c for c in ring_candidates(threshold(pyr[L], p), L, p)
                if abs(c.major_px - d) < 0.1 * d and np.hypot(*np.subtract(c.ellipse[0], label["center_px"])) < 0.2 * d]

    assert ring_sized(2) == [] and len(ring_sized(3)) == 1
    found = crossdet.Detector(fisheye.default_camera()).detect(image)
    assert found and np.hypot(*np.subtract(found[0].center, label["center_px"])) < 0.5
    import crossdet.detector.candidates as C

    three = crossdet.Detector(fisheye.default_camera(),
                              DetectorParams(pyramid_levels=3, quadrant_rings=False).without("inner_edge"))
    inner = crossdet.Detector(fisheye.default_camera(), DetectorParams(pyramid_levels=3, quadrant_rings=False))
    saved = C.TWO_RUN_MIN_COVERAGE
    try:
        C.TWO_RUN_MIN_COVERAGE = 0.35
        assert three.detect(image) == []
        if index == 261:
            # the ring's outer edge inside the outline joined to the shadow (``inner_edge``) finds it as well
            found = inner.detect(image)
            assert found and np.hypot(*np.subtract(found[0].center, label["center_px"])) < 0.5
    finally:
        C.TWO_RUN_MIN_COVERAGE = saved
    if index == 261:
        found = three.detect(image)
        assert found and np.hypot(*np.subtract(found[0].center, label["center_px"])) < 0.5


def test_board_clipped_share():
    """Share of saturated board pixels around the ring: a closed form on a drawn board."""
    from crossdet.evaluate import board_clipped

    img = np.full((200, 200), 200, np.uint8)
    ell = {"center": [100.0, 100.0], "axes": [40.0, 30.0], "angle_deg": 20.0}
    assert board_clipped(img, ell) == 0.0
    img[:, 100:] = 255  # the right half of the board saturates
    assert board_clipped(img, ell) == pytest.approx(0.5, abs=0.05)
    img[:] = 255
    assert board_clipped(img, ell) == 1.0


def test_levels_for_altitude_cover_a_range_down_to_off_axis_sizes():
    from crossdet.detector.threshold import levels_for_altitude

    p = DetectorParams()
    assert levels_for_altitude(None, 180.0, p) == [0, 1, 2, 3]  # every level: x1 to x1/8
    assert levels_for_altitude(15.0, 180.0, p) == [0]          # 12 px ring at nadir
    assert levels_for_altitude(0.3, 180.0, p) == [2, 3]        # 600 px ring: level 4.6, capped at the coarsest
    for h in (0.3, 0.8, 2.3, 3.5, 6.0):
        lv = levels_for_altitude(h, 180.0, p)
        assert lv == list(range(lv[0], lv[-1] + 1))              # contiguous, no level skipped
        assert lv[0] == 0 or h < 1.0                             # finer levels for rings seen off-axis


def test_board_regions_closer_than_the_gap_are_merged():
    """The regions of two bright blobs (the halves of a board split by its ring) whose boxes (blob plus a
    margin of a fifth of its size + 2 half-res px) lie 4 px apart are one with the default gap, two
    without; a blob far away stays apart."""
    from crossdet.detector.threshold import board_rois

    half = np.full((240, 376), 60, np.uint8)
    half[100:112, 100:110] = 220            # left half of a board: box x 192..228 (full res)
    half[100:112, 120:130] = 220            # right half: box x 232..268, 4 px further
    half[100:112, 200:210] = 220            # another board, far away
    merged = board_rois(half, DetectorParams(), (480, 752))
    apart = board_rois(half, DetectorParams(roi_merge_gap_px=0), (480, 752))
    assert len(merged) == 2 and len(apart) == 3
    assert any(r.box[0] <= 200 and r.box[2] >= 260 for r in merged)   # one box spans both halves
    with pytest.raises(ValueError, match="roi_merge_gap_px"):
        DetectorParams(roi_merge_gap_px=-1)


def _board_mask_reference(bright, box, margin=3):
    """The board mask as OpenCV computes it: ``bright`` around ``box``, dilated by a (2m+1) square, cropped to the
    box's half-resolution pixels (from ``box // 2``) and doubled by nearest-neighbour resizing."""
    x0, y0, x1, y1 = box
    w, h = x1 - x0, y1 - y0
    hx0, hy0 = x0 // 2, y0 // 2
    sub = bright[max(0, hy0 - margin):hy0 + (h + 1) // 2 + margin, max(0, hx0 - margin):hx0 + (w + 1) // 2 + margin]
    m = cv2.dilate(sub, cv2.getStructuringElement(cv2.MORPH_RECT, (2 * margin + 1, 2 * margin + 1)))
    m = m[hy0 - max(0, hy0 - margin):, hx0 - max(0, hx0 - margin):][:(h + 1) // 2, :(w + 1) // 2]
    return cv2.resize(m, (2 * m.shape[1], 2 * m.shape[0]), interpolation=cv2.INTER_NEAREST)[:h, :w]


def test_board_mask_covers_bright_pixels_grown_by_the_margin():
    """A bright half-resolution pixel keeps a (2 * (2m + 1))-px square of the full-resolution region around it
    (a region dark everywhere: the mask itself)."""
    from crossdet.detector._regions import keep_near_bright

    bright = np.zeros((60, 80), np.uint8)
    bright[20, 10] = 255
    bright[0, 79] = 255                                   # at the binary's corner: clipped, no wrap-around

    def mask(box, m):
        x0, y0, x1, y1 = box
        out = np.empty((y1 - y0, x1 - x0), np.uint8)
        keep_near_bright(np.full_like(out, 255), bright, y0 // 2, x0 // 2, m, True, out)
        return out

    for m in (0, 3):
        got = mask((4, 10, 60, 100), m)
        np.testing.assert_array_equal(got, _board_mask_reference(bright, (4, 10, 60, 100), m))
        ys, xs = np.nonzero(got)
        assert (xs.min() + 4, xs.max() + 4, ys.min() + 10, ys.max() + 10) == (20 - 2 * m, 21 + 2 * m, 40 - 2 * m, 41 + 2 * m)
        assert len(xs) == (2 * (2 * m + 1)) ** 2
    assert mask((140, 0, 160, 8), 3).any()    # the region at the top-right corner sees its pixel


@pytest.mark.parametrize("seed", range(3))
def test_fine_threshold_near_the_board_is_opencvs_threshold_denoise_and_mask(seed):
    """The compiled denoise-and-mask pass gives what OpenCV's 3x3 box count and board mask give, on random gray
    regions of odd and even sizes and offsets (one at the frame's corner), with and without the board binary."""
    from crossdet.detector.threshold import fine_threshold

    rng = np.random.default_rng(seed)
    params = DetectorParams()
    gray_frame = cv2.GaussianBlur(rng.integers(0, 256, (480, 752)).astype(np.uint8), (5, 5), 0)
    bright = np.where(rng.random((240, 376)) < 0.15, 255, 0).astype(np.uint8)
    bright = cv2.dilate(bright, np.ones((3, 3), np.uint8))
    for trial in range(30):
        if trial == 0:
            x0, y0, x1, y1 = 752 - 41, 480 - 33, 752, 480
        else:
            x0, y0 = int(rng.integers(0, 700)), int(rng.integers(0, 430))
            x1, y1 = min(752, x0 + int(rng.integers(5, 200))), min(480, y0 + int(rng.integers(5, 200)))
        gray = gray_frame[y0:y1, x0:x1]
        b = cv2.adaptiveThreshold(gray, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY_INV,
                                  params.fine_block_size, params.fine_offset)
        count = cv2.boxFilter(b // 255, -1, (3, 3), normalize=False, borderType=cv2.BORDER_CONSTANT)
        b[count < 3] = 0
        np.testing.assert_array_equal(fine_threshold(gray, params), b)
        for margin in (3, 1):
            want = cv2.bitwise_and(b, _board_mask_reference(bright, (x0, y0, x1, y1), margin))
            got = fine_threshold(gray, params, bright=bright, box=(x0, y0, x1, y1), margin=margin)
            np.testing.assert_array_equal(got, want)


def test_nadir_level_closed_form_and_search_order():
    """The level where a nadir ring is 2.5 px wide: log2(0.1 f D / h / 2.5); with the altitude the detector
    searches that level first, then the finer ones."""
    import crossdet
    import crossdet.detector.search
    import fisheye
    from crossdet.detector.threshold import nadir_level

    p = DetectorParams()
    assert nadir_level(None, 180.0, p) is None and nadir_level(3.0, None, p) is None
    assert nadir_level(3.6, 180.0, p) == pytest.approx(1.0)   # 50 px ring, 5 px wide: 2.5 px at level 1
    assert nadir_level(0.45, 180.0, p) == pytest.approx(4.0)
    det = crossdet.Detector(fisheye.default_camera())
    order = []
    orig = crossdet.detector.search.ring_candidates

    def spy(binary, level, params, **kw):
        order.append(level)
        return orig(binary, level, params, **kw)

    img = np.full((480, 752), 128, np.uint8)
    try:
        crossdet.detector.search.ring_candidates = spy
        det.detect(img, altitude_m=3.6)      # levels 0..1, best 1.0: level 1 first, then 0 (the whole frame)
        assert order and order[0] == 1 and set(order) == {0, 1}
        order.clear()
        det.detect(img)                      # no altitude: coarse levels before the whole frame, the coarsest first
        assert order[0] == p.pyramid_levels - 1 == 3 and order[-1] == 0
    finally:
        crossdet.detector.search.ring_candidates = orig


@pytest.mark.render
def test_altitude_keeps_a_ring_far_off_axis():
    """About 1 m above the board the nadir ring is ~170 px, but near the top border (~70 deg off-axis) it is
    a fraction of that: passing the altitude must not drop the levels that see it."""
    render = pytest.importorskip("render")
    import crossdet
    import fisheye

    cam = fisheye.default_camera()
    h = 1.07
    img, lab = render.render(render.SceneParams(height_above_board_m=h, offset_y_m=3.02, yaw_deg=180.0, roll_deg=-3.44,
                                                car_heading_deg=143.4, seed=121190256), cam)
    assert lab["ring_diameter_px"] < 0.5 * cam.fx / h  # less than half its size at nadir
    found = crossdet.Detector(cam).detect(img, altitude_m=h)
    assert found
    assert np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1]) < 2.0


def test_a_board_with_a_large_ring_is_searched_first_at_the_ring_level():
    """The hole of a board's bright blob is the ring: its size (to the half-resolution pixel) picks the
    pyramid level where the ring is ~2.5 px wide, and the board's region is searched there first, on a
    crop of that level, before any full-resolution search; the ring is found in that first stage."""
    import crossdet
    import crossdet.detector.search
    from crossdet.detector.threshold import board_rois, bright_binary, ring_level, ring_min_px

    p = DetectorParams()
    assert [ring_level(d, p) for d in (10, 30, 40, 60, 100, 200, 400)] == [0, 0, 1, 1, 2, 3, 3]  # round(log2(0.1 d / 2.5))
    assert ring_level(400, DetectorParams(pyramid_levels=3)) == 2  # capped at the coarsest level searched
    for L in (1, 2, 3):  # ring_min_px: the smallest diameter sent to a level
        assert ring_level(ring_min_px(L, p) * 0.999, p) == L - 1 and ring_level(ring_min_px(L, p) * 1.001, p) == L
    img = np.full((480, 752), 90, np.uint8)
    c, r = (300, 260), 24                                   # outer radius 24 + half the 5 px stroke: 53 px across
    cv2.rectangle(img, (c[0] - 50, c[1] - 50), (c[0] + 50, c[1] + 50), 230, -1)
    cv2.circle(img, c, r, 20, 5)
    d = int(0.75 * r / np.sqrt(2))
    for s in (1, -1):
        cv2.line(img, (c[0] - d, c[1] - s * d), (c[0] + d, c[1] + s * d), 20, 5)
    half = cv2.pyrDown(img)
    regs = board_rois(half, p, img.shape, bright=bright_binary(half, p))
    assert len(regs) == 1 and regs[0].holed
    assert 53 <= regs[0].hole_px <= 63                      # the ring's outer diameter, widened by pyrDown's blur
    seen = []
    orig = crossdet.detector.search.ring_candidates

    def spy(binary, level, params, **kw):
        seen.append((level, binary.shape, kw.get("offset")))
        return orig(binary, level, params, **kw)

    try:
        crossdet.detector.search.ring_candidates = spy
        # the half-resolution regions' early stage (the quick look at quarter resolution, on by default, is
        # tested on a rendered frame)
        found = crossdet.Detector(None, DetectorParams().without("quick_boards")).detect(img)
    finally:
        crossdet.detector.search.ring_candidates = orig
    level, shape, off = seen[0]
    box = regs[0].box
    assert level == 1 and off == (box[0] // 2 * 2, box[1] // 2 * 2)
    assert shape == (-(-box[3] // 2) - box[1] // 2, -(-box[2] // 2) - box[0] // 2)   # the region's crop of level 1
    assert len(seen) == 1                                   # found there: no other stage searched
    assert found and np.hypot(found[0].center[0] - c[0], found[0].center[1] - c[1]) < 1.0


def test_a_board_too_large_for_a_region_has_its_ring_searched_first_at_the_ring_level():
    """A close board (300 px, above ``board_max_px``) makes no region (in rendered frames the white quadrants
    inside its ring often do, and were searched first): its bright blob's hole (the ring, 0.68 of the side) is
    reported as a large board (``board_rois(large=...)``), and its ring's level (3: a 204 px ring is 2.5 px wide at
    x1/8) is searched first, on the board's crop; the ring is found in that first stage. Without ``board_levels``
    the whole frame's level 3 is searched instead. A bare board gives no detection."""
    import crossdet
    from crossdet.detector.threshold import board_rois, bright_binary

    from tests.helpers import searched_stages

    p = DetectorParams()

    def drawn(ring: bool):
        img = np.full((480, 752), 90, np.uint8)
        c, side = (376, 240), 300
        cv2.rectangle(img, (c[0] - side // 2, c[1] - side // 2), (c[0] + side // 2, c[1] + side // 2), 230, -1)
        if ring:
            r = int(0.68 * side / 2)
            w = int(0.2 * r)
            cv2.circle(img, c, r - w // 2, 20, w)
            d = int(0.76 * r / np.sqrt(2))
            for s in (1, -1):
                cv2.line(img, (c[0] - d, c[1] - s * d), (c[0] + d, c[1] + s * d), 20, w)
        return img, c

    img, c = drawn(True)
    half = cv2.pyrDown(img)
    large: list = []
    board_rois(half, p, img.shape, bright=bright_binary(half, p), large=large)
    assert len(large) == 1 and 0.95 * 204 <= large[0].hole_px <= 1.1 * 204  # the ring's outer diameter
    assert crossdet.Detector(None).detect(drawn(False)[0]) == []  # a bare board (its rim is a holed bright blob too)
    for flag in (True, False):
        found, seen = searched_stages(crossdet.Detector(None, (DetectorParams() if flag else DetectorParams().without("board_levels")).without("quick_boards")), img)
        assert found and np.hypot(found[0].center[0] - c[0], found[0].center[1] - c[1]) < 1.0
        if flag:
            assert seen == [(3, (large[0].box[0] // 8 * 8, large[0].box[1] // 8 * 8))]  # level 3's crop, on its grid
        else:
            assert seen[0] == (3, (0, 0))  # the whole frame's level 3, after any full-resolution regions


def _board_rois_reference(binary, params, shape0, *, size_px=None, large=None, scale=2, min_hole_px=0.0):
    """board_rois written out plainly with OpenCV's boundingRect / contourArea, for the compiled version."""
    contours, hier = cv2.findContours(binary, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_SIMPLE)
    if hier is None:
        return []
    hier = hier[0]
    H, W = shape0
    lo, hi = (params.board_min_px, params.board_max_px) if size_px is None else size_px
    lo, hi = lo / scale, hi / scale
    rois = []
    for i, cnt in enumerate(contours):
        if hier[i, 3] >= 0 or len(cnt) < 3:
            continue
        x, y, w, h = cv2.boundingRect(cnt)
        big, small = max(w, h), min(w, h)
        children = []
        c = hier[i, 2]
        while c >= 0:
            children.append(contours[c])
            c = hier[c, 0]
        if large is not None and big > params.board_max_px / scale and big <= 4 * small:
            hole = max([max(cv2.boundingRect(k)[2:]) for k in children], default=0)
            if scale * hole >= params.board_max_px / 4 and 0.4 * big <= hole <= 0.95 * big:
                m = max(w, h) // 10 + 2
                large.append(((max(0, scale * (x - m)), max(0, scale * (y - m)), min(W, scale * (x + w + m)),
                               min(H, scale * (y + h + m))), True, float(scale * hole)))
        if not (lo <= big <= hi and big <= 4 * small):
            continue
        holes = [max(cv2.boundingRect(k)[2:]) for k in children if cv2.contourArea(k) > 0.5]
        hole = max(holes, default=0)
        if min_hole_px and scale * hole < min_hole_px:
            continue
        m = max(w, h) // 5 + 2
        rois.append(((max(0, scale * (x - m)), max(0, scale * (y - m)), min(W, scale * (x + w + m)),
                      min(H, scale * (y + h + m))), (bool(holes), w * h), float(scale * hole)))
    if large is not None:
        large.sort(key=lambda r: -r[2])
    return _merge_reference(rois, params.roi_merge_gap_px)


def _merge_reference(rois, gap):
    """Join overlapping boxes (within ``gap``) until none do; highest (holed, area) first."""
    boxes = [[list(b), k, hole] for b, k, hole in rois]
    merged = True
    while merged:
        merged = False
        out = []
        for r, k, hole in boxes:
            for o in out:
                b = o[0]
                if r[0] < b[2] + gap and b[0] < r[2] + gap and r[1] < b[3] + gap and b[1] < r[3] + gap:
                    o[0] = [min(b[0], r[0]), min(b[1], r[1]), max(b[2], r[2]), max(b[3], r[3])]
                    o[1], o[2] = max(o[1], k), max(o[2], hole)
                    merged = True
                    break
            else:
                out.append([r, k, hole])
        boxes = out
    boxes.sort(key=lambda bk: bk[1], reverse=True)
    return [(tuple(b), bool(k[0]), float(hole)) for b, k, hole in boxes]


def _blobs_from_opencv(b):
    """What ``region_boxes`` needs, read off OpenCV's two-level contours: per outer contour (OpenCV's order) its
    bounding box, speck (fewer than 3 points), largest hole side (boundingRect of the hole contours of area
    above 0.5) and whether it has such a hole."""
    contours, hier = cv2.findContours(b, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_SIMPLE)
    rows = []
    for i, c in enumerate(contours):
        if hier[0][i, 3] >= 0:
            continue
        x, y, w, h = cv2.boundingRect(c)
        holes, k = [], hier[0][i, 2]
        while k >= 0:
            if cv2.contourArea(contours[k]) > 0.5:
                holes.append(max(cv2.boundingRect(contours[k])[2:]))
            k = hier[0][k, 0]
        rows.append((x, y, w, h, len(c) < 3, max(holes, default=0), bool(holes)))
    return [np.array(col) for col in zip(*rows)]


@pytest.mark.parametrize("seed", range(6))
def test_blobs_from_runs_are_opencvs_contours(seed):
    """Blobs labelled from pixel runs, as ``findContours(RETR_CCOMP, CHAIN_APPROX_SIMPLE)`` describes them: order,
    boxes, specks (one pixel, one-pixel lines along rows, columns and both diagonals), holes (nested blobs in
    holes, holes open to the edge, diagonal gaps, which 8-connected blobs close) on images of odd and even
    widths, sparse and dense."""
    from crossdet.detector.threshold import bright_blobs

    rng = np.random.default_rng(seed)
    for trial in range(40):
        H, W = int(rng.integers(5, 130)), int(rng.integers(5, 200))
        b = np.zeros((H, W), np.uint8)
        for _ in range(int(rng.integers(1, 25))):
            x, y = int(rng.integers(-5, W)), int(rng.integers(-5, H))
            kind = rng.integers(0, 5)
            if kind == 0:  # a board with a ring-shaped hole and maybe a blob inside it
                r = int(rng.integers(3, 30))
                cv2.rectangle(b, (x, y), (x + 2 * r, y + 2 * r), 255, -1)
                cv2.circle(b, (x + r, y + r), int(0.7 * r), 0, -1)
                if rng.uniform() < 0.5:
                    cv2.circle(b, (x + r, y + r), int(0.3 * r), 255, -1)
            elif kind == 1:  # lines: rows, columns, diagonals
                d = int(rng.integers(1, 20))
                end = [(x + d, y), (x, y + d), (x + d, y + d), (x + d, y - d)][int(rng.integers(0, 4))]
                cv2.line(b, (x, y), end, 255, 1, lineType=4 if rng.uniform() < 0.5 else 8)
            elif kind == 2:  # an outline (a hole the size of the shape)
                cv2.ellipse(b, (x, y), (int(rng.integers(2, 25)), int(rng.integers(2, 25))), float(rng.uniform(0, 180)),
                            0, 360, 255, int(rng.integers(1, 3)))
            else:
                cv2.rectangle(b, (x, y), (x + int(rng.integers(0, 12)), y + int(rng.integers(0, 12))), 255, -1)
        b[rng.uniform(size=b.shape) < rng.choice([0.0, 0.01, 0.2, 0.5])] = 255  # specks, up to dense noise
        if not b.any():
            continue
        want, got = _blobs_from_opencv(b), bright_blobs(b)
        for name, x, y in zip(("x0", "y0", "w", "h", "speck", "hole", "holed"), want, got):
            np.testing.assert_array_equal(y, x, err_msg=f"{name}, trial {trial}, {b.shape}")


@pytest.mark.parametrize("seed", range(3))
def test_roof_blobs_are_opencvs_components_of_roof_size(seed):
    """Random half-resolution bright binaries (roofs, boards, strips, specks): ``roof_blobs`` gives the boxes of
    OpenCV's 8-connected components whose longer side is over ``board_max_px`` and up to ``roof_blob_max_px``
    at full resolution and at most four times their shorter side, grown by ``ROOF_MARGIN_PX`` and clipped to the frame, the largest boxes first, at most
    ``ROOF_MAX_BLOBS``."""
    from crossdet.detector.threshold import ROOF_MARGIN_PX, ROOF_MAX_BLOBS, roof_blobs

    rng = np.random.default_rng(seed)
    params = DetectorParams()
    m = ROOF_MARGIN_PX
    n_found = 0
    for trial in range(20):
        img = np.zeros((240, 376), np.uint8)
        for _ in range(int(rng.integers(2, 12))):
            x, y = int(rng.integers(-20, 376)), int(rng.integers(-20, 240))
            w, h = int(rng.integers(1, 260)), int(rng.integers(1, 120))
            cv2.rectangle(img, (x, y), (x + w, y + h), 255, -1)
            if rng.uniform() < 0.5 and min(w, h) > 8:  # a dark car or a hole in it
                cv2.rectangle(img, (x + 3, y + 3), (x + w // 2, y + h // 2), 0, -1)
        img[rng.uniform(size=img.shape) < 0.01] = 255
        n, _, st, _ = cv2.connectedComponentsWithStats(img, connectivity=8)
        want = []
        for x, y, w, h, _a in st[1:]:
            if params.board_max_px < 2 * max(w, h) <= params.roof_blob_max_px and max(w, h) <= 4 * min(w, h):
                want.append(((w * h), (max(0, 2 * x - m), max(0, 2 * y - m), min(752, 2 * (x + w) + m), min(480, 2 * (y + h) + m))))
        got = roof_blobs(img, params, (480, 752))
        assert len(got) == min(len(want), ROOF_MAX_BLOBS)
        assert len(set(got)) == len(got) and set(got) <= {b for _, b in want}
        # the largest boxes: each returned box is as large as every one left out
        left = [a for a, b in want if b not in got]
        kept = [a for a, b in want if b in got]
        assert not left or min(kept) >= max(left), (kept, left)
        n_found += len(got)
    assert n_found > 10  # the binaries do hold roof-sized blobs


@pytest.mark.parametrize("seed", range(4))
def test_compiled_board_regions_match_the_plain_opencv_version(seed):
    """Random bright blobs (boards with and without holes, merged pairs, long strips, specks) at half and quarter
    resolution: the same regions, priorities, holes and large boards as the plain loop over OpenCV's contours."""
    from crossdet.detector.threshold import board_rois

    rng = np.random.default_rng(seed)
    params = DetectorParams()
    for trial in range(12):
        scale = 2 if trial % 3 else 4
        img = np.zeros((480 // scale, 752 // scale), np.uint8)
        for _ in range(int(rng.integers(3, 30))):
            x, y = int(rng.integers(0, img.shape[1])), int(rng.integers(0, img.shape[0]))
            w, h = int(rng.integers(1, 90)), int(rng.integers(1, 90))
            cv2.rectangle(img, (x, y), (x + w, y + h), 255, -1)
            if rng.uniform() < 0.6 and min(w, h) > 4:  # a hole: the ring
                cv2.ellipse(img, (x + w // 2, y + h // 2), (int(w * rng.uniform(0.1, 0.45)), int(h * rng.uniform(0.1, 0.45))),
                            0, 0, 360, 0, -1)
        img[rng.uniform(size=img.shape) < 0.02] = 255  # specks
        kw = {"scale": scale, "min_hole_px": float(rng.choice([0.0, 20.0, 35.0]))}
        if trial % 2:
            kw["size_px"] = (float(rng.uniform(8, 30)), float(rng.uniform(60, 200)))
        large_a, large_b = [], []
        got = board_rois(img, params, (480, 752), bright=img, large=large_a, **kw)
        want = _board_rois_reference(img, params, (480, 752), large=large_b, **kw)
        assert [(r.box, r.holed, r.hole_px) for r in got] == want
        assert [(r.box, r.holed, r.hole_px) for r in large_a] == large_b


def test_ring_depth_reads_the_drawn_ring_and_nothing_on_a_blank_board():
    """The labelled ring's depth below the board beside it: the drawn gray levels (235 board, 20 ink: 215 deep,
    less the area-averaging at its edges), a fraction of a stroke's contrast for a thin ring, 0 on a blank board."""
    from crossdet.evaluate import RING_WASHED_OUT_GRAY, ring_depth

    from tests.detector.drawn import draw_pattern, draw_pattern_on

    ell = {"center": [200.0, 150.0], "axes": [60.0, 60.0], "angle_deg": 0.0}
    img = draw_pattern_on(np.full((300, 400), 90, np.uint8), (200.0, 150.0), 60)
    assert ring_depth(img, ell) == pytest.approx(215, abs=3)
    blank = img.copy()
    cv2.rectangle(blank, (130, 80), (270, 220), 235, -1)
    assert abs(ring_depth(blank, ell)) < RING_WASHED_OUT_GRAY
    # a thin ring (2.5 % of its diameter: 1.5 px at 60 px) is still tens of gray levels deep
    thin = draw_pattern(fisheye.THIN, 60.0, noise=0.0, angle_deg=0.0)
    ell_t = {"center": [331.3, 236.7], "axes": [60.0, 60.0], "angle_deg": 0.0}
    assert 40 < ring_depth(thin, ell_t) < 200
    # half the ring off the image: the half in view is measured; none in view is NaN
    assert ring_depth(img[:, :200], ell) == pytest.approx(215, abs=3)
    assert np.isnan(ring_depth(img, {"center": [-500.0, -500.0], "axes": [60.0, 60.0], "angle_deg": 0.0}))
