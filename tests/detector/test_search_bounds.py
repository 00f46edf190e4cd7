"""The detector's work budget, its inputs, and frames made of parts of a pattern (never a pattern)."""

import cv2
import numpy as np
import pytest

import crossdet
import fisheye
from crossdet.adversarial import FAMILIES, adversarial_frame
from crossdet.detector.budget import WorkBudget

CAM = fisheye.default_camera()


@pytest.fixture(scope="module")
def det():
    d = crossdet.Detector(CAM)
    d.warmup()
    return d


def _drawn_pattern(r: float = 30.0, *, bars: int = 2, size=(480, 752), ss: int = 8):
    """A drawn pattern (MBZIRC proportions: ring and bars 0.2 ring radii wide, bars reaching the ring's inner
    edge, a white board 1.5 ring diameters wide) near the frame's centre, drawn ``ss`` times larger and
    area-averaged (a pixel's light, as a camera sees it). Returns the frame and the true centre (pixels)."""
    H, W = size
    cx, cy = W / 2 + 17.3, H / 2 - 11.6
    x0, y0 = int(cx - 2 * r) - 2, int(cy - 2 * r) - 2
    n = int(4 * r) + 5
    big = np.full((n * ss, n * ss), 90, np.uint8)
    c = ((cx - x0 + 0.5) * ss - 0.5, (cy - y0 + 0.5) * ss - 0.5)
    ci = (int(round(c[0])), int(round(c[1])))
    R, w = r * ss, 0.2 * r * ss
    cv2.rectangle(big, (int(ci[0] - 1.5 * R), int(ci[1] - 1.5 * R)), (int(ci[0] + 1.5 * R), int(ci[1] + 1.5 * R)), 225, -1)
    cv2.circle(big, ci, int(round(R - w / 2)), 20, max(1, int(round(w))))
    d = 0.8 * R / np.sqrt(2)
    for k in (1, -1)[:bars]:
        cv2.line(big, (int(ci[0] - d), int(ci[1] - k * d)), (int(ci[0] + d), int(ci[1] + k * d)), 20, max(1, int(round(w))))
    img = np.full((H, W), 90, np.uint8)
    img[y0:y0 + n, x0:x0 + n] = cv2.resize(big, (n, n), interpolation=cv2.INTER_AREA)
    return img, (x0 + (ci[0] + 0.5) / ss - 0.5, y0 + (ci[1] + 0.5) / ss - 0.5)


# --- altitude_m ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("alt", [5, 5.0, np.float64(5), np.float32(5), np.float16(5), np.int32(5), np.array(5.0),
                                 np.array(5, np.float16)])
def test_any_real_scalar_altitude_gives_the_same_detections(det, alt):
    img, _ = _drawn_pattern()
    ref = det.detect(img, altitude_m=5.0)
    assert ref
    assert det.detect(img, altitude_m=alt) == ref


@pytest.mark.parametrize("bad", ["5", [5], 5j, np.array([5.0]), True, np.complex64(1), object()])
def test_altitude_that_is_not_a_real_scalar_is_a_type_error_naming_it(det, bad):
    with pytest.raises(TypeError, match="altitude_m"):
        det.detect(np.full((480, 752), 128, np.uint8), altitude_m=bad)


@pytest.mark.parametrize("bad", [0, -1.0, float("nan"), float("inf"), np.float16("inf"), 10**400])
def test_altitude_that_is_not_positive_and_finite_is_a_value_error_naming_it(det, bad):
    with pytest.raises(ValueError, match="altitude_m"):
        det.detect(np.full((480, 752), 128, np.uint8), altitude_m=bad)


def test_after_warmup_no_altitude_type_compiles_a_kernel(det):
    """Every compiled kernel's specialisations are the same before and after frames with numpy altitudes."""
    import sys

    mods = [m for k, m in list(sys.modules.items()) if k.split(".")[0] in ("crossdet", "fisheye")]
    kernels = [getattr(m, n) for m in mods for n in dir(m) if hasattr(getattr(m, n), "signatures")]
    img, _ = _drawn_pattern(12.0)
    det.detect(img, altitude_m=5.0)
    before = [len(k.signatures) for k in kernels]
    for alt in (np.float32(5), np.float16(5), np.int64(5), np.array(5.0, np.float32)):
        det.detect(img, altitude_m=alt)
    assert [len(k.signatures) for k in kernels] == before


