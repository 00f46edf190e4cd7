"""The model-fit cross test for rings a few pixels across (``verify_model``), against an independent rasterizer
and a numpy least-squares reference."""

import cv2
import numpy as np
import pytest
from scipy.special import ndtr

from crossdet.detector.params import DetectorParams
from crossdet.detector.verify._pattern_fit import MBZIRC_SHAPE, PHI_TABLE, pattern_fit, pattern_search
from crossdet.detector.rectify import Patch, ViewGeometry
from crossdet.detector.verify.model import verify_model
from tests.helpers import dataset_frame

WHITE, BLACK = 200.0, 30.0


def _tiny_pattern(*, major=10.0, ratio=0.65, squeeze_deg=20.0, cross_deg=0.0, ring=True, bars=2, line=False,
                  blob=False, noise=3.0, texture=0.0, seed=0, size=40, ring_ink=1.0, bar_ink=1.0, bar_width=0.2):
    """A pattern ``major`` px across, squeezed to ``ratio`` along ``squeeze_deg`` (a tilted board), its bars at
    ``cross_deg`` (before the squeeze). Rasterized by point sampling (16 x 16 per pixel) of the board, ring and bars
    in board coordinates (ring radius 1), blurred (sigma 0.4 px), with Gaussian noise. ``ring_ink``, ``bar_ink``:
    the strokes' darkness (1: black); ``bar_width`` in ring radii. Returns the image, the ring's outer ellipse (cv2
    form), its centre and the board -> image affine."""
    rng = np.random.default_rng(seed)
    R = major / 2
    a = np.radians(squeeze_deg)
    Rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    A = R * Rot @ np.diag([1.0, ratio]) @ Rot.T  # board (ring radii) -> image px
    c = np.array([size / 2 - 0.5, size / 2 - 0.5]) + rng.uniform(-0.5, 0.5, 2)
    S = 16
    g = (np.arange(size * S) + 0.5) / S - 0.5
    X, Y = np.meshgrid(g, g)
    B = np.linalg.solve(A, np.stack([X.ravel() - c[0], Y.ravel() - c[1]]))
    bx, by = B
    r = np.hypot(bx, by)
    ink = np.zeros(bx.shape)
    if ring:
        ink = np.maximum(ink, ring_ink * ((r >= 0.8) & (r <= 1.0)))
    t = np.radians(cross_deg)
    for k in range(bars):
        d = np.array([np.cos(t + k * np.pi / 2), np.sin(t + k * np.pi / 2)])
        along, across = d[0] * bx + d[1] * by, -d[1] * bx + d[0] * by
        ink = np.maximum(ink, bar_ink * ((np.abs(across) <= bar_width / 2) & (np.abs(along) <= (3.0 if line else 0.76))))
    if blob:
        ink = np.maximum(ink, 1.0 * (r <= 0.3))
    val = (WHITE - (WHITE - BLACK) * ink).reshape(size * S, size * S)
    img = cv2.resize(val.astype(np.float32), (size, size), interpolation=cv2.INTER_AREA)
    img = cv2.GaussianBlur(img, (0, 0), 0.4)
    if texture:
        tex = cv2.GaussianBlur(rng.normal(0, 1, (size, size)).astype(np.float32), (0, 0), 1.2)
        img += texture * tex / tex.std()
    img += rng.normal(0, noise, img.shape)
    ang = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    ell = cv2.fitEllipse((c + (A @ np.stack([np.cos(ang), np.sin(ang)])).T).astype(np.float32))
    return np.clip(np.rint(img), 0, 255).astype(np.uint8), ell, c, A


def _model(img, ell, *, cut=False):
    view = ViewGeometry(None, None).virtual(ell[0])
    patch = Patch(img, view, ell, 14, extent=1.75)
    return verify_model(img, patch, DetectorParams(), major_px=max(ell[1]), cut=cut), patch


