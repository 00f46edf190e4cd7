"""Compiled standard Hough transform with OpenCV's results, and the lines variant's parallel-pair search.

``cv2.HoughLines(img, 1, np.pi / 180, threshold)`` on the edges of a lines patch (59 x 59) costs about
100 us here; ``hough_lines`` about 55 us (``make bench``, group ``hough-lines``): it votes only into the rho
bins a patch can reach, with 16-bit counts, and sorts only the peaks. It gives the same lines in the same order: one degree and one pixel bins, votes rounded from float32
products, a line kept where its bin has more than ``threshold`` votes and is a local maximum over its
four neighbours (strictly above the lower ones, at least the upper ones), sorted by votes, ties by
bin index (angle-major). ``tests/test_hough.py`` checks it against OpenCV.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from ._hough_kernels import _hough, line_support, parallel_pairs, rho_bins

__all__ = ["hough_lines", "parallel_pairs", "line_support"]

_NUM_ANGLE = 180
_THETA = np.float32(np.pi / 180)


def _trig_tables() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """cos, sin (float32, of float32 angles accumulated in float32 steps) and the output angles."""
    ang = np.float32(0.0)
    cos, sin = np.empty(_NUM_ANGLE, np.float32), np.empty(_NUM_ANGLE, np.float32)
    for n in range(_NUM_ANGLE):
        cos[n], sin[n] = np.float32(math.cos(float(ang))), np.float32(math.sin(float(ang)))
        ang = np.float32(ang + _THETA)
    out = np.float32(0.0) + np.arange(_NUM_ANGLE, dtype=np.float32) * _THETA
    return cos, sin, out


_COS, _SIN, _ANGLE = _trig_tables()


def hough_lines(img: np.ndarray, threshold: int, *, max_lines: int = 1 << 30) -> np.ndarray:
    """``cv2.HoughLines(img, 1, np.pi / 180, threshold)[:max_lines, 0]``, compiled.

    Parameters
    ----------
    img : ndarray
        2-D uint8 or bool image; nonzero pixels vote.
    threshold : int
        A line needs more than this many votes.
    max_lines : int, optional
        Keep at most this many lines (the strongest).

    Returns
    -------
    ndarray
        ``(N, 2)`` float32 ``(rho, theta)``, strongest first (``x cos(theta) + y sin(theta) = rho``,
        ``theta`` in [0, pi)); ``(0, 2)`` when no bin passes.
    """
    if img.ndim != 2:
        raise ValueError(f"hough_lines needs a 2-D image, got shape {img.shape}")
    if img.dtype == np.bool_:
        img = img.view(np.uint8)
    elif img.dtype != np.uint8:
        raise TypeError(f"hough_lines needs a uint8 or bool image, got {img.dtype}")
    img = np.ascontiguousarray(img)
    r_lo, r_hi = rho_bins(*img.shape)
    # a bin's votes are at most the voting pixels: 16-bit counts when they fit (half the memory, faster)
    acc = np.zeros((_NUM_ANGLE + 2) * (r_hi - r_lo + 3), np.int16 if cv2.countNonZero(img) < 1 << 15 else np.int32)
    return _hough(img, int(threshold), int(max_lines), _COS, _SIN, _ANGLE, acc)
