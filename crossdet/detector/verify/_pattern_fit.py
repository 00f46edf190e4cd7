"""Compiled core of ``verify.verify_model``: a least-squares fit of the pattern's blurred image to a tiny ring.

A ring 8-12 px across has strokes under a pixel wide: thresholds and skeletons lose its cross, but
the gray levels still carry it. Each image pixel near the ring is modelled as the board's white minus
the ink it sees, ``y = white - ring * f_ring - cross * f_cross``, where ``f`` is the share of the pixel
(blurred by a Gaussian PSF, mapped into the ring's unit frame) that falls on the ring (0.8-1.0 ring
radii) or on the cross (two bars 0.2 ring radii wide, tips at 0.76). The shares are products of normal
CDFs across (and along) each stroke, read from a table. Hypotheses are the cross's rotation, a small
shift of its centre and a scale of the pattern; the best is the one whose cross is the most
significant. That one is fitted again with each bar's two arms (0.3-0.76 ring radii out) and the
crossing as separate strokes, and the lag-1 correlation of its residuals between neighbouring pixels
is measured (sensor noise: about 0; a texture: more).
"""

from __future__ import annotations

import math

import numpy as np

from ._pattern_fit_kernels import pattern_fit, pattern_search

__all__ = ["MBZIRC_SHAPE", "PHI_TABLE", "PHI_RANGE", "pattern_fit", "pattern_search", "pattern_shape"]

#: the standard normal CDF on [-PHI_RANGE, PHI_RANGE], for linear interpolation
PHI_RANGE = 6.0
_PHI_N = 4097
_PHI_SCALE = (_PHI_N - 1) / (2.0 * PHI_RANGE)
PHI_TABLE = np.array([0.5 * (1.0 + math.erf(x / math.sqrt(2.0))) for x in np.linspace(-PHI_RANGE, PHI_RANGE, _PHI_N)])

# the pattern in ring radii (PATTERN.md: outer diameter 1.0 m, ring and bars 0.1 m wide, bars 0.76 m tip to tip)
R_IN, R_OUT = 0.8, 1.0
BAR_HALF_WIDTH = 0.1
BAR_HALF_LENGTH = 0.76
ARM_START = 0.3  #: the final fit's arms start this far from the centre (the crossing within is fitted apart)
#: the kernels' ``shape`` argument for MBZIRC's pattern: ring inner and outer radius, a bar's half width and half
#: length, the arms' start (``pattern_shape`` makes it for any pattern)
MBZIRC_SHAPE = np.array([R_IN, R_OUT, BAR_HALF_WIDTH, BAR_HALF_LENGTH, ARM_START])


def pattern_shape(inner: float, bar_half: float, tip: float) -> np.ndarray:
    """The kernels' ``shape`` argument of a pattern in ring radii (``crossdet.detector.proportions``)."""
    return np.array([inner, 1.0, bar_half, tip, min(ARM_START, 0.4 * tip)])