CASES = [(major, ratio, sq, cr) for major in (8.0, 9.5, 11.0) for ratio, sq, cr in
         ((1.0, 0.0, 17.0), (0.65, 20.0, 20.0), (0.6, 70.0, 25.0), (0.65, 30.0, 75.0))]


@pytest.mark.parametrize("major,ratio,squeeze,cross", CASES)
def test_model_finds_tiny_crosses_with_their_centre_and_bars(major, ratio, squeeze, cross):
    """8-11 px rings, round or squeezed to 0.6 with a bar along the squeezed axis (its width under half a
    pixel), in noise of 3: found, the crossing within 0.3 px, the bars within 6 degrees (mapped into the image)."""
    for seed in range(3):
        img, ell, c, A = _tiny_pattern(major=major, ratio=ratio, squeeze_deg=squeeze, cross_deg=cross, seed=seed)
        ev, patch = _model(img, ell)
        assert ev is not None, (major, ratio, seed)
        centre = patch.to_pixels(np.array([ev.center]))[0]
        assert np.hypot(*(centre - c)) < 0.3
        # a bar direction in the patch -> image direction -> board direction: the truth's (mod 90)
        for ang in ev.angles:
            p0 = np.array([ev.center])
            p1 = p0 + 2.0 * np.array([[np.cos(ang), np.sin(ang)]])
            d_img = patch.to_pixels(p1)[0] - patch.to_pixels(p0)[0]
            d_board = np.linalg.solve(A, d_img)
            got = np.degrees(np.arctan2(d_board[1], d_board[0])) % 90
            assert min(abs(got - cross % 90), 90 - abs(got - cross % 90)) < 6


@pytest.mark.parametrize("kind", ["ring only", "one bar", "line across", "cross only", "ring and blob", "blank",
                                  "texture", "grey ring", "grey cross", "faint ring", "thick cross"])
def test_model_rejects_what_is_not_the_pattern(kind):
    """Each differs from the pattern in one way: missing strokes, a line through, a blob, ring and cross of
    different inks (the pattern's are the same black), a cross in a ring too faint to count, bars twice too wide
    (more ink than the bars' width can hold: deeper than the board is white)."""
    kw = {"ring only": dict(bars=0), "one bar": dict(bars=1), "line across": dict(bars=1, line=True),
          "cross only": dict(ring=False), "ring and blob": dict(bars=0, blob=True), "blank": dict(ring=False, bars=0),
          "texture": dict(ring=False, bars=0, texture=25.0), "grey ring": dict(ring_ink=0.35),
          "grey cross": dict(bar_ink=0.3), "faint ring": dict(ring_ink=0.12), "thick cross": dict(bar_width=0.45)}[kind]
    hits = 0
    for seed in range(8):
        for ratio, sq in ((1.0, 0.0), (0.65, 30.0)):
            img, ell, *_ = _tiny_pattern(ratio=ratio, squeeze_deg=sq, cross_deg=20.0, seed=seed, **kw)
            hits += _model(img, ell)[0] is not None
    assert hits == 0


def test_model_rejects_ink_that_is_not_black_on_white():
    """A pattern whose strokes are only a shade darker than the board (a texture's shade, 25% of the board's
    level) is not the black ink; the same pattern at full contrast is found. (Noise of 1 keeps every stroke
    significant.)"""
    img, ell, *_ = _tiny_pattern(ratio=0.8, squeeze_deg=10.0, cross_deg=20.0, noise=1.0)
    assert _model(img, ell)[0] is not None
    faint = (WHITE - 0.25 * (WHITE - img.astype(np.float32)) * WHITE / (WHITE - BLACK)).astype(np.uint8)
    assert _model(faint, ell)[0] is None


