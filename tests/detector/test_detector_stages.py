"""Detector stages alone, against closed forms."""

import subprocess
import sys
from dataclasses import replace

import cv2
import numpy as np
import pytest

import crossdet
import fisheye
from crossdet.detector.candidates import ring_candidates
from crossdet.detector.params import DetectorParams
from crossdet.detector.rectify import concentric_rectification, conic, ellipse_affine


def _project(H, pts):
    q = np.column_stack([pts, np.ones(len(pts))]) @ H.T
    return q[:, :2] / q[:, 2:3]


def _ellipse_of(H, r):
    a = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    return cv2.fitEllipse(_project(H, r * np.column_stack([np.cos(a), np.sin(a)])).astype(np.float32))


@pytest.mark.parametrize("seed", range(5))
def test_two_circle_rectification_recovers_projected_centre(seed):
    """Images of two concentric circles under a random homography: the recovered centre is the projected centre."""
    rng = np.random.default_rng(seed)
    H = np.array([[1.0, 0.2, 0.0], [-0.1, 0.8, 0.0], [0.0, 0.0, 1.0]]) + rng.normal(0, 0.05, (3, 3))
    H[2, :2] = rng.uniform(-0.25, 0.25, 2)  # strong perspective
    H[2, 2] = 1.0
    outer, inner = _ellipse_of(H, 1.0), _ellipse_of(H, 0.8)
    centre_img = _project(H, np.zeros((1, 2)))[0]
    # the ellipse centre is biased under perspective; the pole of the vanishing line is not
    assert np.hypot(*(np.array(outer[0]) - centre_img)) > 1e-3
    Hr = concentric_rectification(outer, inner)
    assert Hr is not None
    # Hr maps the vanishing line to infinity: the rectified conics are concentric, centred on Hr(c)
    Ci = np.linalg.inv(Hr).T @ conic(outer) @ np.linalg.inv(Hr)
    Ci2 = np.linalg.inv(Hr).T @ conic(inner) @ np.linalg.inv(Hr)
    c1 = -np.linalg.solve(Ci[:2, :2], Ci[:2, 2])
    c2 = -np.linalg.solve(Ci2[:2, :2], Ci2[:2, 2])
    np.testing.assert_allclose(c1, c2, atol=1e-3)
    np.testing.assert_allclose(_project(np.linalg.inv(Hr), c1[None])[0], centre_img, atol=2e-3)


@pytest.mark.parametrize("seed", range(5))
def test_two_circle_frame_maps_the_unit_circle_onto_the_projected_ring(seed):
    """Edge points of two concentric circles (radii 1 and 0.8) under a random homography, 100 px across: the frame
    from them sends the unit circle onto the outer circle's image and its centre onto the projected centre, up
    to a rotation of the plane (the frame's only freedom)."""
    from crossdet.detector.rectify import _two_circle_frame

    rng = np.random.default_rng(seed)
    H = np.array([[50.0, 8.0, 300.0], [-4.0, 42.0, 200.0], [0.0, 0.0, 1.0]]) + rng.normal(0, 2.0, (3, 3)) * [[1, 1, 0], [1, 1, 0], [0, 0, 0]]
    H[2, :2] = rng.uniform(-0.002, 0.002, 2) * 50  # strong perspective (in the circle's unit coordinates)
    a = rng.uniform(0, 2 * np.pi, 48)
    unit = np.column_stack([np.cos(a), np.sin(a)])
    outer, inner = _project(H, unit), _project(H, 0.8 * unit)
    G = _two_circle_frame(outer, inner)
    assert G is not None
    np.testing.assert_allclose(_project(G, np.zeros((1, 2)))[0], _project(H, np.zeros((1, 2)))[0], atol=1e-3)
    # G^-1 H is a rotation: it keeps the unit circle and the centre
    Q = np.linalg.inv(G) @ H
    Q = Q / Q[2, 2]
    np.testing.assert_allclose(Q[2, :2], 0.0, atol=1e-5)
    np.testing.assert_allclose(Q[:2, :2] @ Q[:2, :2].T, np.eye(2), atol=1e-4)
    assert _two_circle_frame(outer, 0.5 * (inner - inner.mean(axis=0)) + inner.mean(axis=0)) is None  # inner too small


def _vanishing_line_by_eig(outer, inner):
    """Reference: LAPACK eigen-decomposition of C_inner^-1 C_outer (the detector's earlier numpy code)."""
    C1, C2 = conic(outer), conic(inner)
    w, V = np.linalg.eig(np.linalg.solve(C2, C1))
    if np.max(np.abs(w.imag)) > 1e-6 * np.max(np.abs(w)):
        return None
    w = w.real
    k = int(np.argmax([min(abs(w[i] - w[j]) for j in range(3) if j != i) for i in range(3)]))
    c = V[:, k].real
    c = c / c[2]
    line = C1 @ c
    return line / (line @ c)


def test_closed_form_vanishing_line_matches_lapack_on_random_conic_pairs():
    """The compiled closed form (Cardano) decides like LAPACK's eigenvalues on random ellipse pairs (some
    with complex eigenvalues: not concentric circles' images, rejected) and gives the same line."""
    rng = np.random.default_rng(1)
    rejected = 0
    for _ in range(2000):
        outer = ((rng.normal(0, 0.05), rng.normal(0, 0.05)), tuple(2 * rng.uniform(0.8, 1.2, 2)), rng.uniform(0, 180))
        inner = ((rng.normal(0, 0.1), rng.normal(0, 0.1)), tuple(2 * rng.uniform(0.5, 1.0, 2)), rng.uniform(0, 180))
        ref = _vanishing_line_by_eig(outer, inner)
        H = concentric_rectification(outer, inner)
        assert (H is None) == (ref is None)
        if ref is None:
            rejected += 1
            continue
        np.testing.assert_allclose(H[2], ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())
        np.testing.assert_array_equal(H[:2], np.eye(3)[:2])
    assert 200 < rejected < 1800   # both outcomes exercised


def test_conic_of_ellipse():
    e = ((3.0, -2.0), (8.0, 4.0), 30.0)
    C = conic(e)
    a = np.linspace(0, 2 * np.pi, 20)
    pts = _project(ellipse_affine(e), np.column_stack([np.cos(a), np.sin(a)]))
    vals = np.einsum("ni,ij,nj->n", np.column_stack([pts, np.ones(20)]), C, np.column_stack([pts, np.ones(20)]))
    np.testing.assert_allclose(vals, 0.0, atol=1e-9)


def test_ring_cut_by_border_is_a_partial_candidate():
    img = np.full((200, 300), 255, np.uint8)
    cv2.circle(img, (150, 20), 60, 0, 12)  # a ring whose top runs off the frame
    b = cv2.adaptiveThreshold(img, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY_INV, 31, 10)
    p = DetectorParams()
    assert ring_candidates(b, 0, p) == []
    cands = ring_candidates(b, 0, p, partial=True)
    assert len(cands) == 1 and cands[0].partial
    (cx, cy), (w, h), _ = cands[0].ellipse
    assert abs(cx - 150) < 1.5 and abs(cy - 20) < 1.5 and abs(max(w, h) / 2 - 66) < 2.0


def test_whole_ring_candidate_and_hole_test():
    img = np.full((200, 300), 255, np.uint8)
    cv2.circle(img, (150, 100), 40, 0, 8)
    cv2.circle(img, (60, 60), 20, 0, -1)  # a solid disc: no hole, not a ring
    b = cv2.adaptiveThreshold(img, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY_INV, 31, 10)
    cands = ring_candidates(b, 0, DetectorParams())
    assert len(cands) == 1
    assert np.hypot(cands[0].ellipse[0][0] - 150, cands[0].ellipse[0][1] - 100) < 1.0


