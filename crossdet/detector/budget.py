"""The detector's per-frame work budget, counted in work units rather than seconds.

A frame made of pattern-like parts (many small boards with rings, a mosaic) can offer thousands of outlines to
fit and of ring hypotheses to verify. Every step of the search is charged what it costs (``COST``; one unit is
about 10 microseconds on the reference machine's core, each step's cost measured there), so that the budget
bounds a frame's time while the result depends only on the frame: the same frame and parameters give the same
detections on any machine. An optional wall-clock deadline (``DetectorParams.deadline_ms``) is the one
exception, for flight code that must return in time whatever the machine does.
"""

from __future__ import annotations

import time
from collections import Counter

__all__ = ["BLOB_PX_PER_UNIT", "COST", "MAX_VERIFICATION", "WorkBudget"]

#: work units charged per step (about 10 microseconds each: each step's mean time on the reference machine, over
#: 492 frames of rendered positives and negatives of five specs and the adversarial families;
#: ``benchmarks/work_units.py``): a verification's start (the contrast precheck and its set-up), the precheck of a
#: whole ring bent by the lens on its ellipse in the virtual view (``view_precheck``), the rectified
#: patch and cross test of a hypothesis that passes it (``patch`` for a small ring's closing test, ``patch_ring``
#: for a larger one's thinning, ``patch_large`` for a ring rectified from its two edges or tested for lines; again
#: for a patch re-lit by the ``shade`` rescue or moved by ``recentre``), the
#: faint small-ring test, the pattern-model fit, a border-cut patch searched for a ring inside (``nested``; each
#: ring found there is verified as a patch), the snap search around a failed small outline, an outline's
#: ellipse-and-hole test (``fit``) or cut-ring fit (``cut_fit``), a board region's brightest blobs
#: (``blob``, and one unit per ``BLOB_PX_PER_UNIT`` pixels), a small board's holes (``hole``, and ``hole_ring``
#: each hole measured), the board-sized blobs of the hole binary (``hull``) and a narrower board binary and its
#: boards (``narrow``), a pyramid level's bar crossings (``bars_level``: its dark binary, distance transform and
#: circles) and each crossing followed along its arms to the ring (``bars_cross``). Thresholding a binary is
#: charged by its size (``search.trace_cost``), tracing it by the outlines found (``search.CONTOURS_PER_UNIT``)
COST = {"precheck": 1, "view_precheck": 3, "patch": 20, "patch_ring": 32, "patch_large": 40, "faint": 20,
        "model": 45, "nested": 43, "snap": 4, "fit": 2, "cut_fit": 6, "blob": 5, "hole": 3, "hole_ring": 1, "hull": 10,
        "narrow": 18, "bars_level": 25, "bars_cross": 10,
        "split": 4}
#: ``blob``: pixels of the region per further unit
BLOB_PX_PER_UNIT = 4000
#: the most one verification, once started, can charge: its start, eight patches (its own; a cut ring's recentred
#: one and, in it, ``shade``'s two closings and ``glare``'s and ``ink_level``'s retests; ``other_pairs``' skeleton on
#: the patch and on its lit copy; ``shade_rules``' second look charges only its two closings), the faint test, two
#: model fits (one judging a faint cross, one on its own) and the nested search. A frame overruns its budget, and a
#: stage its share, by at most this, or by one binary's outlines (``report()["largest_step"]``)
MAX_VERIFICATION = COST["precheck"] + 8 * COST["patch_large"] + COST["faint"] + 2 * COST["model"] + COST["nested"]


class WorkBudget:
    """Counts one frame's work against per-frame and per-stage caps.

    Parameters
    ----------
    max_work : int
        Work units allowed in the whole frame.
    max_stage_work : int
        Work units allowed in any one search stage not in ``stage_work`` (a stage that finds nothing in its
        share leaves the rest to the stages after it).
    stage_work : mapping of str to int, optional
        Work units allowed in the named stages.
    deadline_ms : float or None, optional
        Wall-clock limit from the budget's creation; None: no limit.

    Notes
    -----
    ``spend`` starts a step only while the caps allow it; ``charge`` adds the cost of a step inside one that
    was started (a verification is finished once begun, a binary's outlines are charged once traced), so a frame
    may overrun its cap, and a stage its share, by at most one verification (``MAX_VERIFICATION`` units) or one
    binary's outlines (``report()["largest_step"]``).

    Examples
    --------
    >>> b = WorkBudget(max_work=3, max_stage_work=2)
    >>> [b.spend("regions") for _ in range(3)]
    [True, True, False]
    >>> b.spend("levels"), b.spend("levels")
    (True, False)
    >>> b.report()["cut"]
    {'regions': 1, 'levels': 1}
    >>> WorkBudget(max_work=10, max_stage_work=5, stage_work={"levels": 2}).share("levels")
    2
    """

    def __init__(self, *, max_work: int, max_stage_work: int, stage_work=None,
                 deadline_ms: float | None = None) -> None:
        self.max_work = int(max_work)
        self.max_stage_work = int(max_stage_work)
        self.stage_work = dict(stage_work or {})
        self._clock = time.perf_counter
        self._deadline = None if deadline_ms is None else self._clock() + deadline_ms / 1000.0
        self.work = 0
        self.verifications = 0
        self.per_stage: Counter = Counter()
        self.cut: Counter = Counter()  #: stage -> steps refused
        self.deadline_hit = False
        self.largest_step = 0  #: the most units one step was charged (a frame overruns its cap by at most that)

    def spend(self, stage: str, units: int = COST["precheck"]) -> bool:
        """Start a step of ``units`` for ``stage``; False (counted as cut) once a cap or the deadline is reached."""
        if self.work >= self.max_work or self.per_stage[stage] >= self.share(stage):
            self.cut[stage] += 1
            return False
        if self._deadline is not None and self._clock() > self._deadline:
            self.deadline_hit = True
            self.cut[stage] += 1
            return False
        self.work += units
        self.per_stage[stage] += units
        self.largest_step = max(self.largest_step, units)
        return True

    def verify(self, stage: str) -> bool:
        """Start a verification (its precheck) for ``stage``; False once a cap or the deadline is reached."""
        if self.spend(stage, COST["precheck"]):
            self.verifications += 1
            return True
        return False

    def charge(self, stage: str, units: int) -> None:
        """Add the cost of a step inside one already started (a verification's patch, a binary's outlines)."""
        self.work += units
        self.per_stage[stage] += units
        self.largest_step = max(self.largest_step, units)

    def left(self, stage: str) -> bool:
        """Whether ``stage`` may start another step."""
        return not self.exhausted and self.per_stage[stage] < self.share(stage)

    def share(self, stage: str) -> int:
        """The work units ``stage`` may spend."""
        return self.stage_work.get(stage, self.max_stage_work)

    @property
    def exhausted(self) -> bool:
        """No step may start in any stage (the frame's cap or the deadline)."""
        if self.work >= self.max_work or self.deadline_hit:
            return True
        if self._deadline is not None and self._clock() > self._deadline:
            self.deadline_hit = True
        return self.deadline_hit

    def report(self) -> dict:
        """``{"work", "verifications", "per_stage", "cut", "deadline_hit", "largest_step"}``: what the frame spent
        (units), how many hypotheses it verified, the units per stage, the steps refused per stage, whether the
        deadline stopped it, and the most units one step was charged."""
        return {"work": self.work, "verifications": self.verifications, "per_stage": dict(self.per_stage),
                "cut": dict(self.cut), "deadline_hit": self.deadline_hit, "largest_step": self.largest_step}