# --- the work budget -----------------------------------------------------------------------------------
def test_work_budget_counts_per_frame_and_per_stage():
    b = WorkBudget(max_work=6, max_stage_work=3)
    assert [b.verify("a") for _ in range(4)] == [True, True, True, False]
    assert [b.verify("b") for _ in range(2)] == [True, True]
    assert b.spend("c", 1) and not b.spend("c", 1)  # a step of another kind: counted as work, not as a verification
    assert b.exhausted and b.report() == {"work": 6, "verifications": 5, "per_stage": {"a": 3, "b": 2, "c": 1},
                                          "cut": {"a": 1, "c": 1}, "deadline_hit": False, "largest_step": 1}


def test_a_started_step_is_charged_in_full_and_the_next_refused():
    b = WorkBudget(max_work=10, max_stage_work=10)
    assert b.spend("a", 1)
    b.charge("a", 15)  # a verification once begun is finished
    assert b.work == 16 and not b.spend("a") and b.report()["cut"] == {"a": 1}
    assert b.report()["largest_step"] == 15


@pytest.mark.parametrize("field, bad", [("max_work", 0), ("max_work", 2.5),
                                        ("max_work", True), ("max_stage_work", -1),
                                        ("deadline_ms", 0), ("deadline_ms", float("nan")), ("deadline_ms", "5"),
                                        ("whole_cross_min_px", -1.0), ("max_continued_arms", -1), ("max_dark_quadrants", 5),
                                        ("max_dark_quadrants", 1.0), ("max_broken_arms", 5),
                                        ("small_precheck_contrast", -1.0), ("small_precheck_contrast", "9"),
                                        ("small_precheck_contrast", float("nan")), ("blob_max_regions", 0),
                                        ("large_precheck_contrast", -2),
                                        ("blob_max_regions", 2.0)])
def test_bad_budget_and_cross_params_are_value_errors_naming_the_field(field, bad):
    with pytest.raises(ValueError, match=field):
        crossdet.DetectorParams(**{field: bad})


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_adversarial_frames_stay_within_the_work_budget_and_give_no_pattern(det, family):
    """Frames made of parts of the pattern: never a detection, and the work of one frame never exceeds the
    frame's budget, nor any stage's its share, by more than one verification or one binary's outlines (work
    counted, not time)."""
    from crossdet.detector.budget import MAX_VERIFICATION, WorkBudget

    p = det.params
    shares = WorkBudget(max_work=p.max_work, max_stage_work=p.max_stage_work, stage_work=p.stage_work)
    for seed in range(2):
        tm: dict = {}
        assert det.detect(adversarial_frame(family, seed=seed), timings=tm) == [], (family, seed)
        b = tm["budget"]
        over = max(MAX_VERIFICATION, b["largest_step"])
        assert b["largest_step"] <= 600  # the outlines of a whole frame of look-alikes, traced at full resolution
        assert b["work"] <= p.max_work + over
        for stage, units in b["per_stage"].items():
            assert units <= shares.share(stage) + over, (stage, units)
        assert b["work"] == sum(b["per_stage"].values())


