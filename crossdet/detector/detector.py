"""The landing-pattern detector: frame checks -> the search plan (``search``) -> the verification chain (``chain``)."""

from __future__ import annotations

import time
from dataclasses import replace

import cv2
import numpy as np

import fisheye

from .budget import WorkBudget
from .chain import Verifier
from .detection import Detection
from .frame import as_altitude, as_gray, step_fraction
from .params import DetectorParams
from .rectify import ViewGeometry
from .search import SEARCH_STAGES, Frame, _stage_name, board_sizes, early_entries, new_frame, plan, planned_stages, run
from .threshold import BoardRegion, board_rois, bright_binary, bright_blobs, fine_threshold, ring_level, ring_min_px, threshold

__all__ = ["Detector", "SEARCH_STAGES", "STAGES"]

#: the work of a frame as ``detect(timings=...)`` reports it (seconds each)
STAGES = ("threshold", "candidates", "verification", "refinement")


class Detector:
    """Finds a ring-and-cross landing pattern (MBZIRC's by default: black ring + X cross) in a frame.

    Parameters
    ----------
    camera : fisheye.CameraModel or None
        The calibrated camera; None for an uncalibrated (perspective) camera,
        in which case geometry is done in image pixels.
    params : DetectorParams, optional
        Thresholds, the enabled search stages and rescues, the work budget; defaults follow the paper.
    pattern : fisheye.PatternSpec or str, optional
        The pattern looked for (a spec, or a preset name: ``"mbzirc"``, ``"thin"``); it replaces
        ``params.pattern`` (MBZIRC's by default). Every stage reads its proportions from it.

    Examples
    --------
    >>> import numpy as np, fisheye
    >>> det = Detector(fisheye.default_camera())
    >>> det.detect(np.full((480, 752), 128, np.uint8))
    []
    """

    def __init__(self, camera: fisheye.CameraModel | None, params: DetectorParams | None = None, *,
                 pattern: fisheye.PatternSpec | str | None = None) -> None:
        if camera is not None and not isinstance(camera, fisheye.CameraModel):
            raise TypeError(f"camera must be a fisheye camera model or None, got {type(camera).__name__}")
        if params is not None and not isinstance(params, DetectorParams):
            raise TypeError(f"params must be a DetectorParams, got {type(params).__name__}")
        self.camera = camera
        p = params or DetectorParams()
        if pattern is not None:
            p = replace(p, pattern=fisheye.pattern_spec(pattern))
        self.params = p
        self.pattern = p.pattern
        #: the narrow-board fallback's board threshold, and the board-hole fallbacks'
        self.narrow_params = replace(p, board_block_size=p.fallback_board_block_size)
        self.holes_params = replace(p, board_block_size=p.hole_board_block_size)
        # the quick look's board threshold at quarter resolution: the same neighbourhood, half the block
        self._quarter = replace(p, board_block_size=p.board_block_size // 2 | 1)
        lut = None
        if camera is not None:
            try:
                lut = fisheye.LutUndistorter(camera, bins=p.lut_bins)
            except ValueError:
                lut = None  # tangential distortion: exact undistortion instead
        self.geometry = ViewGeometry(camera, lut)
        self.verifier = Verifier(p, self.geometry, camera)

    def detect(self, image, altitude_m: float | None = None, *, roi=None, timings: dict | None = None) -> list[Detection]:
        """Detect the pattern in one frame.

        Parameters
        ----------
        image : ndarray
            HxW uint8 gray or HxWx3 BGR uint8, the camera's size.
        altitude_m : float, optional
            Camera height above the board (any real scalar); narrows the threshold scales searched.
        roi : Detection or (x0, y0, x1, y1), optional
            Where to look first (tracking): the previous frame's detection (its board, grown by
            ``params.roi_margin`` ring diameters on each side, at the ring's own pyramid levels) or a box in
            pixels. When the pattern is not found there, the whole frame is searched as without it; the
            detector keeps no state of its own between frames.
        timings : dict, optional
            If given, filled with seconds spent per step (``STAGES``), ``total``, ``candidates_n`` and
            ``budget`` (the work spent, per search stage, and what the budget cut: ``WorkBudget.report``).

        Returns
        -------
        list of Detection
            Best first, each naming the search stage that found it; empty when there is no pattern, when the
            frame is noise rather than a scene (``params.max_step_fraction``), or when the work budget ran out
            first. Never raises on a valid frame.

        Raises
        ------
        TypeError, ValueError
            A frame that is not an image of the camera's size, or an ``altitude_m`` that is not a positive
            real number.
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
                nothing = WorkBudget(max_work=p.max_work, max_stage_work=p.max_stage_work,
                                     stage_work=p.stage_work).report()
                timings.update(t, total=clock() - t0, candidates_n=0, budget=nothing)
            return []
        fr = new_frame(self, gray, altitude_m, t)
        t["threshold"] += clock() - t0
        found = run(self, fr, plan(self, fr, roi))
        if timings is not None:
            timings.update(t)
            timings["total"] = clock() - t0
            timings["candidates_n"] = fr.candidates_n
            timings["budget"] = fr.work.budget.report()
        return found

    # --- the entries the search stages trace ------------------------------------------------------------
    def planned_entries(self, fr: Frame) -> list:
        """The board regions (set on ``fr``), then the entries of the stages after the quick look."""
        p = self.params
        focal = None if self.camera is None else self.camera.fx
        early: list = []
        if 0 in fr.levels:
            t1 = time.perf_counter()
            fr.regions, fr.bright, fr.big_boards, fr.boards, fr.blobs = self._fine_regions(
                fr.gray, fr.pyr, fr.altitude_m, merged=fr.merged)
            if "board_levels" in p.stages:
                early = early_entries(fr.big_boards + [r for r in fr.regions if r is not None and r.holed],
                                      fr.levels, len(fr.pyr), p)
            fr.t["threshold"] += time.perf_counter() - t1
        else:
            fr.regions = []
        entries = planned_stages(fr.regions, fr.levels, len(fr.pyr), early, fr.altitude_m, focal, p, fr.gray.size)
        return [e for e in entries if _stage_name(*e) in p.stages]

    def quick_entries(self, pyr: list[np.ndarray], t: dict) -> list:
        """Entries for the boards seen at quarter resolution whose hole is a ring large enough for a coarser
        level (``ring_level`` >= 1: about 35 px): each ring's level, on its board's crop."""
        if len(pyr) < 3:
            return []
        p = self.params
        t1 = time.perf_counter()
        big: list = []
        q = self._quarter
        lo = ring_min_px(1, p)  # a blob holding such a ring is at least as large
        rois = board_rois(pyr[2], q, pyr[0].shape, size_px=(lo, p.board_max_px), bright=bright_binary(pyr[2], q),
                          large=big, scale=4, min_hole_px=lo)
        entries = []
        for reg in big + [r for r in rois if r.holed]:
            L = ring_level(reg.hole_px, p)
            if 0 < L < len(pyr):
                entries.append((L, reg, "clean"))
        t["threshold"] += time.perf_counter() - t1
        return entries

    def hole_binary(self, fr: Frame) -> np.ndarray:
        """The half-resolution board binary of the narrow hole block (``board_holes``, ``board_hulls``), once a frame."""
        if "hole_binary" not in fr.traced:
            fr.traced["hole_binary"] = bright_binary(fr.pyr[1], self.holes_params)
        return fr.traced["hole_binary"]

    def _fine_regions(self, gray: np.ndarray, pyr: list[np.ndarray],
                      altitude_m: float | None = None, *,
                      merged: list | None = None) -> tuple[list, np.ndarray | None, list, list, tuple | None]:
        """Where to search at full resolution, the half-resolution bright binary, boards too large for a
        region whose hole is a large ring (``board_rois(large=...)``), and every board region found (even
        when they are too many to narrow the search: the board-blob last resort looks at them): regions
        (``BoardRegion``) where small rings sit on small bright boards (most likely first), or the
        whole frame (``[None]``) when the regions do not narrow the search. With the
        altitude, only blobs from 0.15 to 3.5 times the board's size at nadir (off-axis and tilted
        boards look smaller, a board merged with a bright roof larger). ``merged`` receives the boxes of holed
        blobs too large for a region (``board_rois(merged=...)``). Last, the bright binary's blobs
        (``bright_blobs``), for the stages that look at the blobs too large for a region."""
        p = self.params
        size = board_sizes(self.camera, altitude_m, p)
        if len(pyr) < 2 or (size is not None and size[0] >= size[1]):
            return [None], None, [], [], None
        bright = bright_binary(pyr[1], p)
        blobs = bright_blobs(bright)
        large: list = []
        rois = board_rois(pyr[1], p, gray.shape, size_px=size, bright=bright,
                          large=large if "board_levels" in p.stages else None,
                          merged=merged if "split_boards" in p.stages else None, blobs=blobs)
        if not rois or sum((r.box[2] - r.box[0]) * (r.box[3] - r.box[1]) for r in rois) > p.max_roi_fraction * gray.size:
            return [None], bright, large, rois, blobs
        return rois, bright, large, rois, blobs

    def fine_binary(self, gray: np.ndarray, reg: BoardRegion | None,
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

    # --- the verification chain -------------------------------------------------------------------------
    def choose_variant(self, minor_px: float) -> str:
        """The paper's size bands (axis < 30 px closing, 30-150 thinning, else lines), within ``params.variants``."""
        return self.verifier.choose_variant(minor_px)

    def _verify(self, gray, cand, t: dict, *, snap: bool = False, work=None) -> Detection | None:
        """One candidate through the verification chain (``Verifier.verify``)."""
        return self.verifier.verify(gray, cand, t, snap=snap, work=work)

    def _rectified_patch(self, gray, view, ell_v, R: int, *, partial: bool = False):
        return self.verifier.rectified_patch(gray, view, ell_v, R, partial=partial)

    def warmup(self) -> None:
        """Build the detector's per-camera tables now instead of on the first frames.

        The kernels are compiled when the package is built; what a fresh detector still builds on
        its first frames are the camera's lookup tables and the cached patch grids of each ring size.
        Call this once at start-up so that flight frames run at their usual speed. Runs the detector
        on drawn patterns (whole, and cut by the border).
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
