"""Stage 3: cross verification inside a ring's canonical patch, and the sub-pixel centre (stage 4).

Each variant returns a :class:`CrossEvidence` (bar directions, a first centre,
an evidence score in 0..1) or None when there is no cross.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from ._closing import closing_areas
from ._hough import hough_lines, line_support, parallel_pairs
from ._pattern_fit import PHI_TABLE, pattern_fit, pattern_search
from ._kernels import annulus_levels, bar_crossing, best_fourth_harmonic, white_away_from_lines
from ._stats import median
from .guo_hall import guo_hall
from .params import DetectorParams
from .rectify import Patch, _radius

__all__ = ["CrossEvidence", "PatchLevels", "continued_arms", "dark_quadrants", "faint_floor", "patch_levels", "verify_closing", "verify_faint", "verify_model", "verify_thinning",
           "verify_lines", "refine_center", "PATCH_RADIUS"]

#: canonical ring radius (px) per variant
PATCH_RADIUS = {"closing": 14, "thinning": 24, "lines": 22}

INNER = 0.74  # cross tips at 0.76, ring inner edge at 0.80 (in ring radii)
#: share of the inner disk away from both bars that must be white (about 0.9 on a real pattern; a dark blob
#: inside an outline, e.g. a car's roof around a blank board, skeletonises to crossing lines too, at 0.2-0.45)
MIN_WHITE_QUADRANTS = 0.6


@dataclass(frozen=True)
class PatchLevels:
    dark: float
    white: float
    threshold: float
    contrast: float
    ring_fill: float  #: fraction of the ring annulus darker than the threshold


@dataclass(frozen=True)
class CrossEvidence:
    angles: tuple[float, float]  #: bar directions (rad) in patch coordinates
    center: tuple[float, float]  #: first centre estimate, patch pixels (x, y)
    evidence: float
    bars: int = 2                #: bars seen clearly (1: the other faded on a clipped board, ``verify_faint``)
    fitted: bool = False         #: ``center`` is already the fitted crossing (``verify_model``)


def patch_levels(p: Patch) -> PatchLevels | None:
    """Black ring vs white board levels in the patch; None if there is no ring-on-white."""
    n_ring, n_out, n_in, dark, white_out, white_in, below = annulus_levels(p.img, p.radius, p.valid, INNER)
    if n_ring < 8 or n_out < 8 or n_in < 8:
        return None
    white = float(min(white_out, white_in))
    return PatchLevels(float(dark), white, 0.5 * (dark + white), white - float(dark), below / n_ring)


@lru_cache(maxsize=64)
def _unit_disk(n: int, R: int, rmax: float) -> np.ndarray:
    out = _radius(n, R) < rmax
    out.setflags(write=False)
    return out


def _disk(p: Patch, rmax: float) -> np.ndarray:
    """Valid patch pixels within ``rmax`` ring radii of the centre."""
    d = _unit_disk(p.n, p.R, float(rmax))
    return d if p.valid.all() else d & p.valid


def verify_closing(p: Patch, lv: PatchLevels, params: DetectorParams) -> CrossEvidence | None:
    """Four closed white areas of similar size between the bars (paper, circle axis < 30 px).

    Anything clearly below the white board is ink (small rings are blurred to grey); the ink mask is closed
    with a 3x3 cross, and the white areas inside the ring (4-connected) are counted (``_closing.closing_areas``,
    compiled, OpenCV's morphology and labelling).
    """
    disk_area = np.pi * (INNER * p.R) ** 2
    areas, cxs, cys = np.empty(8), np.empty(8), np.empty(8)
    n_big, sx, sy, n_dark = closing_areas(p.img, p.radius, p.valid, lv.white - 0.3 * lv.contrast, INNER + 0.02, 0.6,
                                          0.03 * disk_area, areas, cxs, cys)
    if n_big != 4:
        return None
    areas = areas[:4]
    if areas.max() / areas.min() > params.max_area_ratio:
        return None
    cc = np.column_stack([cxs[:4], cys[:4]]) - p.c
    ang = np.sort(np.arctan2(cc[:, 1], cc[:, 0]))
    gaps = np.diff(np.append(ang, ang[0] + 2 * np.pi))
    if np.any(np.abs(np.degrees(gaps) - 90) > 35):
        return None
    # white areas must not reach the centre: the bars cross there
    if np.any(np.hypot(cc[:, 0], cc[:, 1]) < 0.2 * p.R):
        return None
    mids = ang + gaps / 2  # bar directions lie between the areas
    a1, a2 = float(mids[0]), float(mids[1])
    if n_dark < 4:
        return None
    center = (sx / n_dark, sy / n_dark)  # the ink within 0.6 ring radii
    evidence = float(1.0 - (areas.max() - areas.min()) / areas.max())
    return CrossEvidence((a1, a2), center, 0.5 + 0.5 * evidence)


@lru_cache(maxsize=8)
def _grid(n: int):
    yy, xx = np.mgrid[0:n, 0:n]
    return xx.ravel().astype(np.float32), yy.ravel().astype(np.float32)


@lru_cache(maxsize=8)
def _grid_angle(n: int) -> np.ndarray:
    """Each pixel's direction (rad) from the centre of an ``n`` x ``n`` patch, raveled (as ``_grid``)."""
    xs, ys = _grid(n)
    c = (n - 1) / 2.0
    out = np.arctan2(ys - c, xs - c)
    out.setflags(write=False)
    return out


def _ang_dist(a: np.ndarray, b: float) -> np.ndarray:
    return np.abs((a - b + np.pi) % (2 * np.pi) - np.pi)


#: centre shifts tried by the faint test (ring radii: none, and 0.1 in eight directions): a small ring's ellipse is
#: often a pixel off
FAINT_SHIFTS = np.array([(0.0, 0.0)] + [(0.1 * np.cos(t), 0.1 * np.sin(t)) for t in np.linspace(0, 2 * np.pi, 8, endpoint=False)])


#: ``verify_faint``: beyond the ring (1.06-1.22 radii), along the bars, the board may be darker than its white by at
#: most this share of the ring's depth (a pattern's bars stop inside the ring: up to 0.53 in the 256 faint-test passes
#: on rendered patterns of the default, far, partial and low-altitude sets)
_FAINT_MAX_BEYOND = 0.6
#: ... and the ring, away from the bars (over 20 degrees from each), at least this share of its whole depth (a lone
#: cross darkens the ring's annulus only where its arms cross it: 0.21; the 197 faint-test passes on the patterns of
#: the default seeds 0-7, far, far tuning and partial seeds 0-2 sets: 0.35 and up, 0.55 and up with both bars)
_FAINT_MIN_RING_AWAY = 0.25
_AWAY = np.radians(20.0)  #: ... away: more than this from each bar's direction
#: ``verify_faint``: the board's white (the median just beyond the ring) at least this bright: the 203 faint-test
#: passes on rendered patterns (default seeds 0-7, far, far tuning, partial seeds 0-2, low altitude) are at 106 and
#: up, while sensor noise in dark frames (asphalt at low exposure, the ground 42-52 gray levels) passed at 42 and 51
_FAINT_MIN_WHITE = 80.0


def verify_faint(p: Patch, lv: PatchLevels, params: DetectorParams, *, scale: float = 1.0) -> CrossEvidence | None:
    """Four-armed cross test for small, faint rings (blurred, noisy or next to a saturated board).

    Where the closing's binary areas break up, the angular profile of the inner
    disk (0.25-0.68 ring radii) still shows the X: its fourth harmonic gives the
    bar directions, and each of the four arms must be darker than the quadrants
    between them by ``faint_z`` standard errors (the board's own noise over the
    image pixels averaged; one arm may fade if the other three are clear), with
    a darkness comparable to the ring's (both are the same black ink, 0.1 m
    wide), a dark crossing point and white quadrants. On a clipped (saturated)
    board a bar may fade: one clear bar, two opposite arms, is enough there if it
    stops inside the ring and the other bar is still measurably there
    (``_faded_bar``; the centre is then the ring's); a ring with one bar is never
    the pattern. Beyond
    the ring, along the bars, the board must be white (``_FAINT_MAX_BEYOND``):
    the pattern's bars stop inside the ring; and the ring must be dark away from
    the bars too (``_FAINT_MIN_RING_AWAY``), not only where they cross it. A
    ring alone, a cross alone (also one larger than the ring hypothesised
    around it, or one whose arms reach the ring's annulus) or a ring with a line
    across the board fails one of these. The centre is searched within 0.1 ring
    radii (the strongest fourth harmonic).
    The arms must be ``params.faint_min_contrast`` deep, or ``params.clipped_min_contrast`` on a clipped board
    (white at ``CLIPPED_WHITE`` or above), whose noise the clipping halves (nothing is brighter than its white).
    ``scale`` is patch pixels per image pixel (for the standard errors).
    """
    if not p.valid.all():
        return None
    xs, ys = _grid(p.n)
    img = p.img.ravel().astype(np.float32)
    r0 = p.radius.ravel()
    out = img[(r0 > 1.06) & (r0 < 1.22)]
    ring_sel = (r0 > 0.84) & (r0 < 0.96)
    white = median(out)
    if white < _FAINT_MIN_WHITE:
        return None
    sigma = max(1.4826 * median(np.abs(out - np.float32(white))), 1.0)
    px_area = scale * scale  # patch pixels per image pixel

    def se(count: int) -> float:
        return sigma / np.sqrt(max(count / px_area, 1.0))

    ring_v = img[ring_sel]
    ring_depth = white - float(ring_v.mean())
    if ring_depth < max(params.faint_z * se(int(ring_sel.sum())), sigma):
        return None
    # the centre shift with the strongest fourth harmonic (compiled), then its annulus
    k, _ = best_fourth_harmonic(p.img, float(p.c), float(p.R), FAINT_SHIFTS, 0.25, 0.68)
    cx, cy = p.c + FAINT_SHIFTS[k, 0] * p.R, p.c + FAINT_SHIFTS[k, 1] * p.R
    r = np.hypot(xs - cx, ys - cy) / p.R
    sel = (r > 0.25) & (r < 0.68)
    ai = np.arctan2(ys[sel] - cy, xs[sel] - cx)
    vi = img[sel]
    dv = vi - vi.mean()  # the pixel grid's own fourth harmonic would pull the bars to 45 deg
    psi = float(np.angle(complex(np.sum(dv * np.cos(4 * ai)), np.sum(dv * np.sin(4 * ai)))))
    arms = psi / 4 + np.pi / 4 + np.arange(4) * np.pi / 2  # profile minima
    quad = arms + np.pi / 4
    arm_m = [_ang_dist(ai, b) < np.radians(12) for b in arms]
    quad_m = [_ang_dist(ai, b) < np.radians(20) for b in quad]
    if min(int(m.sum()) for m in arm_m + quad_m) < 4:
        return None
    arm_v = np.array([vi[m].mean() for m in arm_m])
    quad_v = np.array([vi[m].mean() for m in quad_m])
    depth = quad_v.mean() - arm_v
    n_arm = int(min(m.sum() for m in arm_m))
    # four arms; one may fade (a saturated board bleeds over a 1 px bar) if the other three are clear
    weak = int(np.argmin(depth))
    strong = np.delete(depth, weak)
    mean_depth = float(depth.mean())
    one_bar = False
    if depth[weak] < max(0.3 * mean_depth, se(n_arm)):
        mean_depth = float(strong.mean())
        if strong.min() < max(0.5 * mean_depth, 2 * se(n_arm)):
            # on a clipped board a bar may fade (blurred across its width) but not vanish: the other bar, two
            # opposite arms, must stop inside the ring, and the faded one still be there (a ring with one bar is
            # never the pattern)
            if not _faded_bar(depth, white, se(n_arm), params.faint_z * se(2 * n_arm), img, r0, p, arms):
                return None
            one_bar = True
            mean_depth = float(np.sort(depth)[-2:].mean())
    if mean_depth < params.faint_z * se(4 * n_arm):
        return None
    q_all = np.concatenate([vi[m] for m in quad_m])
    q_sigma = 1.4826 * median(np.abs(q_all - np.float32(median(q_all))))
    if mean_depth < max(faint_floor(params, white), 1.5 * q_sigma, sigma):
        return None  # arms no deeper than the quadrants' own scatter: noise, not a cross
    if not 0.3 <= mean_depth / ring_depth <= 3.0:
        return None
    if quad_v.min() < white - 0.6 * max(ring_depth, mean_depth):
        return None  # the quadrants are board-white, not a dark blob
    # the bars stop inside the ring: beyond it, along them, the board is white (a lone cross's arms, longer than
    # the ring hypothesised around them, go on)
    dark, count = _beyond_ring(white, img, r0, p, arms, 1.06, 1.22)
    if count >= 8 and dark > _FAINT_MAX_BEYOND * ring_depth:
        return None
    centre = img[r < 0.18]
    if centre.size < 4 or quad_v.mean() - float(centre.mean()) < 0.6 * mean_depth:
        return None
    # the ring is dark all around, not only where the bars cross it (the arms are 90 degrees apart: over 20
    # degrees from each is 20-70 degrees past one, modulo 90)
    off = np.mod(_grid_angle(p.n)[ring_sel] - arms[0], np.pi / 2)
    away = (off > _AWAY) & (off < np.pi / 2 - _AWAY)
    if white - float(ring_v[away].mean()) < _FAINT_MIN_RING_AWAY * ring_depth:
        return None
    evidence = min(1.0, mean_depth / (2 * params.faint_z * se(4 * n_arm)))
    if one_bar:
        return CrossEvidence((float(arms[0]), float(arms[1])), (float(cx), float(cy)), 0.5 + 0.15 * evidence, bars=1)
    return CrossEvidence((float(arms[0]), float(arms[1])), (float(cx), float(cy)), 0.5 + 0.3 * evidence)


#: the image's blur (Gaussian sigma, px) that ``verify_model`` searches with, besides each pixel's own area; the
#: best hypothesis is fitted again with each of ``MODEL_PSF_FIT_PX`` and the one that fits best is judged
MODEL_PSF_PX = 0.5
MODEL_PSF_FIT_PX = (0.2, 0.35, 0.5, 0.7, 0.9)
#: ... the pixels it fits: within this many ring radii of the ring's centre. The board is 1.5 ring diameters
#: across, and a board may have a dark frame along its edge (PATTERN.md), from 1.33 ring radii out on the
#: real boards; blurred, it reaches in about a pixel (0.2 ring radii at 10 px). The model has no frame: a
#: window that takes it in (1.35, before session 13) fits the frame's darkening as residuals, three times the
#: sensor noise on grey boards, and loses their rings
MODEL_EXTENT = 1.15
#: ... its first search: the cross's rotation in 3 degree steps; then +-1.5 degrees with the centre shifted
#: by up to 0.08 ring radii in eight directions; then the scale (``_MODEL_SCALES``, of the outline's ellipse)
_MODEL_THETAS = np.radians(np.arange(0.0, 90.0, 3.0))
_MODEL_SHIFTS = np.array([(0.0, 0.0)] + [(0.08 * np.cos(t), 0.08 * np.sin(t)) for t in np.linspace(0, 2 * np.pi, 8, endpoint=False)])
_MODEL_HYPS = np.column_stack([_MODEL_THETAS, np.zeros((len(_MODEL_THETAS), 2)), np.ones(len(_MODEL_THETAS))])
_MODEL_SCALES = np.array([0.92, 0.96, 1.0, 1.04, 1.08])
_MODEL_STEPS = np.radians([-1.5, 0.0, 1.5])
_MODEL_Z_RING = 5.0    #: the ring's own t value
_MODEL_Z_BAR = 3.0     #: ... each bar's arms' (0.3-0.76 ring radii out; the crossing is fitted apart)
_MODEL_INK = (0.5, 2.0)  #: each bar's arms' depth over the ring's (the same black ink)
_MODEL_MIN_INK = 0.3   #: the ring's depth over the board's white
_MODEL_MAX_INK = 1.25  #: no depth beyond the white (black is 0), but for the model's blur (a Gaussian for a pixel's box)


def _pixels_to_unit(p: Patch, px: np.ndarray) -> np.ndarray:
    """Image pixels -> the patch's unit coordinates (ring radius 1); NaN where invalid."""
    v = p.view.from_pixels(px)
    q = np.column_stack([v, np.ones(len(v))]) @ np.linalg.inv(p.G).T
    with np.errstate(divide="ignore", invalid="ignore"):
        return q[:, :2] / q[:, 2:3]


def _model_pixels(gray: np.ndarray, p: Patch, major_px: float):
    """The image pixels near a ring for ``verify_model``: ``(u, y, nbr, JJ)`` with ``u`` their unit coordinates
    (N x 2), ``y`` their gray levels, ``nbr`` each one's right and lower neighbour among them (N x 2 row indices,
    -1: none) and ``JJ`` the covariance in unit coordinates (2 x 2) of an isotropic image blur of 1 px^2
    (``J J^T``, ``J`` the unit coordinates' Jacobian at the centre); None when the ring's centre is off the lens'
    field."""
    ctr = p.to_pixels(np.array([[p.c, p.c]]))[0]
    if not np.isfinite(ctr).all():
        return None
    H, W = gray.shape
    h = int(math.ceil(0.5 * major_px * MODEL_EXTENT)) + 1
    x0, y0 = int(round(ctr[0])), int(round(ctr[1]))
    xa, xb, ya, yb = max(x0 - h, 0), min(x0 + h + 1, W), max(y0 - h, 0), min(y0 + h + 1, H)
    if xb - xa < 3 or yb - ya < 3:
        return None
    jj, ii = np.meshgrid(np.arange(xa, xb, dtype=np.float64), np.arange(ya, yb, dtype=np.float64))
    e = 0.5
    probe = ctr + np.array([[e, 0.0], [-e, 0.0], [0.0, e], [0.0, -e]])
    u = _pixels_to_unit(p, np.vstack([np.column_stack([jj.ravel(), ii.ravel()]), probe]))
    up, u = u[-4:], u[:-4]
    if not np.isfinite(up).all():
        return None
    J = np.column_stack([(up[0] - up[1]) / (2 * e), (up[2] - up[3]) / (2 * e)])  # unit coordinates per pixel
    with np.errstate(invalid="ignore"):
        sel = np.hypot(u[:, 0], u[:, 1]) < MODEL_EXTENT
    y = gray[ya:yb, xa:xb].ravel()[sel].astype(np.float64)
    idx = np.full(sel.shape, -1, np.int64)
    idx[sel] = np.arange(int(sel.sum()))
    idx = idx.reshape(jj.shape)
    right = np.full(idx.shape, -1, np.int64)
    right[:, :-1] = idx[:, 1:]
    down = np.full(idx.shape, -1, np.int64)
    down[:-1, :] = idx[1:, :]
    nbr = np.column_stack([right.ravel()[sel], down.ravel()[sel]])
    return np.ascontiguousarray(u[sel]), y, nbr, J @ J.T


def verify_model(gray: np.ndarray, p: Patch, params: DetectorParams, *, major_px: float) -> CrossEvidence | None:
    """Cross test for rings a few pixels across: the pattern's blurred image fitted to the gray levels.

    Where a ring 8-12 px across has strokes under a pixel wide, the closing's areas and the faint test's
    angular profile break up, most of all when the ring is foreshortened (one bar's width then falls along
    the squeezed axis and fades). Here every image pixel within ``MODEL_EXTENT`` ring radii of the ring's centre
    is fitted by least squares as the board's white minus the ring's and the bars' ink, each weighted by the
    share of the pixel it covers (``_pattern_fit``: the pattern's geometry mapped through the patch's frame into
    the image, a Gaussian blur of ``MODEL_PSF_PX`` with each pixel's area). Searched: the cross's rotation (3
    degree steps, then +-1.5), a centre shift of up to 0.08 ring radii and a scale of 0.92-1.08 (the outline's
    ellipse is often a few percent off); the best hypothesis is the one whose two bars together are the most
    significant. It is fitted again with each blur of ``MODEL_PSF_FIT_PX`` and judged with the one that fits
    best, the bars' arms (0.3-0.76 ring radii out) and their crossing fitted apart, so that a blob in the middle
    is not taken for two bars.

    A cross needs: the bars together ``params.model_z`` standard errors deep, the ring 5 and each bar's arms 3
    (each discounted for residuals correlated between neighbouring pixels, as a texture's are and sensor noise's
    are not); each bar's arms 0.5-2 times as deep as the ring (the same ink); the ring at least 0.3 of the board's
    white deep and no stroke deeper than 1.25 times the white (black ink on a white board). A ring alone, a ring
    with one line through it or a blob inside, a cross alone, strokes of two inks or a shade, and ground texture
    fail one of these. ``major_px`` is the ring's major axis in image pixels (the fitted window). The evidence's
    centre is the fitted crossing (patch pixels).
    """
    if not p.valid.all():
        return None
    got = _model_pixels(gray, p, major_px)
    if got is None:
        return None
    u, y, nbr, JJ = got
    if len(y) < 24:
        return None
    cov = (MODEL_PSF_PX ** 2 + 1.0 / 12.0) * JJ  # (a pixel's area: a box of variance 1/12)
    c00, c01, c11 = float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 1])
    out = np.empty(16)
    # the searches need only their best hypothesis (``pattern_search``); the final fits, with each blur, the rest
    if pattern_search(u, y, c00, c01, c11, _MODEL_HYPS, PHI_TABLE, out) < 0:
        return None
    # then the centre, the rotation and the scale (the outline's ellipse may be a few percent off the ring)
    th = out[0] + _MODEL_STEPS
    hyps = np.column_stack([np.tile(th, len(_MODEL_SHIFTS)), np.repeat(_MODEL_SHIFTS, 3, axis=0), np.ones(3 * len(_MODEL_SHIFTS))])
    if pattern_search(u, y, c00, c01, c11, hyps, PHI_TABLE, out) < 0:
        return None
    hyps = np.repeat(out[None, :4], len(_MODEL_SCALES), axis=0)
    hyps[:, 3] = _MODEL_SCALES
    if pattern_search(u, y, c00, c01, c11, hyps, PHI_TABLE, out) < 0:
        return None
    # the blur that fits best: the depths (gray levels of full cover) scale with it
    one, fit, best = np.array([[out[0], out[1], out[2], out[14]]]), np.empty(16), None
    for psf in MODEL_PSF_FIT_PX:
        cov = (psf ** 2 + 1.0 / 12.0) * JJ
        if pattern_fit(u, y, nbr, float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 1]), one, PHI_TABLE, fit) >= 0 \
                and (best is None or fit[11] < best[11]):
            best = fit.copy()
    if best is None:
        return None
    out = best
    theta, sx, sy, white, ring, arms1, arms2, t_ring, t1, t2, t_cross, _, _, _, _, rho = (float(v) for v in out)
    # residuals correlated between neighbours (a texture, not sensor noise): fewer independent pixels, smaller
    # t values (an AR(1) series' effective sample size, n (1 - rho) / (1 + rho))
    rho = min(max(rho, 0.0), 0.99)
    k = math.sqrt((1.0 - rho) / (1.0 + rho))
    t_ring, t1, t2, t_cross = k * t_ring, k * t1, k * t2, k * t_cross
    if t_cross < params.model_z or t_ring < _MODEL_Z_RING or min(t1, t2) < _MODEL_Z_BAR:
        return None
    lo, hi = _MODEL_INK
    if ring <= 0 or not (lo * ring <= min(arms1, arms2) and max(arms1, arms2) <= hi * ring):
        return None
    if ring < _MODEL_MIN_INK * white or max(ring, arms1, arms2) > _MODEL_MAX_INK * white:
        return None  # ink is black on the white board: far darker than it (a texture's shade is not), never below 0
    evidence = min(1.0, t_cross / (2 * params.model_z))
    center = (float(p.c + sx * p.R), float(p.c + sy * p.R))
    return CrossEvidence((theta, theta + np.pi / 2), center, 0.5 + 0.3 * evidence, fitted=True)