def test_the_budget_cuts_the_tiled_boards_and_reports_it():
    """On tiled boards with a ring and one bar each, a small budget stops the search within a verification (or a
    binary's outlines) of its cap, the rest is reported as cut, and a larger budget tests more of the outlines."""
    from crossdet.detector.budget import MAX_VERIFICATION

    img = adversarial_frame("one_bar_tiles", seed=0)
    small = crossdet.Detector(CAM, crossdet.DetectorParams(max_work=400, max_stage_work=150, stage_work={}))
    tm: dict = {}
    assert small.detect(img, timings=tm) == []
    over = max(MAX_VERIFICATION, tm["budget"]["largest_step"])
    assert 400 <= tm["budget"]["work"] <= 400 + over and sum(tm["budget"]["cut"].values()) >= 1
    assert all(v <= 150 + over for v in tm["budget"]["per_stage"].values())
    big = crossdet.Detector(CAM, crossdet.DetectorParams(max_work=1200, max_stage_work=600, stage_work={}))
    tm2: dict = {}
    big.detect(img, timings=tm2)
    # on these frames the work is in fitting the outlines of thousands of boards: a larger budget fits more
    assert tm2["budget"]["work"] >= 1200 and tm2["candidates_n"] > tm["candidates_n"]


def test_a_stage_share_bounds_that_stage_and_leaves_the_rest_to_the_others():
    """``stage_work`` caps the named stage (the coarse levels of a mosaic here) and not the others."""
    from crossdet.detector.budget import MAX_VERIFICATION

    img = adversarial_frame("mosaic", seed=0)
    free = crossdet.Detector(CAM, crossdet.DetectorParams(max_work=10**6, max_stage_work=10**6, stage_work={}))
    tight = crossdet.Detector(CAM, crossdet.DetectorParams(max_work=10**6, max_stage_work=10**6,
                                                           stage_work={"levels": 100}))
    t_free: dict = {}
    t_tight: dict = {}
    free.detect(img, timings=t_free)
    tight.detect(img, timings=t_tight)
    over = max(MAX_VERIFICATION, t_tight["budget"]["largest_step"])
    assert t_free["budget"]["per_stage"]["levels"] > 100 + over
    assert t_tight["budget"]["per_stage"]["levels"] <= 100 + over
    assert t_tight["budget"]["cut"].get("levels", 0) >= 1 and "levels" not in t_free["budget"]["cut"]
    others = {k: v for k, v in t_tight["budget"]["per_stage"].items() if k != "levels"}
    assert others and all(v > 0 for v in others.values())


@pytest.mark.parametrize("bad, match", [({"levelz": 10}, "unknown stage"), ({"levels": 0}, "levels"),
                                        ({"levels": 2.5}, "levels"), ({"levels": True}, "levels"), (5, "stage_work")])
def test_bad_stage_shares_are_value_errors_naming_them(bad, match):
    with pytest.raises(ValueError, match=match):
        crossdet.DetectorParams(stage_work=bad)


def test_the_board_blobs_look_at_their_first_regions_only(monkeypatch):
    """``blob_max_regions``: on a frame of many boards, the board-blob stage scans at most that many regions (its
    calls counted)."""
    from crossdet.detector import search

    seen = []
    orig = search.board_blob_candidates

    def counted(gray, box, params, **kw):
        seen.append(box)
        return orig(gray, box, params, **kw)

    monkeypatch.setattr(search, "board_blob_candidates", counted)
    img = adversarial_frame("many_rings", seed=1)  # 23 board regions
    free = dict(max_work=10**6, max_stage_work=10**6, stage_work={})
    for n in (1, 6, 50):
        seen.clear()
        # (the roof-blob stage's boxes are not board regions: off here, so that only the board blobs are counted)
        crossdet.Detector(CAM, crossdet.DetectorParams(blob_max_regions=n, **free).without("roof_blobs")).detect(img)
        assert 1 <= len(seen) <= n, (n, len(seen))
        if n == 50:
            assert len(seen) > 6  # the frame has more board regions than the default looks at


def test_stage_shares_round_trip_through_a_dict():
    p = crossdet.DetectorParams(stage_work={"levels": 300, "frame": 200})
    assert dict(p.stage_work) == {"levels": 300, "frame": 200}
    assert p.to_dict()["stage_work"] == {"frame": 200, "levels": 300}
    assert crossdet.DetectorParams.from_dict(p.to_dict()) == p


def test_a_deadline_returns_early_and_says_so():
    img = adversarial_frame("one_bar_tiles", seed=1)
    d = crossdet.Detector(CAM, crossdet.DetectorParams(deadline_ms=1e-6, max_work=10**6, max_stage_work=10**6))
    tm: dict = {}
    assert d.detect(img, timings=tm) == []
    assert tm["budget"]["deadline_hit"] and tm["budget"]["verifications"] == 0