def _numpy_fit(u, y, nbr, C, hyps):
    """Reference: the shares with scipy's normal CDF, every hypothesis by ``np.linalg.lstsq``; the final fit's
    residual correlation over the neighbour pairs ``nbr``."""
    def band(d, half, s):
        return ndtr((half - d) / s) - ndtr((-half - d) / s)

    def shares(th, sx, sy, k):
        def sd(x, z):  # the PSF in the pattern's frame, scaled by 1 / k
            return np.sqrt(C[0, 0] * x * x + 2 * C[0, 1] * x * z + C[1, 1] * z * z) / k

        x, z = (u[:, 0] - sx) / k, (u[:, 1] - sy) / k
        r = np.hypot(x, z)
        ring = band(r - 0.9, 0.1, sd(x / r, z / r))
        ct, st = np.cos(th), np.sin(th)
        a, n = ct * x + st * z, -st * x + ct * z
        s_n, s_a = sd(-st, ct), sd(ct, st)
        b1 = band(n, 0.1, s_n) * band(a, 0.76, s_a)
        b2 = band(a, 0.1, s_a) * band(n, 0.76, s_n)
        # the final fit: each bar's arms (0.3-0.76 out) and the crossing (both bars within 0.3) apart
        arms1 = band(n, 0.1, s_n) * (band(a, 0.76, s_a) - band(a, 0.3, s_a))
        arms2 = band(a, 0.1, s_a) * (band(n, 0.76, s_n) - band(n, 0.3, s_n))
        c1, c2 = band(n, 0.1, s_n) * band(a, 0.3, s_a), band(a, 0.1, s_a) * band(n, 0.3, s_n)
        return ring, b1, b2, (arms1, arms2, c1 + c2 - c1 * c2)

    def ols(X):
        coef, *_ = np.linalg.lstsq(X, y, rcond=None)
        res = y - X @ coef
        s2 = res @ res / (len(y) - X.shape[1])
        return coef, np.sqrt(s2 * np.diag(np.linalg.inv(X.T @ X))), np.sqrt(s2)

    ts = []
    for th, sx, sy, k in hyps:
        ring, b1, b2, _ = shares(th, sx, sy, k)
        coef, se, _ = ols(np.column_stack([np.ones_like(y), ring, b1 + b2 - b1 * b2]))
        ts.append(-coef[2] / se[2])
    k = int(np.argmax(ts))
    ring, b1, b2, (arms1, arms2, centre) = shares(*hyps[k])
    X = np.column_stack([np.ones_like(y), ring, arms1, arms2, centre])
    coef, se, sig = ols(X)
    t = -coef / se
    res = y - X @ coef
    i, j = np.nonzero(nbr >= 0)
    a, b = res[i], res[nbr[i, j]]
    rho = (a * b).sum() / (0.5 * (a * a + b * b).sum())
    return k, np.concatenate([hyps[k, :3], [coef[0]], -coef[1:4], t[1:4], [ts[k], sig, -coef[4], t[4], hyps[k, 3], rho]])


