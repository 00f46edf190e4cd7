"""Every threshold of the detector, the search stages and rescues it runs, and its work budget, in one frozen
dataclass whose fields are grouped by stage (their names carry the stage, as OpenCV ArUco's do)."""

from __future__ import annotations

import math

from dataclasses import asdict, dataclass, field, fields, replace
from functools import cached_property

from fisheye import MBZIRC, PatternSpec, pattern_spec

from .proportions import Proportions, proportions

__all__ = ["DEFAULT_STAGES", "DetectorParams", "FALLBACKS", "RESCUES", "SEARCH_STAGES", "STAGE_WORK", "VARIANTS"]

VARIANTS = ("closing", "thinning", "lines")
#: the search stages, in the order a frame runs them (``crossdet.detector.search``; ``Detection.stage``)
SEARCH_STAGES = ("roi", "quick_boards", "board_levels", "regions", "levels", "frame", "region_hulls", "bars",
                 "split_boards", "narrow_boards", "wide", "board_blobs", "roof_blobs", "board_holes", "board_hulls",
                 "border", "full_frame")
#: the stages run by default: all but
#:
#: - ``narrow_boards``, ``wide`` and ``board_holes``: without them, alone or together, no frame's result changed on
#:   3,743 frames (tuning, held-out and fresh seeds of every spec, the CMU photos; commit ``3da8b27``), the stages
#:   after them finding what they found; they cost 6-8% (the first and last) and 5-6% (``wide``) on frames without
#:   the pattern. ``wide`` finds a rendered ring that the drone's shadow joins to the board's frame, made for it;
#: - ``full_frame``, which finds 5 and 4 more of the 87 and 86 positives of the oblique spec's tuning and held-out
#:   seeds (boards merged with a bright roof, squeezed far off-axis) and costs 20% on frames without the pattern
#:   (median, 200 negatives).
#:
#: ``roof_blobs`` (a board merged with a bright car roof) is on: on the 4,335 frame records it finds 7 frames, 6 of
#: them on held-out and fresh seeds, for 5% of the time on the negatives sets (``docs/results.md``).
DEFAULT_STAGES = tuple(s for s in SEARCH_STAGES
                       if s not in ("narrow_boards", "wide", "board_holes", "full_frame"))
#: the stages run only when the stages before them found nothing
FALLBACKS = ("bars", "split_boards", "narrow_boards", "wide", "board_blobs", "roof_blobs", "board_holes",
             "board_hulls", "border", "full_frame")
#: the rescues the verification chain may give a failed hypothesis (``crossdet.detector.chain``)
RESCUES = ("board_frame", "snap", "snap_shape", "recentre", "nested", "shade", "glare", "faint", "model", "edge_refine",
           "squeezed", "ink_level", "shade_rules", "other_pairs", "inner_edge")
#: each stage's share of the frame's work budget (units; ``DetectorParams.stage_work``), from the units each stage
#: had spent when it found its pattern on 3,300 rendered positives (tuning and held-out seeds of every spec, fresh
#: seeds of oblique, descent and perspective) and the CMU photos: about 1.3 times the most any stage needed
#: (quick boards 111, board levels 103, regions 390, levels 744, frame 972, region hulls 539, wide 394, board blobs
#: 781, board hulls 413, narrow boards 72), 150 for ``board_holes``, which found none of them; 220 for ``border``
#: (its 9 finds on 3,743 frames needed 50-167). ``regions``: 650, since a ring cut by the top edge on generator 2's
#: frames (``obl777`` 156) needed 574 (13 of the 4,335 frame records spend 480 or more there)
STAGE_WORK = {"roi": 900, "quick_boards": 150, "board_levels": 150, "regions": 650, "levels": 950, "frame": 1300,
              "region_hulls": 700, "narrow_boards": 150, "wide": 520, "board_blobs": 1000, "roof_blobs": 500,
              "board_holes": 150, "board_hulls": 540, "border": 220, "bars": 200,
              "split_boards": 130}