#: a board is clipped (saturated) from this gray level on: there a whole bar may fade
CLIPPED_WHITE = 240.0


def faint_floor(params: DetectorParams, white: float) -> float:
    """The faint test's contrast floor (gray levels) on a board whose white is ``white``: ``params.faint_min_contrast``,
    or ``params.clipped_min_contrast`` on a clipped board (``CLIPPED_WHITE`` or above), whose noise the clipping
    halves."""
    return params.clipped_min_contrast if white >= CLIPPED_WHITE else params.faint_min_contrast
#: ``_faded_bar``: a faded bar's arms are at most this deep, relative to the other bar's ...
_FADED = 0.5
#: ... and at least this many standard errors deep each (faded, not gone)
_FADED_MIN_Z = 2.0


def _faded_bar(depth: np.ndarray, white: float, se_arm: float, need: float, img, r0, p: Patch, arms) -> bool:
    """A cross with one bar faded: the board is clipped, the two deepest arms are opposite (one bar) and
    ``need`` deep, the other two faint but there (each ``_FADED_MIN_Z`` standard errors deep: a ring with one
    bar has nothing there), and the bar does not go on beyond the ring (1.08-1.4 ring radii along it are as
    white as the board around the ring)."""
    if white < CLIPPED_WHITE:
        return False
    order = np.argsort(depth)[::-1]
    a, b = int(order[0]), int(order[1])
    if (a - b) % 4 != 2 or min(depth[a], depth[b]) < need:
        return False
    faded = min(depth[order[2]], depth[order[3]])
    if max(depth[order[2]], depth[order[3]]) > _FADED * min(depth[a], depth[b]) or faded < _FADED_MIN_Z * se_arm:
        return False
    dark, count = _beyond_ring(white, img, r0, p, (arms[a], arms[b]), 1.08, 1.4)
    if count < 8:
        return False
    return dark < max(0.25 * min(depth[a], depth[b]), 2 * se_arm)