@pytest.mark.render
def test_import_render_without_opengl_gives_clear_error():
    code = ("import sys; sys.modules['pyrender'] = None\n"
            "import render\n"
            "try:\n    render.render()\nexcept render.RenderUnavailable as e:\n    print('ERR', e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "ERR" in out.stdout and "libegl1" in out.stdout and "libgl1-mesa-dri" in out.stdout


def test_crossdet_never_imports_opengl():
    code = "import sys, crossdet, crossdet.geometry, crossdet.calibrate; print(any(m.startswith(('OpenGL', 'pyrender', 'render')) for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.stdout.strip() == "False", out.stderr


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


def _small_ring_found(spec: str, seed: int, index: int, params: DetectorParams | None = None) -> np.ndarray:
    """Render frame ``index`` of ``spec`` and ``seed``, check that it shows a whole 9-12 px ring, and that the
    detector (default ``params``) finds it (closing variant) within 0.5 px of the labelled centre; returns the image."""
    from tests.helpers import dataset_frame

    image, label = dataset_frame(spec, seed, index)
    assert label["in_view"] == "full" and 9 < label["ring_diameter_px"] < 12
    found = crossdet.Detector(fisheye.default_camera(), params).detect(image)
    assert found and found[0].variant == "closing"
    assert np.hypot(*np.subtract(found[0].center, label["center_px"])) < 0.5
    return image


@pytest.mark.parametrize("seed,index", [(0, 26), (3, 30)])
def test_a_grey_board_s_small_ring_is_fitted_inside_the_board_s_frame(seed, index, monkeypatch):
    """Rendered frames of the default spec: an 11 px ring on a grey board over bright ground (sand, concrete), whose
    strokes are too thin for the closing and too noisy for the faint test. The gray-level model finds it within
    0.5 px when it fits the pixels inside the board's dark frame only; a window reaching the frame (1.35 ring radii)
    takes its blurred edge for residuals and rejects the ring."""
    image = _small_ring_found("default", seed, index)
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


@pytest.mark.render
@pytest.mark.parametrize("seed,index", [(0, 206)])
def test_a_board_merged_with_a_bright_roof_is_the_roof_blob_s_brightest_pixels(seed, index):
    """A rendered frame of the default spec: a 9.5 px ring on a board clipped white on a bright car roof. Board and
    roof make one bright blob too large for a board region, and the ring leaves no outline. The roof-blob
    fallback (off by default: it found none of the fresh positive frames it was measured on) takes the
    blob's brightest 60 px for the board and finds the ring within 0.5 px; with it off, as by default, the frame is
    lost."""
    from crossdet.detector.params import SEARCH_STAGES
    from crossdet.detector.threshold import bright_binary, pyramid, roof_blobs

    from tests.helpers import dataset_frame

    image = _small_ring_found("default", seed, index, DetectorParams(stages=SEARCH_STAGES))
    (cx, cy) = dataset_frame("default", seed, index)[1]["center_px"]
    p = DetectorParams()
    boxes = roof_blobs(bright_binary(pyramid(image, 2)[1], p), p, image.shape)
    assert any(x0 < cx < x1 and y0 < cy < y1 for x0, y0, x1, y1 in boxes)  # the ring is inside a roof blob
    assert crossdet.Detector(fisheye.default_camera()).detect(image) == []


@pytest.mark.render
@pytest.mark.parametrize("seed,index", [(20, 161), (26, 261)])
def test_a_large_ring_joined_to_the_drone_s_shadow_is_a_clean_contour_at_one_eighth_resolution(seed, index):
    """Rendered frames of the default spec: a whole 182 px / 236 px ring 0.6-0.85 m below the camera, the drone's
    shadow touching it. At x1/4 (level 2) the ring's contour runs into the shadow and no candidate of the ring's
    size is left; at x1/8 (level 3) the ring is a clean contour, fitted to within 10% of its labelled diameter. The
    default search (``pyramid_levels=4``) finds the pattern within 0.5 px; down to x1/4 only, it is missed."""
    from crossdet.detector.candidates import ring_candidates
    from crossdet.detector.threshold import pyramid, threshold

    from tests.helpers import dataset_frame

    image, label = dataset_frame("default", seed, index)
    d = label["ring_diameter_px"]
    assert label["in_view"] == "full" and 150 < d < 250 and label["shadow_on_pattern"] > 0
    p = DetectorParams()
    pyr = pyramid(image, 4)

    def ring_sized(L):
        return [c for c in ring_candidates(threshold(pyr[L], p), L, p)
                if abs(c.major_px - d) < 0.1 * d and np.hypot(*np.subtract(c.ellipse[0], label["center_px"])) < 0.2 * d]

    assert ring_sized(2) == [] and len(ring_sized(3)) == 1
    found = crossdet.Detector(fisheye.default_camera()).detect(image)
    assert found and np.hypot(*np.subtract(found[0].center, label["center_px"])) < 0.5
    assert crossdet.Detector(fisheye.default_camera(), DetectorParams(pyramid_levels=3)).detect(image) == []


@pytest.mark.parametrize("seed,index", [(5, 156)])
def test_a_snapped_small_ring_is_verified_from_ten_gray_levels(seed, index):
    """Rendered frames of the default spec (a 10 px ring on a grey board, an 11.6 px ring on a clipped one): the
    outline snapped onto the ring measures 10-15 gray levels of ring contrast, under the old bar of 15; verified
    from ``snap_min_contrast`` (10) on, the ring is found within 0.5 px, and with 15 it is lost."""
    image = _small_ring_found("default", seed, index)
    assert crossdet.Detector(fisheye.default_camera(), DetectorParams(snap_min_contrast=15.0)).detect(image) == []


@pytest.mark.parametrize("seed,index", [(0, 26)])
def test_a_snapped_small_outline_gets_the_ring_s_shape(seed, index, monkeypatch):
    """Rendered frames of the default spec: a 10-12 px ring whose outline, moved and scaled onto the ring
    (``snap_ring``), is still off in shape (turned or squeezed by a few degrees or a tenth), so its 1 px strokes
    fall off the hypothesis' annulus. Fitting the shape too (``_snap_shape``) finds the ring within 0.5 px; without
    it the frame is lost."""
    image = _small_ring_found("default", seed, index)
    fixed = DetectorParams(snap_shape_turn_deg=0.0, snap_shape_squeeze=0.0)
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


def _draw_pattern(img, c, diameter):
    """Board, black ring (outer diameter ``diameter``, width 0.1 of it) and X bars, drawn at 8x and shrunk."""
    S = 8
    big = cv2.resize(img, None, fx=S, fy=S, interpolation=cv2.INTER_NEAREST)
    cx, cy, R = int(c[0] * S), int(c[1] * S), diameter * S / 2
    cv2.rectangle(big, (int(cx - 1.5 * R), int(cy - 1.5 * R)), (int(cx + 1.5 * R), int(cy + 1.5 * R)), 235, -1)
    cv2.circle(big, (cx, cy), int(0.9 * R), 20, int(0.2 * R))
    for a in (45, 135):
        d = 0.76 * R * np.array([np.cos(np.radians(a)), np.sin(np.radians(a))])
        cv2.line(big, (int(cx - d[0]), int(cy - d[1])), (int(cx + d[0]), int(cy + d[1])), 20, int(0.2 * R))
    return cv2.resize(big, (img.shape[1], img.shape[0]), interpolation=cv2.INTER_AREA)


def test_max_detections_limits_the_search_but_zero_finds_every_pattern():
    import crossdet

    img = np.full((300, 500), 90, np.uint8)
    img = _draw_pattern(img, (130, 150), 80)
    img = _draw_pattern(img, (370, 150), 60)
    truth = [(130, 150), (370, 150)]
    one = crossdet.Detector(None).detect(img)
    every = crossdet.Detector(None, DetectorParams(max_detections=0)).detect(img)
    assert len(one) == 1 and len(every) == 2
    for d in every:
        assert min(np.hypot(d.center[0] - x, d.center[1] - y) for x, y in truth) < 1.0
    with pytest.raises(ValueError, match="max_detections"):
        DetectorParams(max_detections=-1)


@pytest.mark.parametrize("centre", [(376.0, 240.0), (120.0, 240.0), (40.0, 240.0), (650.0, 420.0), (740.0, 470.0)])
def test_interpolated_patch_map_matches_the_exact_map(centre):
    """The fisheye patch map is evaluated on a coarse grid and interpolated: within 1.5 times its error bound (0.02 image
    px or 0.05 patch px, whichever is larger) of every pixel's exact value, and valid exactly where the exact map is."""
    import fisheye
    from crossdet.detector._rectify_kernels import patch_map_kb
    from crossdet.detector.rectify import Patch, ViewGeometry, _kb_map

    cam = fisheye.default_camera()
    view = ViewGeometry(cam, fisheye.LutUndistorter(cam)).virtual(np.array(centre))
    gray = np.zeros((480, 752), np.uint8)
    for R, ext in [(16, 1.75), (28, 1.3), (40, 1.3)]:
        for ell in [((0.0, 0.0), (60.0, 50.0), 20.0), ((5.0, -3.0), (12.0, 8.0), 70.0), ((0.0, 0.0), (200.0, 120.0), 0.0)]:
            p = Patch(gray, view, ell, R, extent=ext)
            M = p.G @ np.array([[1.0 / p.R, 0, -p.c / p.R], [0, 1.0 / p.R, -p.c / p.R], [0, 0, 1.0]])
            mx, my, count = _kb_map(M, view, cam, p.n, 752, 480)
            ex, ey = np.empty_like(mx), np.empty_like(my)
            exact = patch_map_kb(M, view.R, float(view.f), cam.K, cam.D, float(cam.theta_max), 752, 480, ex, ey)
            assert count == exact
            ok = ex > -9
            np.testing.assert_array_equal(mx > -9, ok)
            # tolerance: 0.02 image px or 0.05 patch px, whichever is larger (with a margin for the bound's estimate)
            gx, gy = np.gradient(ex.astype(np.float64))[1], np.gradient(ey.astype(np.float64))[1]
            bound = np.maximum(0.02, 0.05 * np.hypot(gx, gy))
            err = np.hypot(mx - ex, my - ey) / bound
            assert np.max(err[ok], initial=0.0) < 1.5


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


def _refine_reference(img, valid, radius, R, inner, center, angles, white, contrast, iterations=3):
    """Straight numpy version of the bar-crossing fit (weighted bar centre lines, 2x2 eigen-decomposition)."""
    ys, xs = np.nonzero((radius < inner) & valid)
    xx, yy = xs.astype(np.float64), ys.astype(np.float64)
    wgt = np.clip((white - img[ys, xs].astype(np.float64)) / max(contrast, 1.0), 0.0, 1.0)
    c = np.array(center, dtype=np.float64)
    angles = list(angles)
    spreads = [0.0, 0.0]
    for _ in range(iterations):
        fits = []
        for k, a in enumerate(angles):
            d = np.array([np.cos(a), np.sin(a)])
            along = (xx - c[0]) * d[0] + (yy - c[1]) * d[1]
            perp = -(xx - c[0]) * d[1] + (yy - c[1]) * d[0]
            sel = (np.abs(along) > 0.22 * R) & (np.abs(perp) < 0.22 * R)
            w = wgt[sel]
            if w.sum() < 0.5 * R:
                return None
            px = np.column_stack([xx[sel], yy[sel]])
            m = (px * w[:, None]).sum(0) / w.sum()
            q = px - m
            evals, evecs = np.linalg.eigh((q * w[:, None]).T @ q / w.sum())
            angles[k] = float(np.arctan2(evecs[1, 1], evecs[0, 1]))
            spreads[k] = float(np.sqrt(max(evals[0], 0.0)) / R)
            fits.append((m, evecs[:, 1]))
        (m1, d1), (m2, d2) = fits
        A = np.column_stack([d1, -d2])
        if abs(np.linalg.det(A)) < 1e-3:
            return None
        c = m1 + np.linalg.solve(A, m2 - m1)[0] * d1
    return c, spreads


@pytest.mark.parametrize("seed", range(6))
def test_compiled_bar_crossing_matches_the_numpy_reference(seed):
    from crossdet.detector.rectify import Patch, ViewGeometry
    from crossdet.detector.verify.levels import INNER, CrossEvidence, PatchLevels
    from crossdet.detector.refine import refine_center

    rng = np.random.default_rng(seed)
    c = rng.uniform(90, 110, 2)
    img = _draw_pattern(np.full((200, 200), 90, np.uint8), tuple(c), rng.uniform(30, 80))
    img = np.clip(img + rng.normal(0, 4, img.shape), 0, 255).astype(np.uint8)
    ell = (tuple(c + rng.normal(0, 1, 2)), (60.0, 55.0), float(rng.uniform(0, 180)))
    p = Patch(img, ViewGeometry(None, None).virtual(np.array(ell[0])), ell, int(rng.choice([16, 28, 40])))
    lv = PatchLevels(20.0, 230.0, 125.0, 210.0, 1.0)
    a = rng.uniform(0, np.pi / 2)
    ev = CrossEvidence((a, a + np.pi / 2), (p.c + rng.normal(0, 1), p.c + rng.normal(0, 1)), 0.9)
    got = refine_center(p, lv, ev)
    ref = _refine_reference(p.img, p.valid, p.radius, p.R, INNER, ev.center, ev.angles, lv.white, lv.contrast)
    assert (got is None) == (ref is None)
    if ref is not None:
        np.testing.assert_allclose(got[0], ref[0], atol=1e-6)
        np.testing.assert_allclose(got[1], ref[1], atol=1e-6)


def test_lines_needs_white_quadrants():
    """The lines variant's quadrant test: about all white on a real cross, about none on a dark area."""
    from crossdet.detector.rectify import Patch, ViewGeometry
    from crossdet.detector.verify.levels import PatchLevels
    from crossdet.detector.verify.whole import _quadrants_white

    img = _draw_pattern(np.full((200, 200), 90, np.uint8), (100, 100), 120)
    view = ViewGeometry(None, None).virtual(np.array([100.0, 100.0]))
    p = Patch(img, view, ((100.0, 100.0), (120.0, 120.0), 0.0), 40)
    lv = PatchLevels(20.0, 235.0, 127.0, 215.0, 1.0)
    # bar centre lines through the patch centre at 45 and 135 deg, as (rho, theta) of their normals
    bars = [(p.c * (np.cos(t) + np.sin(t)), t) for t in (np.radians(135), np.radians(45))]
    assert _quadrants_white(p, lv, bars) > 0.85
    dark = Patch(np.full((200, 200), 30, np.uint8), view, ((100.0, 100.0), (120.0, 120.0), 0.0), 40)
    assert _quadrants_white(dark, lv, bars) == 0.0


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


@pytest.mark.parametrize("camera", ["fisheye", "none"])
def test_patch_validity_mask_is_read_only_whether_or_not_the_patch_leaves_the_frame(camera):
    """The compiled kernels see one array type for the mask (a writable one would compile, or load, a second
    specialisation of each in mid-flight, ~20 ms on the first border-cut ring)."""
    import fisheye
    from crossdet.detector.rectify import Patch, ViewGeometry

    cam = fisheye.default_camera() if camera == "fisheye" else None
    geo = ViewGeometry(cam, None if cam is None else fisheye.LutUndistorter(cam))
    gray = np.zeros((480, 752), np.uint8)
    for centre, inside in [((376.0, 240.0), True), ((745.0, 475.0), False)]:
        view = geo.virtual(np.array(centre))
        ell = ((0.0, 0.0), (40.0, 30.0), 10.0) if cam is not None else (centre, (40.0, 30.0), 10.0)
        p = Patch(gray, view, ell, 16)
        assert p.valid.all() == inside
        assert not p.valid.flags.writeable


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


def test_virtual_view_from_pixels_compiled_matches_rays_and_exact_inverse_beyond_the_table():
    """The compiled lookup-table path of ``VirtualView.from_pixels`` gives what rotating the undistorted
    rays gives, with the exact inverse at pixels beyond the table (the frame corners, beyond 89.5 deg and
    even 90 deg off-axis) and NaN where a ray points away from the view."""
    import fisheye
    from crossdet.detector.rectify import ViewGeometry

    cam = fisheye.default_camera()
    lut = fisheye.LutUndistorter(cam)
    geo = ViewGeometry(cam, lut)
    rng = np.random.default_rng(0)
    corners = np.array([[0.0, 0.0], [751.0, 479.0], [0.0, 479.0], [751.0, 0.0]])
    assert np.isnan(lut(corners)).all()                    # beyond the table
    for centre in ([376.0, 240.0], [20.0, 30.0], [700.0, 400.0]):
        view = geo.virtual(np.array(centre))
        pts = np.vstack([corners, np.column_stack([rng.uniform(0, 751, 300), rng.uniform(0, 479, 300)])])
        got = view.from_pixels(pts)
        rays = cam.unproject(pts) @ view.R                 # exact rays, camera -> virtual
        ok = rays[:, 2] > 1e-6
        np.testing.assert_array_equal(np.isnan(got).any(axis=1), ~ok)
        ref = cam.fx * rays[ok, :2] / rays[ok, 2:3]
        np.testing.assert_allclose(got[ok], ref, rtol=2e-4, atol=1e-6)  # the table's own accuracy (1e-4)
        if centre[0] < 100:
            assert np.isfinite(got[0]).all()               # the corner next to it: served by the exact inverse


def _board_pattern(*, bars: int = 2, exposure: float = 1.0, line: bool = False, seed: int = 0):
    """An 18 px pattern on a 36 px board, drawn at 8x and area-averaged, gray 90 ground; the board's white
    is ``90 + 165 * exposure`` before clipping at 255 (overexposed above 1). Returns image and true centre."""
    S, diam = 8, 18.0
    big = np.full((120 * S, 188 * S), 90, np.uint8)
    cx, cy = 94 * S, 60 * S
    side = int(2 * diam * S)
    cv2.rectangle(big, (cx - side // 2, cy - side // 2), (cx + side // 2, cy + side // 2), 255, -1)
    w = int(0.1 * diam * S)
    cv2.circle(big, (cx, cy), int(diam / 2 * S - w / 2), 0, w)
    d = 0.38 * diam * S / np.sqrt(2)
    for s in (1, -1)[:bars]:
        cv2.line(big, (int(cx - d), int(cy - s * d)), (int(cx + d), int(cy + s * d)), 0, w)
    if line:  # a dark line across the whole board, through the centre, along the drawn bar
        L = 3 * diam * S
        cv2.line(big, (int(cx - L), int(cy + L)), (int(cx + L), int(cy - L)), 0, w)
    small = cv2.resize(big, (188, 120), interpolation=cv2.INTER_AREA).astype(np.float64)
    img = np.full((480, 752), 90.0)
    img[180:300, 282:470] = 90 + (small - 90) * exposure
    img += np.random.default_rng(seed).normal(0, 2.0, img.shape)
    # pixel (i, j) of the 8x drawing covers small pixel (i + 0.5) / 8 - 0.5
    return np.clip(img, 0, 255).astype(np.uint8), (282 + (cx + 0.5) / S - 0.5, 180 + (cy + 0.5) / S - 0.5)


@pytest.mark.parametrize("seed", range(3))
def test_a_ring_with_one_bar_is_never_the_pattern(seed):
    """A small pattern is found on a normal and on an overexposed (clipped) board; a ring with one bar (also on a
    clipped board, where the other bar of a real pattern may fade), a ring crossed by a line that goes on over
    the board and a ring alone are never the pattern."""
    import crossdet

    det = crossdet.Detector(None)
    for bars, exposure in ((2, 1.0), (2, 2.5)):
        img, c = _board_pattern(bars=bars, exposure=exposure, seed=seed)
        found = det.detect(img)
        assert found, (bars, exposure)
        assert np.hypot(found[0].center[0] - c[0], found[0].center[1] - c[1]) < 0.5
    for kw in (dict(bars=1, exposure=2.5), dict(bars=1, exposure=2.5, line=True), dict(bars=1, exposure=0.7),
               dict(bars=1, exposure=1.0), dict(bars=0, exposure=2.5)):
        img, _ = _board_pattern(seed=seed, **kw)
        assert det.detect(img) == [], kw


def test_a_hull_of_few_points_is_verified_from_its_ellipse():
    """A small ring's convex hull can have fewer than 8 points (too few for an ellipse fit in the virtual view):
    its image-space ellipse stands in, so the pattern is still verified; on a patternless board it is not."""
    import crossdet
    from crossdet.detector.candidates import RingCandidate

    det = crossdet.Detector(None)
    img, c = _board_pattern()
    a = np.linspace(0, 2 * np.pi, 7, endpoint=False)
    hull = np.column_stack([c[0] + 9.0 * np.cos(a), c[1] + 9.0 * np.sin(a)])
    cand = RingCandidate(hull, (c, (18.0, 18.0), 0.0), 0.02, 0.5, 0)
    t = {"verification": 0.0, "refinement": 0.0}
    found = det._verify(img, cand, t)
    assert found is not None and np.hypot(found.center[0] - c[0], found.center[1] - c[1]) < 0.5
    blank, _ = _board_pattern(bars=0)
    assert det._verify(blank, cand, t) is None


def _drawn_cross(radius: float, *, shadow: bool, size=(480, 752), ss: int = 4):
    """A ring and X cross on a board, drawn 4x supersampled (bars at 30 and 120 deg), the true crossing, and a shadow
    (x0.45) over the white on one side of the 30 deg bar near the crossing when asked."""
    H, W = size
    big = np.full((H * ss, W * ss), 90, np.uint8)
    K = np.array([W * ss // 2 + 1, H * ss // 2 + 3])  # the crossing, 4x pixels (not on a pixel centre)
    r = radius * ss
    b = int(r / 0.68)  # the white board's half side
    cv2.rectangle(big, tuple(int(v) for v in K - b), tuple(int(v) for v in K + b), 230, -1)
    cv2.circle(big, tuple(int(v) for v in K), int(0.9 * r), 25, int(0.2 * r))  # the ring: 0.8-1.0 radii
    for a in np.radians([30.0, 120.0]):
        d = 0.76 * r * np.array([np.cos(a), np.sin(a)])
        cv2.line(big, tuple(int(v) for v in K - d), tuple(int(v) for v in K + d), 25, int(0.2 * r))
    img = cv2.resize(big, (W, H), interpolation=cv2.INTER_AREA)
    truth = (K + 0.5) / ss - 0.5
    if shadow:
        yy, xx = np.mgrid[0:H, 0:W]
        a = np.radians(30.0)
        side = -(xx - truth[0]) * np.sin(a) + (yy - truth[1]) * np.cos(a)  # across the 30 deg bar
        along = (xx - truth[0]) * np.cos(a) + (yy - truth[1]) * np.sin(a)
        m = (side > 0.1 * radius) & (side < 0.3 * radius) & (np.abs(along) < 0.7 * radius)
        img[m] = (img[m] * 0.45).astype(np.uint8)
    return img, truth


@pytest.mark.parametrize("shadow", [False, True])
def test_bar_edges_give_the_crossing_where_a_shadow_pulls_the_dark_mass_fit(shadow):
    """Against the drawn crossing: from a guess 2 px off with bar angles 2 deg off, the bars' edges give the
    centre within 0.1 px, with or without a shadow along one side of a bar; the detector's within 0.15 px.
    Without the edges (``without("edge_refine")``) the shadowed frame's centre is pulled off by more than 1 px."""
    import crossdet
    from crossdet.detector.refine import refine_center_edges
    from crossdet.detector.rectify import Patch, ViewGeometry

    img, truth = _drawn_cross(150.0, shadow=shadow)
    view = ViewGeometry(None, None).virtual(truth)
    patch = Patch(img, view, ((truth[0], truth[1]), (300.0, 300.0), 0.0), 22)
    guess = np.array([patch.c, patch.c]) + np.array([2.0, -1.0]) * 22 / 150  # 2.2 image px off
    got = refine_center_edges(img, patch, guess, (np.radians(32.0), np.radians(118.0)))
    assert got is not None
    assert np.hypot(*(patch.to_pixels(got[None])[0] - truth)) < 0.1
    err = {}
    for e in (0.0, 40.0):
        found = crossdet.Detector(None, (crossdet.DetectorParams() if e else crossdet.DetectorParams().without("edge_refine"))).detect(img)
        assert found
        err[e] = np.hypot(*(np.array(found[0].center) - truth))
    assert err[40.0] < 0.15  # the drawing itself rounds bar ends to a quarter pixel
    if shadow:
        assert err[0.0] > 1.0


def test_bar_edges_leave_narrow_bars_to_the_dark_mass_fit():
    """A 30 px ring's 3 px bars are not resolved: no edge refinement (None)."""
    from crossdet.detector.refine import refine_center_edges
    from crossdet.detector.rectify import Patch, ViewGeometry

    img, truth = _drawn_cross(15.0, shadow=False)
    patch = Patch(img, ViewGeometry(None, None).virtual(truth), ((truth[0], truth[1]), (30.0, 30.0), 0.0), 14)
    assert refine_center_edges(img, patch, (patch.c, patch.c), (np.radians(30.0), np.radians(120.0))) is None


@pytest.mark.parametrize("seed", range(3))
def test_edge_pair_midpoints_against_drawn_profiles(seed):
    """Compiled edge-pair search on area-sampled bars (edges at random sub-sample positions, a 3-tap blur, a
    weaker shadow step beside the bar on half the rows): the midpoint is the bar's centre within 0.05 samples;
    a lone edge (no bar) gives NaN."""
    from crossdet.detector._refine_kernels import edge_pair_midpoints

    rng = np.random.default_rng(seed)
    n, rows = 81, 12
    x = np.arange(n, dtype=np.float64)
    prof = np.empty((rows + 1, n))
    truth = np.empty(rows)
    for r in range(rows):
        lo = rng.uniform(25.0, 35.0)
        hi = lo + rng.uniform(12.0, 20.0)
        cover = np.clip(np.minimum(x + 0.5, hi) - np.maximum(x - 0.5, lo), 0.0, 1.0)  # bar share of each sample
        p = 220.0 - 180.0 * cover
        if r % 2:
            p[x > hi + 6] *= 0.6  # a shadow's edge beside the bar
        prof[r] = np.convolve(np.pad(p, 1, mode="edge"), [0.25, 0.5, 0.25], mode="valid")
        truth[r] = 0.5 * (lo + hi)
    prof[rows] = np.where(x < 40, 220.0, 40.0)  # one falling edge only
    mid, strength = np.empty(rows + 1), np.empty(rows + 1)
    edge_pair_midpoints(prof, 8, 24, mid, strength)
    assert np.abs(mid[:rows] - truth).max() < 0.05
    assert np.isnan(mid[rows])
    assert (strength[:rows] > 100).all()


def test_outer_contour_filter_matches_the_hierarchy_test():
    """The compiled early filter keeps what the numpy test on OpenCV's hierarchy keeps, in order."""
    from crossdet.detector._candidates_kernels import outer_contours

    rng = np.random.default_rng(8)
    for _ in range(30):
        b = (rng.random((60, 80)) < 0.45).astype(np.uint8) * 255
        b = cv2.medianBlur(b, 3)
        contours, hier = cv2.findContours(b, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
        h = hier[0]
        lengths = np.fromiter(map(len, contours), np.int64, len(contours))
        for min_points in (1, 14):
            for holeless in (False, True):
                want = np.nonzero((h[:, 3] < 0) & (lengths >= min_points) & ((h[:, 2] >= 0) | holeless))[0]
                np.testing.assert_array_equal(outer_contours(lengths, h, min_points, holeless), want)


def test_longest_off_border_runs_are_the_two_longest_of_all_runs():
    """The two longest runs of off-border points along a closed outline, as sorting every run by length gives them
    (stable: of equal runs the later one counts as longer), wrapping around the outline's start."""
    from crossdet.detector.candidates import _longest_off_border_runs

    rng = np.random.default_rng(4)
    for _ in range(300):
        n = int(rng.integers(2, 80))
        off = rng.random(n) < rng.uniform(0.3, 0.95)
        off[int(rng.integers(0, n))] = False  # at least one point on the border
        runs, i = [], 0
        k = int(np.argmin(off))
        order = [(k + j) % n for j in range(n)]
        while i < n:  # every run, walking from the first border point
            if off[order[i]]:
                j = i
                while j < n and off[order[j]]:
                    j += 1
                runs.append(np.array(order[i:j]))
                i = j
            else:
                i += 1
        want = sorted(runs, key=len)[-2:]
        got = _longest_off_border_runs(off)
        assert len(got) == len(want)
        for a, b in zip(got, want):
            np.testing.assert_array_equal(a, b)


def test_bar_profile_nodes_match_numpy():
    """The compiled profile nodes are the broadcast ``c + t * dir + across * normal`` they replaced, bit for bit."""
    from crossdet.detector._refine_kernels import bar_nodes

    rng = np.random.default_rng(3)
    for _ in range(20):
        c = rng.uniform(0, 60, 2)
        a = rng.uniform(-np.pi, np.pi, 2)
        dirs = np.column_stack([np.cos(a), np.sin(a)])
        nrms = np.column_stack([-dirs[:, 1], dirs[:, 0]])
        t, across = rng.uniform(-15, 15, 14), np.array([-1.0, 0.0, 1.0]) * rng.uniform(2, 8)
        ref = c + t[None, :, None, None] * dirs[:, None, None, :] + across[None, None, :, None] * nrms[:, None, None, :]
        out = np.empty((2, 14, 3, 2))
        bar_nodes(float(c[0]), float(c[1]), dirs, t, across, out)
        np.testing.assert_array_equal(out, ref)


def _pair_search_reference(prof, k_lo, k_hi):
    """The plain search: every falling edge i, every rising edge j at k_lo..k_hi samples after it; the first
    (i, then j) of the largest sum; its midpoint from the two gradient peaks' parabolas (NaN when one edge is
    under a quarter of the other). Returns (strength, midpoint) per row."""
    def vertex(a, b, c):
        den = a - 2.0 * b + c
        return 0.0 if den >= 0.0 else min(max(0.5 * (a - c) / den, -0.5), 0.5)

    out = []
    for row in prof:
        g = np.zeros(len(row))
        g[1:-1] = 0.5 * (row[2:] - row[:-2])
        best, bi, bj = -1.0, 0, 0
        for i in range(1, len(row) - 1):
            if -g[i] <= 0:
                continue
            for j in range(i + k_lo, min(i + k_hi, len(row) - 2) + 1):
                if g[j] > 0 and -g[i] + g[j] > best:
                    best, bi, bj = -g[i] + g[j], i, j
        mid = np.nan
        if best > 0 and min(-g[bi], g[bj]) >= 0.25 * max(-g[bi], g[bj]):
            mid = 0.5 * ((bi + vertex(-g[bi - 1], -g[bi], -g[bi + 1])) + (bj + vertex(g[bj - 1], g[bj], g[bj + 1])))
        out.append((max(best, 0.0), mid))
    return np.array(out)


@pytest.mark.parametrize("seed", range(3))
def test_edge_pair_search_is_the_plain_search(seed):
    """The pruned search (strongest falling edges first) picks the plain search's pair, ties included: integer
    profiles (many equal sums), noise, several dark bars of different depths."""
    from crossdet.detector._refine_kernels import edge_pair_midpoints

    rng = np.random.default_rng(seed)
    rows, n = 300, 61
    prof = np.full((rows, n), 200.0)
    for r in range(rows):
        for _ in range(int(rng.integers(0, 4))):
            a = int(rng.integers(0, n - 5))
            prof[r, a:a + int(rng.integers(2, 20))] -= rng.integers(10, 150)
        prof[r] += rng.normal(0, rng.choice([0.0, 2.0, 8.0]), n)
        if r % 2:
            prof[r] = np.round(prof[r] / 10) * 10  # coarse steps: equal sums
    mid, strength = np.empty(rows), np.empty(rows)
    edge_pair_midpoints(prof, 4, 18, mid, strength)
    ref = _pair_search_reference(prof, 4, 18)
    np.testing.assert_array_equal(strength, ref[:, 0])
    np.testing.assert_array_equal(mid, ref[:, 1])  # the same pair, to the bit (NaN where the reference has NaN)
    assert np.isfinite(mid).sum() > 100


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


def test_compiled_patch_projection_matches_patch_to_pixels():
    """``Patch.to_pixels`` (one compiled pass for a Kannala-Brandt camera) against the numpy chain through the
    virtual view and the camera model (``view.to_pixels(patch.to_virtual(...))``) on random patch points, far
    off-axis included: the same pixels to 1e-9, and NaN exactly where the chain has none finite."""
    import fisheye
    from crossdet.detector.rectify import Patch, ViewGeometry

    cam = fisheye.default_camera()
    geo = ViewGeometry(cam, fisheye.LutUndistorter(cam))
    img = np.full((480, 752), 128, np.uint8)
    rng = np.random.default_rng(0)
    for centre in ((376.0, 240.0), (60.0, 30.0), (700.0, 460.0)):
        view = geo.virtual(np.array(centre))
        patch = Patch(img, view, ((0.0, 0.0), (60.0, 40.0), 30.0), 22)
        pts = rng.uniform(-200, 250, (500, 2))
        a, b = patch.to_pixels(pts), view.to_pixels(patch.to_virtual(pts))
        fa, fb = np.isfinite(a).all(axis=1), np.isfinite(b).all(axis=1)
        assert (fa == fb).all() and fa.any()
        assert np.abs(a[fa] - b[fb]).max() < 1e-9



@pytest.mark.parametrize("angle", [0.0, 20.0, 45.0])
def test_board_blob_candidates_put_the_ring_at_the_clipped_board_and_its_size(angle):
    """A 24 px square board clipped white (255) over a bright roof (200), a faint ring on it: the one solid
    blob within ``blob_margin`` of the region's brightest is the board, and its hypothesis is the ring's circle
    (centre within 0.5 px, diameter within 5% of 0.68 of the side, the closed form of a square's second
    moments). A bright L (not solid), a 4 px speck (too small for a ring of ``min_ring_px``) and a plain clipped
    square (nothing darker than the board where its ring would be) give none."""
    from crossdet.detector.candidates import board_blob_candidates, fit_residual

    img = np.full((120, 160), 200, np.uint8)
    c = np.array([60.3, 58.7])
    side = 24.0
    t = np.radians(angle)
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * side / 2 @ np.array([[np.cos(t), np.sin(t)], [-np.sin(t), np.cos(t)]])
    ss = 8  # drawn supersampled, so the square's edges are area-averaged like a render's
    big = cv2.resize(img, (160 * ss, 120 * ss), interpolation=cv2.INTER_NEAREST)
    cv2.fillConvexPoly(big, np.round(((corners + c + 0.5) * ss)).astype(np.int32), 255)
    cv2.circle(big, tuple(int(v) for v in (c + 0.5) * ss), int(0.3 * side * ss), 235, int(0.07 * side * ss))
    # an L of clipped white (its hull is half empty) and a speck, away from the board
    cv2.rectangle(big, (115 * ss, 10 * ss), (150 * ss, 16 * ss), 255, -1)
    cv2.rectangle(big, (115 * ss, 10 * ss), (121 * ss, 45 * ss), 255, -1)
    cv2.rectangle(big, (130 * ss, 90 * ss), (134 * ss, 94 * ss), 255, -1)
    cv2.rectangle(big, (18 * ss, 84 * ss), (42 * ss, 108 * ss), 255, -1)  # a plain clipped square: no pattern inside
    img = cv2.resize(big, (160, 120), interpolation=cv2.INTER_AREA)
    p = DetectorParams()
    cands = board_blob_candidates(img, (0, 0, 160, 120), p)
    assert len(cands) == 1
    (x, y), (w, h), _ = cands[0].ellipse
    assert np.hypot(x - c[0], y - c[1]) < 0.5
    assert abs(w / (0.68 * side) - 1) < 0.05 and abs(h / (0.68 * side) - 1) < 0.05
    assert cands[0].contour.shape == (32, 2) and fit_residual(cands[0].contour, cands[0].ellipse) < 1e-9  # on it
    # the offset of a region's box carries into frame pixels; an empty box has no blob
    sub = board_blob_candidates(img, (20, 10, 110, 110), p)
    assert len(sub) == 1 and np.allclose(sub[0].ellipse[0], cands[0].ellipse[0], atol=0.3)
    assert board_blob_candidates(img, (50, 50, 50, 60), p) == []


def test_a_squashed_cut_ring_whose_cross_joins_it_is_a_candidate_from_its_outer_arc():
    """A thin ring squashed 3:1 (outer semi-axes 93 x 33 px), cut by the top border, the cross drawn into it: the
    radius split of its outline fails, and the longest run of the outline off the border (the outer arc) gives a
    cut-ring candidate within 2 px of the outer ellipse, its axes within 2% and 8%; without the runs there is none. A dark bar across
    the border makes such a candidate too, and no detection."""
    import crossdet.detector.candidates as C

    b = np.zeros((120, 240), np.uint8)
    cv2.ellipse(b, (120, 8), (90, 30), 0, 0, 360, 255, 6)
    for s in (1, -1):
        cv2.line(b, (50, 8 - s * 22), (190, 8 + s * 22), 255, 6)
    p = DetectorParams()
    got = C.ring_candidates(b, 0, p, partial=True)
    assert len(got) == 1 and got[0].partial
    (x, y), axes, _ = got[0].ellipse
    assert np.hypot(x - 120, y - 8) < 2.0
    assert abs(max(axes) / 186 - 1) < 0.02 and abs(min(axes) / 66 - 1) < 0.08  # the minor axis from half an arc
    saved = C._longest_off_border_runs
    try:
        C._longest_off_border_runs = lambda off: []
        assert C.ring_candidates(b, 0, p, partial=True) == []
    finally:
        C._longest_off_border_runs = saved
    # a dark bar across the border is such an arc too (three sides of a rectangle fit an ellipse this well): a
    # hypothesis only, which the cross verification rejects
    img = np.full((240, 376), 220, np.uint8)
    cv2.rectangle(img, (150, 0), (180, 90), 30, -1)
    assert any(c.partial for c in C.ring_candidates(np.where(img < 128, 255, 0).astype(np.uint8), 0, p, partial=True))
    assert crossdet.Detector(None).detect(img) == []


def test_short_array_order_statistics_are_numpys():
    """The detector's short-array median and percentile give ``np.median``'s and ``np.percentile``'s values exactly:
    odd and even lengths, float64 and (the median) float32, every quantile the detector uses and the ends."""
    from crossdet.detector._stats import median, percentile

    rng = np.random.default_rng(5)
    for n in range(1, 60):
        v = rng.normal(size=n) * 10 ** rng.uniform(-3, 3)
        for arr in (v, v.astype(np.float32)):
            assert median(arr) == float(np.median(arr))
        for q in (0, 20, 50, 80, 90, 100):
            assert percentile(v, q) == float(np.percentile(v, q))
        g = rng.integers(0, 256, n * 50).astype(np.uint8)  # gray levels (a patch's pixels)
        assert percentile(g, 90) == float(np.percentile(g, 90))


def _fisheye_ring(cam, off_axis_deg: float, *, radius_m: float = 0.5, dist_m: float = 3.0, tilt_deg: float = 25.0,
                  ss: int = 3):
    """A black ring (0.8-1.0 radii) on a white plane, imaged exactly through ``cam`` (each of ``ss`` x ``ss``
    sub-pixels unprojected onto the plane), and the plane's ring frame: centre and in-plane axes scaled by
    the outer radius (camera frame)."""
    a = np.radians(off_axis_deg)
    d = np.array([np.sin(a), 0.0, np.cos(a)])                  # the ring centre's direction
    P0 = dist_m * d
    t = np.radians(tilt_deg)
    n = -np.array([np.sin(a + t), 0.0, np.cos(a + t)])         # the plane's normal, tilted from the view ray
    e1 = np.cross(n, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    W, H = cam.size
    ang = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    rim = cam.project(P0 + 1.1 * radius_m * (np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2))
    x0, y0 = np.maximum(np.floor(rim.min(axis=0)).astype(int) - 2, 0)
    x1, y1 = np.minimum(np.ceil(rim.max(axis=0)).astype(int) + 3, (W, H))
    ys, xs = np.mgrid[y0 * ss:y1 * ss, x0 * ss:x1 * ss]
    px = (np.column_stack([xs.ravel(), ys.ravel()]) + 0.5) / ss - 0.5
    rays = cam.unproject(px)
    s = (P0 @ n) / (rays @ n)
    rho = np.linalg.norm(rays * s[:, None] - P0, axis=1) / radius_m
    val = np.where((rho >= 0.8) & (rho <= 1.0), 25.0, 230.0).reshape(ys.shape)
    img = np.full((H, W), 230, np.uint8)
    img[y0:y1, x0:x1] = np.rint(val.reshape(y1 - y0, ss, x1 - x0, ss).mean(axis=(1, 3))).astype(np.uint8)
    return img, P0, radius_m * e1, radius_m * e2


@pytest.mark.parametrize("camera, off_axis", [("default", 0.0), ("default", 45.0), ("default", 70.0), ("long", 0.0),
                                              ("long", 30.0), ("long", 55.0)])
def test_ring_edge_sampled_in_the_frame_lies_on_the_true_ring_edges(camera, off_axis):
    """``ring_edge`` (spokes sampled in the frame, no patch) against the exactly imaged ring (optics blur 0.7 px):
    given the plane's own unit-circle frame, its outer and inner edge points map back to 1.0 and 0.8 radii (median
    within 0.005, every point within 0.015), as close as the patch's own edges (``Patch.edge``, resampled from a
    22 px patch) or closer."""
    from tests.conftest import kb_cameras
    from crossdet.detector.rectify import Patch, ViewGeometry, ring_edge

    cam = kb_cameras()[camera]
    img, P0, a1, a2 = _fisheye_ring(cam, off_axis, ss=2)
    img = cv2.GaussianBlur(img, (0, 0), 0.7)
    view = ViewGeometry(cam, fisheye.LutUndistorter(cam)).virtual(cam.project(P0[None])[0])
    # unit circle -> virtual view: the plane's ring frame seen by the virtual pinhole (focal view.f)
    G = np.diag([view.f, view.f, 1.0]) @ view.R.T @ np.column_stack([a1, a2, P0])
    G /= G[2, 2]
    Ginv = np.linalg.inv(G)

    def radii(pts):
        q = np.column_stack([pts, np.ones(len(pts))]) @ Ginv.T
        return np.hypot(q[:, 0] / q[:, 2], q[:, 1] / q[:, 2])

    patch = Patch(img, view, G, 22)
    for kw, r_true in ((dict(rising=True), 1.0), (dict(rising=False, r_lo=0.4, r_hi=0.95), 0.8)):
        direct = ring_edge(img, view, G, 22, **kw)
        assert direct is not None and len(direct) >= 40
        err = np.abs(radii(direct) - r_true)
        assert np.median(err) < 0.005 and err.max() < 0.015
        via_patch = patch.edge(**kw)
        assert np.median(err) <= np.median(np.abs(radii(via_patch) - r_true)) + 0.002


def test_ring_edge_skips_spokes_off_the_frame():
    """A ring cut by the frame's left edge: the spokes that would leave the frame are dropped, the rest are on the ring."""
    from crossdet.detector.rectify import ViewGeometry, ring_edge

    img = np.full((240, 320), 230, np.uint8)
    cv2.circle(img, (20, 120), 45, 25, 10)  # outer radius 50, inner 40: cut by the border at x = 0
    view = ViewGeometry(None, None).virtual(np.array([20.0, 120.0]))
    pts = ring_edge(img, view, ((20.0, 120.0), (100.0, 100.0), 0.0), 22, rising=True)
    assert pts is not None
    assert 12 <= len(pts) < 40  # about the half of the 48 spokes that stay on the frame, not all
    assert pts[:, 0].min() >= -0.5
    np.testing.assert_allclose(np.hypot(pts[:, 0] - 20, pts[:, 1] - 120), 50.0, atol=0.75)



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


def test_virtual_view_of_one_pixel_through_the_table_is_the_rays_view():
    """A candidate's virtual view takes its pixel through the compiled table directly: the same rotation as from
    ``ViewGeometry.rays`` (table, or the exact inverse beyond it: the frame's corners)."""
    from crossdet.detector.rectify import ViewGeometry, _rotation_to

    cam = fisheye.default_camera()
    geo = ViewGeometry(cam, fisheye.LutUndistorter(cam))
    for px in ((376.0, 240.0), (100.5, 33.25), (700.0, 460.0), (0.0, 0.0), (751.0, 479.0)):
        c = np.array(px)
        np.testing.assert_allclose(geo.virtual(c).R, _rotation_to(geo.rays(c[None])[0]), atol=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_patch_levels_are_numpys_order_statistics(seed):
    """The histogram levels of a patch against numpy's median / 85th percentile over the same annuli."""
    from crossdet.detector.rectify import _radius
    from crossdet.detector.verify.levels import INNER, patch_levels

    class _P:  # the three fields patch_levels reads
        pass

    rng = np.random.default_rng(seed)
    for trial in range(25):
        p = _P()
        R = int(rng.integers(6, 30))
        p.n = 2 * int(np.ceil(1.3 * R)) + 1
        p.radius = _radius(p.n, R)
        p.img = np.clip(rng.normal(rng.uniform(60, 200), rng.uniform(1, 40), (p.n, p.n)), 0, 255).astype(np.uint8)
        p.img[(p.radius > 0.8) & (p.radius < 1.0)] //= 3  # a darker ring
        p.valid = np.ones((p.n, p.n), bool) if trial % 2 else rng.uniform(size=(p.n, p.n)) > 0.3
        lv = patch_levels(p)
        pix = p.img[p.valid].astype(float)
        r = p.radius[p.valid]
        ring, out, ins = pix[(r > 0.84) & (r < 0.96)], pix[(r > 1.06) & (r < 1.22)], pix[(r < INNER)]
        dark, white = np.median(ring), min(np.median(out), np.percentile(ins, 85))
        assert lv is not None
        assert (lv.dark, lv.white) == (dark, white)
        assert lv.threshold == 0.5 * (dark + white)
        assert lv.ring_fill == np.mean(ring < 0.5 * (dark + white))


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
    at full resolution, grown by ``ROOF_MARGIN_PX`` and clipped to the frame, the largest boxes first, at most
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
            if params.board_max_px < 2 * max(w, h) <= params.roof_blob_max_px:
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


def _verify_closing_reference(p, lv, params):
    """The closing variant written with OpenCV's morphology and connected components."""
    from crossdet.detector.verify.levels import INNER, _disk

    dark = (p.img < lv.white - 0.3 * lv.contrast).astype(np.uint8)
    dark = cv2.morphologyEx(dark, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3)))
    white = ((dark == 0) & _disk(p, INNER + 0.02)).astype(np.uint8)
    n, _, stats, cents = cv2.connectedComponentsWithStats(white, connectivity=4)
    disk_area = np.pi * (INNER * p.R) ** 2
    big = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] > 0.03 * disk_area]
    if len(big) != 4:
        return None
    areas = stats[big, cv2.CC_STAT_AREA].astype(float)
    if areas.max() / areas.min() > params.max_area_ratio:
        return None
    cc = cents[big] - p.c
    ang = np.sort(np.arctan2(cc[:, 1], cc[:, 0]))
    gaps = np.diff(np.append(ang, ang[0] + 2 * np.pi))
    if np.any(np.abs(np.degrees(gaps) - 90) > 35) or np.any(np.hypot(cc[:, 0], cc[:, 1]) < 0.2 * p.R):
        return None
    mids = ang + gaps / 2
    ys, xs = np.nonzero(dark.astype(bool) & _disk(p, 0.6))
    if xs.size < 4:
        return None
    evidence = float(1.0 - (areas.max() - areas.min()) / areas.max())
    return (float(mids[0]), float(mids[1])), (float(xs.mean()), float(ys.mean())), 0.5 + 0.5 * evidence


@pytest.mark.parametrize("seed", range(3))
def test_compiled_closing_matches_opencv_morphology_and_labelling(seed):
    """Drawn small patterns (ring and X, blurred, noisy, some with a bar missing or a part off the frame) and plain
    noise: the compiled closing variant gives OpenCV's verdict, bar directions and centre."""
    from crossdet.detector.rectify import _radius
    from crossdet.detector.verify.levels import patch_levels
    from crossdet.detector.verify.closing import verify_closing

    class _P:
        pass

    rng = np.random.default_rng(seed)
    params = DetectorParams()
    found = 0
    for trial in range(60):
        p = _P()
        p.R = 14
        p.n = 2 * int(np.ceil(rng.choice([1.3, 1.75]) * p.R)) + 1
        p.c = (p.n - 1) / 2.0
        p.radius = _radius(p.n, p.R)
        img = np.full((p.n, p.n), rng.uniform(150, 250))
        if trial % 6:
            img[(p.radius > 0.8) & (p.radius < 1.0)] = rng.uniform(10, 90)
            yy, xx = np.mgrid[0:p.n, 0:p.n] - p.c
            t = rng.uniform(0, np.pi / 2)
            for k, a in enumerate((t + np.pi / 4, t - np.pi / 4)):
                if k == 1 and trial % 5 == 0:
                    continue  # one bar missing
                d = np.abs(-xx * np.sin(a) + yy * np.cos(a))
                img[(d < 0.1 * p.R) & (p.radius < 0.76)] = rng.uniform(10, 90)
        img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.3, 1.5)) + rng.normal(0, rng.uniform(1, 15), img.shape)
        p.img = np.clip(img, 0, 255).astype(np.uint8)
        p.valid = np.ones((p.n, p.n), bool)
        if trial % 7 == 0:
            p.valid[:, : p.n // 5] = False  # a patch running off the frame
        lv = patch_levels(p)
        if lv is None:
            continue
        got = verify_closing(p, lv, params)
        want = _verify_closing_reference(p, lv, params)
        assert (got is None) == (want is None)
        if got is not None:
            found += 1
            assert got.angles == want[0] and got.center == want[1] and got.evidence == want[2]
    assert found >= 10


@pytest.mark.parametrize("seed", range(3))
def test_compiled_white_quadrants_match_numpy(seed):
    """The share of white pixels away from two lines, compiled, against the same count in numpy."""
    from crossdet.detector.rectify import _radius
    from crossdet.detector.verify.levels import INNER, PatchLevels
    from crossdet.detector.verify.whole import _quadrants_white

    class _P:
        pass

    rng = np.random.default_rng(seed)
    for trial in range(30):
        p = _P()
        p.R = int(rng.integers(14, 30))
        p.n = 2 * int(np.ceil(1.3 * p.R)) + 1
        p.radius = _radius(p.n, p.R)
        p.img = rng.integers(0, 256, (p.n, p.n)).astype(np.uint8)
        p.valid = np.ones((p.n, p.n), bool) if trial % 2 else rng.uniform(size=(p.n, p.n)) > 0.2
        lv = PatchLevels(20.0, 200.0, float(rng.uniform(60, 200)), 180.0, 1.0)
        bars = [(float(rng.uniform(0, p.n)), float(rng.uniform(0, np.pi))) for _ in range(2)]
        yy, xx = np.nonzero((p.radius < INNER) & p.valid)
        far = np.ones(len(xx), bool)
        for rho, th in bars:
            far &= np.abs(xx * np.cos(th) + yy * np.sin(th) - rho) > 0.2 * p.R
        want = float(np.mean(p.img[yy[far], xx[far]] > lv.threshold)) if far.sum() >= 8 else 0.0
        assert _quadrants_white(p, lv, bars) == want
