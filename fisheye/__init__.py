"""fisheye: camera models (Kannala-Brandt, pinhole, unified, double sphere), the lookup-table undistorter, camera files,
bilinear sampling that is the same on every OpenCV version.

Light on purpose: numpy, OpenCV and PyYAML only; its kernels are compiled when the package is built.
"""

from ._base import CameraModel
from .defaults import default_camera
from .double_sphere import DoubleSphere
from .io import camera_from_dict, load_camera, save_camera
from .kannala_brandt import KannalaBrandt
from .lut import LutUndistorter, init_undistort_map
from .pattern import MBZIRC, THIN, PatternSpec, pattern_spec
from .pinhole import Pinhole
from .presets import CAMERA_PRESETS, camera_preset
from .sampling import remap_linear
from .unified import Unified

__all__ = [
    "CAMERA_PRESETS",
    "CameraModel",
    "DoubleSphere",
    "KannalaBrandt",
    "LutUndistorter",
    "MBZIRC",
    "PatternSpec",
    "Pinhole",
    "THIN",
    "Unified",
    "camera_from_dict",
    "camera_preset",
    "default_camera",
    "init_undistort_map",
    "load_camera",
    "pattern_spec",
    "remap_linear",
    "save_camera",
]
