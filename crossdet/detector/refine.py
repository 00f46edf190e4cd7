"""Centre refinement from the cross bars' edges, sampled in the image at full resolution.

The dark-mass fit of ``verify.refine_center`` weighs every pixel by how dark it is against the
board's white. A shadow across the pattern (the drone's, at low altitude) makes the white beside a
bar darker on one side, and the fitted centre line moves towards it: 2-4 px on a 300 px ring.
A bar's two edges do not move with the light: here each bar is crossed by short profiles at full
image resolution, the strongest falling/rising edge pair of a bar's width is found on each, and
lines through the pairs' midpoints give the crossing.
"""

from __future__ import annotations

import math

import numpy as np

from ._refine_kernels import bar_crossing, bar_edge_line, bar_nodes
from .rectify import Patch
from .verify.levels import CrossEvidence, INNER, PatchLevels

__all__ = ["refine_center_edges"]

#: profiles per arm, at these distances from the crossing (ring radii): clear of the crossing and the tips (0.76)
_ALONG = np.array([0.26, 0.32, 0.38, 0.44, 0.5, 0.56, 0.62])
_ALONG_BOTH = np.concatenate([-_ALONG[::-1], _ALONG])
_NODES = np.array([-1.0, 0.0, 1.0])  #: where each profile is mapped exactly (of its half-length)
_HALF = 0.28       #: a profile spans +- this across the bar (ring radii; a bar is 0.2 wide)
_WIDTH = (0.12, 0.32)  #: bar widths searched (ring radii)
_MAX_SAMPLES = 161  #: per profile; the step is about half an image pixel up to this


def refine_center_edges(gray: np.ndarray, patch: Patch, center, angles, *, max_shift: float = 0.1,
                        min_points: int = 5, min_bar_px: float = 5.0,
                        widths: tuple[float, float] = _WIDTH) -> np.ndarray | None:
    """Crossing of the two bars' edge midlines, in patch pixels, or None.

    Parameters
    ----------
    gray : ndarray
        The frame (uint8), sampled bilinearly at the profiles' image positions.
    patch : Patch
        The ring's canonical patch (ring radius ``patch.R`` px); profiles are laid out in its
        coordinates and mapped to the image through it.
    center : array_like
        First crossing estimate (x, y), patch pixels.
    angles : tuple of float
        The two bars' directions (rad) in patch coordinates.
    max_shift : float, optional
        The refined crossing must lie within this many ring radii of ``center``.
    min_points : int, optional
        Edge midpoints needed per bar.
    min_bar_px : float, optional
        Least bar width across the bar in the image (px); narrower bars (small rings, grazing views)
        are left to the dark-mass fit.
    widths : (float, float), optional
        Bar widths searched (ring radii; MBZIRC's bars are 0.2 wide).

    Returns
    -------
    ndarray or None
        ``(x, y)`` in patch pixels; None when a bar is too narrow in the image or has too few clear
        edge pairs (then keep ``center``).
    """
    R = float(patch.R)
    cx, cy = float(center[0]), float(center[1])
    t = _ALONG_BOTH * R
    h = _HALF * R
    dirs = np.array([[math.cos(angles[0]), math.sin(angles[0])], [math.cos(angles[1]), math.sin(angles[1])]])
    # each profile's two ends and middle, mapped exactly; the samples between follow the quadratic through them
    # (over a profile the lens bends the image by well under a pixel; only the positions across the bar matter)
    nodes = np.empty((2, len(t), 3, 2))
    bar_nodes(cx, cy, dirs, t, _NODES * h, nodes)
    px = patch.to_pixels(nodes.reshape(-1, 2)).reshape(2, len(t), 3, 2)
    lines = []
    for (dx, dy), q3 in zip(dirs.tolist(), px):
        # the bar's width in the image (too narrow: left to the dark-mass fit), its profiles, their edge midline
        status, off, slope = bar_edge_line(gray, q3, t, h, R, float(min_bar_px), int(min_points), widths[0], widths[1],
                                           _MAX_SAMPLES)
        if status:
            return None
        # the bar's centre line: across-offset off + slope * along (normal (-dy, dx)), from the first estimate
        norm = math.hypot(1.0, slope)
        lines.append((cx - off * dy, cy + off * dx, (dx - slope * dy) / norm, (dy + slope * dx) / norm))
    (px0, py0, ux0, uy0), (px1, py1, ux1, uy1) = lines
    det = ux0 * -uy1 + ux1 * uy0
    if abs(det) < 0.2:
        return None  # the bars are nearly parallel
    k = ((px1 - px0) * -uy1 + ux1 * (py1 - py0)) / det
    x, y = px0 + k * ux0, py0 + k * uy0
    if math.hypot(x - cx, y - cy) > max_shift * R:
        return None
    return np.array([x, y])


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