@pytest.mark.parametrize("seed", range(4))
def test_pattern_fit_matches_numpy_least_squares(seed):
    """The compiled fit (tabulated normal CDF, normal equations) against the reference, on a drawn pattern's
    pixels under a random anisotropic PSF and hypotheses of rotation, shift and scale."""
    rng = np.random.default_rng(seed)
    img, ell, c, A = _tiny_pattern(major=rng.uniform(8, 14), ratio=rng.uniform(0.6, 1.0), squeeze_deg=rng.uniform(0, 180),
                                   cross_deg=rng.uniform(0, 90), seed=seed)
    yy, xx = np.mgrid[0:img.shape[0], 0:img.shape[1]]
    u = np.linalg.solve(A, np.stack([xx.ravel() - c[0], yy.ravel() - c[1]])).T
    keep = np.hypot(u[:, 0], u[:, 1]) < 1.35
    u, y = np.ascontiguousarray(u[keep]), img.ravel()[keep].astype(np.float64)
    idx = np.full(img.shape, -1)
    idx.ravel()[keep] = np.arange(int(keep.sum()))
    right, down = np.full(img.shape, -1), np.full(img.shape, -1)
    right[:, :-1], down[:-1, :] = idx[:, 1:], idx[1:, :]
    nbr = np.column_stack([right.ravel()[keep], down.ravel()[keep]])
    L = rng.normal(0, 0.1, (2, 2)) + np.diag([0.12, 0.08])
    C = L @ L.T
    hyps = np.column_stack([rng.uniform(0, np.pi / 2, 12), rng.uniform(-0.1, 0.1, (12, 2)), rng.uniform(0.9, 1.1, 12)])
    hyps = hyps[np.argsort(hyps[:, 1])]
    out = np.empty(16)
    k = pattern_fit(u, y, nbr, C[0, 0], C[0, 1], C[1, 1], hyps, PHI_TABLE, MBZIRC_SHAPE, out)
    k_ref, ref = _numpy_fit(u, y, nbr, C, hyps)
    assert k == k_ref
    np.testing.assert_allclose(out, ref, rtol=1e-4, atol=1e-4)
    # the search alone (``verify_model``'s first three passes) picks the same hypothesis, with its t value
    found = np.full(16, np.nan)
    assert pattern_search(u, y, C[0, 0], C[0, 1], C[1, 1], hyps, PHI_TABLE, MBZIRC_SHAPE, found) == k_ref
    np.testing.assert_allclose(found[[0, 1, 2, 10, 14]], ref[[0, 1, 2, 10, 14]], rtol=1e-4, atol=1e-4)
    assert np.isnan(np.delete(found, [0, 1, 2, 10, 14])).all()  # the rest is the final fit's, not written


@pytest.mark.render
@pytest.mark.parametrize("spec,seed,index", [("default", 0, 133), ("partial", 1, 151)])
def test_model_test_does_not_take_ground_texture_for_a_pattern(spec, seed, index):
    """Two rendered frames whose ground texture (a noisy car roof, rough asphalt) once passed the model test as a
    tiny pattern: its residuals are correlated between neighbouring pixels, unlike sensor noise, and their t values
    are discounted for it. Nothing is detected away from the rendered pattern (frame 133 has none; frame 151's
    is found)."""
    import crossdet
    import fisheye

    image, label = dataset_frame(spec, seed, index)
    found = crossdet.Detector(fisheye.default_camera()).detect(image)
    centre = label.get("center_px") if label.get("has_pattern") else None
    away = [d for d in found if centre is None or np.hypot(d.center[0] - centre[0], d.center[1] - centre[1]) > 3]
    assert away == []
    if centre is not None:
        assert len(found) == 1


@pytest.mark.render
def test_a_ring_found_by_the_model_fit_alone_must_score_model_min_score(monkeypatch):
    """A rendered 11 px ring that only the gray-level model test finds (the default spec, seed 0, frame 26; score
    0.53). With that test's evidence lowered so that the ring scores 0.40, it is dropped at ``model_min_score``
    (0.45) and kept at the general ``min_score`` (0.35): the stricter floor applies to rings the model fit alone
    found. (It was set against noise on a car body beside a blank board that scored 0.41 in the renders before the
    world had a horizon; the 66 patterns the fit alone found then scored 0.49 and up.)"""
    from dataclasses import replace

    import crossdet
    import crossdet.detector.chain as chain
    import fisheye

    image, label = dataset_frame("default", 0, 26)
    cam = fisheye.default_camera()
    # the isotropic blurs only: with the motion blurs (``model_motion_px``) the faint test's small cross passes the
    # model's check too, and the ring is no longer one the model fit alone finds
    iso = crossdet.DetectorParams(model_motion_px=())
    (found,) = crossdet.Detector(cam, iso).detect(image)
    assert np.hypot(*np.subtract(found.center, label["center_px"])) < 1.0 and 0.45 < found.score < 0.6
    real, seen = chain.verify_model, []

    def weaker(*a, **k):
        ev = real(*a, **k)
        if ev is None:
            return None
        seen.append(ev)
        return replace(ev, evidence=ev.evidence - 2 * (found.score - 0.40))

    monkeypatch.setattr(chain, "verify_model", weaker)
    assert crossdet.Detector(cam, iso).detect(image) == [] and seen
    (kept,) = crossdet.Detector(cam, replace(iso, model_min_score=0.35)).detect(image)
    assert kept.score == pytest.approx(0.40, abs=0.01) and kept.center == found.center


