"""Cameras users fly, by name: the project's fisheye, a perspective action camera and a second fisheye lens."""

from __future__ import annotations

import numpy as np

from ._base import CameraModel
from .defaults import default_camera
from .double_sphere import DoubleSphere
from .pinhole import Pinhole

__all__ = ["CAMERA_PRESETS", "camera_preset"]


def _action_640x360() -> Pinhole:
    """A 640 x 360 action camera in its linear (undistorted-looking) mode: about 88 deg across, mild barrel
    distortion left by the camera's own correction."""
    K = np.array([[330.0, 0.0, 320.0], [0.0, 330.0, 180.0], [0.0, 0.0, 1.0]])
    return Pinhole(K, [-0.12, 0.03, 0.0004, -0.0003, 0.0], (640, 360))


def _fisheye_ds_640x480() -> DoubleSphere:
    """A second fisheye lens: 640 x 480, about 146 deg across the width, as a double-sphere calibration (Kalibr
    ``ds``)."""
    K = np.array([[205.0, 0.0, 322.0], [0.0, 205.0, 238.0], [0.0, 0.0, 1.0]])
    return DoubleSphere(K, -0.18, 0.59, (640, 480))


#: name -> factory
CAMERA_PRESETS = {
    "mvbluefox-dsl215": default_camera,
    "action-640x360": _action_640x360,
    "fisheye-ds-640x480": _fisheye_ds_640x480,
}


def camera_preset(name: str) -> CameraModel:
    """The camera of a preset name (:data:`CAMERA_PRESETS`; ``"default"`` is ``"mvbluefox-dsl215"``).

    Examples
    --------
    >>> camera_preset("action-640x360").size
    (640, 360)
    """
    if not isinstance(name, str):
        raise TypeError(f"a camera preset is a name, got {type(name).__name__}")
    key = "mvbluefox-dsl215" if name == "default" else name
    if key not in CAMERA_PRESETS:
        raise ValueError(f"unknown camera preset {name!r}; presets: {sorted(CAMERA_PRESETS)}")
    return CAMERA_PRESETS[key]()
