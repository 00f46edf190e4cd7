"""Small rings: the faint test, lone crosses, grey and dark boards, snapping an outline onto a ring."""

import cv2
import numpy as np
import pytest

import crossdet
import fisheye
from crossdet.detector.params import DetectorParams
from tests.detector.drawn import small_ring_found


def _small_pattern(*, ring=True, bars=2, contrast=30.0, noise=3.0, seed=0, angle=30.0, reach=0.76, width=0.2):
    """A 10 px pattern drawn at 16x and area-averaged: board 230, the darkest pixel ``contrast`` below it; the bars
    reach ``reach`` ring radii from the centre and are ``width`` ring radii wide (the pattern's: 0.76 and 0.2)."""
    S, n = 16, 40
    big = np.full((n * S, n * S), 1.0, np.float32)
    c = (n * S) // 2
    R = 5.0 * S
    if ring:
        cv2.circle(big, (c, c), int(0.9 * R), 0.0, int(0.2 * R))
    for k in range(bars):
        a = np.radians(angle + 90 * k)
        d = reach * R * np.array([np.cos(a), np.sin(a)])
        cv2.line(big, (int(c - d[0]), int(c - d[1])), (int(c + d[0]), int(c + d[1])), 0.0, int(width * R))
    small = cv2.resize(big, (n, n), interpolation=cv2.INTER_AREA)
    ink = small.min()
    depth = (1.0 - small) / (1.0 - ink) if ink < 1.0 else np.zeros_like(small)  # nothing drawn: a blank board
    img = 230.0 - contrast * depth
    img += np.random.default_rng(seed).normal(0, noise, img.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8), ((n / 2 - 0.5, n / 2 - 0.5), (10.0, 10.0), 0.0)


def _faint(img, ell):
    from crossdet.detector.rectify import Patch, ViewGeometry
    from crossdet.detector.verify.levels import PatchLevels
    from crossdet.detector.verify.faint import verify_faint

    view = ViewGeometry(None, None).virtual(ell[0])
    patch = Patch(img, view, ell, 16, extent=1.3)
    return verify_faint(patch, PatchLevels(0, 0, 0, 0, 0), DetectorParams(), scale=16 / 5.0), patch


@pytest.mark.parametrize("seed", range(4))
def test_faint_cross_is_found_with_its_bar_directions(seed):
    """A 10 px ring with the X, 30 gray levels at the darkest pixel, in noise of 3."""
    img, ell = _small_pattern(seed=seed)
    ev, patch = _faint(img, ell)
    assert ev is not None
    # bars at 30 and 120 deg (image y down = patch y down)
    got = sorted(np.degrees(a) % 90 for a in ev.angles)
    assert all(min(abs(g - 30), 90 - abs(g - 30)) < 8 for g in got)
    assert np.hypot(ev.center[0] - patch.c, ev.center[1] - patch.c) < 0.15 * patch.R


@pytest.mark.parametrize("kind", ["ring only", "one bar", "cross only", "noise", "bars through the ring",
                                  "cross reaching the ring"])
def test_faint_test_rejects_what_is_not_the_pattern(kind):
    """... and a ring with bars that go on beyond it, 1.5 ring radii out (a lone cross larger than the ring
    hypothesised around it: the bars of the pattern stop inside the ring); the same bars stopping at 0.76 radii pass
    (``test_faint_bars_as_wide_as_a_larger_cross_pass_when_they_stop_inside``); and a lone cross of wide bars
    reaching 0.85 radii, into the ring's annulus (dark there only where the arms cross it: without the check that
    the ring is dark away from the bars, seeds 1, 2 and 5 pass)."""
    ring, bars, contrast, reach = {"ring only": (True, 0, 30.0, 0.76), "one bar": (True, 1, 30.0, 0.76),
                                   "cross only": (False, 2, 30.0, 0.76), "noise": (False, 0, 0.0, 0.76),
                                   "bars through the ring": (True, 2, 30.0, 1.5),
                                   "cross reaching the ring": (False, 2, 30.0, 0.85)}[kind]
    width = {"bars through the ring": 0.35, "cross reaching the ring": 0.4}.get(kind, 0.2)
    noise = 2.0 if kind == "cross reaching the ring" else 3.0
    hits = 0
    for seed in range(6):
        img, ell = _small_pattern(ring=ring, bars=bars, contrast=contrast, seed=seed, reach=reach, width=width,
                                  noise=noise)
        hits += _faint(img, ell)[0] is not None
    assert hits == 0


def test_faint_bars_as_wide_as_a_larger_cross_pass_when_they_stop_inside():
    """The control for the bars through the ring: the same 0.35-radius-wide bars, stopping at 0.76 ring radii."""
    assert all(_faint(*_small_pattern(seed=seed, width=0.35))[0] is not None for seed in range(6))


