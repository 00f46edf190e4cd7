"""The cube-face rig: for every (supersampled) output pixel, its ray and where to read it in the face atlas."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

import fisheye

__all__ = ["FACES", "Rig", "rig_for"]

# face frame (OpenCV axes) -> camera frame: columns x_f, y_f, z_f
FACES = {
    "front": np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1]], float).T,
    "right": np.array([[0, 0, -1], [0, 1, 0], [1, 0, 0]], float).T,
    "left": np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], float).T,
    "down": np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float).T,
    "up": np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float).T,
}


@dataclass
class Rig:
    camera: fisheye.CameraModel
    ss: int
    sizes: dict           #: face -> side length (px)
    offsets: dict         #: face -> atlas row offset
    atlas_shape: tuple    #: (rows, cols)
    rays: np.ndarray      #: (H*ss, W*ss, 3) unit rays, camera frame (NaN where invalid)
    valid: np.ndarray     #: (H*ss, W*ss) bool
    map_x: np.ndarray     #: float32 atlas coordinates for cv2.remap
    map_y: np.ndarray
    theta: np.ndarray     #: off-axis angle per sample (rad)
    axis_cos: np.ndarray  #: cos of the angle between a sample's ray and its face's axis (flat)
    faces_used: tuple

    @cached_property
    def valid_weights(self) -> np.ndarray:
        """``valid`` as float32 weights (the supersampled image is multiplied by it)."""
        out = self.valid.astype(np.float32)
        out.setflags(write=False)
        return out

    @cached_property
    def pixel_valid(self) -> np.ndarray:
        """Output pixels whose samples are mostly valid (the mean of ``valid`` over each pixel's samples > 0.5)."""
        H, W = self.valid.shape[0] // self.ss, self.valid.shape[1] // self.ss
        out = self.valid_weights.reshape(H, self.ss, W, self.ss).mean(axis=(1, 3)) > 0.5
        out.setflags(write=False)
        return out

    @cached_property
    def pixel_theta(self) -> np.ndarray:
        """Each output pixel's off-axis angle: the mean of its samples'."""
        H, W = self.theta.shape[0] // self.ss, self.theta.shape[1] // self.ss
        out = self.theta.reshape(H, self.ss, W, self.ss).mean(axis=(1, 3))
        out.setflags(write=False)
        return out


@lru_cache(maxsize=8)
def rig_for(camera: fisheye.CameraModel, ss: int, front_px: int, side_px: int) -> Rig:
    """Build (and cache) the sampling rig for a camera: sample rays, face choice, atlas coordinates."""
    W, H = camera.size
    offs = (np.arange(ss) + 0.5) / ss - 0.5
    us = (np.arange(W)[:, None] + offs[None, :]).ravel()
    vs = (np.arange(H)[:, None] + offs[None, :]).ravel()
    uu, vv = np.meshgrid(us, vs)
    rays = camera.unproject(np.column_stack([uu.ravel(), vv.ravel()]))
    valid = np.isfinite(rays).all(axis=1)
    r = np.where(valid[:, None], rays, [0.0, 0.0, 1.0])
    names = list(FACES)
    dots = np.stack([r @ FACES[n][:, 2] for n in names], axis=1)
    best = np.argmax(dots, axis=1)
    sizes = {n: (front_px if n == "front" else side_px) for n in names}
    used = tuple(n for i, n in enumerate(names) if np.any(best[valid] == i))
    offsets, row = {}, 0
    for n in used:
        offsets[n] = row
        row += sizes[n]
    cols = max(sizes[n] for n in used)
    mx = np.full(len(r), -1.0)
    my = np.full(len(r), -1.0)
    for i, n in enumerate(names):
        if n not in used:
            continue
        sel = (best == i) & valid
        loc = r[sel] @ FACES[n]  # coordinates in the face frame
        S = sizes[n]
        f = S / 2.0
        mx[sel] = f * loc[:, 0] / loc[:, 2] + S / 2.0 - 0.5
        my[sel] = f * loc[:, 1] / loc[:, 2] + S / 2.0 - 0.5 + offsets[n]
        # keep samples inside their own face (bilinear taps must not bleed into a neighbour)
        mx[sel] = np.clip(mx[sel], 0.0, S - 1.0)
        my[sel] = np.clip(my[sel], offsets[n], offsets[n] + S - 1.0)
    shape = (H * ss, W * ss)
    theta = np.arccos(np.clip(r[:, 2], -1, 1))
    axis_cos = np.ascontiguousarray(dots[np.arange(len(r)), best])
    return Rig(camera, ss, sizes, offsets, (row, cols), np.ascontiguousarray(r.reshape(*shape, 3)), valid.reshape(shape),
               mx.reshape(shape).astype(np.float32), my.reshape(shape).astype(np.float32),
               theta.reshape(shape), axis_cos, used)
