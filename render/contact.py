"""Contact sheets: a grid of frames with their labels drawn, written as one PNG."""

from __future__ import annotations

import os

import cv2
import numpy as np

__all__ = ["contact_sheet", "draw_label"]


def draw_label(image: np.ndarray, label: dict | None, *, detections=()) -> np.ndarray:
    """BGR copy of ``image`` with the label (green) and detections (red) drawn."""
    out = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR) if image.ndim == 2 else image.copy()
    if label:
        e = label.get("ring_outer_ellipse")
        if e:
            cv2.ellipse(out, ((e["center"][0], e["center"][1]), (e["axes"][0], e["axes"][1]), e["angle_deg"]),
                        (0, 200, 0), 1, cv2.LINE_AA)
        c = label.get("center_px")
        if c:
            cv2.drawMarker(out, (int(round(c[0])), int(round(c[1]))), (0, 200, 0), cv2.MARKER_CROSS, 12, 1)
    for d in detections:
        cx, cy = d["center"] if isinstance(d, dict) else d.center
        cv2.drawMarker(out, (int(round(cx)), int(round(cy))), (0, 0, 255), cv2.MARKER_TILTED_CROSS, 14, 2)
    return out


def contact_sheet(images, labels=None, path: str | os.PathLike | None = None, *, cols: int = 4,
                  width: int = 376, captions=None, detections=None) -> np.ndarray:
    """Tile frames (with labels drawn) into one BGR image; written to ``path`` if given."""
    images = list(images)
    if not images:
        raise ValueError("contact_sheet needs at least one image")
    labels = list(labels) if labels is not None else [None] * len(images)
    tiles = []
    for i, (img, lab) in enumerate(zip(images, labels)):
        dets = detections[i] if detections is not None else ()
        t = draw_label(img, lab, detections=dets)
        h = int(round(t.shape[0] * width / t.shape[1]))
        t = cv2.resize(t, (width, h), interpolation=cv2.INTER_AREA)
        cap = captions[i] if captions is not None else None
        if cap:
            cv2.putText(t, str(cap)[:60], (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 255, 255), 1, cv2.LINE_AA)
        tiles.append(t)
    h = max(t.shape[0] for t in tiles)
    tiles = [cv2.copyMakeBorder(t, 0, h - t.shape[0], 0, 0, cv2.BORDER_CONSTANT) for t in tiles]
    while len(tiles) % cols:
        tiles.append(np.zeros_like(tiles[0]))
    rows = [np.hstack(tiles[i:i + cols]) for i in range(0, len(tiles), cols)]
    sheet = np.vstack(rows)
    if path is not None:
        if not cv2.imwrite(str(path), sheet):
            raise ValueError(f"could not write contact sheet to {path}")
    return sheet