def _beyond_ring(white: float, img, r0, p: Patch, angles, r_lo: float, r_hi: float) -> tuple[float, int]:
    """How much darker than ``white`` the patch is beyond the ring (``r_lo``-``r_hi`` ring radii) within 12 degrees
    of the given bar directions, and over how many pixels: a pattern's bars stop inside the ring, so there it is
    board white."""
    ang = _grid_angle(p.n)
    along = np.zeros(ang.shape, bool)
    for a in angles:
        along |= _ang_dist(ang, a) < np.radians(12)
    sel = (r0 > r_lo) & (r0 < r_hi) & along
    count = int(sel.sum())
    return (white - float(img[sel].mean()) if count else 0.0), count


#: ``continued_arms``: beyond the ring (these ring radii out) ...
_BEYOND = (1.06, 1.25)
#: ... an arm goes on when its sector (within 12 degrees of the bar) is darker than the sectors between the arms
#: (45 degrees off) by more than this share of the ring's contrast
_CONTINUED_DEPTH = 0.4


def continued_arms(p: Patch, lv: PatchLevels, angles: tuple[float, float]) -> int:
    """How many of the cross's four arms go on beyond the ring.

    A pattern's bars stop at the ring's inner edge, and the board around the ring is white: beyond the ring
    (``_BEYOND`` radii), the sector along each arm is as bright as the sectors between the arms. The dark
    gaps between tiled boards, a line across the board or a cross larger than the ring hypothesised around it
    are darker along the arms. Sectors with fewer than 4 valid pixels (a ring cut by the border) count as
    stopping. ``angles`` are the bars' directions (patch coordinates, radians).
    """
    ang = _grid_angle(p.n)
    r0 = p.radius.ravel()
    ring = (r0 > _BEYOND[0]) & (r0 < _BEYOND[1]) & p.valid.ravel()
    img = p.img.ravel()
    width = np.radians(12.0)
    n = 0
    for a in angles:
        for arm in (a, a + np.pi):
            on = ring & (_ang_dist(ang, arm) < width)
            off = ring & (np.abs(_ang_dist(ang, arm) - np.pi / 4) < width)
            if on.sum() < 4 or off.sum() < 4:
                continue
            if float(img[off].mean()) - float(img[on].mean()) > _CONTINUED_DEPTH * lv.contrast:
                n += 1
    return n


