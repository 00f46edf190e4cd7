"""fisheye: camera models (Kannala-Brandt, pinhole, unified, double sphere), the lookup-table undistorter, camera files.

Light on purpose: numpy, OpenCV, PyYAML and numba only.
"""

from ._base import CameraModel
from .defaults import default_camera
from .double_sphere import DoubleSphere
from .io import camera_from_dict, load_camera, save_camera
from .kannala_brandt import KannalaBrandt
from .lut import LutUndistorter, init_undistort_map
from .pinhole import Pinhole
from .unified import Unified

__all__ = [
    "CameraModel",
    "DoubleSphere",
    "KannalaBrandt",
    "LutUndistorter",
    "Pinhole",
    "Unified",
    "camera_from_dict",
    "default_camera",
    "init_undistort_map",
    "load_camera",
    "save_camera",
]
