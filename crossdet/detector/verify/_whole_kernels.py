"""Compiled kernel (numba) of the white-quadrant test between two bar lines."""

from __future__ import annotations

from numba import njit

from ..threshold import threshold

__all__ = ["white_away_from_lines"]


@njit(cache=True, nogil=True)
def white_away_from_lines(img, radius, valid, rmax, c1, s1, rho1, c2, s2, rho2, dist, threshold):  # pragma: no cover
    """``(white, count)``: of the valid pixels within ``rmax`` ring radii farther than ``dist`` from both lines
    ``x cos + y sin = rho`` (``c = cos``, ``s = sin`` given), how many are brighter than ``threshold``, and how many
    there are (``verify._quadrants_white``)."""
    white = 0
    count = 0
    for i in range(img.shape[0]):
        for j in range(img.shape[1]):
            if not valid[i, j] or not radius[i, j] < rmax:
                continue
            if abs(j * c1 + i * s1 - rho1) > dist and abs(j * c2 + i * s2 - rho2) > dist:
                count += 1
                if img[i, j] > threshold:
                    white += 1
    return white, count