def dark_quadrants(p: Patch, lv: PatchLevels, center, angles: tuple[float, float]) -> int:
    """How many of the four quadrants between the bars (0.3-0.65 ring radii from the crossing, over 20 degrees
    from each bar) are not board-white: their mean below the white by more than 0.4 of the ring's contrast.

    A pattern's quadrants are white board (a shadow's edge may darken one); a hypothesis whose "cross" is a
    dark gap or another ring next to it has dark ones. Quadrants with fewer than 4 valid pixels do not count.
    ``center`` is the crossing in patch pixels, ``angles`` the bars' directions.
    """
    xs, ys = _grid(p.n)
    cx, cy = float(center[0]), float(center[1])
    r = np.hypot(xs - cx, ys - cy) / p.R
    a = np.arctan2(ys - cy, xs - cx)
    sel = (r > 0.3) & (r < 0.65) & p.valid.ravel()
    img = p.img.ravel()
    width = np.radians(25.0)  # half-width around the quadrant's middle: over 20 degrees from each bar at 90
    a1, a2 = float(angles[0]), float(angles[1])
    mids = []
    for b1 in (a1, a1 + np.pi):
        for b2 in (a2, a2 + np.pi):
            d = (b2 - b1 + np.pi) % (2 * np.pi) - np.pi
            mids.append(b1 + d / 2)  # halfway between two neighbouring arms
    n = 0
    for m in mids:
        q = sel & (_ang_dist(a, m) < width)
        if q.sum() >= 4 and lv.white - float(img[q].mean()) > 0.4 * lv.contrast:
            n += 1
    return n


