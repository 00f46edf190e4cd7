"""The MBZIRC figure-8 track: two 20 m circles, centres 55 m apart, joined by crossing tangents."""

from __future__ import annotations

import numpy as np

__all__ = ["Figure8"]


class Figure8:
    """Closed centre line of the figure-8, parametrised by arc length (metres)."""

    def __init__(self, radius: float = 20.0, spacing: float = 55.0, *, step: float = 0.05) -> None:
        d, r = spacing / 2, radius
        if r >= d:
            raise ValueError("radius must be less than half the spacing")
        beta = np.arcsin(r / d)
        L = np.sqrt(d * d - r * r)
        u1, u2 = np.array([np.cos(beta), np.sin(beta)]), np.array([np.cos(beta), -np.sin(beta)])
        parts = []

        def seg(a, b):
            n = max(2, int(np.linalg.norm(b - a) / step))
            parts.append(a + np.linspace(0, 1, n, endpoint=False)[:, None] * (b - a))

        def arc(c, a0, a1):
            n = max(2, int(abs(a1 - a0) * r / step))
            a = np.linspace(a0, a1, n, endpoint=False)
            parts.append(c + r * np.column_stack([np.cos(a), np.sin(a)]))

        cr, cl = np.array([d, 0.0]), np.array([-d, 0.0])
        t1, t2 = L * u1, L * u2
        seg(np.zeros(2), t1)
        a1 = np.arctan2(*(t1 - cr)[::-1])
        a2 = np.arctan2(*(t2 - cr)[::-1])
        arc(cr, a1, a2 - 2 * np.pi if a2 > a1 else a2)  # clockwise the long way, round the east side
        seg(t2, -t2)
        a3 = np.arctan2(*(-t2 - cl)[::-1])
        a4 = np.arctan2(*(-t1 - cl)[::-1])
        arc(cl, a3, a4 + 2 * np.pi if a4 < a3 else a4)  # counter-clockwise round the west side
        seg(-t1, np.zeros(2))
        self.points = np.vstack(parts)
        seglen = np.linalg.norm(np.diff(np.vstack([self.points, self.points[:1]]), axis=0), axis=1)
        self.s = np.concatenate([[0.0], np.cumsum(seglen)])
        self.length = float(self.s[-1])
        closed = np.vstack([self.points, self.points[:1]])
        self._x, self._y = closed[:, 0], closed[:, 1]

    def point(self, s: float) -> np.ndarray:
        s = s % self.length
        return np.array([np.interp(s, self.s, self._x), np.interp(s, self.s, self._y)])

    def heading(self, s: float, *, ds: float = 0.5) -> float:
        a, b = self.point(s - ds), self.point(s + ds)
        return float(np.arctan2(b[1] - a[1], b[0] - a[0]))