def test_the_stage_that_found_a_pattern_is_named(det):
    img, c = _drawn_pattern(30.0)
    found = det.detect(img)
    assert found and np.hypot(found[0].center[0] - c[0], found[0].center[1] - c[1]) < 1.0
    assert found[0].stage in crossdet.SEARCH_STAGES
    assert found[0].to_dict()["stage"] == found[0].stage


# --- the cross must be whole ---------------------------------------------------------------------------
@pytest.mark.parametrize("r", [4.0, 5.0, 7.0, 9.0, 14.0, 30.0, 60.0, 100.0])
def test_a_ring_with_one_bar_or_none_is_never_a_pattern_at_any_size(det, r):
    img, c = _drawn_pattern(r)
    found = det.detect(img)
    assert found and np.hypot(found[0].center[0] - c[0], found[0].center[1] - c[1]) < max(1.0, 0.1 * r), r
    for bars in (1, 0):
        assert det.detect(_drawn_pattern(r, bars=bars)[0]) == [], (r, bars)


@pytest.mark.parametrize("variant", ["closing", "thinning", "lines"])
def test_no_variant_accepts_a_ring_with_one_bar(variant):
    d = crossdet.Detector(CAM, crossdet.DetectorParams(variants=(variant,)))
    for r in (9.0, 30.0, 80.0):
        assert d.detect(_drawn_pattern(r, bars=1)[0]) == [], (variant, r)


@pytest.mark.render
@pytest.mark.parametrize("h", [1.2, 3.0, 6.0, 9.0])
def test_a_rendered_pattern_with_one_bar_painted_out_is_not_a_pattern(h):
    """Rendered patterns (rings of about 20-150 px): found as rendered; with one bar painted over in the board's
    white (the label's bar, widened by the blur), never a detection near the ring."""
    render = pytest.importorskip("render")
    img, lab = render.render(render.SceneParams(height_above_board_m=h, offset_x_m=0.2 * h, seed=int(10 * h)), CAM)
    det = crossdet.Detector(CAM)
    c = lab["center_px"]
    found = det.detect(img)
    assert found and np.hypot(found[0].center[0] - c[0], found[0].center[1] - c[1]) < 2.0
    d = lab["ring_diameter_px"]
    (x0, y0), (x1, y1) = lab["cross_bars_px"][0]
    # the board's white: the brightest tenth of the ring's inner disk (its quadrants)
    yy, xx = np.mgrid[: img.shape[0], : img.shape[1]]
    disk = np.hypot(xx - c[0], yy - c[1]) < 0.35 * d
    white = int(np.percentile(img[disk], 90))
    painted = img.copy()
    cv2.line(painted, (int(round(x0)), int(round(y0))), (int(round(x1)), int(round(y1))), white,
             max(3, int(round(0.16 * d))), cv2.LINE_AA)
    near = [f for f in det.detect(painted) if np.hypot(f.center[0] - c[0], f.center[1] - c[1]) < d]
    assert near == [], (h, near)


@pytest.mark.parametrize("camera", ["fisheye", "none"])
def test_rings_inside_rings_cut_by_the_border_are_not_a_cross(camera):
    """Overlapping rings without bars (``many_rings``): the arcs of a ring inside another, cut by the frame's edge,
    give the lines variant two pairs of parallel edges; the arms along them are not dark all the way to the ring
    (``broken_arms``) and the profiles across them are off their lines (``irregular_bars``), so nothing is found.
    With either test off nothing is found either; with both off (``max_broken_arms=4``, ``max_irregular_bars=1``)
    a false pattern is."""
    cam = CAM if camera == "fisheye" else None
    seed = 12 if camera == "fisheye" else 19
    img = adversarial_frame("many_rings", seed=seed)
    assert crossdet.Detector(cam).detect(img) == []
    # the whole search, not cut by the work budget: the arms test, not the budget, is what rejects them
    free = dict(max_work=10**6, max_stage_work=10**6, stage_work={})
    assert crossdet.Detector(cam, crossdet.DetectorParams(**free)).detect(img) == []
    assert crossdet.Detector(cam, crossdet.DetectorParams(max_broken_arms=4, **free)).detect(img) == []
    assert crossdet.Detector(cam, crossdet.DetectorParams(max_irregular_bars=1.0, **free)).detect(img) == []
    both = crossdet.DetectorParams(max_broken_arms=4, max_irregular_bars=1.0, **free)
    assert crossdet.Detector(cam, both).detect(img) != []


