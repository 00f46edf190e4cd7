"""The detector's result type."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Detection"]

Ellipse = tuple[tuple[float, float], tuple[float, float], float]


@dataclass(frozen=True)
class Detection:
    """One landing pattern found in a frame.

    Attributes
    ----------
    center : (float, float)
        Pattern centre (crossing of the cross bars) in the input image's pixels.
    variant : str
        Cross verification that accepted it: ``"closing"``, ``"thinning"`` or ``"lines"``, or ``"bars"``
        for a pattern found by its cross alone, its ring mostly out of the frame (the ``bars`` stage).
    score : float
        Confidence in 0..1.
    ellipse : ((cx, cy), (w, h), angle_deg) or None
        The ring's outer ellipse in image pixels (``cv2.fitEllipse`` convention,
        full axes); for a ring cut by the frame border, the ellipse of its visible arc.
        None when too little of the ring was seen to fit one (``"bars"`` only: fewer than 5 points on it).
    distance_m : float or None
        Camera-to-pattern distance from the ring's apparent size (camera known; None for ``"bars"``).
    ray : (float, float, float) or None
        Unit ray to the centre in the camera frame (camera known).
    stage : str or None
        The search stage that found it (``"quick_boards"``, ``"regions"``, ``"levels"``, ...; see
        ``crossdet.SEARCH_STAGES``); None for a detection made outside ``Detector.detect``.
    """

    center: tuple[float, float]
    variant: str
    score: float
    ellipse: Ellipse | None = None
    distance_m: float | None = None
    ray: tuple[float, float, float] | None = None
    stage: str | None = None

    @property
    def diameter_px(self) -> float | None:
        """Ring's major axis in pixels (None without a ring)."""
        return None if self.ellipse is None else float(max(self.ellipse[1]))

    def to_dict(self) -> dict:
        e = self.ellipse
        return {
            "center": [float(self.center[0]), float(self.center[1])],
            "variant": self.variant,
            "score": float(self.score),
            "ellipse": None if e is None else {"center": [float(e[0][0]), float(e[0][1])],
                                                "axes": [float(e[1][0]), float(e[1][1])],
                                                "angle_deg": float(e[2])},
            "distance_m": None if self.distance_m is None else float(self.distance_m),
            "ray": None if self.ray is None else [float(v) for v in self.ray],
            "stage": self.stage,
        }
