"""Rendered frames beside real photos, at the same scale: for judging the renderer's realism by looking."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

__all__ = ["compare_sheet", "pattern_crop"]


def pattern_crop(image: np.ndarray, center, diameter_px: float, *, tile: int = 192, window: float = 2.4) -> np.ndarray:
    """A ``tile`` x ``tile`` gray crop centred on the pattern, ``window`` ring diameters across, so that patterns of
    any size in any image appear at the same scale (the frame's border, where the crop leaves it, is black)."""
    g = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    half = max(8.0, window * float(diameter_px) / 2)
    s = tile / (2 * half)
    M = np.array([[s, 0, tile / 2 - s * center[0]], [0, s, tile / 2 - s * center[1]]])
    return cv2.warpAffine(g, M, (tile, tile), flags=cv2.INTER_AREA if s < 1 else cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=0)


def _label(img: np.ndarray, text: str) -> np.ndarray:
    out = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    cv2.putText(out, text[:28], (3, 13), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 255, 255), 1, cv2.LINE_AA)
    return out


def compare_sheet(rendered: str | os.PathLike, real: str | os.PathLike, out: str | os.PathLike, *, n: int = 8,
                  tile: int = 192) -> Path:
    """Rows of rendered frames (a generated dataset) over rows of real photos (the CMU layout), each crop centred
    on the pattern and scaled to the same number of ring diameters, rings of similar sizes side by side.

    Returns the PNG's path.
    """
    from .cmu import read_cmu
    from .dataset.generate import read_labels

    rendered, real = Path(rendered), Path(real)
    labs = [r for _, r in sorted(read_labels(rendered).items()) if r.get("has_pattern") and r.get("center_px")
            and r.get("in_view") == "full" and r.get("ring_diameter_px")]
    photos = [s for s in read_cmu(real) if s.has_target and s.center is not None and s.size]
    if not labs:
        raise ValueError(f"{rendered}: no frame with a whole ring to compare")
    if not photos:
        raise ValueError(f"{real}: no labelled photo of the pattern")
    # the same spread of ring sizes on both rows: quantiles of each side's sizes
    q = np.linspace(0.05, 0.95, n)
    ds = np.array([r["ring_diameter_px"] for r in labs])
    dp = np.array([max(s.size) for s in photos])
    top, bottom = [], []
    for x in q:
        r = labs[int(np.argmin(np.abs(ds - np.quantile(ds, x))))]
        img = cv2.imread(str(rendered / r["image"]), cv2.IMREAD_GRAYSCALE)
        top.append(_label(pattern_crop(img, r["center_px"], r["ring_diameter_px"], tile=tile),
                          f"rendered {r['ring_diameter_px']:.0f} px"))
        s = photos[int(np.argmin(np.abs(dp - np.quantile(dp, x))))]
        img = cv2.imread(str(s.image), cv2.IMREAD_GRAYSCALE)
        bottom.append(_label(pattern_crop(img, s.center, max(s.size), tile=tile), f"real {max(s.size):.0f} px"))
    cols = min(n, 4)
    rows = []
    for k in range(0, n, cols):
        rows += [np.hstack(top[k:k + cols]), np.hstack(bottom[k:k + cols])]
    sheet = np.vstack([np.vstack([rows[i], rows[i + 1], np.full((6, rows[i].shape[1], 3), 255, np.uint8)])
                       for i in range(0, len(rows), 2)])
    out = Path(out)
    if not cv2.imwrite(str(out), sheet):
        raise OSError(f"{out}: could not be written")
    return out
