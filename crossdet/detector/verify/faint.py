"""The faint small-ring test: the cross's four arms in the angular profile of the inner disk."""

from __future__ import annotations

import numpy as np

from .._stats import median
from ..params import DetectorParams
from ..rectify import Patch
from ._faint_kernels import best_fourth_harmonic
from .levels import CLIPPED_WHITE, CrossEvidence, PatchLevels, _ang_dist, _grid, _grid_angle, faint_floor

__all__ = ["FAINT_SHIFTS", "verify_faint"]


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
    band_lo, band_hi = params.proportions.ring_band
    ring_sel = (r0 > band_lo) & (r0 < band_hi)
    white = median(out)
    if white < params.faint_min_white:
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
            if not _faded_bar(depth, white, se(n_arm), params.faint_z * se(2 * n_arm), img, r0, p, arms, params):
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


def _faded_bar(depth: np.ndarray, white: float, se_arm: float, need: float, img, r0, p: Patch, arms,
               params: DetectorParams) -> bool:
    """A cross with one bar faded: the board is clipped, the two deepest arms are opposite (one bar) and
    ``need`` deep, the other two faint (``params.faded_bar_max`` of it at most) but there (each
    ``params.faded_bar_min_z`` standard errors deep: a ring with one
    bar has nothing there), and the bar does not go on beyond the ring (1.08-1.4 ring radii along it are as
    white as the board around the ring)."""
    if white < CLIPPED_WHITE:
        return False
    order = np.argsort(depth)[::-1]
    a, b = int(order[0]), int(order[1])
    if (a - b) % 4 != 2 or min(depth[a], depth[b]) < need:
        return False
    faded = min(depth[order[2]], depth[order[3]])
    if max(depth[order[2]], depth[order[3]]) > params.faded_bar_max * min(depth[a], depth[b]) \
            or faded < params.faded_bar_min_z * se_arm:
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
