"""The landing-pattern detector: threshold -> candidates -> verify -> refine -> Detection."""

from __future__ import annotations

import math
import time
from dataclasses import replace

import cv2
import numpy as np

import fisheye

from ._precheck_kernels import snap_ring
from ._stats import percentile
from .budget import COST, WorkBudget
from .candidates import RingCandidate, board_blob_candidates, board_hole_candidates, board_hull_candidates, ellipse_points, find_contours, fit_residual, ring_candidates
from .detection import Detection
from .ellipse_fit import fit_ellipse
from .frame import as_altitude, as_gray, step_fraction
from .params import DetectorParams, VARIANTS
from .precheck import _SNAP_COS, _SNAP_MAX_AXIS_RATIO, _SNAP_RATIOS, _SNAP_SIN, _ring_contrast_ok, _scaled, _smooth_ring_contrast, _snap_shape
from .rectify import Patch, ViewGeometry, _circle_through, _two_circle_frame, ellipse_affine, ring_edge
from .refine import refine_center, refine_center_edges
from .roi import search_box
from .threshold import BoardRegion, board_rois, bright_binary, fine_threshold, levels_for_altitude, nadir_level, pyramid, ring_level, ring_min_px, roof_blobs, threshold
from .verify._faint_kernels import best_fourth_harmonic
from .verify._pattern_fit import PHI_TABLE, pattern_fit, pattern_search
from .verify.closing import verify_closing
from .verify.faint import FAINT_SHIFTS, verify_faint
from .verify.levels import PATCH_RADIUS, faint_floor, patch_levels
from .verify.lines import verify_lines
from .verify.model import verify_model
from .verify.thinning import verify_thinning
from .verify.whole import continued_arms, dark_quadrants

__all__ = ["Detector", "SEARCH_STAGES", "STAGES"]

STAGES = ("threshold", "candidates", "verification", "refinement")
#: the search stages, in the order a frame runs them (``Detection.stage`` names the one that found it): the
#: previous frame's region (``roi=``), boards seen at quarter resolution, boards too large for a region at their
#: ring's level, the clean rings of the board regions, the coarse levels of the whole frame, the whole frame at
#: full resolution, the hulls of broken rings in the regions, then the fallbacks run only when nothing is found
SEARCH_STAGES = ("roi", "quick_boards", "board_levels", "regions", "levels", "frame", "region_hulls",
                 "narrow_boards", "wide", "board_blobs", "roof_blobs", "board_holes", "board_hulls")
_VERIFY = {"closing": verify_closing, "thinning": verify_thinning, "lines": verify_lines}
#: a hull of fewer than 8 points is verified from its ellipse and must score this much (noise makes such hulls too)
_SHORT_HULL_MIN_SCORE = 0.5
#: a board region's two candidate passes: its clean rings, then the hulls of broken ones
_PASSES = {"clean": {"hull": False}, "hulls": {"hull": True, "hollow": False}, "wide": {"hull": False}}


