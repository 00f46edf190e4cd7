"""Frame validation: what the detector accepts, with messages that say what to fix."""

from __future__ import annotations

import math

import cv2
import numpy as np

__all__ = ["NOISE_STEP", "as_altitude", "as_gray", "step_fraction"]

#: a step between neighbouring pixels larger than this (gray levels) is counted by ``step_fraction``
NOISE_STEP = 40
#: ... in every this many rows (a sample: the statistic is of the whole frame)
_ROW_STRIDE = 4


def as_gray(image, *, size: tuple[int, int] | None = None) -> np.ndarray:
    """Validate a frame and return it as a contiguous HxW uint8 gray image.

    Parameters
    ----------
    image : ndarray
        HxW uint8 gray or HxWx3 BGR uint8 (HxWx1 and BGRA are accepted too).
    size : (width, height), optional
        The camera's image size; a frame of another size is rejected.

    Raises
    ------
    TypeError
        Not a numpy array, or not uint8 (float frames: convert with
        ``(img * 255).clip(0, 255).astype(np.uint8)`` first).
    ValueError
        Empty, wrong number of channels, or a size other than the camera's.
    """
    if not isinstance(image, np.ndarray):
        raise TypeError(f"image must be a numpy array (HxW or HxWx3 uint8), got {type(image).__name__}")
    if image.dtype != np.uint8:
        hint = " (it contains NaN)" if image.dtype.kind == "f" and np.isnan(image).any() else ""
        raise TypeError(f"image must be uint8, got {image.dtype}{hint}; convert to 8-bit first")
    if image.size == 0:
        raise ValueError(f"image is empty (shape {image.shape})")
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if image.ndim == 2:
        gray = image
    elif image.ndim == 3 and image.shape[2] == 3:
        gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    elif image.ndim == 3 and image.shape[2] == 4:
        gray = cv2.cvtColor(image, cv2.COLOR_BGRA2GRAY)
    else:
        raise ValueError(f"image must be HxW gray or HxWx3 BGR, got shape {image.shape}")
    if gray.shape[0] < 16 or gray.shape[1] < 16:
        raise ValueError(f"image is too small ({gray.shape[1]}x{gray.shape[0]}); need at least 16x16")
    if size is not None and (gray.shape[1], gray.shape[0]) != tuple(size):
        raise ValueError(f"image is {gray.shape[1]}x{gray.shape[0]} but the camera is {size[0]}x{size[1]}; "
                         f"pass the matching camera (or Detector(None) for an uncalibrated one)")
    return np.ascontiguousarray(gray)


def as_altitude(value) -> float | None:
    """Validate ``altitude_m`` and return it as a Python float (or None).

    Any real scalar is accepted: a Python ``int`` or ``float``, a numpy integer or floating scalar of any
    width (``float16`` included), or a 0-d array of one. Converting once here keeps every later stage on one
    type, so nothing is compiled after ``Detector.warmup()`` whatever the caller passes.

    Raises
    ------
    TypeError
        Not a real scalar (a string, a list, a 1-element array, a complex number, a bool).
    ValueError
        Not finite, or not positive.

    Examples
    --------
    >>> as_altitude(np.float16(5))
    5.0
    >>> as_altitude(None) is None
    True
    """
    if value is None:
        return None
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"altitude_m must be a real number of metres or None, got {type(value).__name__}"
                        + (f" of shape {value.shape}" if isinstance(value, np.ndarray) else ""))
    try:
        out = float(value)
    except OverflowError:
        out = math.inf
    if not (math.isfinite(out) and out > 0):
        raise ValueError(f"altitude_m must be a positive, finite number of metres or None, got {value!r:.40}")
    return out


def step_fraction(gray: np.ndarray, *, step: int = NOISE_STEP) -> float:
    """The share of horizontally neighbouring pixel pairs (every fourth row) that differ by more than ``step``.

    A frame of a scene has smooth areas and edges: its sensor noise (a few gray levels) rarely makes such a
    step, and edges are a small share of the pixels (rendered and real frames of this project: at most
    0.12, that one in heavy low-light noise). A corrupted frame is mostly steps: 50% salt-and-pepper noise
    gives 0.62, uniform random bytes 0.71, Gaussian noise of 42 gray levels 0.5.

    Parameters
    ----------
    gray : ndarray
        HxW uint8 (``as_gray``).
    step : int
        Gray levels.

    Returns
    -------
    float
        In [0, 1]; 0 for a frame one pixel wide or empty.

    Raises
    ------
    TypeError
        Not an HxW uint8 array.

    Examples
    --------
    >>> import numpy as np
    >>> step_fraction(np.tile(np.uint8([0, 255]), (8, 8)))
    1.0
    >>> step_fraction(np.full((8, 16), 128, np.uint8))
    0.0
    """
    if not isinstance(gray, np.ndarray) or gray.dtype != np.uint8 or gray.ndim != 2:
        what = type(gray).__name__ if not isinstance(gray, np.ndarray) else f"{gray.dtype} array of shape {gray.shape}"
        raise TypeError(f"gray must be an HxW uint8 array (crossdet.detector.as_gray converts a frame), got {what}")
    rows = gray[::_ROW_STRIDE]
    if rows.shape[1] < 2 or rows.shape[0] == 0:
        return 0.0
    d = cv2.absdiff(rows[:, 1:], rows[:, :-1])
    cv2.threshold(d, step, 255, cv2.THRESH_BINARY, dst=d)  # in place: one temporary a frame
    return cv2.countNonZero(d) / d.size
