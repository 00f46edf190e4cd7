"""The pattern-model test for rings a few pixels across: the pattern's blurred image fitted to the gray levels."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ..params import DetectorParams
from ..proportions import Proportions
from ..rectify import Patch
from ._pattern_fit import PHI_TABLE, pattern_fit, pattern_search, pattern_shape
from .levels import CLIPPED_WHITE, CrossEvidence

__all__ = ["MODEL_MOTION_DEG", "MODEL_MOTION_MAX_RESIDUAL", "MODEL_PSF_FIT_PX", "MODEL_PSF_PX", "verify_model"]


#: the image's blur (Gaussian sigma, px) that ``verify_model`` searches with, besides each pixel's own area; the
#: best hypothesis is fitted again with each of ``MODEL_PSF_FIT_PX`` and the one that fits best is judged
MODEL_PSF_PX = 0.5
MODEL_PSF_FIT_PX = (0.2, 0.35, 0.5, 0.7, 0.9)
#: ... and with each motion blur of ``DetectorParams.model_motion_px`` in these directions (degrees in the image):
#: a line ``L`` px long, fitted as a Gaussian of its variance ``L**2 / 12`` along it on top of ``MODEL_PSF_PX``
MODEL_MOTION_DEG = (0.0, 45.0, 90.0, 135.0)
#: ... a motion blur's fit is judged only when its residual is at most this share of the isotropic blurs' best
MODEL_MOTION_MAX_RESIDUAL = 0.9
#: ``_fit_blurs``' image covariances: a pixel's box and ``MODEL_PSF_PX``, and each motion direction's ``d d^T``
_BASE_COV = (MODEL_PSF_PX ** 2 + 1.0 / 12.0) * np.eye(2)
_MOTION_DD = tuple(np.outer(d, d) for d in
                   (np.array([math.cos(a), math.sin(a)]) for a in np.radians(MODEL_MOTION_DEG)))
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
#: ... on a clipped board (white at ``levels.CLIPPED_WHITE`` or above): the sensor cut the white short, and a stroke
#: covering part of a pixel darkens it from beyond 255, so the fitted depth is a fraction of the ink's
_MODEL_MIN_INK_CLIPPED = 0.15
_MODEL_MAX_INK = 1.25  #: no depth beyond the white (black is 0), but for the model's blur (a Gaussian for a pixel's box)


def _pixels_to_unit(p: Patch, px: np.ndarray) -> np.ndarray:
    """Image pixels -> the patch's unit coordinates (ring radius 1); NaN where invalid."""
    v = p.view.from_pixels(px)
    q = np.column_stack([v, np.ones(len(v))]) @ np.linalg.inv(p.G).T
    with np.errstate(divide="ignore", invalid="ignore"):
        return q[:, :2] / q[:, 2:3]


def _model_pixels(gray: np.ndarray, p: Patch, major_px: float, extent: float = 1.15):
    """The image pixels near a ring for ``verify_model``: ``(u, y, nbr, J)`` with ``u`` their unit coordinates
    (N x 2), ``y`` their gray levels, ``nbr`` each one's right and lower neighbour among them (N x 2 row indices,
    -1: none) and ``J`` the unit coordinates' Jacobian at the centre (2 x 2, unit coordinates per image pixel: an
    image blur of covariance ``S`` is ``J S J^T`` in unit coordinates); None when the ring's centre is off the
    lens' field."""
    ctr = p.to_pixels(np.array([[p.c, p.c]]))[0]
    if not np.isfinite(ctr).all():
        return None
    H, W = gray.shape
    h = int(math.ceil(0.5 * major_px * extent)) + 1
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
        sel = np.hypot(u[:, 0], u[:, 1]) < extent
    y = gray[ya:yb, xa:xb].ravel()[sel].astype(np.float64)
    idx = np.full(sel.shape, -1, np.int64)
    idx[sel] = np.arange(int(sel.sum()))
    idx = idx.reshape(jj.shape)
    right = np.full(idx.shape, -1, np.int64)
    right[:, :-1] = idx[:, 1:]
    down = np.full(idx.shape, -1, np.int64)
    down[:-1, :] = idx[1:, :]
    nbr = np.column_stack([right.ravel()[sel], down.ravel()[sel]])
    return np.ascontiguousarray(u[sel]), y, nbr, J