class Detector:
    """Finds the MBZIRC landing pattern (black ring + X cross) in a frame.

    Parameters
    ----------
    camera : fisheye.CameraModel or None
        The calibrated camera; None for an uncalibrated (perspective) camera,
        in which case geometry is done in image pixels.
    params : DetectorParams, optional
        Thresholds; defaults follow the paper.

    Examples
    --------
    >>> import numpy as np, fisheye
    >>> det = Detector(fisheye.default_camera())
    >>> det.detect(np.full((480, 752), 128, np.uint8))
    []
    """

    def __init__(self, camera: fisheye.CameraModel | None, params: DetectorParams | None = None) -> None:
        if camera is not None and not isinstance(camera, fisheye.CameraModel):
            raise TypeError(f"camera must be a fisheye camera model or None, got {type(camera).__name__}")
        if params is not None and not isinstance(params, DetectorParams):
            raise TypeError(f"params must be a DetectorParams, got {type(params).__name__}")
        self.camera = camera
        self.params = params or DetectorParams()
        fb = self.params.fallback_board_block_size
        self._narrow = replace(self.params, board_block_size=fb) if fb else None  # the fallback's board threshold
        hb = self.params.hole_board_block_size
        self._holes = replace(self.params, board_block_size=hb) if hb else None  # the last fallback's
        # the quick look's board threshold at quarter resolution: the same neighbourhood, half the block
        self._quarter = replace(self.params, board_block_size=self.params.board_block_size // 2 | 1)
        lut = None
        if camera is not None:
            try:
                lut = fisheye.LutUndistorter(camera, bins=self.params.lut_bins)
            except ValueError:
                lut = None  # tangential distortion: exact undistortion instead
        self.geometry = ViewGeometry(camera, lut)

    # ------------------------------------------------------------------------------------
    def detect(self, image, altitude_m: float | None = None, *, roi=None, timings: dict | None = None) -> list[Detection]:
        """Detect the pattern in one frame.

        Parameters
        ----------
        image : ndarray
            HxW uint8 gray or HxWx3 BGR uint8, the camera's size.
        altitude_m : float, optional
            Camera height above the board; narrows the threshold scales searched.
        roi : Detection or (x0, y0, x1, y1), optional
            Where to look first (tracking): the previous frame's detection (its board, grown by
            ``params.roi_margin`` ring diameters on each side, at the ring's own pyramid levels) or a box in
            pixels. When the pattern is not found there, the whole frame is searched as without it; the
            detector keeps no state of its own between frames.
        timings : dict, optional
            If given, filled with seconds spent per stage (``STAGES``).

        Returns
        -------
        list of Detection
            Best first; empty when there is no pattern, or when the frame is noise rather than a scene
            (``params.max_step_fraction``); never raises on a valid frame.
        """
        gray = as_gray(image, size=None if self.camera is None else self.camera.size)
        altitude_m = as_altitude(altitude_m)
        t = {k: 0.0 for k in STAGES}
        clock = time.perf_counter
        p = self.params
        t0 = clock()
        if p.max_step_fraction < 1 and step_fraction(gray) > p.max_step_fraction:
            # noise, not a scene (corrupted transmission, impulse noise): patterns "verified" in it are chance
            if timings is not None:
                timings.update(t, total=clock() - t0, candidates_n=0)
            return []
        focal = None if self.camera is None else self.camera.fx
        levels = levels_for_altitude(altitude_m, focal, p)
        pyr = pyramid(gray, max(max(levels) + 1, 2))
        t["threshold"] += clock() - t0
        cut = p.partial and "lines" in p.variants
        # with a lens model, a ring bent by the distortion is tested as an ellipse in the undistorted view
        loose = None if self.camera is None else max(p.max_fit_residual_image, p.max_fit_residual)
        found: list[Detection] = []
        n_cands = 0
        work = _Work(WorkBudget(max_work=p.max_work, max_stage_work=p.max_stage_work, deadline_ms=p.deadline_ms))
        traced: dict = {}  # (level, box) -> (offset, binary, contours), shared by a region's two passes

        def search(stage_list, mask, name: str | None = None) -> bool:
            """Run the stages (``mask``: the half-resolution bright binary of their regions; ``name``: the stage
            name their detections and work are reported under, else each stage's own); True once done."""
            nonlocal n_cands
            for L, reg, kind in stage_list:
                work.stage = name or _stage_name(L, reg, kind)
                if work.budget.exhausted:
                    return True
                t1 = clock()
                box = None if reg is None else reg.box
                key = (L, box, kind == "wide")
                if key not in traced:
                    if kind == "wide":
                        off, b = (box[0], box[1]), threshold(gray[box[1]:box[3], box[0]:box[2]], p, prefilter=True)
                    elif L == 0:
                        off, b = self._fine_binary(gray, reg, mask)
                    elif reg is None:
                        off, b = (0, 0), threshold(pyr[L], p)
                    else:
                        off, b = _level_binary(pyr[L], L, reg.box, p)
                    t2 = clock()
                    t["threshold"] += t2 - t1
                    traced[key] = (off, b, find_contours(b))
                    t1 = t2
                off, b, contours = traced[key]
                kw = _PASSES.get(kind) or {"partial": 0 < L <= p.partial_max_level and cut}
                if L == 0 and kind == "clean" and cut and p.partial_in_regions and box is not None \
                        and _at_border(box, gray.shape):
                    # a board region reaching the frame's edge: its ring may be cut there, and a ring cut near its
                    # centre and squeezed far off-axis is a pixel thick, broken up on the coarse levels (the crop's
                    # other edges count as a border too: a ring the crop cuts is fitted from its arc as well)
                    kw = {**kw, "partial": True}
                cands = ring_candidates(b, L, p, offset=off, max_residual=loose, contours=contours, **kw)
                groups = [g for g in _group(cands) if not _covered(g[0], found)][: p.max_candidates]
                n_cands += len(groups)
                t["candidates"] += clock() - t1
                # snapping a failed outline onto a ring nearby: on a small or holed board only (in a large
                # region or the whole frame, the more hypotheses tested in noise, the more pass by chance)
                snap = reg is not None and (reg.holed or (reg.box[2] - reg.box[0]) * (reg.box[3] - reg.box[1]) <= p.small_roi_px)
                for group in groups:
                    if not work.left():
                        break
                    for cand in group:  # the same ring from several thresholds: best fit first, stop at the first that verifies
                        det = self._verify(gray, cand, t, snap=snap, work=work)
                        if det is not None:
                            found.append(replace(det, stage=work.stage))
                            break
                    if det is not None and p.max_detections and len(_nms(found)) >= p.max_detections:
                        return True
            return False

        # the cheapest way to the most likely pattern first; with ``max_detections`` the search stops once that
        # many patterns are verified. Boards whose ring is large enough for a coarser level show at quarter
        # resolution: those rings first, before the half-resolution board regions are traced at all (most frames
        # with such a ring end there); then the planned stages (``_plan``) and, with nothing found, the fallbacks
        done = False
        if roi is not None:
            t1 = clock()
            box = search_box(roi, gray.shape, margin=p.roi_margin)
            t["threshold"] += clock() - t1
            done = box is not None and search(self._roi_stages(*box, levels, len(pyr)), None, "roi")
        quick = [st for st in self._quick_stages(pyr, t) if st[0] in levels] \
            if p.quick_boards and 0 in levels and not done else []
        regions_found, bright, boards, stages = [], None, [], []
        done = done or (bool(quick) and search(quick, None, "quick_boards"))
        if not done:
            regions_found, bright, boards, stages = self._plan(gray, pyr, levels, altitude_m, t)
            done = search(stages, bright)
        if not done and not found and self._narrow is not None and bright is not None \
                and None not in regions_found:
            # nothing found: a board darker than a wide neighbourhood (grey on a dark car in bright sand) makes no
            # region with the wide block; look again with a narrower one, in the small regions not searched yet
            t1 = clock()
            narrow = bright_binary(pyr[1], self._narrow)
            searched = [r.box for r in regions_found if r is not None]
            extra = [r for r in board_rois(pyr[1], p, gray.shape, size_px=_board_sizes(self.camera, altitude_m, p),
                                           bright=narrow)
                     if r.holed and (r.box[2] - r.box[0]) * (r.box[3] - r.box[1]) <= p.small_roi_px
                     and not any(_inside(r.box, d) for d in searched)]
            t["threshold"] += clock() - t1
            search(_region_stages(extra), narrow, "narrow_boards")
        if not found and p.wide_min_px and 0 in levels:
            # still nothing: a ring whose own level merges it with something dark beside it (the drone's shadow
            # joining it to the board's frame) can be clean at full resolution with the coarse block
            wide = [(0, r, "wide") for r in regions_found if r is not None and r.holed
                    and min(r.box[2] - r.box[0], r.box[3] - r.box[1]) >= p.wide_min_px]
            search(wide, bright, "wide")
        if not found and p.blob_margin and 0 in levels:
            # still nothing: a board clipped white over a bright roof leaves its faint small ring no outline;
            # the board itself, the brightest blob of its region, says where the ring is and how large (every
            # board region, also when they were too many to narrow the search)
            work.stage = "board_blobs"
            for reg in boards:
                if not work.left():
                    break
                t1 = clock()
                cands = board_blob_candidates(gray, reg.box, p)
                t["candidates"] += clock() - t1
                det = self._first_verified(gray, cands, t, work)
                if det is not None:
                    found.append(det)
                    break
            if not found and p.roof_blob_max_px and bright is not None:
                # and still nothing: a board merged with a bright roof into one blob too large for a region; the
                # board, clipped whiter than the roof, is its brightest few pixels (a board's worth at most)
                work.stage = "roof_blobs"
                t1 = clock()
                boxes = roof_blobs(bright, p, gray.shape)
                cands: list = []
                for box in boxes:  # a blob in another's hole has a box inside the other's: the same boards twice
                    cands += [c for c in board_blob_candidates(
                        gray, box, p, quantile=max(0.99, 1 - _ROOF_TOP_PX / ((box[2] - box[0]) * (box[3] - box[1]))))
                        if not any(math.dist(c.ellipse[0], o.ellipse[0]) < 0.25 * o.major_px for o in cands)]
                t["candidates"] += clock() - t1
                det = self._first_verified(gray, cands, t, work)
                if det is not None:
                    found.append(det)
        if not found and self._holes is not None and 0 in levels and len(pyr) > 1:
            # still nothing: a grey board a few pixels across on a dark car roof is no brighter than the ground
            # around the car (no region) and its ring joins the board's edge (no outline): with a narrow block
            # the board is a blob and its ring and cross a hole, whose moments give the ring
            work.stage = "board_holes"
            t1 = clock()
            hb = bright_binary(pyr[1], self._holes)
            regs = [r for r in board_rois(pyr[1], self._holes, gray.shape, bright=hb, size_px=(p.board_min_px, _HOLE_BOARD_MAX_PX))
                    if r.holed][:_HOLE_MAX_REGIONS]
            cands = [c for r in regs for c in board_hole_candidates(hb, r.box)]
            t["candidates"] += clock() - t1
            det = self._first_verified(gray, cands, t, work)
            if det is None and p.hull_max_blobs:
                # and still nothing: the board's white margin, a pixel wide at half resolution, is open on one
                # side (no hole); the blob's convex hull still covers the board, and its centre is the ring's
                work.stage = "board_hulls"
                t1 = clock()
                cands = board_hull_candidates(hb, p, camera=self.camera)
                t["candidates"] += clock() - t1
                det = self._first_verified(gray, cands, t, work)
            if det is not None:
                found.append(det)
        found = _nms(found)
        found.sort(key=lambda d: -d.score)
        if timings is not None:
            timings.update(t)
            timings["total"] = clock() - t0
            timings["candidates_n"] = n_cands
            timings["budget"] = work.budget.report()
        return found[: p.max_detections] if p.max_detections else found

    def _plan(self, gray: np.ndarray, pyr: list[np.ndarray], levels: list[int], altitude_m: float | None,
              t: dict) -> tuple[list, np.ndarray | None, list, list]:
        """The search stages, cheapest way to the most likely pattern first, with the board regions they come from:
        ``(regions, bright binary, every board region, stages)`` (``_fine_regions``).

        A stage is ``(level, board region or None, pass)``. Board regions with a hole (the ring and cross inside
        a white board, most likely first, whatever their size: a board merged with a bright roof is large), then
        small regions without, the coarser levels, then large regions and the whole frame, the costliest.
        """
        p = self.params
        clock = time.perf_counter
        focal = None if self.camera is None else self.camera.fx
        holed: list = []
        small: list = []
        large: list = []
        # a board whose hole (the ring) is large: its region at the ring's own pyramid level first (a quarter or
        # a sixteenth or a 64th of the pixels and noise contours), then at full resolution with the other holed regions
        early: list = []
        regions_found: list = []
        boards: list = []
        bright = None
        if 0 in levels:
            t1 = clock()
            regions_found, bright, big_boards, boards = self._fine_regions(gray, pyr, altitude_m)
            # a board too large for a region (close by) whose hole is a large ring: that ring's level, on the
            # board's crop, before every full-resolution region (their blobs may be the ring's white quadrants)
            for reg in big_boards + [r for r in regions_found if r is not None and r.holed]:
                L = ring_level(reg.hole_px, p)
                if 0 < L < len(pyr) and L in levels:
                    early.append((L, reg, "clean"))
            for reg in regions_found:
                area = gray.size if reg is None else (reg.box[2] - reg.box[0]) * (reg.box[3] - reg.box[1])
                (holed if reg is not None and reg.holed else small if area <= p.small_roi_px else large).append(reg)
            t["threshold"] += clock() - t1
        coarse = [(L, None, "frame") for L in sorted(levels, reverse=True) if 0 < L < len(pyr)]
        best = nadir_level(altitude_m, focal, p)
        if best is None:
            stages = early + _region_stages(holed + small) + coarse + _region_stages(large)
        else:
            # with the altitude, the level that fits a ring at nadir first, then the finer ones (off-axis
            # rings look smaller); the full-resolution regions count as level 0
            groups = [(st[0], [st]) for st in coarse] + ([(0, _region_stages(holed + small + large))] if 0 in levels else [])
            groups.sort(key=lambda g: (abs(g[0] - best), -g[0]))
            stages = early + [s for _, grp in groups for s in grp]
        return regions_found, bright, boards, stages

    def _roi_stages(self, box: tuple[int, int, int, int], ring_px: float | None, levels: list[int], n_levels: int) -> list:
        """Stages for a region to look at first (``detect(roi=...)``): the ring's own pyramid level and its
        neighbours' when its size is known (it changes between frames), else every coarse level the box can hold
        a ring for; then full resolution, clean rings and hulls."""
        p = self.params
        reg = BoardRegion(box, True, float(ring_px or 0.0))
        if ring_px:
            coarse = sorted({ring_level(ring_px * k, p) for k in (1 / 1.3, 1.0, 1.3)}, reverse=True)
        else:
            side = min(box[2] - box[0], box[3] - box[1])
            coarse = [L for L in range(n_levels - 1, 0, -1) if ring_min_px(L) <= side]
        stages = [(L, reg, "clean") for L in coarse if 0 < L < n_levels and L in levels]
        if 0 in levels:
            stages += [(0, reg, "clean"), (0, reg, "hulls")]
        return stages

    def _quick_stages(self, pyr: list[np.ndarray], t: dict) -> list:
        """Stages for the boards seen at quarter resolution whose hole is a ring large enough for a coarser level
        (``ring_level`` >= 1: about 35 px): each ring's level, on its board's crop (``params.quick_boards``)."""
        if len(pyr) < 3:
            return []
        p = self.params
        t1 = time.perf_counter()
        big: list = []
        q = self._quarter
        lo = ring_min_px(1)  # a blob holding such a ring is at least as large
        rois = board_rois(pyr[2], q, pyr[0].shape, size_px=(lo, p.board_max_px), bright=bright_binary(pyr[2], q),
                          large=big, scale=4, min_hole_px=lo)
        stages = []
        for reg in big + [r for r in rois if r.holed]:
            L = ring_level(reg.hole_px, p)
            if 0 < L < len(pyr):
                stages.append((L, reg, "clean"))
        t["threshold"] += time.perf_counter() - t1
        return stages

    def warmup(self) -> None:
        """Load (or compile) the detector's compiled kernels now instead of on the first frames.

        A fresh process spends a few hundred milliseconds on the first frame and a few more on the
        first ring cut by the border; call this once at start-up so that flight frames run at their
        usual speed. Runs the detector on drawn patterns (whole, and cut by the border).
        """
        W, H = (752, 480) if self.camera is None else self.camera.size
        if self.camera is not None:
            self.geometry.rays(np.array([[0.0, 0.0], [W / 2, H / 2]]))  # a corner: beyond the LUT, exact unprojection
        for cx, cy, r in ((W / 2, H / 2, 20), (W / 2, H / 2, 60), (W / 2, H - 10, 80)):
            img = np.full((H, W), 90, np.uint8)
            c = (int(cx), int(cy))
            cv2.rectangle(img, (c[0] - int(1.5 * r), c[1] - int(1.5 * r)), (c[0] + int(1.5 * r), c[1] + int(1.5 * r)), 230, -1)
            cv2.circle(img, c, r, 20, max(1, r // 8))
            d = int(0.75 * r / np.sqrt(2))
            for s in (1, -1):
                cv2.line(img, (c[0] - d, c[1] - s * d), (c[0] + d, c[1] + s * d), 20, max(1, r // 8))
            self.detect(img)
        # a failed small outline snapped onto a ring, a faint small ring's precheck and cross test (no warm-up
        # frame needs them)
        snap_ring(img, W / 2, H / 2, 20.0, 20.0, 0.0, _SNAP_RATIOS, 0.3, _SNAP_COS, _SNAP_SIN)
        _smooth_ring_contrast(img, ((W / 2, H / 2), (20.0, 20.0), 0.0))  # the precheck's second look
        best_fourth_harmonic(np.zeros((51, 51), np.uint8), 25.0, 14.0, FAINT_SHIFTS, 0.25, 0.68)  # the faint test's search
        rng = np.random.default_rng(0)  # the model test's search and fit (``verify_model``)
        u, y, one = rng.uniform(-1, 1, (16, 2)), rng.uniform(0, 255, 16), np.array([[0.0, 0.0, 0.0, 1.0]])
        pattern_search(u, y, 0.01, 0.0, 0.01, one, PHI_TABLE, np.empty(16))
        pattern_fit(u, y, np.full((16, 2), -1, np.int64), 0.01, 0.0, 0.01, one, PHI_TABLE, np.empty(16))

    def _fine_regions(self, gray: np.ndarray, pyr: list[np.ndarray],
                      altitude_m: float | None = None) -> tuple[list, np.ndarray | None, list, list]:
        """Where to search at full resolution, the half-resolution bright binary, boards too large for a
        region whose hole is a large ring (``board_rois(large=...)``), and every board region found (even
        when they are too many to narrow the search: the board-blob last resort looks at them): regions
        (``BoardRegion``) where small rings sit on small bright boards (most likely first), or the
        whole frame (``[None]``) when the regions do not narrow the search. With the
        altitude, only blobs from 0.15 to 3.5 times the board's size at nadir (off-axis and tilted
        boards look smaller, a board merged with a bright roof larger)."""
        p = self.params
        size = _board_sizes(self.camera, altitude_m, p)
        if len(pyr) < 2 or (size is not None and size[0] >= size[1]):
            return [None], None, [], []
        bright = bright_binary(pyr[1], p)
        large: list = []
        rois = board_rois(pyr[1], p, gray.shape, size_px=size, bright=bright, large=large if p.large_boards else None)
        if not rois or sum((r.box[2] - r.box[0]) * (r.box[3] - r.box[1]) for r in rois) > p.max_roi_fraction * gray.size:
            return [None], bright, large, rois
        return rois, bright, large, rois

    def _fine_binary(self, gray: np.ndarray, reg: BoardRegion | None,
                     bright: np.ndarray | None) -> tuple[tuple[int, int], np.ndarray]:
        """``(offset, binary)`` at full resolution of one region (the paper's 5 px block, denoised), or of
        the whole frame (smoothed first: there sensor noise would leave thousands of contours). In a region
        only what is near bright pixels (``bright``, the half-resolution board binary, grown a little) is
        kept: the ground around a board (merged with a bright roof: a large region) would add hundreds of
        noise contours."""
        p = self.params
        if reg is None:
            return (0, 0), threshold(gray, p, prefilter=True)
        x0, y0, x1, y1 = reg.box
        return (x0, y0), fine_threshold(gray[y0:y1, x0:x1], p, bright=bright, box=reg.box)

    # ------------------------------------------------------------------------------------
    def _candidate_variant(self, minor_px: float, partial: bool) -> str:
        """A ring cut by the border goes to ``lines`` (when allowed), any other by its size."""
        return "lines" if partial and "lines" in self.params.variants else self.choose_variant(minor_px)

    def choose_variant(self, minor_px: float) -> str:
        """The paper's size bands (axis < 30 px closing, 30-150 thinning, else lines), within ``params.variants``."""
        p = self.params
        band = "closing" if minor_px < p.closing_max_px else "thinning" if minor_px < p.thinning_max_px else "lines"
        if band in p.variants:
            return band
        order = {v: i for i, v in enumerate(VARIANTS)}
        return min(p.variants, key=lambda v: abs(order[v] - order[band]))

    def _rectified_patch(self, gray: np.ndarray, view, ell_v, R: int, *, partial: bool = False) -> Patch:
        """Canonical patch of a ring: ellipse moved onto the ring's real outer edge, then (large rings)
        rectified projectively from the outer and inner edges (two concentric circles), twice.

        A ring cut by the frame border (``partial``) starts from an ellipse fitted to a short arc,
        often off by a good part of the radius: its outer edge is searched wider, up to three times.
        """
        if partial:
            for _ in range(3):
                edge = ring_edge(gray, view, ell_v, R, rising=True, r_lo=0.55, r_hi=1.5)
                if edge is None:
                    break
                e_new = fit_ellipse(edge)
                if not (min(e_new[1]) > 0 and 0.5 < max(e_new[1]) / max(ell_v[1]) < 2.0):
                    break
                moved = np.hypot(e_new[0][0] - ell_v[0][0], e_new[0][1] - ell_v[0][1]) / (max(ell_v[1]) / 2)
                ell_v = e_new
                if moved < 0.03:
                    break
        small = max(ell_v[1]) < self.params.closing_max_px
        # a small ring's hypothesis (convex hull of a broken ring) can be well inside the ring: search wider.
        # A larger whole ring's first look (contrast, outer edge) needs only half the patch resolution:
        # the edges are measured again, at full resolution, in the patches that follow.
        extent = 1.75 if small else 1.3
        half = not small and not partial
        patch = Patch(gray, view, ell_v, R // 2 if half else R, extent=extent)
        lv0 = patch_levels(patch)
        if lv0 is None or lv0.contrast < 0.5 * self.params.min_contrast:
            return patch  # no ring-on-white here: rejected by the caller, skip the refits
        edge = patch.edge(rising=True, r_hi=1.65 if small else 1.27)
        if edge is None:
            return Patch(gray, view, ell_v, R, extent=extent) if half else patch
        e_out = fit_ellipse(edge)
        if not (min(e_out[1]) > 0 and 0.7 < max(e_out[1]) / max(ell_v[1]) < (1.7 if small else 1.3)):
            return Patch(gray, view, ell_v, R, extent=extent) if half else patch
        G = best = ellipse_affine(e_out)  # unit circle -> virtual view
        if max(e_out[1]) >= self.params.rectify_min_px:
            # the edges of each frame are sampled in the image (``ring_edge``): only the last frame's patch is built
            for _ in range(2):
                outer = ring_edge(gray, view, G, R, rising=True)
                inner = ring_edge(gray, view, G, R, rising=False, r_lo=0.4, r_hi=0.95)
                if outer is None or inner is None:
                    break
                G_new = _two_circle_frame(outer, inner)
                if G_new is None:
                    break
                if G[2, 0] or G[2, 1]:
                    # already rectified: stop when the new frame moves the ring by < 0.2 px
                    if np.max(np.abs(_circle_through(G_new) - _circle_through(G))) < 0.2:
                        break
                G = best = G_new
        patch = Patch(gray, view, best, R)
        patch.outer_ellipse = e_out
        return patch

    def _first_verified(self, gray: np.ndarray, cands: list, t: dict, work: "_Work") -> Detection | None:
        """The first of ``cands`` that verifies (small outlines snapped onto a ring), as found by ``work.stage``;
        None when none does or the budget runs out."""
        for c in cands:
            if not work.left():
                return None
            det = self._verify(gray, c, t, snap=True, work=work)
            if det is not None:
                return replace(det, stage=work.stage)
        return None

    def _verify(self, gray: np.ndarray, cand: RingCandidate, t: dict, *, snap: bool = False,
                work: "_Work | None" = None) -> Detection | None:
        """Verify one candidate; a small outline that fails may be the board's dark frame (real boards have one,
        a square about twice the ring's size): then the ring inside it is tried, ``params.frame_ratio`` its size.
        With ``snap`` (a small or holed board region), a small outline that still fails is moved and scaled onto
        the darkest ring on white nearby (``snap_ring``) and verified once more."""
        det = self._verify_one(gray, cand, t, work)
        p = self.params
        if det is not None or cand.partial or cand.major_px >= 2 * p.closing_max_px:
            return det
        frame = p.frame_ratio and cand.major_px * p.frame_ratio >= p.min_ring_px
        if frame:
            det = self._verify_one(gray, _scaled(cand, p.frame_ratio), t, work)
        (cx, cy), (w, h), ang = cand.ellipse
        if det is not None or not (snap and p.snap_shift) or max(w, h) > _SNAP_MAX_AXIS_RATIO * min(w, h):
            return det
        # a small outline is often off the ring by a part of its radius (a hull of broken pieces, the frame's
        # rounded square): the ellipse of its shape, moved and scaled onto the darkest ring on white nearby, then
        # its shape fitted to the ring
        for base in (1.0, p.frame_ratio) if frame else (1.0,):
            t0 = time.perf_counter()
            sc, x, y, k = snap_ring(gray, float(cx), float(cy), float(w), float(h), float(ang), base * _SNAP_RATIOS,
                                    float(p.snap_shift), _SNAP_COS, _SNAP_SIN)
            t["verification"] += time.perf_counter() - t0
            if sc < p.snap_min_contrast or max(w, h) * k < p.min_ring_px:
                continue
            ell = ((x, y), (w * k, h * k), ang)
            if max(w, h) * k < p.model_max_px:
                ell = _snap_shape(gray, ell)  # a tiny ring's shape, fitted (a larger one's outline has it)
            det = self._verify_one(gray, RingCandidate(ellipse_points(ell), ell, cand.residual, cand.hole_fraction,
                                                       cand.level), t, work)
            if det is not None:
                return det
        return None

    def _verify_one(self, gray: np.ndarray, cand: RingCandidate, t: dict, work: "_Work | None" = None) -> Detection | None:
        """One hypothesis verified, one unit of the frame's work budget (None, unverified, once it is spent)."""
        if work is not None and not work.budget.spend(work.stage):
            return None
        p = self.params
        clock = time.perf_counter
        t0 = clock()
        variant = self._candidate_variant(cand.minor_px, cand.partial)
        small = variant == "closing"
        need = p.faint_min_contrast if small else 0.5 * p.min_contrast
        bent = cand.residual > p.max_fit_residual  # not an ellipse in the image: the precheck's samples would miss it
        if not cand.partial and not bent and not _ring_contrast_ok(gray, cand.ellipse, need):
            t["verification"] += clock() - t0
            return None
        if work is not None:
            work.charge("patch")
        try:
            view = self.geometry.virtual(cand.ellipse[0])
        except ValueError:
            return None
        # a small ring's convex hull can have only a handful of points: then its image-space ellipse stands in,
        # and the pattern must score higher (such hulls come from noise too)
        short = len(cand.contour) < 8
        outline = ellipse_points(cand.ellipse) if short else cand.contour
        pts_v = view.from_pixels(outline)
        pts_v = pts_v[np.isfinite(pts_v).all(axis=1)]
        if len(pts_v) < 8:
            return None
        ell_v = fit_ellipse(pts_v)
        if min(ell_v[1]) <= 0:
            return None
        residual = fit_residual(pts_v, ell_v) if bent else cand.residual
        if residual > (1.5 if bent else 1.0) * p.max_fit_residual:
            return None
        patch, det = self._verify_view(gray, view, ell_v, variant, residual, cand.ellipse, cand.major_px,
                                       partial=cand.partial, t=t, t0=t0, work=work)
        if det is None and cand.partial and p.nested_search:
            det = self._nested(gray, view, patch, t, work)
        if det is not None and short and det.score < _SHORT_HULL_MIN_SCORE:
            return None
        return det

    def _verify_view(self, gray, view, ell_v, variant: str, residual: float, ellipse_px, major_px: float, *,
                     partial: bool, t: dict, t0: float, recentre: bool = True, work: "_Work | None" = None):
        """Patch, levels, cross variant and centre of a ring hypothesis (ellipse in the virtual view).

        A border-cut ring's ellipse comes from a short arc and can sit a good part of the radius
        off: there the bars may cross up to twice as far from the patch centre, and the
        hypothesis is moved onto the crossing and verified once more from the start.
        Returns ``(patch, detection or None)``.
        """
        p = self.params
        clock = time.perf_counter
        small = variant == "closing"
        patch = self._rectified_patch(gray, view, ell_v, PATCH_RADIUS[variant], partial=partial)
        lv = patch_levels(patch)
        ok = lv is not None and lv.contrast >= p.min_contrast and lv.ring_fill >= p.min_ring_fill
        ev = _VERIFY[variant](patch, lv, p) if ok else None
        if ev is None and ok and partial and recentre and variant == "lines":
            far = _VERIFY[variant](patch, lv, replace(p, max_center_offset=2 * p.max_center_offset))
            if far is not None:
                _, axes, ang = ell_v
                c_v = patch.to_virtual(np.array([far.center]))[0]
                t["verification"] += clock() - t0
                return self._verify_view(gray, view, ((float(c_v[0]), float(c_v[1])), axes, ang), variant, residual,
                                         ellipse_px, major_px, partial=True, t=t, t0=clock(), recentre=False,
                                         work=work)
        faint = False
        if ev is None and small and major_px < p.closing_max_px and lv is not None \
                and lv.contrast >= faint_floor(p, lv.white):
            if work is not None:
                work.charge("faint")
            ev = verify_faint(patch, lv, p, scale=2 * patch.R / max(major_px, 1.0))  # faint or blurred small ring
            faint = True
        if ev is not None and faint and major_px >= p.whole_cross_min_px and ev.bars == 2:
            # a small cross read from an angular profile alone (another ring's arc, the gap between two boards
            # read as arms): on a ring large enough, the pattern's image must fit the gray levels too
            if work is not None:
                work.charge("model")
            if verify_model(gray, patch, p, major_px=major_px) is None:
                ev = None
        if ev is None and faint and major_px < p.model_max_px:
            if work is not None:
                work.charge("model")
            ev = verify_model(gray, patch, p, major_px=major_px)  # strokes under a pixel: fit the gray levels
        t1 = clock()
        t["verification"] += t1 - t0
        if ev is None:
            return patch, None
        ref = (np.array(ev.center), (0.0, 0.0)) if ev.fitted else refine_center(patch, lv, ev)
        if ref is None and ev.bars == 1:
            # one bar clear and the other faded on a clipped board (``verify_faint``): the ring's centre, on a
            # small ring whose canonical frame was fitted to its outer edge
            ref = np.array([patch.c, patch.c]), (0.0, 0.0)
        t["refinement"] += clock() - t1
        if ref is None:
            return patch, None
        c_patch, spreads = ref
        # a cut ring's patch is centred on its outer ellipse's centre (not rectified from two edges), which a
        # steep tilt close by moves off the pattern's centre: its refined crossing may be farther off
        reach = p.partial_max_center_offset if partial and variant == "lines" else p.max_center_offset
        if math.hypot(c_patch[0] - patch.c, c_patch[1] - patch.c) > reach * patch.R:
            return patch, None
        if max(spreads) > 0.13:
            return patch, None  # the "bars" are not bar-like
        if major_px >= p.whole_cross_min_px and (continued_arms(patch, lv, ev.angles) > p.max_continued_arms
                                                 or dark_quadrants(patch, lv, c_patch, ev.angles) > p.max_dark_quadrants):
            return patch, None  # the "bars" go on beyond the ring, or what lies between them is not board: no cross
        if p.edge_min_px and major_px >= p.edge_min_px and ev.bars == 2:
            # a large ring: the bars' edges at full resolution, which a shadow across the pattern does not move
            t2 = clock()
            sharp = refine_center_edges(gray, patch, c_patch, ev.angles)
            if sharp is not None:
                c_patch = sharp
            t["refinement"] += clock() - t2
        cu, cv = (float(v) for v in patch.to_pixels(c_patch[None, :])[0])
        H, W = gray.shape
        if not (-0.5 <= cu <= W - 0.5 and -0.5 <= cv <= H - 0.5):  # (False for NaN too)
            return patch, None  # the crossing is off the frame: nothing to report in image pixels
        fit_q = max(0.0, 1.0 - residual / p.max_fit_residual)
        contrast_q = min(1.0, lv.contrast / 80.0)
        score = min(max(0.25 * fit_q + 0.25 * contrast_q + 0.5 * float(ev.evidence), 0.0), 1.0)
        if score < p.min_score:
            return patch, None
        distance = None
        ray = patch.ray(c_patch)
        if self.camera is not None:
            # the major semi-axis in the virtual pinhole view is the least foreshortened
            outer = getattr(patch, "outer_ellipse", ell_v)
            distance = float(view.f * (p.ring_diameter_m / 2) / (max(outer[1]) / 2))
        (ex, ey), (ew, eh), ea = ellipse_px
        return patch, Detection(
            center=(cu, cv),
            variant=variant,
            score=score,
            ellipse=((float(ex), float(ey)), (float(ew), float(eh)), float(ea)),
            distance_m=distance,
            ray=None if ray is None else tuple(float(v) for v in ray),
        )

    def _nested(self, gray: np.ndarray, view, patch: Patch, t: dict, work: "_Work | None" = None) -> Detection | None:
        """Search a failed border-cut hypothesis' undistorted patch for a smaller ring inside it.

        Near the frame border a fisheye bends and squeezes the pattern; the outline found there is
        often the board's or the car's, cut by the border, with the ring inside. In the patch (a
        perspective view) that ring is an ordinary ellipse: the patch is thresholded and searched
        like a frame (border-cut rings included), and each ring found is verified from the start.
        """
        p = self.params
        t0 = time.perf_counter()
        img = patch.img.copy()
        if not patch.valid.any():
            return None
        white = percentile(img[patch.valid], 90)
        img[~patch.valid] = int(white)  # off the frame: board-white, so it adds no dark edges
        block = max(11, 2 * (patch.n // 16) + 1)
        b = cv2.adaptiveThreshold(img, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY_INV, block, p.offset)
        b[~patch.valid] = 0
        sub = ring_candidates(b, 0, p, partial=True)
        t["verification"] += time.perf_counter() - t0
        for c in sorted(sub, key=lambda c: -c.major_px):
            if c.major_px > 0.85 * patch.n or c.major_px < 0.15 * patch.n:
                continue
            if work is not None and not work.budget.spend(work.stage, COST["nested"]):
                return None
            t0 = time.perf_counter()
            pts_v = patch.to_virtual(c.contour)
            ell_v = fit_ellipse(pts_v)
            if min(ell_v[1]) <= 0:
                continue
            px = view.to_pixels(pts_v)
            px = px[np.isfinite(px).all(axis=1)]
            if len(px) < 8:
                continue
            ell_px = fit_ellipse(px)
            variant = self._candidate_variant(min(ell_px[1]), c.partial)
            _, det = self._verify_view(gray, view, ell_v, variant, c.residual, ell_px, max(ell_px[1]),
                                       partial=c.partial, t=t, t0=t0, work=work)
            if det is not None:
                return det
        return None


class _Work:
    """One frame's work budget and the name of the search stage now spending it."""

    __slots__ = ("budget", "stage")

    def __init__(self, budget: WorkBudget) -> None:
        self.budget = budget
        self.stage = "frame"

    def left(self) -> bool:
        """The current stage may still verify (neither its cap nor the frame's is reached)."""
        return self.budget.left(self.stage)

    def charge(self, step: str) -> None:
        """Charge a step of a verification already started (``budget.COST``)."""
        self.budget.charge(self.stage, COST[step])


def _stage_name(level: int, reg, kind: str) -> str:
    """The search stage a planned ``(level, board region or None, pass)`` belongs to."""
    if reg is None:
        return "levels" if level > 0 else "frame"
    if level > 0:
        return "board_levels"
    return {"clean": "regions", "hulls": "region_hulls", "wide": "wide"}.get(kind, "regions")


def _region_stages(regs: list) -> list:
    """Board regions are searched in two passes: the clean rings of every region, then (costlier, many from
    noise) the hulls of broken ones, region by region, most likely first; the whole frame (None) in one."""
    clean = [(0, reg, "clean" if reg is not None else "frame") for reg in regs]
    return clean + [(0, reg, "hulls") for reg in regs if reg is not None]


def _board_sizes(camera, altitude_m: float | None, p: DetectorParams) -> tuple[float, float] | None:
    """Board sizes (full-resolution px) searched given the altitude: 0.15 to 3.5 times the board at nadir
    (off-axis and tilted boards look smaller, a board merged with a bright roof larger); None: all."""
    if altitude_m is None or camera is None:
        return None
    board = 1.5 * camera.fx * p.ring_diameter_m / altitude_m
    return max(p.board_min_px, 0.15 * board), min(p.board_max_px, 3.5 * board)


def _inside(box, outer) -> bool:
    """``box``'s centre lies in ``outer`` (both (x0, y0, x1, y1))."""
    cx, cy = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
    return outer[0] <= cx < outer[2] and outer[1] <= cy < outer[3]


_HOLE_BOARD_MAX_PX = 30.0  #: the holes fallback: boards up to this size (full-resolution px; rings to ~20 px)
_ROOF_TOP_PX = 60.0  #: the roof-blob fallback: the board is among a blob box's brightest this many px (the
#: board of the smallest ring, 7 px, covers about 50 px at 2:1 obliquity)
_HOLE_MAX_REGIONS = 10     #: ... at most this many holed regions, most likely first
def _at_border(box: tuple[int, int, int, int], shape: tuple[int, int]) -> bool:
    """Whether a full-resolution box ``(x0, y0, x1, y1)`` reaches the edge of a frame of ``shape`` (H, W)."""
    x0, y0, x1, y1 = box
    return x0 <= 0 or y0 <= 0 or x1 >= shape[1] or y1 >= shape[0]


def _level_binary(img: np.ndarray, level: int, box: tuple[int, int, int, int],
                  params: DetectorParams) -> tuple[tuple[int, int], np.ndarray]:
    """``(offset, binary)``: the coarse threshold of pyramid level ``level`` (``img``) over a full-resolution box."""
    s = 2**level
    x0, y0 = box[0] // s, box[1] // s
    x1, y1 = -(-box[2] // s), -(-box[3] // s)
    crop = img[y0:y1, x0:x1]
    if min(crop.shape) < 3:
        return (0, 0), np.zeros((1, 1), np.uint8)
    return (x0 * s, y0 * s), threshold(crop, params)


def _group(cands: list[RingCandidate]) -> list[list[RingCandidate]]:
    """Group candidates of the same ring (centre within 0.2 radii, size within 15 %).

    Best ellipse fit first, within a group and among groups (the verification order: a clean
    ring is the likeliest pattern and the search stops at the first that verifies).
    """
    groups: list[list[RingCandidate]] = []
    for c in sorted(cands, key=lambda c: c.residual):
        (x, y), r = c.ellipse[0], c.major_px / 2
        for g in groups:
            k = g[0]
            if np.hypot(x - k.ellipse[0][0], y - k.ellipse[0][1]) < 0.2 * r and abs(k.major_px - c.major_px) < 0.15 * c.major_px:
                g.append(c)
                break
        else:
            groups.append([c])
    return groups  # built in residual order: each group's first member, and the groups, best fit first


def _covered(cand: RingCandidate, found: list[Detection]) -> bool:
    """The candidate's ring is one already verified (centre inside it, similar size)."""
    (x, y), d = cand.ellipse[0], cand.major_px
    for k in found:
        kd = k.diameter_px or 0.0
        if np.hypot(x - k.center[0], y - k.center[1]) < 0.3 * max(kd, d) and 0.6 < d / max(kd, 1e-6) < 1.6:
            return True
    return False


def _nms(dets: list[Detection]) -> list[Detection]:
    """One detection per pattern: suppress lower scores whose centre lies inside a better one's ring."""
    dets = sorted(dets, key=lambda d: -d.score)
    keep: list[Detection] = []
    for d in dets:
        clash = False
        for k in keep:
            r = 0.5 * max(k.diameter_px or 0.0, d.diameter_px or 0.0, 20.0)
            if np.hypot(d.center[0] - k.center[0], d.center[1] - k.center[1]) < r:
                clash = True
                break
        if not clash:
            keep.append(d)
    return keep
