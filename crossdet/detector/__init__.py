"""The landing-pattern detector, one module per stage in the order data flows.

``frame`` (input checks) -> ``threshold`` (adaptive thresholds, board regions) -> ``candidates`` (ring
outlines) -> ``precheck`` (cheap contrast test) -> ``rectify`` (the ring's canonical patch) -> ``verify``
(the cross: closing, thinning, lines, faint, model, whole) -> ``refine`` (sub-pixel centre). ``search``
holds the named search stages and the one loop that runs them within the frame's ``budget``;
``detector`` ties them together in :class:`Detector`.
"""

from .budget import WorkBudget
from .detection import Detection
from .detector import SEARCH_STAGES, STAGES, Detector
from .frame import as_altitude, as_gray, step_fraction
from .params import VARIANTS, DetectorParams

__all__ = ["Detection", "Detector", "DetectorParams", "SEARCH_STAGES", "STAGES", "VARIANTS", "WorkBudget",
           "as_altitude", "as_gray", "step_fraction"]
