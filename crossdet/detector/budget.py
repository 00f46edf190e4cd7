"""The detector's per-frame work budget, counted in work units rather than seconds.

Verifying ring hypotheses is where a frame's time goes, and a frame made of pattern-like parts (many small
boards with rings) can offer thousands of them. Each step of a verification is charged a fixed number of
units (``COST``; one unit is about 0.1 ms on the reference machine's core), so that the budget bounds a
frame's time while the result depends only on the frame: the same frame and parameters give the same
detections on any machine. An optional wall-clock deadline (``DetectorParams.deadline_ms``) is the one
exception, for flight code that must return in time whatever the machine does.
"""

from __future__ import annotations

import time
from collections import Counter

__all__ = ["COST", "WorkBudget"]

#: work units charged per step of a verification (about 0.1 ms each; measured on tiled adversarial frames and
#: the rendered sets): the cheap contrast precheck every hypothesis gets, the rectified patch and cross test of
#: one that passes it, the faint small-ring test, the pattern-model fit, and each ring tried inside a border-cut
#: patch. Tracing a binary is charged by its size (``search.trace_cost``)
COST = {"precheck": 1, "patch": 5, "faint": 10, "model": 15, "nested": 5}


class WorkBudget:
    """Counts one frame's work against per-frame and per-stage caps.

    Parameters
    ----------
    max_work : int
        Work units allowed in the whole frame.
    max_stage_work : int
        Work units allowed in any one search stage (a stage that finds nothing in its share leaves the rest
        to the stages after it).
    deadline_ms : float or None, optional
        Wall-clock limit from the budget's creation; None: no limit.

    Notes
    -----
    ``spend`` starts a step only while the caps allow it; ``charge`` adds the cost of a step inside one that
    was started (a verification is finished once begun), so a frame may overrun its cap by at most one
    verification (``sum(COST.values())`` units).

    Examples
    --------
    >>> b = WorkBudget(max_work=3, max_stage_work=2)
    >>> [b.spend("regions") for _ in range(3)]
    [True, True, False]
    >>> b.spend("levels"), b.spend("levels")
    (True, False)
    >>> b.report()["cut"]
    {'regions': 1, 'levels': 1}
    """

    def __init__(self, *, max_work: int, max_stage_work: int, deadline_ms: float | None = None) -> None:
        self.max_work = int(max_work)
        self.max_stage_work = int(max_stage_work)
        self._clock = time.perf_counter
        self._deadline = None if deadline_ms is None else self._clock() + deadline_ms / 1000.0
        self.work = 0
        self.verifications = 0
        self.per_stage: Counter = Counter()
        self.cut: Counter = Counter()  #: stage -> steps refused
        self.deadline_hit = False

    def spend(self, stage: str, units: int = COST["precheck"]) -> bool:
        """Start a step of ``units`` for ``stage``; False (counted as cut) once a cap or the deadline is reached."""
        if self.work >= self.max_work or self.per_stage[stage] >= self.max_stage_work:
            self.cut[stage] += 1
            return False
        if self._deadline is not None and self._clock() > self._deadline:
            self.deadline_hit = True
            self.cut[stage] += 1
            return False
        self.work += units
        self.per_stage[stage] += units
        return True

    def verify(self, stage: str) -> bool:
        """Start a verification (its precheck) for ``stage``; False once a cap or the deadline is reached."""
        if self.spend(stage, COST["precheck"]):
            self.verifications += 1
            return True
        return False

    def charge(self, stage: str, units: int) -> None:
        """Add the cost of a step inside a verification already started."""
        self.work += units
        self.per_stage[stage] += units

    def left(self, stage: str) -> bool:
        """Whether ``stage`` may start another step."""
        return not self.exhausted and self.per_stage[stage] < self.max_stage_work

    @property
    def exhausted(self) -> bool:
        """No step may start in any stage (the frame's cap or the deadline)."""
        if self.work >= self.max_work or self.deadline_hit:
            return True
        if self._deadline is not None and self._clock() > self._deadline:
            self.deadline_hit = True
        return self.deadline_hit

    def report(self) -> dict:
        """``{"work", "verifications", "per_stage", "cut", "deadline_hit"}``: what the frame spent (units), how
        many hypotheses it verified, the units per stage and the steps refused per stage."""
        return {"work": self.work, "verifications": self.verifications, "per_stage": dict(self.per_stage),
                "cut": dict(self.cut), "deadline_hit": self.deadline_hit}
