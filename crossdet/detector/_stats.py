"""Order statistics of short 1-D arrays: numpy's values, without its per-call overhead (a tenth of it)."""

from __future__ import annotations

import numpy as np

__all__ = ["median", "percentile"]


def median(v: np.ndarray) -> float:
    """``np.median`` of a short 1-D array (the same value)."""
    srt = np.sort(v, axis=None)
    n = len(srt)
    return float(srt[n // 2]) if n % 2 else float((srt[n // 2 - 1] + srt[n // 2]) / 2)


def percentile(v: np.ndarray, q: float) -> float:
    """``np.percentile(v, q)`` (linear method) of a short 1-D float64 array (the same value)."""
    srt = np.sort(np.asarray(v, dtype=np.float64), axis=None)
    return _at(srt, q)


def _at(srt: np.ndarray, q: float) -> float:
    pos = q / 100.0 * (len(srt) - 1)
    lo = int(np.floor(pos))
    if lo >= len(srt) - 1:
        return float(srt[-1])
    t = pos - lo
    a, b = float(srt[lo]), float(srt[lo + 1])
    d = b - a
    return b - d * (1.0 - t) if t >= 0.5 else a + d * t  # numpy's lerp, exactly
