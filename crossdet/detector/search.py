"""The search: named stages in a fixed order, and the one loop that runs them within the frame's work budget.

A stage yields groups of ring candidates, most likely first (the same ring from several thresholds is one
group); the loop verifies each group's members until one verifies (``Verifier.verify``), charges the frame's
budget for every verification, and stops once ``max_detections`` patterns are found or the budget is spent.
A fallback is a stage like any other, run only when the stages before it found nothing. The plan is built
lazily (``plan``): the board regions are traced only when the stages that need them are reached.

The stages, in the order a frame runs them (``SEARCH_STAGES``):

- ``roi``: the previous frame's region (``detect(roi=...)``), at the ring's own levels, then full resolution.
- ``quick_boards``: boards seen at quarter resolution whose hole is a ring of about 35 px or more, at its level.
- ``board_levels``: boards too large for a region (close by) with a large hole, at the ring's level.
- ``regions``: the clean rings of the half-resolution board regions, at full resolution.
- ``levels``: the coarse pyramid levels of the whole frame.
- ``frame``: the whole frame at full resolution (when the regions do not narrow the search).
- ``region_hulls``: the convex hulls of broken rings in the board regions.
- fallbacks, with nothing found: ``bars`` (a pattern so close that its ring is mostly out of the frame, found by
  its cross's bars on the x1/8 level, ``crossdet.detector.bars``; it verifies what it finds itself),
  ``split_boards`` (a board joined to a bright roof or a lane line into one holed blob too large for a region,
  cut off by opening the board binary in that blob's box, ``threshold.split_binary``), ``narrow_boards`` (boards
  from a narrower block), ``wide`` (large holed regions, coarse block at full
  resolution), ``board_blobs`` (a region's brightest blob is the board),
  ``roof_blobs`` (a board merged with a bright roof), ``board_holes`` (a small board's hole is its ring),
  ``board_hulls`` (the hull of a small board open on one side), ``border`` (bands along the frame's edges at full
  resolution with the coarse block: a ring cut by the edge, or touching it, whose board no region holds) and
  ``full_frame`` (the whole frame at full resolution with the coarse block, hulls and cut rings too: a board merged
  with a bright roof, or squeezed far off-axis, that no board region covers). ``narrow_boards``, ``wide``,
  ``roof_blobs``, ``board_holes`` and ``full_frame`` are off by default (``params.DEFAULT_STAGES`` says why).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Iterator

import numpy as np

from .bars import bar_crosses
from .budget import BLOB_PX_PER_UNIT, COST, WorkBudget
from .candidates import (RingCandidate, board_blob_candidates, board_hole_candidates, board_hull_candidates,
                         find_contours, ring_candidates)
from .detection import Detection
from .precheck import _smooth_ring_contrast
from .params import FALLBACKS, SEARCH_STAGES, DetectorParams
from .roi import search_box
from .threshold import (BoardRegion, board_rois, bright_binary, levels_for_altitude, nadir_level, pyramid, ring_level,
                        ring_min_px, roof_blobs, split_binary, threshold)

__all__ = ["FALLBACKS", "SEARCH_STAGES", "BarsStage", "BlobStage", "Frame", "HoleStage", "HullStage", "RoofBlobStage",
           "Stage", "TraceStage", "bars_detection", "border_bands", "plan", "run"]

#: a board region's candidate passes: its clean rings, the hulls of broken ones, and the coarse block at full
#: resolution (``wide``)
#: the stages whose groups, from all their binaries, are verified in one order, darkest ring first
_RANKED = {"region_hulls"}
_PASSES = {"clean": {"hull": False}, "hulls": {"hull": True, "hollow": False}, "wide": {"hull": False},
           "full": {"hull": True, "partial": True}, "border": {"hull": True, "partial": True}}
#: the passes thresholded with the coarse block at full resolution, smoothed first (a crop, or the whole frame)
_COARSE_FULL = ("wide", "full", "border")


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

    def afford(self, step: str) -> bool:
        """Start a step (``budget.COST``) of the current stage; False once its share or the frame's budget is spent."""
        return self.budget.spend(self.stage, COST[step])

    def outlines(self, n: int) -> None:
        """Charge tracing ``n`` outlines (done: ``cv2.findContours`` returned them)."""
        self.budget.charge(self.stage, n // CONTOURS_PER_UNIT)


@dataclass
class Frame:
    """One frame's state shared by the stages: the image, its pyramid, what has been traced and found."""

    gray: np.ndarray
    params: DetectorParams
    camera: object
    altitude_m: float | None
    levels: list
    pyr: list
    work: _Work
    t: dict
    found: list = field(default_factory=list)
    traced: dict = field(default_factory=dict)  #: (level, box, wide) -> (offset, binary, contours)
    candidates_n: int = 0
    #: the board regions (``Detector.fine_regions``), computed when a stage first needs them
    regions: list | None = None
    bright: np.ndarray | None = None
    blobs: tuple | None = None  #: ``threshold.bright_blobs(bright)``
    big_boards: list = field(default_factory=list)
    boards: list = field(default_factory=list)
    #: a ring hypothesis cut by the frame's border was verified (and failed): the ``bars`` stage runs only then
    cut_tried: bool = False
    #: the boxes (half resolution) of holed bright blobs too large for a board region (``split_boards``)
    merged: list = field(default_factory=list)

    @property
    def cut(self) -> bool:
        """Rings cut by the border are looked for."""
        return self.params.partial and "lines" in self.params.variants

    @property
    def loose(self) -> float | None:
        """The image-space fit residual allowed before the ellipse is tested in the undistorted view."""
        p = self.params
        return None if self.camera is None else max(p.max_fit_residual_image, p.max_fit_residual)


class Stage:
    """A named search stage: ``groups(detector, frame)`` yields groups of ring candidates, most likely first,
    each as ``(candidates, snap)`` (``snap``: a small outline that fails may be snapped onto a ring nearby);
    ``detections(detector, frame)`` the patterns the chain verifies among them (a stage that tests what it finds
    itself overrides it)."""

    name: str = "frame"

    def groups(self, det, fr: Frame) -> Iterator[tuple[list[RingCandidate], bool]]:  # pragma: no cover - abstract
        raise NotImplementedError

    def detections(self, det, fr: Frame) -> Iterator[Detection]:
        """The patterns found, as found: of each group (the same ring from several thresholds, best fit first) the
        first member that ``det.verifier`` verifies, while the stage's and the frame's budget last."""
        work = fr.work
        for group, snap in self.groups(det, fr):
            if not work.left():
                return
            for cand in group:
                fr.cut_tried |= cand.partial
                d = det.verifier.verify(fr.gray, cand, fr.t, snap=snap, work=work)
                if d is not None:
                    yield d
                    break

    @property
    def fallback(self) -> bool:
        return self.name in FALLBACKS

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


class TraceStage(Stage):
    """Threshold, trace and fit: ring candidates from binaries of ``entries`` ``(level, region or None, pass)``
    (a region's crop at a pyramid level, or the whole frame), each binary's groups best fit first, at most
    ``params.max_candidates`` per binary."""

    def __init__(self, name: str, entries: list, *, mask: str | None = None) -> None:
        self.name = name
        self.entries = list(entries)
        self.mask = mask  #: ``"bright"`` or ``"narrow"``: the half-resolution board binary kept near at full resolution
        self.narrow: np.ndarray | None = None
        #: the groups of all its binaries verified in one order, darkest ring first (``region_hulls``)
        self.ranked = name in _RANKED

    def groups(self, det, fr: Frame):
        p, clock, t = fr.params, time.perf_counter, fr.t
        mask = fr.bright if self.mask == "bright" else self.narrow
        pool: list = []
        for L, reg, kind in self.entries:
            if not fr.work.left():
                return  # the stage's share or the frame's budget is spent: trace nothing more
            t1 = clock()
            box = None if reg is None else reg.box
            key = (L, box, kind in _COARSE_FULL)
            if key not in fr.traced:
                cost = trace_cost(box, fr.gray.shape, L, fine=L == 0 and kind not in _COARSE_FULL,
                                  prefilter=kind in _COARSE_FULL or (L == 0 and box is None))
                if not fr.work.budget.spend(self.name, cost):
                    return
                if kind == "full":
                    off, b = (0, 0), threshold(fr.gray, p, prefilter=True)
                elif kind in ("wide", "border"):
                    off, b = (box[0], box[1]), threshold(fr.gray[box[1]:box[3], box[0]:box[2]], p, prefilter=True)
                elif L == 0:
                    off, b = det.fine_binary(fr.gray, reg, mask)
                elif reg is None:
                    off, b = (0, 0), threshold(fr.pyr[L], p)
                else:
                    off, b = _level_binary(fr.pyr[L], L, reg.box, p)
                t2 = clock()
                t["threshold"] += t2 - t1
                contours = find_contours(b)
                fr.traced[key] = (off, b, contours)
                fr.work.outlines(len(contours[0]))
                t1 = t2
            off, b, contours = fr.traced[key]
            kw = _PASSES.get(kind) or {"partial": 0 < L <= p.partial_max_level and fr.cut}
            if L == 0 and kind == "clean" and fr.cut and p.partial_in_regions and box is not None \
                    and _at_border(box, fr.gray.shape):
                # a board region reaching the frame's edge: its ring may be cut there, and a ring cut near its
                # centre and squeezed far off-axis is a pixel thick, broken up on the coarse levels (the crop's
                # other edges count as a border too: a ring the crop cuts is fitted from its arc as well)
                kw = {**kw, "partial": True}
            if kind == "border":  # only the frame's own edges cut a ring here, and larger rings are the coarse levels'
                kw = {**kw, "edges": _frame_edges(box, fr.gray.shape), "max_px": 2 * ring_min_px(1, p)}
            if kind == "clean" and reg is not None and reg.hole_px > 0 and p.occluded_rings:
                # a board region: its ring, about the size of the board's hole, may be broken by something across it
                kw = {**kw, "occluded": reg.hole_px}
            cands = ring_candidates(b, L, p, offset=off, max_residual=fr.loose, contours=contours, work=fr.work, **kw)
            if len(cands) > p.max_ring_candidates:  # best fit first: the grouping below is quadratic in their number
                cands = sorted(cands, key=lambda c: c.residual)[: p.max_ring_candidates]
            groups = [g for g in _group(cands) if not _covered(g[0], fr.found)][: p.max_candidates]
            fr.candidates_n += len(groups)
            t["candidates"] += clock() - t1
            # snapping a failed outline onto a ring nearby: on a small or holed board only (in a large
            # region or the whole frame, the more hypotheses tested in noise, the more pass by chance)
            snap = reg is not None and (reg.holed or _area(reg.box) <= p.small_roi_px)
            if self.ranked:
                pool += [(g, snap) for g in groups]
                continue
            for g in groups:
                yield g, snap
        if self.ranked and pool:
            # most likely first across the stage's binaries: the darkest ring on white (the bilinear ring contrast
            # of each group's best fit), not region by region
            t1 = clock()
            score = [_smooth_ring_contrast(fr.gray, g[0].ellipse) for g, _ in pool]
            order = sorted(range(len(pool)), key=lambda k: -score[k])
            t["candidates"] += clock() - t1
            for k in order:
                yield pool[k]


class BlobStage(Stage):
    """``board_blobs``: a board clipped white over a bright roof leaves its faint small ring no outline; the
    board itself, the brightest blob of its region, says where the ring is and how large (the first
    ``params.blob_max_regions`` board regions, also when they were too many to narrow the search)."""

    name = "board_blobs"

    def groups(self, det, fr: Frame):
        for reg in fr.boards[: fr.params.blob_max_regions]:
            if not fr.work.budget.spend(self.name, _blob_cost(reg.box)):
                return
            t1 = time.perf_counter()
            cands = board_blob_candidates(fr.gray, reg.box, fr.params, work=fr.work)
            fr.t["candidates"] += time.perf_counter() - t1
            for c in cands:
                yield [c], True


class RoofBlobStage(Stage):
    """``roof_blobs``: a board merged with a bright roof into one blob too large for a region; the board,
    clipped whiter than the roof, is its brightest few pixels (a board's worth at most)."""

    name = "roof_blobs"

    def groups(self, det, fr: Frame):
        p = fr.params
        t1 = time.perf_counter()
        cands: list = []
        for box in roof_blobs(fr.bright, p, fr.gray.shape, blobs=fr.blobs):  # a blob in another's hole: the same boards twice
            if not fr.work.budget.spend(self.name, _blob_cost(box)):
                break
            q = max(0.99, 1 - p.roof_top_px / _area(box))
            cands += [c for c in board_blob_candidates(fr.gray, box, p, quantile=q, work=fr.work)
                      if not any(math.dist(c.ellipse[0], o.ellipse[0]) < 0.25 * o.major_px for o in cands)]
        fr.t["candidates"] += time.perf_counter() - t1
        for c in cands:
            yield [c], True


class BarsStage(Stage):
    """``bars``: a pattern so close that its ring is mostly out of the frame, found by its cross's bars on the
    coarse levels ``params.bars_levels`` (``crossdet.detector.bars``); it verifies what it finds itself
    (``detections``), with no ring hypothesis for the chain. It runs only on a frame where the stages before it
    verified a ring hypothesis cut by the frame's border in vain (``Frame.cut_tried``): the arcs of a close
    pattern's ring make one (all 8 frames it finds of 4,335), while 11-22 % of the frames of the rendered negatives
    sets have one."""

    name = "bars"

    def detections(self, det, fr: Frame) -> list[Detection]:
        if not fr.cut_tried:
            return []
        p, budget = fr.params, fr.work.budget
        t1 = time.perf_counter()
        out = []
        levels = [L for L in p.bars_levels if L < len(fr.pyr) and (L in fr.levels or L == 0)]
        for L in levels:
            if not budget.spend(self.name, COST["bars_level"]):
                break
            for cross in bar_crosses(fr.pyr, (L,), p.proportions, window=p.bars_window, min_range=p.bars_min_range,
                                     max_points=p.bars_max_points, edge_arms=p.bars_edge_arms,
                                     spend=lambda: budget.spend(self.name, COST["bars_cross"])):
                d = bars_detection(cross, fr.gray.shape, det.camera, det.verifier.geometry)
                if d is not None:
                    out.append(d)
            if out:
                break
        fr.t["candidates"] += time.perf_counter() - t1
        return out


def bars_detection(cross, shape: tuple[int, int], camera, geometry=None) -> Detection | None:
    """A ``BarCross`` as a detection (``variant="bars"``), None when its crossing is off the frame. Its score is
    0.5 and up: more for more of the ring found (``score = 0.5 + 0.02`` per ring point, at most 0.8). The ray
    comes from ``geometry`` (the detector's ``rectify.ViewGeometry``, as every other detection's does), or from
    ``camera`` without one."""
    H, W = shape
    x, y = cross.center
    if not (-0.5 <= x <= W - 0.5 and -0.5 <= y <= H - 0.5):
        return None
    ray = None
    if camera is not None:
        px = np.array([[x, y]], float)
        r = np.asarray(camera.unproject(px) if geometry is None else geometry.rays(px), float).reshape(-1)[:3]
        n = float(np.linalg.norm(r))
        ray = None if not np.isfinite(n) or n == 0 else tuple(float(v) / n for v in r)
    score = min(0.5 + 0.02 * len(cross.inner), 0.8)
    return Detection(center=(float(x), float(y)), variant="bars", score=score, ellipse=cross.ellipse, ray=ray)


class HoleStage(Stage):
    """``board_holes``: a grey board a few pixels across on a dark car roof is no brighter than the ground
    around the car (no region) and its ring joins the board's edge (no outline): with a narrow block the
    board is a blob and its ring and cross a hole, whose moments give the ring."""

    name = "board_holes"

    def groups(self, det, fr: Frame):
        p, hp = fr.params, det.holes_params
        if not fr.work.budget.spend(self.name, COST["narrow"]):  # the hole binary and its boards
            return
        t1 = time.perf_counter()
        hb = det.hole_binary(fr)
        regs = [r for r in board_rois(fr.pyr[1], hp, fr.gray.shape, bright=hb,
                                      size_px=(p.board_min_px, p.hole_board_max_px)) if r.holed][: p.hole_max_regions]
        cands = []
        for r in regs:
            if not fr.work.budget.spend(self.name, COST["hole"]):
                break
            cands += board_hole_candidates(hb, r.box, work=fr.work)
        fr.t["candidates"] += time.perf_counter() - t1
        for c in cands:
            yield [c], True


class HullStage(Stage):
    """``board_hulls``: the board's white margin, a pixel wide at half resolution, is open on one side (no
    hole); the blob's convex hull still covers the board, and its centre is the ring's."""

    name = "board_hulls"

    def groups(self, det, fr: Frame):
        # the hole binary is thresholded here unless ``board_holes`` made it
        cost = COST["hull"] + (0 if "hole_binary" in fr.traced else trace_cost(None, fr.gray.shape, 1))
        if not fr.work.budget.spend(self.name, cost):
            return
        t1 = time.perf_counter()
        cands = board_hull_candidates(det.hole_binary(fr), fr.params, camera=det.camera, work=fr.work)
        fr.t["candidates"] += time.perf_counter() - t1
        for c in cands:
            yield [c], True


def plan(det, fr: Frame, roi=None) -> Iterator[Stage]:
    """The frame's stages in order (``SEARCH_STAGES``), built as the search reaches them: the board regions
    are traced only when a stage after ``quick_boards`` is needed."""
    p, t, clock = fr.params, fr.t, time.perf_counter
    if roi is not None:
        t1 = clock()
        got = search_box(roi, fr.gray.shape, margin=p.roi_margin, board_half=p.proportions.board_half / 2)
        t["threshold"] += clock() - t1
        if got is not None and "roi" in p.stages:
            box, ring_px = got
            yield TraceStage("roi", roi_entries(box, ring_px, fr.levels, len(fr.pyr), p))
    if "quick_boards" in p.stages and 0 in fr.levels:
        quick = [e for e in det.quick_entries(fr.pyr, t) if e[0] in fr.levels]
        if quick:
            yield TraceStage("quick_boards", quick)
    # the board regions, then the planned stages: consecutive entries of one stage name are one stage
    entries = det.planned_entries(fr)
    run_: list = []
    for e in entries:
        name = _stage_name(*e)
        if run_ and run_[0] != name:
            yield TraceStage(run_[0], run_[1], mask="bright")
            run_ = []
        if not run_:
            run_ = [name, []]
        run_[1].append(e)
    if run_:
        yield TraceStage(run_[0], run_[1], mask="bright")
    levels0 = 0 in fr.levels
    if "bars" in p.stages:
        yield BarsStage()
    if "split_boards" in p.stages and fr.merged and fr.regions and None not in fr.regions and not fr.found \
            and fr.work.budget.spend("split_boards", COST["split"]):
        # a board joined to a bright roof or a lane line: one blob too large for a region; cut the thin joins off
        t1 = clock()
        split = split_binary(fr.bright, fr.merged)
        extra = _new_regions(det, fr, split)
        t["threshold"] += clock() - t1
        yield _binary_stage("split_boards", extra, split)
    if "narrow_boards" in p.stages and fr.bright is not None and fr.regions and None not in fr.regions \
            and not fr.found and fr.work.budget.spend("narrow_boards", COST["narrow"]):
        # a board darker than a wide neighbourhood (grey on a dark car in bright sand) makes no region with the
        # wide block; look again with a narrower one, in the small regions not searched yet
        t1 = clock()
        narrow = bright_binary(fr.pyr[1], det.narrow_params)
        extra = [r for r in _new_regions(det, fr, narrow) if _area(r.box) <= p.small_roi_px]
        t["threshold"] += clock() - t1
        yield _binary_stage("narrow_boards", extra, narrow)
    if "wide" in p.stages and levels0 and fr.regions:
        # a ring whose own level merges it with something dark beside it (the drone's shadow joining it to the
        # board's frame) can be clean at full resolution with the coarse block
        wide = [(0, r, "wide") for r in fr.regions if r is not None and r.holed
                and min(r.box[2] - r.box[0], r.box[3] - r.box[1]) >= p.wide_min_px]
        yield TraceStage("wide", wide, mask="bright")
    if levels0 and "board_blobs" in p.stages:
        yield BlobStage()
        if "roof_blobs" in p.stages and fr.bright is not None:
            yield RoofBlobStage()
    if levels0 and len(fr.pyr) > 1:
        if "board_holes" in p.stages:
            yield HoleStage()
        if "board_hulls" in p.stages:
            yield HullStage()
    if levels0 and "border" in p.stages:
        # a ring cut by the frame's edge (or touching it) whose board no region holds: squeezed far off-axis at the
        # top or bottom of a fisheye frame it is a few pixels thick, broken up on the coarse levels
        bands = border_bands(fr.gray, p.border_band_px)
        if bands:
            yield TraceStage("border", [(0, BoardRegion(b, False, 0.0), "border") for b in bands])
    if levels0 and "full_frame" in p.stages:
        # a board merged with a bright roof or squeezed far off-axis makes no board region that covers its ring:
        # the whole frame at full resolution with the coarse block, rings cut by the border included
        yield TraceStage("full_frame", [(0, None, "full")])


def _new_regions(det, fr: Frame, binary: np.ndarray) -> list[BoardRegion]:
    """The holed board regions of another half-resolution board binary that lie inside none of the frame's
    regions (those were searched already)."""
    p = fr.params
    searched = [r.box for r in fr.regions if r is not None]
    return [r for r in board_rois(fr.pyr[1], p, fr.gray.shape, size_px=board_sizes(det.camera, fr.altitude_m, p),
                                  bright=binary)
            if r.holed and not any(_inside(r.box, d) for d in searched)]


def _binary_stage(name: str, regions: list[BoardRegion], binary: np.ndarray) -> TraceStage:
    """A stage searching ``regions`` as board regions are searched, at full resolution kept near ``binary``'s
    bright pixels (instead of the frame's own board binary)."""
    st = TraceStage(name, region_entries(regions), mask="narrow")
    st.narrow = binary
    return st


def run(det, fr: Frame, stages) -> list[Detection]:
    """Run the stages through one verification chain (``det.verifier``) within the frame's budget; the
    detections found, one per pattern, best first."""
    p, work = fr.params, fr.work
    for stage in stages:
        if stage.fallback and fr.found:
            break  # the fallbacks run only when nothing was found (they come last)
        if work.budget.exhausted:
            break
        work.stage = stage.name
        done = False
        for d in stage.detections(det, fr):
            fr.found.append(replace(d, stage=stage.name))
            if p.max_detections and len(nms(fr.found)) >= p.max_detections:
                done = True
                break
            if stage.fallback:
                break  # a fallback gives one pattern
        if done:
            break
    out = nms(fr.found)
    out.sort(key=lambda d: -d.score)
    return out[: p.max_detections] if p.max_detections else out


def new_frame(det, gray: np.ndarray, altitude_m: float | None, t: dict) -> Frame:
    """The frame's state: its pyramid for the levels searched (from the altitude, when known)."""
    p = det.params
    focal = None if det.camera is None else det.camera.fx
    levels = levels_for_altitude(altitude_m, focal, p)
    pyr = pyramid(gray, max(max(levels) + 1, 2))
    work = _Work(WorkBudget(max_work=p.max_work, max_stage_work=p.max_stage_work, stage_work=p.stage_work,
                            deadline_ms=p.deadline_ms))
    return Frame(gray, p, det.camera, altitude_m, levels, pyr, work, t)


def planned_stages(regions: list, levels: list[int], n_levels: int, early: list, altitude_m: float | None,
                   focal: float | None, params: DetectorParams, frame_size: int) -> list:
    """The entries after the quick look, cheapest way to the most likely pattern first: boards too large for a
    region at their ring's level (``early``), board regions with a hole (whatever their size: a board merged
    with a bright roof is large), small regions without, the coarser levels, then large regions and the whole
    frame, the costliest; with the altitude, the level that fits a ring at nadir first, then the finer ones
    (off-axis rings look smaller; the full-resolution regions count as level 0)."""
    p = params
    holed, small, large = [], [], []
    if 0 in levels:
        for reg in regions:
            area = frame_size if reg is None else _area(reg.box)
            (holed if reg is not None and reg.holed else small if area <= p.small_roi_px else large).append(reg)
    coarse = [(L, None, "frame") for L in sorted(levels, reverse=True) if 0 < L < n_levels]
    best = nadir_level(altitude_m, focal, p)
    if best is None:
        return early + region_entries(holed + small) + coarse + region_entries(large)
    groups = [(st[0], [st]) for st in coarse] + ([(0, region_entries(holed + small + large))] if 0 in levels else [])
    groups.sort(key=lambda g: (abs(g[0] - best), -g[0]))
    return early + [s for _, grp in groups for s in grp]


def early_entries(boards: list, levels: list[int], n_levels: int, params: DetectorParams) -> list:
    """A board too large for a region (close by) whose hole is a large ring, and each holed region whose ring is:
    that ring's level, on the board's crop, before every full-resolution region (their blobs may be the ring's
    white quadrants)."""
    out = []
    for reg in boards:
        L = ring_level(reg.hole_px, params)
        if 0 < L < n_levels and L in levels:
            out.append((L, reg, "clean"))
    return out


def roi_entries(box: tuple[int, int, int, int], ring_px: float | None, levels: list[int], n_levels: int,
                params: DetectorParams) -> list:
    """Entries for a region to look at first (``detect(roi=...)``): the ring's own pyramid level and its
    neighbours' when its size is known (it changes between frames), else every coarse level the box can hold a
    ring for; then full resolution, clean rings and hulls."""
    reg = BoardRegion(box, True, float(ring_px or 0.0))
    if ring_px:
        coarse = sorted({ring_level(ring_px * k, params) for k in (1 / 1.3, 1.0, 1.3)}, reverse=True)
    else:
        side = min(box[2] - box[0], box[3] - box[1])
        coarse = [L for L in range(n_levels - 1, 0, -1) if ring_min_px(L, params) <= side]
    entries = [(L, reg, "clean") for L in coarse if 0 < L < n_levels and L in levels]
    if 0 in levels:
        entries += [(0, reg, "clean"), (0, reg, "hulls")]
    return entries


def region_entries(regs: list) -> list:
    """Board regions are searched in two passes: the clean rings of every region, then (costlier, many from
    noise) the hulls of broken ones, region by region, most likely first; the whole frame (None) in one."""
    clean = [(0, reg, "clean" if reg is not None else "frame") for reg in regs]
    return clean + [(0, reg, "hulls") for reg in regs if reg is not None]


def _stage_name(level: int, reg, kind: str) -> str:
    """The search stage a planned ``(level, board region or None, pass)`` belongs to."""
    if reg is None:
        return "levels" if level > 0 else "frame"
    if level > 0:
        return "board_levels"
    return {"clean": "regions", "hulls": "region_hulls", "wide": "wide"}.get(kind, "regions")


def board_sizes(camera, altitude_m: float | None, p: DetectorParams) -> tuple[float, float] | None:
    """Board sizes (full-resolution px) searched given the altitude: 0.15 to 3.5 times the board at nadir
    (off-axis and tilted boards look smaller, a board merged with a bright roof larger); None: all."""
    if altitude_m is None or camera is None:
        return None
    board = camera.fx * p.pattern.board_m / altitude_m
    return max(p.board_min_px, 0.15 * board), min(p.board_max_px, 3.5 * board)


#: tracing a binary's outlines costs a work unit per this many outlines (``cv2.findContours``: 0.7-1.9 us each, the
#: more the longer they are: 1.4 us on the noisiest frames of rendered and adversarial sets)
CONTOURS_PER_UNIT = 7
#: thresholding costs a work unit per this many pixels: the adaptive threshold of a coarse level, that of the whole
#: frame at full resolution or a region's wide block (smoothed first), and a region's at full resolution (denoised)
TRACE_PX_PER_UNIT = {"coarse": 25000, "prefilter": 12500, "fine": 8000}


def trace_cost(box, shape: tuple[int, int], level: int, *, fine: bool = False, prefilter: bool = False) -> int:
    """Work units of thresholding a full-resolution box (None: the whole frame) at a pyramid level: one, and one
    more per ``TRACE_PX_PER_UNIT`` pixels of that level (its outlines are charged once traced:
    ``CONTOURS_PER_UNIT``)."""
    area = shape[0] * shape[1] if box is None else _area(box)
    kind = "prefilter" if prefilter else "fine" if fine else "coarse"
    return 1 + int(area / 4**level) // TRACE_PX_PER_UNIT[kind]


#: ``border_bands``: a band whose gray levels (quarter resolution) spread less than this is blank (beyond a
#: fisheye's image circle) and is not searched
_BLANK_SPREAD = 8


def border_bands(gray: np.ndarray, depth: int) -> list[tuple[int, int, int, int]]:
    """Boxes ``(x0, y0, x1, y1)`` of the bands ``depth`` px deep along the frame's top, bottom, left and right edges
    (the side bands between the top and bottom ones), without the blank ones (gray levels spreading less than
    ``_BLANK_SPREAD`` at quarter resolution: a fisheye's black surround).

    >>> g = np.zeros((480, 752), np.uint8); g[:, 100:650] = np.arange(550) % 200
    >>> border_bands(g, 56)
    [(0, 0, 752, 56), (0, 424, 752, 480)]
    """
    H, W = gray.shape
    d = int(min(depth, H // 2, W // 2))
    if d < 4:
        return []
    boxes = [(0, 0, W, d), (0, H - d, W, H), (0, d, d, H - d), (W - d, d, W, H - d)]
    out = []
    for x0, y0, x1, y1 in boxes:
        q = gray[y0:y1:4, x0:x1:4]
        if q.size and int(q.max()) - int(q.min()) >= _BLANK_SPREAD:
            out.append((x0, y0, x1, y1))
    return out


def _blob_cost(box) -> int:
    """Work units of a region's brightest blobs (``board_blob_candidates``): ``blob``, and one per
    ``BLOB_PX_PER_UNIT`` pixels of the box."""
    return COST["blob"] + _area(box) // BLOB_PX_PER_UNIT


def _area(box) -> int:
    return (box[2] - box[0]) * (box[3] - box[1])


def _inside(box, outer) -> bool:
    """``box``'s centre lies in ``outer`` (both (x0, y0, x1, y1))."""
    cx, cy = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
    return outer[0] <= cx < outer[2] and outer[1] <= cy < outer[3]


def _frame_edges(box: tuple[int, int, int, int], shape: tuple[int, int]) -> tuple[bool, bool, bool, bool]:
    """Which sides (left, top, right, bottom) of a full-resolution box ``(x0, y0, x1, y1)`` lie on the edges of a
    frame of ``shape`` (H, W)."""
    x0, y0, x1, y1 = box
    return x0 <= 0, y0 <= 0, x1 >= shape[1], y1 >= shape[0]


def _at_border(box: tuple[int, int, int, int], shape: tuple[int, int]) -> bool:
    """Whether a full-resolution box ``(x0, y0, x1, y1)`` reaches the edge of a frame of ``shape`` (H, W)."""
    return any(_frame_edges(box, shape))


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
    ring is the likeliest pattern and the search stops at the first that verifies); each candidate joins the
    first group whose first member it matches.
    """
    groups: list[list[RingCandidate]] = []
    hx = np.empty(len(cands))
    hy = np.empty(len(cands))
    hd = np.empty(len(cands))
    for c in sorted(cands, key=lambda c: c.residual):
        (x, y), d = c.ellipse[0], c.major_px
        n = len(groups)
        if n:
            hit = np.flatnonzero((np.hypot(x - hx[:n], y - hy[:n]) < 0.1 * d) & (np.abs(hd[:n] - d) < 0.15 * d))
            if len(hit):
                groups[hit[0]].append(c)
                continue
        hx[n], hy[n], hd[n] = x, y, d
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


def nms(dets: list[Detection]) -> list[Detection]:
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