def _hough_pairs(lines: np.ndarray, min_sep_deg: float = 55.0):
    """First line and the strongest one at least ``min_sep_deg`` away in direction (``lines``: (N, 2), strongest first)."""
    if len(lines) < 2:
        return None
    rho0, th0 = lines[0]
    for rho, th in lines[1:]:
        d = abs(np.degrees(th - th0)) % 180
        d = min(d, 180 - d)
        if d >= min_sep_deg:
            return (float(rho0), float(th0)), (float(rho), float(th))
    return None


def _intersect(l1, l2):
    """Crossing of two lines ``(rho, theta)`` (``x cos(theta) + y sin(theta) = rho``), None if near parallel."""
    (r1, t1), (r2, t2) = l1, l2
    a, b, c, d = math.cos(t1), math.sin(t1), math.cos(t2), math.sin(t2)
    det = a * d - b * c
    if abs(det) < 1e-6:
        return None
    return np.array([(r1 * d - b * r2) / det, (a * r2 - r1 * c) / det])


def verify_thinning(p: Patch, lv: PatchLevels, params: DetectorParams) -> CrossEvidence | None:
    """Guo-Hall skeleton of the dark pixels inside the ring: its two longest lines cross at the centre, with white
    between them (``MIN_WHITE_QUADRANTS``)."""
    dark = (p.img < lv.threshold) & _disk(p, INNER)
    skel = guo_hall(dark)
    if skel.sum() < params.min_line_length * p.R:
        return None
    pair = _hough_pairs(hough_lines(skel, int(0.5 * p.R)))
    if pair is None:
        return None
    x = _intersect(*pair)
    if x is None or np.hypot(x[0] - p.c, x[1] - p.c) > params.max_center_offset * p.R:
        return None
    support = [line_support(skel, math.cos(th), math.sin(th), rho, 1.5) for rho, th in pair]
    if min(support) < params.min_line_length * p.R:
        return None
    if _quadrants_white(p, lv, pair) < MIN_WHITE_QUADRANTS:
        return None  # the lines are the skeleton of a dark blob, not of two bars on white
    # a Hough normal angle th means direction th + 90 deg
    angles = (pair[0][1] + np.pi / 2, pair[1][1] + np.pi / 2)
    frac = min(1.0, sum(support) / (2 * 1.4 * p.R))
    return CrossEvidence(angles, (float(x[0]), float(x[1])), 0.5 + 0.5 * frac)