@dataclass(frozen=True)
class DetectorParams:
    """Detector thresholds; defaults follow the paper (Baca et al. 2017, sec. III) where it gives them.

    Size bands (paper): ring axis < ``closing_max_px`` -> closing, up to
    ``thinning_max_px`` -> Guo-Hall thinning, above (or ring not whole) -> lines.

    What runs is explicit: ``stages`` (the search stages, ``SEARCH_STAGES``) and ``rescues`` (the chain's
    second chances, ``RESCUES``) are the enabled sets; ``without`` returns a copy with some turned off.

    Examples
    --------
    >>> p = DetectorParams().without("board_blobs", "snap")
    >>> "board_blobs" in p.stages, "snap" in p.rescues
    (False, False)
    """

    # --- what runs ---------------------------------------------------------------------------------
    stages: frozenset = frozenset(DEFAULT_STAGES)  #: the search stages run (of ``SEARCH_STAGES``)
    rescues: frozenset = frozenset(RESCUES)  #: the verification chain's rescues run (``RESCUES``)

    # --- stage 1: adaptive threshold --------------------------------------------------
    block_size: int = 11          #: adaptive-threshold block (paper: 5 and 11 px), applied per pyramid level
    offset: float = 10.0          #: adaptive-threshold offset C (gray levels); low C floods with noise contours
    fine_block_size: int = 5      #: block at full resolution, for the smallest rings (paper: 5 px)
    fine_offset: float = 6.0      #: offset C at full resolution
    board_block_size: int = 31    #: half-resolution block for the bright-board regions of small rings
    board_offset: float = 8.0     #: a board is this much brighter than its surroundings (gray levels)
    fallback_board_block_size: int = 15  #: ``narrow_boards``: boards looked for again with this narrower block
    hole_board_block_size: int = 7  #: ``board_holes``: small boards from this narrower block, their holes as rings
    hole_board_max_px: float = 30.0  #: ... boards up to this size (full-resolution px; rings to ~20 px)
    hole_max_regions: int = 10    #: ... at most this many holed regions, most likely first
    hull_max_blobs: int = 4       #: ``board_hulls``: rings on the hulls of this many board-sized blobs of that binary,
    #: largest first (the stage's patterns on the far, default, thin-pattern and clutter tuning sets were on the first
    #: two; on their held-out and fresh seeds on the first three; 12 cost frames without the pattern about 6% more
    #: time, in an interleaved A/B on 100 of them)
    wide_min_px: float = 60.0    #: ``wide``: holed board regions this wide searched at full resolution, coarse block
    board_min_px: float = 8.0     #: board size range at full resolution (px) searched at full resolution
    board_max_px: float = 160.0  #: large: a saturated car roof merges with the board
    small_roi_px: int = 20000     #: board regions up to this area (px) are searched before the coarse levels
    max_roi_fraction: float = 0.3  #: above this share of the frame, skip the region search
    roi_merge_gap_px: int = 6     #: board regions closer than this (full-resolution px) are searched as one
    roi_margin: float = 1.0       #: ``detect(roi=earlier_detection)``: its board grown by this many ring diameters
    #: on each side (the motion between frames: 0.42 m at 15 km/h and 10 Hz, the ring is 1 m) is searched first
    pyramid_levels: int = 4       #: levels searched when the altitude is unknown (x1, x1/2, x1/4, x1/8)
    max_step_fraction: float = 0.3  #: a frame where more than this share of neighbouring pixels differ by over
    #: ``image.NOISE_STEP`` gray levels is noise (a corrupted transmission, a failing sensor: impulse noise, random
    #: bytes) and gives no detection without a search (rendered and real frames: at most 0.12); 1: off
    # --- stage 2: ring candidates -----------------------------------------------------
    min_ring_px: float = 7.0      #: smallest ring (outer diameter, px) considered
    min_contour_points: int = 14  #: early filter: contours shorter than this are skipped
    max_fit_residual: float = 0.09  #: mean |r - 1| of contour points in the unit-circle frame of the fit
    max_fit_residual_image: float = 0.2  #: with a lens model: image-space limit, retested in the undistorted view
    max_axis_ratio: float = 6.0   #: most oblique ring accepted (major / minor axis)
    min_hole_fraction: float = 0.12  #: hole area / ellipse area (ring must be hollow)
    max_hole_fraction: float = 0.85
    min_contrast: float = 18.0    #: white board vs black ring, gray levels
    min_ring_fill: float = 0.7    #: share of the ring annulus darker than the board-ring midpoint
    max_candidates: int = 40      #: ring groups verified per traced binary, best ellipse fit first
    max_ring_candidates: int = 320  #: ring candidates grouped per traced binary, best ellipse fit first (a frame of
    #: tiled boards traces thousands, and grouping them is quadratic)
    max_detections: int = 1       #: stop once this many patterns are verified (the arena has one); 0: search everything
    max_work: int = 1600          #: the frame's work budget (``crossdet.detector.budget``; units of about 10 us): once
    #: spent the search stops and returns what it has (the positives measured for ``STAGE_WORK`` needed 1,445 at most)
    max_stage_work: int = 800     #: ... and any one search stage's not named in ``stage_work``
    #: each named stage's share (units), a mapping ``{stage: units}`` (stored as sorted ``(stage, units)`` pairs;
    #: ``STAGE_WORK``): a stage that has spent its share yields to the next, so that no stage spends on a frame of
    #: look-alikes what the stages after it need
    stage_work: tuple = tuple(sorted(STAGE_WORK.items()))
    deadline_ms: float | None = None  #: wall-clock limit of one ``detect()`` (ms), checked before each verification;
    #: None: none (results then depend only on the frame, not on the machine's speed)
    edge_min_px: float = 40.0     #: ``edge_refine``: rings this large (px): centre from the bars' edges at full resolution
    rectify_min_px: float = 40.0  #: rings this large (px) are rectified projectively from both ring edges
    frame_ratio: float = 0.5      #: ``board_frame``: a failed outline up to twice the closing band may be the board's
    #: dark frame (a square about twice the ring's size): the ring inside is tried at this fraction of its size
    snap_shift: float = 0.3       #: ``snap``: a failed small outline is moved (up to this many radii) and scaled onto a ring
    snap_shape_turn_deg: float = 8.0  #: ``snap_shape``: the snapped ellipse's axes turned by this many degrees
    #: either way ...
    snap_shape_squeeze: float = 0.1  #: ... and its minor axis made this share shorter or longer, twice
    snap_min_contrast: float = 10.0  #: ... when a ring that much darker than the white around it is found there
    #: (a faint grey-board ring of 8-12 px measures 10-15)
    blob_max_regions: int = 6     #: ``board_blobs``: the board regions looked at, most likely first (the stage's
    #: patterns on the far, default, thin and clutter tuning sets were in their first three; on the held-out and
    #: fresh seeds in the first four; frames without the pattern have 9 a frame, mean)
    blob_margin: float = 12.0     #: ``board_blobs``: a board region's brightest blobs (within this many gray levels of
    #: its 99th percentile, at most 250: a clipped board) are boards, their ring ``board_ring_ratio`` of their size
    roof_blob_max_px: float = 400.0  #: ``roof_blobs``: the bright blobs too large for a board region
    #: (``board_max_px``) up to this size (px; a board merged with a bright car roof): their brightest pixels,
    #: at most ``roof_top_px``, are the board (its level within ``blob_margin`` of theirs, so only with
    #: ``board_blobs``)
    roof_top_px: float = 60.0     #: ... the board is among a blob box's brightest this many px (the board of the
    #: smallest ring, 7 px, covers about 50 px at 2:1 obliquity)
    board_ring_ratio: float = 0.68  #: ring outer diameter / board side (PATTERN.md, measured on real frames)
    # --- stage 3: cross verification ------------------------------------------------------
    closing_max_px: float = 30.0  #: paper: axis < 30 px -> closing + four areas
    thinning_max_px: float = 150.0  #: paper: 30-150 px -> Guo-Hall thinning
    variants: tuple[str, ...] = VARIANTS  #: allowed variants; force one to test its working range
    faint_z: float = 4.0          #: closing fallback for faint small rings: ring and arms this many noise sigmas deep
    faint_min_contrast: float = 6.0  #: ... and at least this ring-board contrast (gray levels)
    small_precheck_contrast: float = 9.0  #: a closing-band hypothesis is patched only when its ring (and the crossing
    #: at its centre) is this much darker than the white just outside it in the image (``precheck``; rings thinner
    #: than MBZIRC's: ``faint_min_contrast``). The small rings verified on the far, default and clutter tuning sets
    #: measured 12 and more; on frames without the pattern four in ten of the hypotheses patched measured 6-9
    large_precheck_contrast: float = 18.0  #: ... and a whole ring over 40 px only when its ring is this much darker
    #: than the white outside it (smaller rings of the thinning band: half ``min_contrast``). The rings over 40 px
    #: verified on six rendered tuning sets measured 28 and more (thin strokes) and 113 and more (MBZIRC's), on the
    #: CMU photos 60 and more; on frames without the pattern a third of those patched measured 9-18
    precheck_min_arms: int = 3    #: ... and a whole ring over 20 px (over 40 px for bars thinner than MBZIRC's) only
    #: when at least this many dark runs (the bars' arms) cross the ellipse 0.6 of its size
    #: (``precheck._arm_crossings``); 0: off. Every ring over 40 px verified on five rendered tuning sets, the
    #: thin-pattern set and the CMU photos (555) had 4, every one of 20-40 px on four of the MBZIRC sets (132) 3 or
    #: more; of the hypotheses over 40 px that failed on frames without the pattern, 73% had fewer than 3
    clipped_min_contrast: float = 4.0  #: ... or this much on a clipped board (its white at ``verify.CLIPPED_WHITE``
    #: or above): the clipping cuts the upper half of its noise off, and a 1 px stroke on it fades to a few gray levels
    min_bar_depth: float = 0.7    #: thinning: each bar's median at least this share of the ring's depth below the
    #: white (the same ink; the grey arms of a drone's shadow inside a ring are not bars)
    ink_level: float = 0.3        #: ``ink_level``: a ring whose thinning test fails is tested again on the pixels
    #: within this share of the ring's contrast from its ink (a shadow on the board, grey, is then not ink)
    model_max_px: float = 16.0    #: ``model``: rings under this many px across that fail both: the pattern's image
    #: fitted to the gray levels (``verify.model``); also a ring cut by the border whose minor axis is under
    #: ``closing_max_px`` (the pixels inside the frame fitted)
    model_z: float = 6.0          #: ... the cross (both bars) this many standard errors deep
    model_motion_px: tuple[float, ...] = (2.0, 3.0, 4.0)  #: ... its final fits also with these motion blurs (px, a
    #: line's length; four directions each, ``verify.model.MODEL_MOTION_DEG``); ``()`` for the isotropic blurs only
    model_min_score: float = 0.45  #: ... and a ring found by that fit alone must score this much (on default seeds
    #: 0-7 and far 5 and 7 the 66 patterns it found scored 0.49 and up; noise on a car body beside a blank board 0.41)
    max_area_ratio: float = 3.0   #: closing: largest / smallest of the four areas
    max_center_offset: float = 0.2  #: crossing point to ellipse centre, in ring radii
    min_line_length: float = 0.9  #: thinning: skeleton support of each bar, in ring radii
    bar_width_range: tuple[float, float] = (0.1, 0.34)  #: lines: bar width in ring radii (nominal 0.2)
    lines_min_angle_deg: float = 40.0  #: lines: least angle between the two bars (90 when rectified; less when cut)
    min_score: float = 0.35       #: detections below are dropped
    min_white_quadrants: float = 0.6  #: thinning, lines: share of the inner disk away from both bars that must be
    #: white (about 0.9 on a real pattern; a dark blob inside an outline, e.g. a car's roof around a blank board,
    #: skeletonises to crossing lines too, at 0.2-0.45)
    faint_min_white: float = 80.0  #: faint test: the board's white (the median just beyond the ring) at least this
    #: bright (its passes on rendered patterns are at 106 and up; sensor noise in dark frames passed at 42-51)
    faded_bar_max: float = 0.5    #: faint test on a clipped board: a faded bar's arms at most this deep, relative
    #: to the clear bar's ...
    faded_bar_min_z: float = 2.0  #: ... and at least this many standard errors deep each (faded, not gone: a ring
    #: with one bar is never the pattern)
    model_extent: float = 1.15    #: model test: the pixels within this many ring radii are fitted (the board's dark
    #: frame starts at 1.33 on real boards; blurred, it reaches in about a pixel)
    short_hull_min_score: float = 0.5  #: a hull of fewer than 8 points is verified from its ellipse and must score
    #: this much (noise makes such hulls too)
    whole_cross_min_px: float = 12.0  #: rings this large (major axis, px) must show a whole cross (below, the
    #: quadrants of a blurred ring are a pixel or two, and the faint and model tests judge the cross):
    max_continued_arms: int = 1   #: the bars stop at the ring: at most this many of the four arms may seem to go on
    #: beyond it (``verify.continued_arms``; the gaps between tiled boards, a line across the board: 2-4)
    max_dark_quadrants: int = 1   #: the quadrants between the bars are white board: at most this many darker than
    #: it by ``dark_quadrant_depth`` of the ring's contrast (``verify.whole.dark_quadrants``; a shadow's edge may
    #: darken one)
    dark_quadrant_depth: float = 0.4
    continued_arm_depth: float = 0.4  #: an arm goes on beyond the ring when its sector there is darker than the
    #: sectors between the arms by this share of the ring's contrast (``verify.whole.continued_arms``)
    max_broken_arms: int = 1      #: thinning and lines: the bars are ink from the crossing to the ring; at most this
    #: many of the four arms may be less than ``broken_arm_depth`` of the ring's contrast dark somewhere along them
    #: (``verify.whole.broken_arms``; one may be, by the frame's edge or a shadow; "bars" read from the arcs of other
    #: rings inside the ring have two or more)
    broken_arm_depth: float = 0.3
    max_ring_gaps: int = 1        #: lines: the ring is ink all round; at most this many of its 12 sectors in view may
    #: be under half ink (``verify.whole.ring_gaps``; 0-1 on the rendered and real patterns, 2-3 on outlines
    #: hypothesised around two touching rings or across a checkerboard; not judged on a thin ring)
    max_irregular_bars: float = 0.5  #: lines: at most this share of the profiles across the arms may find a dark
    #: run off the bar's line or not its width (``verify.whole.irregular_bars``; 0-0.5 on the rendered patterns, 99 %
    #: at 0.33 or under; 0.38-0.88 on drawn rings whose arcs were read as bars); 1 to not judge. Not judged on a
    #: board lit unevenly (``shade.is_shaded``): a deep drone shadow's arms beside the bars read 0.56-0.62
    edge_cut_max_faults: int = 0  #: a ring found cut by the frame's edge inside a cut hypothesis' patch (``nested``,
    #: ``RingCandidate.edge_cut``), the weakest hypothesis: at most this many dark quadrants and this many broken
    #: arms (``max_dark_quadrants``, ``max_broken_arms`` when lower). The rendered rings it finds: 0 and 0; touching
    #: rings' arcs at a frame's edge read as such a ring's cross: 1 and 1
    max_dark_margin: float = 0.25  #: thinning and lines: at most this share of the board's margin beyond the ring
    #: darker than the ring/board midpoint (``verify.whole.dark_margin``; 0-0.14 on the rendered and real patterns,
    #: 0.35 on a checkerboard)
    max_dark_margin_closing: float = 0.35  #: ... and the closing variant's (the margin a pixel or two wide, blurred
    #: with the ring: up to 0.32 on rendered patterns; tiled boards with one bar read as a small pattern, 0.37-0.42)
    # --- partial views (no whole ring) ---------------------------------------------------
    partial: bool = True          #: also take rings cut by the frame border (ellipse from the visible arc)
    partial_max_level: int = 3    #: the coarsest pyramid level searched for rings cut by the border (2: x1/4;
    #: frames without the pattern ~4% faster (median ratio): at x1/8 the horizon's edge, seen by a lens past 90
    #: degrees, gives cut arcs verified in vain; but one 291 px cut ring of 193 rendered is found only at x1/8;
    #: 0: no ring cut by the border is looked for)
    cut_inner_ratio: tuple[float, float] = (0.55, 0.92)  #: a cut ring's inner arc over its outer arc in size
    #: (0.8 on the pattern; a fit to the shorter inner arc comes out smaller)
    partial_max_center_offset: float = 0.4  #: a cut ring's refined crossing may be this far (patch radii) off its
    #: patch centre (whole rings: ``max_center_offset``): the patch sits on the outer ellipse fitted to an arc, not
    #: rectified from two edges, and a ring close by and tilted 75 degrees away has its ellipse's centre 0.25 radii off
    recentre_max_offset: float = 0.5  #: ``recentre``: a cut ring whose bars cross up to this far (patch radii) off
    #: its patch centre is moved onto the crossing and verified again (an ellipse fitted to a third of the ring, the
    #: rest out of view, can sit 0.4 radii off it)
    partial_in_regions: bool = True  #: board regions reaching the frame's edge are searched for cut rings at full
    #: resolution too (a ring cut near its centre, squeezed 3-4:1 at 75 degrees off-axis, is a pixel thick and broken
    #: up on the coarse levels)
    border_band_px: int = 40      #: ``border``: the bands along the frame's edges searched at full resolution for
    #: rings cut by the edge (or touching it) that no board region holds, this many px deep: the part in view of a
    #: ring that ``ring_level`` leaves at full resolution (under 36 px across) with its centre in view
    cut_cross_arcs: bool = True   #: a ring cut near its centre whose outline's two runs off the border are its
    #: outer arc and, inside it, its inner edge with the bars joined (``candidates._arc_around_cross``)
    occluded_rings: bool = True   #: in a board region, an outline about the size of the board's hole may be a
    #: ring broken where something lighter lies across it (a hand on the board): a C of two nested arcs
    #: (``candidates._occluded_ring``)
    quadrant_rings: bool = True   #: an outline with holes, 40 px or more, may be a larger dark shape joined to a
    #: ring (the drone's shadow bridging it to the board's frame): the ring from the white quadrants inside it
    #: (``candidates._quadrant_ring``)
    bars_levels: tuple[int, ...] = (3,)  #: ``bars``: the pyramid levels searched for a cross by its bars alone
    #: (``crossdet.detector.bars``; x1/8: bars 34-100 px wide at full resolution, rings of about 340 px and up)
    bars_window: int = 25         #: ... the dark binary's neighbourhood (px on those levels)
    bars_min_range: float = 30.0  #: ... the least range of gray levels in it for ink beside white
    bars_max_points: int = 40     #: ... crossings followed per level, largest first
    bars_edge_arms: bool = True   #: ... a crossing near the frame's edge with three arms in view: the
    #: fourth is the third's opposite, taken as out of view where the ray that way is dark up to the edge
    # --- geometry --------------------------------------------------------------------------
    pattern: PatternSpec = MBZIRC  #: the pattern looked for (``fisheye.PatternSpec``): its proportions set the
    #: stages' bands (``proportions``), its ring's diameter the distance
    lut_bins: int = 1000          #: LUT undistorter table size (paper)

    def __post_init__(self) -> None:
        if self.fine_block_size < 3 or self.fine_block_size % 2 == 0:
            raise ValueError(f"fine_block_size must be an odd integer >= 3, got {self.fine_block_size}")
        if self.block_size < 3 or self.block_size % 2 == 0:
            raise ValueError(f"block_size must be an odd integer >= 3, got {self.block_size}")
        lv = self.bars_levels
        if not isinstance(lv, tuple) or not all(isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 4
                                                 for v in lv):
            raise ValueError(f"bars_levels must be a tuple of pyramid levels in 0..4, got {lv!r}")
        bw = self.bars_window
        if isinstance(bw, bool) or not isinstance(bw, int) or bw < 3 or bw % 2 == 0:
            raise ValueError(f"bars_window must be an odd integer >= 3, got {bw!r}")
        mr = self.bars_min_range
        if isinstance(mr, bool) or not isinstance(mr, (int, float)) or not 0 <= mr <= 255:
            raise ValueError(f"bars_min_range must be in 0..255 (gray levels), got {mr!r}")
        mp = self.bars_max_points
        if isinstance(mp, bool) or not isinstance(mp, int) or mp < 1:
            raise ValueError(f"bars_max_points must be an integer >= 1, got {mp!r}")
        if not isinstance(self.cut_cross_arcs, bool):
            raise ValueError(f"cut_cross_arcs must be True or False, got {self.cut_cross_arcs!r}")
        if not isinstance(self.occluded_rings, bool):
            raise ValueError(f"occluded_rings must be True or False, got {self.occluded_rings!r}")
        if not isinstance(self.quadrant_rings, bool):
            raise ValueError(f"quadrant_rings must be True or False, got {self.quadrant_rings!r}")
        if not isinstance(self.bars_edge_arms, bool):
            raise ValueError(f"bars_edge_arms must be True or False, got {self.bars_edge_arms!r}")
        if not isinstance(self.max_detections, int) or self.max_detections < 0:
            raise ValueError(f"max_detections must be an integer >= 0 (0: no limit), got {self.max_detections!r}")
        if not (isinstance(self.max_step_fraction, (int, float)) and 0 < self.max_step_fraction <= 1):
            raise ValueError(f"max_step_fraction must be in (0, 1] (1: off), got {self.max_step_fraction!r}")
        if not 1 <= self.pyramid_levels <= 5:
            raise ValueError(f"pyramid_levels must be in 1..5, got {self.pyramid_levels}")
        for name in ("max_work", "max_stage_work", "max_candidates", "max_ring_candidates"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
        sw = self.stage_work
        items = sw.items() if hasattr(sw, "items") else sw
        try:
            pairs = tuple(sorted((str(k), v) for k, v in items))
        except (TypeError, ValueError):
            raise ValueError(f"stage_work must map search stages to work units, got {sw!r}") from None
        for k, v in pairs:
            if k not in SEARCH_STAGES:
                raise ValueError(f"stage_work: unknown stage {k!r}; known: {SEARCH_STAGES}")
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"stage_work[{k!r}] must be an integer >= 1, got {v!r}")
        object.__setattr__(self, "stage_work", pairs)
        wc = self.whole_cross_min_px
        if isinstance(wc, bool) or not isinstance(wc, (int, float)) or not math.isfinite(wc) or wc < 0:
            raise ValueError(f"whole_cross_min_px must be a size in pixels >= 0, got {wc!r}")
        for name, most in (("max_continued_arms", 4), ("max_dark_quadrants", 4), ("max_broken_arms", 4),
                           ("max_ring_gaps", 12), ("edge_cut_max_faults", 4)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= most:
                raise ValueError(f"{name} must be an integer in 0..{most}, got {v!r}")
        for name in ("max_dark_margin", "max_dark_margin_closing", "max_irregular_bars"):
            dm = getattr(self, name)
            if isinstance(dm, bool) or not isinstance(dm, (int, float)) or not 0 <= dm <= 1:
                raise ValueError(f"{name} must be a share in 0..1, got {dm!r}")
        dl = self.deadline_ms
        if dl is not None and (isinstance(dl, bool) or not isinstance(dl, (int, float)) or not math.isfinite(dl)
                               or dl <= 0):
            raise ValueError(f"deadline_ms must be None or a positive number of milliseconds, got {dl!r}")
        pc = self.partial_max_center_offset
        if not (isinstance(pc, (int, float)) and not isinstance(pc, bool) and 0 < pc <= 1):
            raise ValueError(f"partial_max_center_offset must be in (0, 1] (patch radii), got {pc!r}")
        ro = self.recentre_max_offset
        if not (isinstance(ro, (int, float)) and not isinstance(ro, bool) and 0 < ro <= 1):
            raise ValueError(f"recentre_max_offset must be in (0, 1] (patch radii), got {ro!r}")
        pm = self.partial_max_level
        if not isinstance(pm, int) or isinstance(pm, bool) or pm < 0:
            raise ValueError(f"partial_max_level must be an integer >= 0 (0: no ring cut by the border is looked "
                             f"for), got {pm!r}")
        v = tuple(self.variants)
        object.__setattr__(self, "variants", v)
        bad = [x for x in v if x not in VARIANTS]
        if bad or not v:
            raise ValueError(f"variants must be a non-empty subset of {VARIANTS}, got {v}")
        if not 0 < self.closing_max_px <= self.thinning_max_px:
            raise ValueError("need 0 < closing_max_px <= thinning_max_px")
        lo, hi = self.bar_width_range
        if not 0 < lo < hi:
            raise ValueError(f"bar_width_range must be (lo, hi) with 0 < lo < hi, got {self.bar_width_range}")
        if not isinstance(self.pattern, PatternSpec):
            object.__setattr__(self, "pattern", pattern_spec(self.pattern))
        for name in ("fallback_board_block_size", "hole_board_block_size"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 3 or v % 2 == 0:
                raise ValueError(f"{name} must be an odd integer >= 3 (turn its stage off in stages), got {v!r}")
        pa = self.precheck_min_arms
        if isinstance(pa, bool) or not isinstance(pa, int) or not 0 <= pa <= 4:
            raise ValueError(f"precheck_min_arms must be an integer in 0..4 (0: off), got {pa!r}")
        for name in ("hull_max_blobs", "hole_max_regions", "blob_max_regions", "border_band_px"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be an integer >= 1 (turn its stage off in stages), got {v!r}")
        for name in ("wide_min_px", "blob_margin", "roof_blob_max_px", "roof_top_px", "model_max_px", "edge_min_px",
                     "hole_board_max_px"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ValueError(f"{name} must be a positive number (turn its stage or rescue off in stages or "
                                 f"rescues), got {v!r}")
        for name, names in (("stages", SEARCH_STAGES), ("rescues", RESCUES)):
            v = getattr(self, name)
            if isinstance(v, str) or not hasattr(v, "__iter__"):
                raise ValueError(f"{name} must be a set of names from {names}, got {v!r}")
            v = frozenset(v)
            bad = sorted(str(x) for x in v if x not in names)
            if bad:
                raise ValueError(f"{name}: unknown {bad}; known: {names}")
            object.__setattr__(self, name, v)
        if not (isinstance(self.model_min_score, (int, float)) and not isinstance(self.model_min_score, bool)
                and 0 <= self.model_min_score <= 1):
            raise ValueError(f"model_min_score must be in [0, 1], got {self.model_min_score!r}")
        if not 0 <= self.short_hull_min_score <= 1:
            raise ValueError(f"short_hull_min_score must be in [0, 1], got {self.short_hull_min_score!r}")
        if not (isinstance(self.frame_ratio, (int, float)) and 0 < self.frame_ratio < 1):
            raise ValueError(f"frame_ratio must be in (0, 1) (turn board_frame off in rescues), got {self.frame_ratio!r}")
        if not (isinstance(self.snap_shift, (int, float)) and 0 < self.snap_shift <= 1):
            raise ValueError(f"snap_shift must be in (0, 1] ring radii (turn snap off in rescues), got {self.snap_shift!r}")
        if not (isinstance(self.board_ring_ratio, (int, float)) and 0 < self.board_ring_ratio < 1):
            raise ValueError(f"board_ring_ratio must be in (0, 1), got {self.board_ring_ratio!r}")
        if isinstance(self.min_bar_depth, bool) or not (isinstance(self.min_bar_depth, (int, float))
                                                        and 0 <= self.min_bar_depth <= 1):
            raise ValueError(f"min_bar_depth must be in [0, 1] of the ring's depth, got {self.min_bar_depth!r}")
        if isinstance(self.ink_level, bool) or not (isinstance(self.ink_level, (int, float)) and 0 < self.ink_level < 0.5):
            raise ValueError(f"ink_level must be in (0, 0.5) of the ring's contrast (turn ink_level off in rescues), "
                             f"got {self.ink_level!r}")
        mm = self.model_motion_px
        if not (isinstance(mm, tuple) and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                and math.isfinite(v) and 0 < v <= 20 for v in mm)):
            raise ValueError(f"model_motion_px must be a tuple of blur lengths in (0, 20] px, got {mm!r}")
        if not (isinstance(self.model_z, (int, float)) and self.model_z > 0):
            raise ValueError(f"model_z must be a positive number of standard errors, got {self.model_z!r}")
        for name in ("small_precheck_contrast", "large_precheck_contrast"):
            sp = getattr(self, name)
            if isinstance(sp, bool) or not isinstance(sp, (int, float)) or not math.isfinite(sp) or sp < 0:
                raise ValueError(f"{name} must be a number of gray levels >= 0, got {sp!r}")
        if not (isinstance(self.clipped_min_contrast, (int, float)) and math.isfinite(self.clipped_min_contrast)
                and self.clipped_min_contrast >= 0):
            raise ValueError(f"clipped_min_contrast must be a number of gray levels >= 0, got {self.clipped_min_contrast!r}")
        if not (isinstance(self.roi_margin, (int, float)) and math.isfinite(self.roi_margin) and self.roi_margin >= 0):
            raise ValueError(f"roi_margin must be a number of ring diameters >= 0, got {self.roi_margin!r}")
        if not isinstance(self.roi_merge_gap_px, int) or self.roi_merge_gap_px < 0:
            raise ValueError(f"roi_merge_gap_px must be an integer >= 0, got {self.roi_merge_gap_px!r}")

    @property
    def ring_diameter_m(self) -> float:
        """The ring's outer diameter (m), from ``pattern``."""
        return self.pattern.ring_outer_m

    @cached_property
    def proportions(self) -> Proportions:
        """``pattern`` in ring radii (``crossdet.detector.proportions``)."""
        return proportions(self.pattern)

    # the bands above, tuned on MBZIRC's pattern, mapped onto ``pattern`` once (the candidates read them for every
    # contour); on MBZIRC's pattern they are the fields themselves

    @cached_property
    def hole_band(self) -> tuple[float, float]:
        """``(min_hole_fraction, max_hole_fraction)`` for ``pattern`` (``Proportions.hole_fraction``)."""
        return self.proportions.hole_fraction(self.min_hole_fraction, self.max_hole_fraction)

    @cached_property
    def cut_inner_band(self) -> tuple[float, float]:
        """``cut_inner_ratio`` for ``pattern`` (``Proportions.cut_inner_ratio``)."""
        return self.proportions.cut_inner_ratio(*self.cut_inner_ratio)

    @cached_property
    def bar_width_band(self) -> tuple[float, float]:
        """``bar_width_range`` for ``pattern`` (``Proportions.bar_width``)."""
        return self.proportions.bar_width(*self.bar_width_range)

    @cached_property
    def board_ring_band(self) -> float:
        """``board_ring_ratio`` for ``pattern`` (``Proportions.board_ring``)."""
        return self.proportions.board_ring(self.board_ring_ratio)

    def without(self, *names: str) -> "DetectorParams":
        """A copy with the named search stages and rescues turned off (``"board_blobs"``, ``"snap"``, ...)."""
        bad = sorted(n for n in names if n not in SEARCH_STAGES and n not in RESCUES)
        if bad:
            raise ValueError(f"without: unknown stages or rescues {bad}; known: {SEARCH_STAGES + RESCUES}")
        return replace(self, stages=self.stages - set(names), rescues=self.rescues - set(names))

    def including(self, *names: str) -> "DetectorParams":
        """A copy with the named search stages and rescues turned on (``"full_frame"``, ``"roof_blobs"``, ...)."""
        bad = sorted(n for n in names if n not in SEARCH_STAGES and n not in RESCUES)
        if bad:
            raise ValueError(f"including: unknown stages or rescues {bad}; known: {SEARCH_STAGES + RESCUES}")
        return replace(self, stages=self.stages | {n for n in names if n in SEARCH_STAGES},
                       rescues=self.rescues | {n for n in names if n in RESCUES})

    def to_dict(self) -> dict:
        """The fields as JSON-ready values (the enabled sets as sorted lists)."""
        d = asdict(self)
        d["stages"] = [n for n in SEARCH_STAGES if n in self.stages]
        d["rescues"] = [n for n in RESCUES if n in self.rescues]
        d["stage_work"] = dict(self.stage_work)
        return d

    @classmethod
    def from_dict(cls, data: dict) -> "DetectorParams":
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"unknown DetectorParams keys: {unknown}")
        d = dict(data)
        for k in ("variants", "bar_width_range", "cut_inner_ratio", "bars_levels", "model_motion_px"):
            if k in d:
                d[k] = tuple(d[k])
        if "pattern" in d:
            d["pattern"] = pattern_spec(d["pattern"])
        return cls(**d)
