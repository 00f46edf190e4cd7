"""crossdet: find the MBZIRC landing pattern (black ring + X cross) in fisheye or perspective frames.

Light on purpose (numpy, OpenCV and :mod:`fisheye`; its kernels are compiled when the package is built); never
imports :mod:`render`. The detector lives in :mod:`crossdet.detector`; geometry, calibration, datasets,
evaluation, the closed loop and the command line are its siblings.
"""

from .detector import SEARCH_STAGES, STAGES, VARIANTS, Detection, Detector, DetectorParams, WorkBudget, step_fraction

__version__ = "0.1.0"

__all__ = ["Detection", "Detector", "DetectorParams", "SEARCH_STAGES", "STAGES", "VARIANTS", "WorkBudget",
           "__version__", "step_fraction"]