def verify_lines(p: Patch, lv: PatchLevels, params: DetectorParams) -> CrossEvidence | None:
    """Two pairs of parallel edge lines, each pair one bar's borders at the bar width apart."""
    blur = cv2.GaussianBlur(p.img, (3, 3), 0)
    lo = max(5.0, 0.3 * lv.contrast)
    edges = cv2.Canny(blur, lo, 2 * lo)
    edges[~_disk(p, INNER - 0.02)] = 0
    lines = hough_lines(edges, int(0.35 * p.R), max_lines=40)
    wlo, whi = params.bar_width_range
    # every pair of nearly parallel lines at a bar width apart, as the bar's (mid rho, theta), strongest first
    bars = parallel_pairs(lines, np.radians(4), np.float32(wlo * p.R), np.float32(whi * p.R))
    if len(bars) < 2:
        return None
    mid_r, mid_t = bars[:, 0], bars[:, 1]
    first = (float(mid_r[0]), float(mid_t[0]))  # bars as (mid rho, theta), strongest first
    for k in range(1, len(bars)):
        b = (float(mid_r[k]), float(mid_t[k]))
        d = abs(np.degrees(b[1] - first[1])) % 180
        d = min(d, 180 - d)
        if d >= params.lines_min_angle_deg:
            x = _intersect(first, b)
            if x is None or np.hypot(x[0] - p.c, x[1] - p.c) > params.max_center_offset * p.R:
                continue
            if _quadrants_white(p, lv, (first, b)) < MIN_WHITE_QUADRANTS:
                continue  # dark between the "bars": edges of some dark area, not a cross on a white board
            angles = (first[1] + np.pi / 2, b[1] + np.pi / 2)
            return CrossEvidence(angles, (float(x[0]), float(x[1])), 0.9)
    return None