@pytest.mark.render
def test_a_lone_cross_larger_than_its_ring_hypothesis_is_not_a_pattern():
    """Rendered frame 93 of the negatives spec, seed 12: a lone cross on a board beside a drone shadow. The board
    blob's ring hypothesis, tried at the board frame's ratio, is half the cross's size; its annulus cuts the bars
    and the shadow, and the faint test took it for a 10 px pattern until it checked that the bars stop inside
    the ring."""
    import crossdet
    import fisheye

    from tests.helpers import dataset_frame

    image, label = dataset_frame("negatives", 12, 93)
    assert not label["has_pattern"] and any(d["kind"] == "cross" for d in label["distractors"])
    assert crossdet.Detector(fisheye.default_camera()).detect(image) == []


@pytest.mark.render
def test_a_lone_cross_reaching_its_ring_hypothesis_is_not_a_pattern():
    """Rendered frame 922 of the negatives spec, seed 14: a lone cross on a board with a shaded corner. A 12 px ring
    hypothesised around it has the cross's arms in its annulus, dark only where they cross it; the faint test took it
    for a pattern until it checked that the ring is dark away from the bars too."""
    import crossdet
    import fisheye

    from tests.helpers import dataset_frame

    image, label = dataset_frame("negatives", 14, 922)
    assert not label["has_pattern"] and [d["kind"] for d in label["distractors"]] == ["cross"]
    assert crossdet.Detector(fisheye.default_camera()).detect(image) == []


@pytest.mark.parametrize("seed,index", [(0, 26), (3, 30)])
def test_a_grey_board_s_small_ring_is_fitted_inside_the_board_s_frame(seed, index, monkeypatch):
    """Rendered frames of the default spec: an 11 px ring on a grey board over bright ground (sand, concrete), whose
    strokes are too thin for the closing and too noisy for the faint test. The gray-level model finds it within
    0.5 px when it fits the pixels inside the board's dark frame only; a window reaching the frame (1.35 ring radii)
    takes its blurred edge for residuals and rejects the ring."""
    image = small_ring_found("default", seed, index)
    # the model's window past the frame's inner edge loses it (these rings pass no other test)
    assert crossdet.Detector(fisheye.default_camera(), DetectorParams(model_extent=1.35)).detect(image) == []


@pytest.mark.render
@pytest.mark.parametrize("spec,seed,index,floor", [("far", 70, 126, 4.0)])
def test_a_dark_frame_s_noise_is_not_a_faint_pattern(spec, seed, index, floor, monkeypatch):
    """A rendered far frame, dark and in heavy sensor noise (the far spec, ``--seed 70``, frame 126): ring hypotheses
    in the noise must not pass the faint test, whose floor for the board's white (``faint_min_white``, 80) and
    contrast floor keep them out: nothing but the pattern is found, with the default contrast floor and with 4.
    (Rendered in the world with a horizon, this frame no longer makes a false pattern even without the white floor,
    nor does any frame of the far spec's seeds 5 and 7.)"""
    from tests.helpers import dataset_frame

    image, label = dataset_frame(spec, seed, index)
    cam = fisheye.default_camera()
    params = DetectorParams(faint_min_contrast=floor)

    def off_pattern(found):
        return [d for d in found if np.hypot(*np.subtract(d.center, label["center_px"])) > 3]

    assert off_pattern(crossdet.Detector(cam).detect(image)) == []
    assert off_pattern(crossdet.Detector(cam, params).detect(image)) == []


@pytest.mark.parametrize("seed,index", [(5, 156)])
def test_a_snapped_small_ring_is_verified_from_ten_gray_levels(seed, index):
    """Rendered frames of the default spec (a 10 px ring on a grey board, an 11.6 px ring on a clipped one): the
    outline snapped onto the ring measures 10-15 gray levels of ring contrast, under the old bar of 15; verified
    from ``snap_min_contrast`` (10) on, the ring is found within 0.5 px, and with 15 it is lost."""
    image = small_ring_found("default", seed, index)
    assert crossdet.Detector(fisheye.default_camera(), DetectorParams(snap_min_contrast=15.0)).detect(image) == []


@pytest.mark.parametrize("seed,index", [(0, 26)])
def test_a_snapped_small_outline_gets_the_ring_s_shape(seed, index, monkeypatch):
    """Rendered frames of the default spec: a 10-12 px ring whose outline, moved and scaled onto the ring
    (``snap_ring``), is still off in shape (turned or squeezed by a few degrees or a tenth), so its 1 px strokes
    fall off the hypothesis' annulus. Fitting the shape too (``_snap_shape``) finds the ring within 0.5 px; without
    it the frame is lost (with the model test's isotropic blurs only: its motion blurs find the ring from the
    unfitted shape too)."""
    image = small_ring_found("default", seed, index)
    fixed = DetectorParams(snap_shape_turn_deg=0.0, snap_shape_squeeze=0.0, model_motion_px=())
    assert crossdet.Detector(fisheye.default_camera(), fixed).detect(image) == []