@pytest.mark.parametrize("a,b,ang", [(2.5, 2.5, 0.0), (2.6, 1.5, 30.0), (3.5, 2.0, 120.0), (5.5, 3.5, 75.0)])
def test_board_hole_candidates_give_the_hole_as_the_ring(a, b, ang):
    """A board blob in a half-resolution bright binary with an elliptical hole (semi-axes ``a``, ``b`` half-res px):
    with ``grow=0`` the candidate is the hole's ellipse in full-resolution pixels (centre within 0.6 px, axes within 25%, the
    major axis' direction within 12 degrees when the hole is oblique)."""
    import cv2
    from crossdet.detector.candidates import board_hole_candidates

    S = 16
    big = np.zeros((60 * S, 80 * S), np.uint8)
    c = np.array([37.3, 28.6])  # half-resolution px
    cv2.rectangle(big, (int((c[0] - 2 * a) * S), int((c[1] - 2 * a) * S)), (int((c[0] + 2 * a) * S), int((c[1] + 2 * a) * S)), 255, -1)
    cv2.ellipse(big, ((float(c[0] * S + S / 2 - 0.5), float(c[1] * S + S / 2 - 0.5)), (2 * a * S, 2 * b * S), ang), 0, -1)
    half = (cv2.resize(big, (80, 60), interpolation=cv2.INTER_AREA) > 127).astype(np.uint8) * 255
    got = board_hole_candidates(half, (0, 0, 160, 120), grow=0.0)
    if 4 * a > 24:  # a ring over 24 px is not a hole this fallback takes
        assert got == []
        return
    assert len(got) == 1
    (cx, cy), (w, h), t = got[0].ellipse
    assert np.hypot(cx - (2 * c[0] + 0.5), cy - (2 * c[1] + 0.5)) < 0.6
    assert abs(max(w, h) / (4 * a) - 1) < 0.25 and abs(min(w, h) / (4 * b) - 1) < 0.25
    if a > 1.3 * b:
        major = t if w >= h else t + 90
        d = (major - ang) % 180
        assert min(d, 180 - d) < 12


def test_board_hole_candidates_need_a_hole():
    import cv2
    from crossdet.detector.candidates import board_hole_candidates

    half = np.zeros((60, 80), np.uint8)
    cv2.rectangle(half, (30, 20), (40, 30), 255, -1)  # a board blob without a hole
    assert board_hole_candidates(half, (0, 0, 160, 120)) == []


@pytest.mark.render
@pytest.mark.parametrize("spec,seed,index", [("default", 2, 215), ("default", 0, 71), ("default", 2, 174)])
def test_small_grey_boards_on_dark_cars_are_found_from_their_holes(spec, seed, index):
    """Rendered frames with a 9-10 px ring on a grey board on a dark car roof (a dark frame over sand or concrete):
    no board region and no ring outline, but a board blob in the narrow-block board binary. Found at the labelled
    centre by the board-hull last resort; not without it. The holes fallback (``board_holes``, made for these
    frames and off by default since: the hulls find all it found) finds one of them alone."""
    import crossdet
    import fisheye

    image, label = dataset_frame(spec, seed, index)
    assert label["has_pattern"] and 8 <= label["ring_diameter_px"] < 12
    centre = label["center_px"]
    tol = max(3.0, 0.15 * label["ring_diameter_px"])

    def hits(params):
        found = crossdet.Detector(fisheye.default_camera(), params).detect(image)
        return [d for d in found if np.hypot(d.center[0] - centre[0], d.center[1] - centre[1]) <= tol], found

    with_holes, found = hits(crossdet.DetectorParams())
    assert len(with_holes) == 1 and len(found) == 1 and found[0].stage == "board_hulls"
    assert hits(crossdet.DetectorParams().without("board_hulls"))[0] == []
    holes_alone = hits(crossdet.DetectorParams().including("board_holes").without("board_hulls"))[0]
    assert [d.stage for d in holes_alone] == (["board_holes"] if (seed, index) == (2, 174) else [])


