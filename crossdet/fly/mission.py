"""The paper's landing state machine: search, follow, descend to 4 m, align, rapid landing, touchdown / step back."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Mission", "MissionParams"]

BOARD_HALF = 0.75


@dataclass(frozen=True)
class MissionParams:
    search_alt_m: float = 8.0
    descend_alt_m: float = 4.0
    follow_gate_m: float = 2.0      #: horizontal error to start descending
    align_gate_m: float = 0.3       #: horizontal error (held align_hold_s) to start the rapid landing
    align_hold_s: float = 0.8
    lost_after_s: float = 1.0       #: no measurement this long in align/land -> step back
    land_speed_mps: float = 1.5
    timeout_s: float = 180.0


class Mission:
    """The landing automaton; :meth:`update` returns the altitude reference and a descent-speed limit."""

    def __init__(self, params: MissionParams = MissionParams()) -> None:
        self.p = params
        self.mode = "search"
        self._since = 0.0
        self.result: str | None = None

    def _go(self, mode: str, t: float) -> None:
        self.mode, self._since = mode, t

    def update(self, t: float, drone_p: np.ndarray, est_ok: bool, est_xy, last_meas_t: float, board_h: float,
               car_xy_true, car_heading_true) -> tuple[float, float | None]:
        """Advance the state machine; returns (altitude reference, vertical speed limit or None)."""
        p = self.p
        err = np.inf if est_xy is None else float(np.linalg.norm(drone_p[:2] - est_xy))
        lost = t - last_meas_t > p.lost_after_s
        if t > p.timeout_s and self.result is None:
            self.result = "timeout"
        if self.mode == "search":
            if est_ok:
                self._go("follow", t)
            return p.search_alt_m, None
        if self.mode == "follow":
            if err < p.follow_gate_m and not lost:
                self._go("descend", t)
            return drone_p[2], None
        if self.mode == "descend":
            if lost:
                self._go("step_back", t)
            elif abs(drone_p[2] - p.descend_alt_m) < 0.3:
                self._go("align", t)
            return p.descend_alt_m, None
        if self.mode == "align":
            if lost:
                self._go("step_back", t)
            elif err > p.align_gate_m:
                self._since = t
            elif t - self._since > p.align_hold_s:
                self._go("land", t)
            return p.descend_alt_m, None
        if self.mode == "land":
            if lost and drone_p[2] > board_h + 0.6:
                self._go("step_back", t)
                return p.descend_alt_m + 1.0, None
            if drone_p[2] <= board_h + 0.02:
                d = drone_p[:2] - np.asarray(car_xy_true)
                c, s = np.cos(car_heading_true), np.sin(car_heading_true)
                local = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
                self.result = "landed" if np.all(np.abs(local) <= BOARD_HALF) else "missed"
                self._go("touchdown", t)
            return board_h - 0.3, p.land_speed_mps
        if self.mode == "step_back":
            if not lost and t - self._since > 1.0:
                self._go("descend", t)
            return p.descend_alt_m + 1.0, None
        return drone_p[2], None