@lru_cache(maxsize=8)
def _shape(shape: Proportions) -> np.ndarray:
    """The fit kernels' pattern (``pattern_shape``) of a pattern's proportions, made once."""
    out = pattern_shape(shape.inner, shape.bar_half, shape.tip)
    out.setflags(write=False)
    return out


def _fit_blurs(J: np.ndarray, motion_px: tuple[float, ...] = (), *, motion_only: bool = False) -> list[np.ndarray]:
    """The blurs ``verify_model``'s final fits try, as covariances in unit coordinates (``J``: unit coordinates per
    image pixel): each isotropic one of ``MODEL_PSF_FIT_PX`` (unless ``motion_only``), then each motion of
    ``motion_px`` in each direction of ``MODEL_MOTION_DEG`` (a pixel's box, ``MODEL_PSF_PX`` and a line ``L`` px
    long: variance ``L**2 / 12`` along it)."""
    JJ = J @ J.T
    out = [] if motion_only else [(psf ** 2 + 1.0 / 12.0) * JJ for psf in MODEL_PSF_FIT_PX]
    for L in motion_px:
        for dd in _MOTION_DD:
            out.append(J @ (_BASE_COV + (L * L / 12.0) * dd) @ J.T)
    return out


def verify_model(gray: np.ndarray, p: Patch, params: DetectorParams, *, major_px: float,
                 cut: bool = False) -> CrossEvidence | None:
    """Cross test for rings a few pixels across: the pattern's blurred image fitted to the gray levels.

    Where a ring 8-12 px across has strokes under a pixel wide, the closing's areas and the faint test's
    angular profile break up, most of all when the ring is foreshortened (one bar's width then falls along
    the squeezed axis and fades). Here every image pixel within ``params.model_extent`` ring radii of the ring's centre
    is fitted by least squares as the board's white minus the ring's and the bars' ink, each weighted by the
    share of the pixel it covers (``_pattern_fit``: the pattern's geometry mapped through the patch's frame into
    the image, a Gaussian blur of ``MODEL_PSF_PX`` with each pixel's area). Searched: the cross's rotation (3
    degree steps, then +-1.5), a centre shift of up to 0.08 ring radii and a scale of 0.92-1.08 (the outline's
    ellipse is often a few percent off); the best hypothesis is the one whose two bars together are the most
    significant. It is fitted again with each blur of ``MODEL_PSF_FIT_PX`` and judged with the one that fits
    best, the bars' arms (0.3-0.76 ring radii out) and their crossing fitted apart, so that a blob in the middle
    is not taken for two bars. When that is no pattern, the same with each motion blur of
    ``params.model_motion_px`` in four directions (``MODEL_MOTION_DEG``: a drone moving or turning during the
    exposure smears a small ring along one direction; a Gaussian of the line's variance along it stands in for
    the line), judged only if it fits clearly better (``MODEL_MOTION_MAX_RESIDUAL``).

    A cross needs: the bars together ``params.model_z`` standard errors deep, the ring 5 and each bar's arms 3
    (each discounted for residuals correlated between neighbouring pixels, as a texture's are and sensor noise's
    are not); each bar's arms 0.5-2 times as deep as the ring (the same ink); the ring at least 0.3 of the board's
    white deep and no stroke deeper than 1.25 times the white (black ink on a white board). A ring alone, a ring
    with one line through it or a blob inside, a cross alone, strokes of two inks or a shade, and ground texture
    fail one of these. ``major_px`` is the ring's major axis in image pixels (the fitted window). ``cut``: the
    ring is cut by the frame's border, and only the pixels inside the frame are fitted (without it, a patch that
    runs off the frame is refused). The evidence's centre is the fitted crossing (patch pixels).
    """
    if not cut and not p.valid.all():
        return None
    got = _model_pixels(gray, p, major_px, params.model_extent)
    if got is None:
        return None
    u, y, nbr, J = got
    JJ = J @ J.T
    if len(y) < 24:
        return None
    cov = (MODEL_PSF_PX ** 2 + 1.0 / 12.0) * JJ  # (a pixel's area: a box of variance 1/12)
    c00, c01, c11 = float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 1])
    out = np.empty(16)
    shape = _shape(params.proportions)
    # the searches need only their best hypothesis (``pattern_search``); the final fits, with each blur, the rest
    if pattern_search(u, y, c00, c01, c11, _MODEL_HYPS, PHI_TABLE, shape, out) < 0:
        return None
    # then the centre, the rotation and the scale (the outline's ellipse may be a few percent off the ring)
    th = out[0] + _MODEL_STEPS
    hyps = np.column_stack([np.tile(th, len(_MODEL_SHIFTS)), np.repeat(_MODEL_SHIFTS, 3, axis=0), np.ones(3 * len(_MODEL_SHIFTS))])
    if pattern_search(u, y, c00, c01, c11, hyps, PHI_TABLE, shape, out) < 0:
        return None
    hyps = np.repeat(out[None, :4], len(_MODEL_SCALES), axis=0)
    hyps[:, 3] = _MODEL_SCALES
    if pattern_search(u, y, c00, c01, c11, hyps, PHI_TABLE, shape, out) < 0:
        return None
    # the blur that fits best: the depths (gray levels of full cover) scale with it
    one = np.array([[out[0], out[1], out[2], out[14]]])
    # judged with the isotropic blur that fits best; when that is no pattern, with the motion blur that fits best,
    # if it fits clearly better (a shade or a grey stroke, fitted with a motion blur, comes out deeper: it must not
    # pass for black ink where the isotropic fit is the better one)
    iso = _best_fit(u, y, nbr, _fit_blurs(J), one, shape)
    if iso is None:
        return None
    ev = _judge(iso, p, params)
    if ev is not None or not params.model_motion_px:
        return ev
    moved = _best_fit(u, y, nbr, _fit_blurs(J, params.model_motion_px, motion_only=True), one, shape)
    if moved is None or moved[11] > MODEL_MOTION_MAX_RESIDUAL * iso[11]:
        return None
    return _judge(moved, p, params)


