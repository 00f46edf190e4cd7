"""Bilinear sampling of gray images at arbitrary points, the same on every OpenCV version.

``cv2.remap`` with ``INTER_LINEAR`` changed between OpenCV 4 (weights rounded to 1/32) and OpenCV 5 (single-precision
weights): a patch sampled from the same frame differs by a gray level at about one pixel in twenty. The detector's
patches and the renderer's lens warp sample through ``remap_linear`` instead, so that a frame gives the same
bytes and the same detections whichever OpenCV is installed. Its arithmetic is OpenCV 5's.
"""

from __future__ import annotations

import numpy as np

from ._kernels import remap_linear as _remap_linear

__all__ = ["remap_linear"]

_BORDERS = ("replicate", "constant")


def remap_linear(img: np.ndarray, map_x: np.ndarray, map_y: np.ndarray, *, border: str = "replicate") -> np.ndarray:
    """Sample a gray ``uint8`` image bilinearly at ``(map_x[i, j], map_y[i, j])`` (pixel coordinates).

    Parameters
    ----------
    img : ndarray
        ``(H, W)`` ``uint8`` image (any strides).
    map_x, map_y : ndarray
        Sample coordinates, one shape (any number of dimensions; ``float32``, or converted to it).
    border : {"replicate", "constant"}, keyword-only
        Neighbours outside the image take the nearest edge pixel, or 0. A NaN coordinate counts as outside.

    Returns
    -------
    ndarray
        ``uint8`` samples of ``map_x``'s shape, rounded half to even: equal to
        ``cv2.remap(img, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)`` (or
        ``BORDER_CONSTANT`` with 0) of OpenCV 5.

    Examples
    --------
    >>> import numpy as np
    >>> img = np.array([[0, 100], [200, 255]], np.uint8)
    >>> remap_linear(img, np.array([[0.5, 1.0]], np.float32), np.array([[0.5, 0.0]], np.float32)).tolist()
    [[139, 100]]
    """
    if not isinstance(img, np.ndarray) or img.dtype != np.uint8 or img.ndim != 2:
        raise TypeError(f"img must be a 2-D uint8 array, got {getattr(img, 'dtype', type(img).__name__)} "
                        f"of {getattr(img, 'ndim', '?')} dimensions")
    if img.size == 0:
        raise ValueError(f"img must have pixels, got shape {img.shape}")
    if border not in _BORDERS:
        raise ValueError(f"border must be one of {_BORDERS}, got {border!r}")
    mx = np.ascontiguousarray(map_x, dtype=np.float32)
    my = np.ascontiguousarray(map_y, dtype=np.float32)
    if mx.shape != my.shape:
        raise ValueError(f"map_x and map_y must have one shape, got {mx.shape} and {my.shape}")
    shape = mx.shape
    out = np.empty(shape, np.uint8)
    if mx.size:
        cols = shape[-1] if mx.ndim else 1
        _remap_linear(img, mx.reshape(-1, cols), my.reshape(-1, cols), out.reshape(-1, cols), border == "replicate")
    return out