def test_snap_shape_moves_a_turned_squeezed_guess_onto_a_drawn_ring():
    """A drawn ring, outer axes 7.6 x 12.6 px at 30 degrees (a 1.2 px stroke, antialiased), and a guess with its axes
    turned to 46 degrees and its minor axis 17% short: the fitted shape is within 4 degrees and 5% of the drawn one
    (two steps of 8 degrees and of 10%), and the ring scores higher on it."""
    from crossdet.detector.precheck import _smooth_ring_contrast, _snap_shape

    S = 8
    big = np.full((40 * S, 40 * S), 235, np.uint8)
    cv2.ellipse(big, ((20 * S, 20 * S), (6.4 * S, 11.4 * S), 30.0), 30, int(1.2 * S))
    img = cv2.resize(big, (40, 40), interpolation=cv2.INTER_AREA)
    guess = ((19.5, 19.5), (7.6 * 0.83, 12.6), 46.0)
    (_, (w, h), ang) = got = _snap_shape(img, guess)
    assert abs(ang - 30.0) <= 4.0 and abs(w / 7.6 - 1) <= 0.05 and h == 12.6
    assert _smooth_ring_contrast(img, got) > _smooth_ring_contrast(img, guess)


@pytest.mark.parametrize("seed", range(4))
def test_snap_ring_moves_an_offset_outline_onto_a_drawn_ring(seed):
    """A 14 px ring (drawn 8x supersampled on white, with noise) and an outline of its shape 0.25 radii off and
    12% too large: ``snap_ring`` lands within 0.08 radii of the ring's centre and 6% of its size, and scores
    the ring's contrast; on the plain white board it finds nothing darker than the noise."""
    from crossdet.detector._precheck_kernels import snap_ring

    rng = np.random.default_rng(seed)
    ss, H, W = 8, 64, 64
    big = np.full((H * ss, W * ss), 230, np.uint8)
    K = np.array([32 * ss + rng.integers(0, ss), 32 * ss + rng.integers(0, ss)])
    r = 7.0 * ss
    cv2.circle(big, (int(K[0]), int(K[1])), int(0.9 * r), 30, int(0.2 * r))
    img = cv2.resize(big, (W, H), interpolation=cv2.INTER_AREA).astype(np.float64)
    img = np.clip(img + rng.normal(0, 3, img.shape), 0, 255).astype(np.uint8)
    truth = (K + 0.5) / ss - 0.5
    a = rng.uniform(0, 2 * np.pi)
    start = truth + 0.25 * 7.0 * np.array([np.cos(a), np.sin(a)])
    spokes = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    ratios = np.array([0.84, 0.92, 1.0, 1.08, 1.16])
    sc, x, y, k = snap_ring(img, start[0], start[1], 14.0 * 1.12, 14.0 * 1.12, 0.0, ratios, 0.3, np.cos(spokes), np.sin(spokes))
    assert np.hypot(x - truth[0], y - truth[1]) < 0.08 * 7.0
    assert abs(1.12 * k - 1.0) < 0.06
    assert sc > 60
    blank = np.clip(230 + rng.normal(0, 3, img.shape), 0, 255).astype(np.uint8)
    sc0, *_ = snap_ring(blank, 32.0, 32.0, 14.0, 14.0, 0.0, ratios, 0.3, np.cos(spokes), np.sin(spokes))
    assert sc0 < 10


@pytest.mark.parametrize("seed", range(3))
def test_compiled_fourth_harmonic_search_matches_numpy(seed):
    """``best_fourth_harmonic`` (the faint test's centre search, compiled, no trigonometry) against numpy in float64:
    on drawn small crosses with noise and on pure noise, the same amplitude at every shift and the same best one."""
    from crossdet.detector.verify._faint_kernels import best_fourth_harmonic
    from crossdet.detector.verify.faint import FAINT_SHIFTS

    rng = np.random.default_rng(seed)
    n, R = 51, 14.0
    c = (n - 1) / 2
    yy, xx = np.mgrid[0:n, 0:n].astype(np.float64)
    from crossdet.detector.rectify import Patch, ViewGeometry

    drawn, ell = _small_pattern(seed=seed, angle=float(rng.uniform(0, 90)))
    cross = Patch(drawn, ViewGeometry(None, None).virtual(np.array(ell[0])), ell, int(R), extent=1.75).img
    assert cross.shape == (n, n)
    for img in (cross, rng.integers(0, 255, (n, n)).astype(np.uint8)):
        amps = []
        for dx, dy in FAINT_SHIFTS:
            cx, cy = c + dx * R, c + dy * R
            r = np.hypot(xx - cx, yy - cy) / R
            sel = (r > 0.25) & (r < 0.68)
            a = np.arctan2(yy[sel] - cy, xx[sel] - cx)
            v = img[sel].astype(np.float64)
            dv = v - v.mean()
            amps.append(abs(complex(np.sum(dv * np.cos(4 * a)), np.sum(dv * np.sin(4 * a)))))
        k, amp = best_fourth_harmonic(img, c, R, FAINT_SHIFTS, 0.25, 0.68)
        assert k == int(np.argmax(amps))
        assert amp == pytest.approx(max(amps), rel=1e-9)