def _best_fit(u, y, nbr, covs: list[np.ndarray], one: np.ndarray, shape: np.ndarray) -> np.ndarray | None:
    """``pattern_fit``'s output (16) for the hypothesis ``one`` with the blur of ``covs`` whose residual is the
    smallest, or None (none is determined, or ``covs`` is empty)."""
    fit, best = np.empty(16), None
    for cov in covs:
        if pattern_fit(u, y, nbr, float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 1]), one, PHI_TABLE, shape, fit) >= 0 \
                and (best is None or fit[11] < best[11]):
            best = fit.copy()
    return best


def _judge(out: np.ndarray, p: Patch, params: DetectorParams) -> CrossEvidence | None:
    """``verify_model``'s tests of a final fit (``pattern_fit``'s output): a cross, or None."""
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
    min_ink = _MODEL_MIN_INK_CLIPPED if white >= CLIPPED_WHITE else _MODEL_MIN_INK
    if ring < min_ink * white or max(ring, arms1, arms2) > _MODEL_MAX_INK * white:
        return None  # ink is black on the white board: far darker than it (a texture's shade is not), never below 0
    evidence = min(1.0, t_cross / (2 * params.model_z))
    center = (float(p.c + sx * p.R), float(p.c + sy * p.R))
    return CrossEvidence((theta, theta + np.pi / 2), center, 0.5 + 0.3 * evidence, fitted=True)
