"""Where to look first: a box, or the neighbourhood of an earlier frame's detection (``Detector.detect(roi=...)``)."""

from __future__ import annotations

import math
from numbers import Real

from .detection import Detection

__all__ = ["search_box"]

#: the board's half side, in ring diameters (a 1.5 m board around a 1.0 m ring)
_BOARD_HALF = 0.75
#: a detection without a ring (none of the current variants makes one): its neighbourhood as for a ring this large (px)
_NO_RING_PX = 24.0


def search_box(roi, shape: tuple[int, int], *, margin: float,
               board_half: float = _BOARD_HALF) -> tuple[tuple[int, int, int, int], float | None] | None:
    """The full-resolution box to search first and the ring's expected diameter (px, None if unknown).

    Parameters
    ----------
    roi : Detection or (x0, y0, x1, y1)
        An earlier frame's detection (the box is its board, grown by ``margin`` ring diameters on each side for the
        motion since), or a box in pixels (``x0 < x1``, ``y0 < y1``).
    shape : (int, int)
        The frame's (height, width).
    margin : float
        Ring diameters added on each side of a detection's board.
    board_half : float, optional
        Half the board's side in ring diameters (0.75 on MBZIRC's pattern).

    Returns
    -------
    ((x0, y0, x1, y1), float or None) or None
        The box clipped to the frame, and the ring diameter when known; None when the box lies off the frame, or
        when a detection's board reaches the frame's edge (its ring may be cut by it next): then the whole frame is
        searched as usual.

    Raises
    ------
    TypeError
        ``roi`` is neither a ``Detection`` nor four numbers.
    ValueError
        A box with non-finite corners or ``x0 >= x1`` / ``y0 >= y1``; a detection with a non-finite centre.
    """
    H, W = shape
    if isinstance(roi, Detection):
        (cx, cy), ring = roi.center, roi.diameter_px
        if not (math.isfinite(cx) and math.isfinite(cy) and (ring is None or math.isfinite(ring))):
            raise ValueError(f"roi detection must have a finite centre and ring size, got {roi.center}, {ring}")
        half = (ring or _NO_RING_PX) * (board_half + margin)
        x0, y0, x1, y1 = cx - half, cy - half, cx + half, cy + half
        if x0 < 0 or y0 < 0 or x1 > W or y1 > H:
            return None  # the board reaches the frame's edge: its ring may be cut there, which only the full search finds
    else:
        try:
            vals = tuple(roi)
        except TypeError:
            raise TypeError(f"roi must be a Detection or a box (x0, y0, x1, y1), got {type(roi).__name__}") from None
        if len(vals) != 4 or not all(isinstance(v, Real) for v in vals):
            raise TypeError(f"roi must be a Detection or four numbers (x0, y0, x1, y1), got {roi!r}")
        x0, y0, x1, y1 = (float(v) for v in vals)
        if not all(math.isfinite(v) for v in (x0, y0, x1, y1)):
            raise ValueError(f"roi corners must be finite numbers, got {roi!r}")
        if not (x0 < x1 and y0 < y1):
            raise ValueError(f"roi must be (x0, y0, x1, y1) with x0 < x1 and y0 < y1, got {roi!r}")
        ring = None
    box = (max(0, int(math.floor(x0))), max(0, int(math.floor(y0))), min(W, int(math.ceil(x1))),
           min(H, int(math.ceil(y1))))
    if box[2] - box[0] < 8 or box[3] - box[1] < 8:
        return None  # (almost) off the frame: nothing to look at there
    return box, ring
