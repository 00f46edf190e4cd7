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
from numba import njit

from ..threshold import threshold

__all__ = ["hough_lines", "parallel_pairs", "line_support"]

_NUM_ANGLE = 180
_THETA = np.float32(np.pi / 180)
_HALF_PI32 = np.float32(np.pi / 2)  #: numpy compares float32 with a Python float in float32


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


@njit(cache=True, nogil=True)
def _vote(img, cos, sin, acc, stride, offset):  # pragma: no cover - compiled
    """Votes of the nonzero pixels into ``acc`` (angle-major, one bin of padding around; bin ``r`` of angle
    ``n`` at ``(n + 1) * stride + r + offset``)."""
    h, w = img.shape
    rs = np.empty(_NUM_ANGLE, np.int64)
    for i in range(h):
        fi = np.float32(i)
        for j in range(w):
            if img[i, j] != 0:
                fj = np.float32(j)
                for n in range(_NUM_ANGLE):
                    rs[n] = int(np.rint(fj * cos[n] + fi * sin[n]))
                for n in range(_NUM_ANGLE):
                    acc[(n + 1) * stride + rs[n] + offset] += 1


@njit(cache=True, nogil=True)
def _peaks(acc, stride, r_lo, r_hi, threshold, keys):  # pragma: no cover - compiled
    """Local maxima above ``threshold`` in rho bins ``r_lo..r_hi``, as sort keys (votes descending, bin index)."""
    count = 0
    for n in range(_NUM_ANGLE):
        row = (n + 1) * stride + 1
        for r in range(r_lo, r_hi + 1):
            base = row + r
            v = acc[base]
            if (v > threshold and v > acc[base - 1] and v >= acc[base + 1] and v > acc[base - stride]
                    and v >= acc[base + stride]):
                if count < len(keys):
                    keys[count] = (np.int64(1 << 30) - v) * np.int64(1 << 31) + base
                count += 1
    return count


@njit(cache=True, nogil=True)
def _rho_bins(h, w):  # pragma: no cover - compiled
    """The rho bins (OpenCV's numbering) that can get votes: rho = x cos + y sin >= -(w - 1) (theta in [0, pi))
    and at most the farthest pixel's distance. In the compact accumulator of only these bins the bins keep
    OpenCV's angle-major order (its tie-break)."""
    numrho = 2 * (w + h) + 1
    half = (numrho - 1) // 2
    return max(0, half - w - 1), min(numrho - 1, half + int(math.sqrt(w * w + h * h)) + 1)


@njit(cache=True, nogil=True)
def _hough(img, threshold, max_lines, cos, sin, angle, acc):  # pragma: no cover - compiled
    """``acc``: zeros, ``(_NUM_ANGLE + 2) * (r_hi - r_lo + 3)`` (``_rho_bins``), of a type that holds the votes."""
    h, w = img.shape
    numrho = 2 * (w + h) + 1
    half = (numrho - 1) // 2
    r_lo, r_hi = _rho_bins(h, w)
    stride = r_hi - r_lo + 3
    _vote(img, cos, sin, acc, stride, half - r_lo + 1)
    keys = np.empty(4096, np.int64)  # a patch's edges give a few hundred peaks; more: scanned again
    count = _peaks(acc, stride, 0, r_hi - r_lo, threshold, keys)
    if count > len(keys):
        keys = np.empty(count, np.int64)
        _peaks(acc, stride, 0, r_hi - r_lo, threshold, keys)
    keys = np.sort(keys[:count])
    m = min(count, max_lines)
    out = np.empty((m, 2), np.float32)
    for k in range(m):
        base = keys[k] & ((1 << 31) - 1)
        n = base // stride - 1
        r = base - (n + 1) * stride - 1 + r_lo
        out[k, 0] = np.float32(r) - np.float32(numrho - 1) * np.float32(0.5)
        out[k, 1] = angle[n]
    return out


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
    r_lo, r_hi = _rho_bins(*img.shape)
    # a bin's votes are at most the voting pixels: 16-bit counts when they fit (half the memory, faster)
    acc = np.zeros((_NUM_ANGLE + 2) * (r_hi - r_lo + 3), np.int16 if cv2.countNonZero(img) < 1 << 15 else np.int32)
    return _hough(img, int(threshold), int(max_lines), _COS, _SIN, _ANGLE, acc)


@njit(cache=True, nogil=True)
def parallel_pairs(lines, max_dtheta, sep_lo, sep_hi):  # pragma: no cover - compiled
    """Bars of the lines variant: every pair ``i < j`` of Hough lines ``(rho, theta)`` (float32, strongest first)
    at most ``max_dtheta`` apart in direction (float64, radians) and ``sep_lo``..``sep_hi`` apart (float32 bounds),
    as the pair's mean ``(rho, theta)`` (float32), ordered by ``i + j`` then ``i`` (strongest lines first).

    A pair across the theta wrap (directions near 0 and near pi) is compared, and averaged, with the
    second line turned by pi (its rho negated). float32 as numpy computes it on OpenCV's float32 lines.
    """
    n = len(lines)
    out = np.empty((max(n * (n - 1) // 2, 1), 2), np.float32)
    m = 0
    for s in range(1, 2 * n - 2):
        for i in range(max(0, s - n + 1), (s + 1) // 2):
            j = s - i
            r1, t1 = lines[i, 0], lines[i, 1]
            r2, t2 = lines[j, 0], lines[j, 1]
            if abs(t1 - t2) > _HALF_PI32:
                t2 = np.float32(t2 - np.pi) if t2 > t1 else np.float32(t2 + np.pi)
                r2 = -r2
            sep = abs(r1 - r2)
            if abs(t1 - t2) <= max_dtheta and sep >= sep_lo and sep <= sep_hi:
                out[m, 0] = (r1 + r2) / np.float32(2)
                out[m, 1] = (t1 + t2) / np.float32(2)
                m += 1
    return out[:m]


@njit(cache=True, nogil=True)
def line_support(img, cos_t, sin_t, rho, tol):  # pragma: no cover - compiled
    """Nonzero pixels of ``img`` within ``tol`` px of the line ``x cos_t + y sin_t = rho`` (strictly)."""
    h, w = img.shape
    count = 0
    for i in range(h):
        for j in range(w):
            if img[i, j] and abs(j * cos_t + i * sin_t - rho) < tol:
                count += 1
    return count
