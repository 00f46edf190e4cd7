"""Guo-Hall thinning (Guo & Hall 1989) of small regions of interest."""

from __future__ import annotations

import numpy as np
from skimage.morphology import thin

__all__ = ["guo_hall"]


def guo_hall(mask: np.ndarray) -> np.ndarray:
    """Skeleton of a boolean mask by Guo-Hall's two-subiteration parallel thinning.

    ``skimage.morphology.thin`` implements exactly this algorithm; the detector
    only thins the small canonical patch inside a ring (about 50 x 50 px), where
    it costs a few tens of microseconds, so no faster table version is needed
    (see ``benchmarks/test_bench_detector.py``).
    """
    if mask.ndim != 2:
        raise ValueError(f"mask must be 2-D, got shape {mask.shape}")
    return thin(mask.astype(bool, copy=False))