def _cut_pattern(*, top: int = 3, **kw):
    """A ring 20 px across squeezed to 0.4 (a board far off-axis), its top cut off by the frame: the image's rows
    from ``top`` px above its centre down (ellipse and centre moved with them)."""
    img, ell, c, A = _tiny_pattern(major=20.0, ratio=0.4, squeeze_deg=90.0, cross_deg=20.0, size=48, **kw)
    y0 = int(round(c[1])) - top
    (ex, ey), axes, ang = ell
    return img[y0:], ((ex, ey - y0), axes, ang), c - np.array([0.0, y0])


@pytest.mark.parametrize("top", [2, 4, 6])
def test_model_finds_a_small_ring_cut_by_the_border_from_the_pixels_in_the_frame(top):
    """A 20 x 8 px ring whose centre is 2-6 px inside the frame's top edge (over a third of it cut off): with
    ``cut`` the pixels inside the frame give the crossing within 0.5 px; without it the patch, running off the
    frame, is refused."""
    for seed in range(3):
        img, ell, c = _cut_pattern(top=top, seed=seed)
        ev, patch = _model(img, ell, cut=True)
        assert not patch.valid.all()
        assert ev is not None, (top, seed)
        assert np.hypot(*(patch.to_pixels(np.array([ev.center]))[0] - c)) < 0.5
        assert _model(img, ell)[0] is None


@pytest.mark.parametrize("kind", ["ring only", "one bar", "line across", "cross only", "blank", "grey cross"])
def test_model_on_a_cut_ring_rejects_what_is_not_the_pattern(kind):
    kw = {"ring only": dict(bars=0), "one bar": dict(bars=1), "line across": dict(bars=1, line=True),
          "cross only": dict(ring=False), "blank": dict(ring=False, bars=0), "grey cross": dict(bar_ink=0.3)}[kind]
    hits = 0
    for seed in range(6):
        for top in (3, 5):
            img, ell, _ = _cut_pattern(top=top, seed=seed, **kw)
            hits += _model(img, ell, cut=True)[0] is not None
    assert hits == 0


@pytest.mark.render
def test_a_squeezed_ring_cut_by_the_top_edge_is_found_by_the_model_fit():
    """Oblique spec, held-out seed, frame 79: a ring 31 x 13 px at 75 degrees off-axis, its centre 5 px below the
    frame's top edge (82 % in view); found at the label by default, and not without the ``model`` rescue."""
    import crossdet
    import fisheye

    img, label = dataset_frame("oblique", 1030, 79)
    assert label["in_view"] == "partial"
    cam = fisheye.default_camera()
    found = crossdet.Detector(cam).detect(img)
    assert len(found) == 1 and np.hypot(*np.subtract(found[0].center, label["center_px"])) < 1.0
    assert crossdet.Detector(cam, DetectorParams().without("model")).detect(img) == []


def _smeared(img: np.ndarray, length: float, deg: float) -> np.ndarray:
    """``img`` smeared along a line ``length`` px long at ``deg`` degrees, drawn as the renderer draws its motion
    blur (``render.effects``: a line of samples, each rounded to the nearest kernel pixel)."""
    n = int(np.ceil(length)) | 1
    k = np.zeros((n, n), np.float32)
    c, a = (n - 1) / 2, np.radians(deg)
    for t in np.linspace(-length / 2, length / 2, 4 * n):
        k[int(round(c + t * np.sin(a))), int(round(c + t * np.cos(a)))] += 1
    return cv2.filter2D(img.astype(np.float32), -1, k / k.sum(), borderType=cv2.BORDER_REFLECT)


