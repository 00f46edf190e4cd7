"""crossdet: find the MBZIRC landing pattern (black ring + X cross) in fisheye or perspective frames.

Light on purpose (numpy, OpenCV, scikit-image, and :mod:`fisheye`); never imports :mod:`render`.
"""

from .detection import Detection
from .detector import SEARCH_STAGES, STAGES, Detector
from .image import step_fraction
from .params import VARIANTS, DetectorParams

__version__ = "0.1.0"

__all__ = ["Detection", "Detector", "DetectorParams", "SEARCH_STAGES", "STAGES", "VARIANTS", "__version__", "step_fraction"]
