"""The closing variant (paper, rings under 30 px): four closed white areas between the bars."""

from __future__ import annotations

import numpy as np

from ..params import DetectorParams
from ..rectify import Patch
from ._closing import closing_areas
from .levels import CrossEvidence, PatchLevels

__all__ = ["verify_closing"]


def verify_closing(p: Patch, lv: PatchLevels, params: DetectorParams) -> CrossEvidence | None:
    """Four closed white areas of similar size between the bars (paper, circle axis < 30 px).

    Anything clearly below the white board is ink (small rings are blurred to grey); the ink mask is closed
    with a 3x3 cross, and the white areas inside the ring (4-connected) are counted (``_closing.closing_areas``,
    compiled, OpenCV's morphology and labelling).
    """
    shape = params.proportions
    inner = shape.inner_disk
    disk_area = np.pi * (inner * p.R) ** 2
    # MBZIRC's bars reach the ring: the white areas are counted out to the bars' tips. Bars that stop well short
    # of the ring (a thinner pattern's) fade at their tips and leave the quadrants joined there: counted within
    # 0.1 ring radii of the tips
    r_white = inner + 0.02 if shape.inner - shape.tip < 0.1 else shape.tip - 0.1
    areas, cxs, cys = np.empty(8), np.empty(8), np.empty(8)
    n_big, sx, sy, n_dark = closing_areas(p.img, p.radius, p.valid, lv.white - 0.3 * lv.contrast, r_white, 0.6,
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