@pytest.mark.render
def test_the_full_frame_stage_finds_a_board_merged_with_a_bright_roof():
    """Oblique spec, tuning seed, frame 10: the board, squeezed 2:1 on a bright car roof, merges with it and no
    board region covers its ring; the opt-in ``full_frame`` stage (the whole frame at full resolution) finds it
    at the label, and a frame without the pattern gives nothing with it either. (By default ``split_boards``
    finds it, and ``roof_blobs`` after it: ``tests/detector/test_split_boards.py``.)"""
    from dataclasses import replace

    from crossdet.detector.params import DEFAULT_STAGES
    from tests.helpers import dataset_frame

    assert "full_frame" not in DEFAULT_STAGES
    img, label = dataset_frame("oblique", 30, 10)
    cam = fisheye.default_camera()
    p = crossdet.DetectorParams().without("split_boards", "roof_blobs")
    assert crossdet.Detector(cam, p).detect(img) == []
    found = crossdet.Detector(cam, replace(p, stages=p.stages | {"full_frame"})).detect(img)
    assert len(found) == 1 and found[0].stage == "full_frame"
    assert np.hypot(*(np.array(found[0].center) - label["center_px"])) < 1.0
    neg, nlabel = dataset_frame("negatives", 3, 0)
    assert not nlabel["has_pattern"]
    assert crossdet.Detector(cam, replace(p, stages=p.stages | {"full_frame"})).detect(neg) == []


def test_stages_and_rescues_are_turned_on_and_off_by_name():
    p = crossdet.DetectorParams()
    on = p.including("wide", "full_frame", "board_frame")
    assert {"wide", "full_frame"} <= on.stages and "board_frame" in on.rescues
    assert on.without("wide", "full_frame") == p  # back to the defaults
    assert p.without("snap").including("snap") == p
    with pytest.raises(ValueError, match="including: unknown stages or rescues \\['nope'\\]"):
        p.including("wide", "nope")
    assert set(crossdet.DetectorParams().stages) == set(crossdet.detector.params.DEFAULT_STAGES)


@pytest.mark.render
@pytest.mark.camera_faces
def test_the_regions_share_holds_a_ring_cut_by_the_top_edge_behind_a_large_false_one():
    """Oblique spec, seed 777, frame 156 as datasets render it now: a ring 29 x 12 px cut by the top edge, its board
    region's binary traced after a larger outline that fails. The ``regions`` stage reaches it at 574 units, within
    its share (``STAGE_WORK["regions"]``, 650); at a share of 500 it is not reached and no later stage finds it.
    The frame's own budget (``max_work``) is the same either way."""
    from tests.helpers import dataset_camera, dataset_frame

    from crossdet.detector.params import STAGE_WORK

    img, lab = dataset_frame("oblique", 777, 156)
    c = np.array(lab["center_px"])
    assert lab["in_view"] == "partial" and c[1] < 5
    cam = dataset_camera("oblique")
    t: dict = {}
    found = crossdet.Detector(cam).detect(img, timings=t)
    assert [d.stage for d in found] == ["regions"] and np.hypot(*(np.array(found[0].center) - c)) < 1.5
    assert 500 < t["budget"]["per_stage"]["regions"] <= STAGE_WORK["regions"]
    small = {**STAGE_WORK, "regions": 500}
    assert crossdet.Detector(cam, crossdet.DetectorParams(stage_work=small)).detect(img) == []