def _motion_case(seed: int, length: float, deg: float, **kw):
    """A 10 px pattern squeezed to 0.65 along 20 degrees (a tilted board) smeared by a motion of ``length`` px at
    ``deg``, then noise of 3; its outer ellipse (cv2 form) as drawn."""
    img, ell, *_ = _tiny_pattern(major=10.0, seed=seed, noise=0.0, size=48, **kw)
    img = _smeared(img, length, deg) + np.random.default_rng(seed + 100).normal(0, 3.0, img.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8), ell


def _model_with(img, ell, params):
    view = ViewGeometry(None, None).virtual(ell[0])
    return verify_model(img, Patch(img, view, ell, 14, extent=1.75), params, major_px=max(ell[1]))


def test_model_finds_a_small_ring_smeared_by_motion():
    """A 10 px ring on a tilted board smeared 3 and 4 px by a motion between the directions fitted (20, 65, 110, 155
    degrees; four seeds each): every one is found with the motion blurs (``model_motion_px``), 6 of the 32 are
    lost without them. A motion of 2 px: all 16 either way."""
    on, off = DetectorParams(), DetectorParams(model_motion_px=())
    found = {True: 0, False: 0}
    for length in (3.0, 4.0):
        for deg in (20.0, 65.0, 110.0, 155.0):
            for seed in range(4):
                img, ell = _motion_case(seed, length, deg)
                found[True] += _model_with(img, ell, on) is not None
                found[False] += _model_with(img, ell, off) is not None
    assert found[True] == 32 and found[False] == 26, found
    for deg in (20.0, 65.0, 110.0, 155.0):
        for seed in range(4):
            img, ell = _motion_case(seed, 2.0, deg)
            assert _model_with(img, ell, on) is not None and _model_with(img, ell, off) is not None


@pytest.mark.parametrize("kind", ["ring only", "one bar", "line across", "cross only", "ring and blob", "blank",
                                  "texture", "grey ring", "grey cross"])
def test_model_rejects_what_is_not_the_pattern_when_smeared_by_motion(kind):
    """The look-alikes of ``test_model_rejects_what_is_not_the_pattern``, smeared 3 px in four directions: the
    motion blurs fitted make none of them a pattern."""
    kw = {"ring only": dict(bars=0), "one bar": dict(bars=1), "line across": dict(bars=1, line=True),
          "cross only": dict(ring=False), "ring and blob": dict(bars=0, blob=True), "blank": dict(ring=False, bars=0),
          "texture": dict(ring=False, bars=0, texture=25.0), "grey ring": dict(ring_ink=0.35),
          "grey cross": dict(bar_ink=0.3)}[kind]
    hits = 0
    for deg in (0.0, 45.0, 100.0, 150.0):
        for seed in range(4):
            img, ell = _motion_case(seed, 3.0, deg, **kw)
            hits += _model_with(img, ell, DetectorParams()) is not None
    assert hits == 0


@pytest.mark.render
@pytest.mark.camera_faces
def test_a_small_ring_blurred_by_the_drones_motion_is_found_by_the_motion_fit():
    """The default spec's tuning seed, frame 26, as datasets render it now: an 11 px ring 57 degrees off-axis with
    1.7 px of motion blur. The model test finds it with a motion blur fitted, at the label; without
    (``model_motion_px=()``), the frame is missed."""
    import crossdet
    from tests.helpers import dataset_camera

    img, lab = dataset_frame("default", 0, 26)
    assert lab["blur_px"] > 1.5 and lab["ring_diameter_px"] < 12
    cam = dataset_camera("default")
    found = crossdet.Detector(cam).detect(img)
    assert len(found) == 1 and np.hypot(*(np.array(found[0].center) - lab["center_px"])) < 1.5
    assert crossdet.Detector(cam, DetectorParams(model_motion_px=())).detect(img) == []