def _quadrants_white(p: Patch, lv: PatchLevels, bars) -> float:
    """Share of the inner disk's valid pixels away from both bar lines (``(rho, theta)``) brighter than the
    ring/board midpoint: the white quadrants of the cross (about 0.9 on a real pattern). One compiled pass."""
    (rho1, t1), (rho2, t2) = bars[0], bars[1]
    white, count = white_away_from_lines(p.img, p.radius, p.valid, INNER, float(np.cos(t1)), float(np.sin(t1)), float(rho1),
                                         float(np.cos(t2)), float(np.sin(t2)), float(rho2), 0.2 * p.R, float(lv.threshold))
    return white / count if count >= 8 else 0.0


def refine_center(p: Patch, lv: PatchLevels, ev: CrossEvidence, *, iterations: int = 3):
    """Sub-pixel centre: intersection of the two bar centre lines fitted to the dark-pixel weights.

    Returns ``(center_xy, bar_spread)`` in patch pixels, or None if a bar is missing.
    ``bar_spread`` is each bar's weighted perpendicular standard deviation in ring radii
    (a 0.2-radius bar gives about 0.058).
    """
    ok, x, y, s1, s2 = bar_crossing(p.img, p.radius, p.valid, INNER, float(ev.center[0]), float(ev.center[1]),
                                    float(ev.angles[0]), float(ev.angles[1]), float(lv.white), float(lv.contrast),
                                    float(p.R), int(iterations))
    if not ok:
        return None
    return np.array([x, y]), (float(s1), float(s2))
