"""Drawing helpers for detections (no OpenGL; used by ``crossdet detect --draw`` and eval reports)."""

from __future__ import annotations

import os

import cv2
import numpy as np

__all__ = ["draw_detections", "tile"]


def draw_detections(image: np.ndarray, detections=(), *, truth=None, caption: str | None = None) -> np.ndarray:
    """BGR copy with detections (red: centre, ring ellipse) and an optional true centre (green)."""
    out = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR) if image.ndim == 2 else image.copy()
    for d in detections:
        d = d if isinstance(d, dict) else d.to_dict()
        e = d.get("ellipse")
        if e:
            cv2.ellipse(out, (tuple(e["center"]), tuple(e["axes"]), e["angle_deg"]), (0, 0, 255), 1, cv2.LINE_AA)
        cx, cy = d["center"]
        cv2.drawMarker(out, (int(round(cx)), int(round(cy))), (0, 0, 255), cv2.MARKER_TILTED_CROSS, 14, 2)
    if truth is not None:
        cv2.drawMarker(out, (int(round(truth[0])), int(round(truth[1]))), (0, 200, 0), cv2.MARKER_CROSS, 18, 1)
    if caption:
        cv2.putText(out, caption[:70], (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 255, 255), 1, cv2.LINE_AA)
    return out


def tile(images: list[np.ndarray], path: str | os.PathLike, *, cols: int = 4, width: int = 376) -> None:
    """Write BGR images as one grid PNG."""
    if not images:
        return
    ts = [cv2.resize(t, (width, int(round(t.shape[0] * width / t.shape[1]))), interpolation=cv2.INTER_AREA) for t in images]
    h = max(t.shape[0] for t in ts)
    ts = [cv2.copyMakeBorder(t, 0, h - t.shape[0], 0, 0, cv2.BORDER_CONSTANT) for t in ts]
    while len(ts) % cols:
        ts.append(np.zeros_like(ts[0]))
    cv2.imwrite(str(path), np.vstack([np.hstack(ts[i:i + cols]) for i in range(0, len(ts), cols)]))
