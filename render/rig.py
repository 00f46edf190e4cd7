"""The cube-face rig: for every (supersampled) output pixel, its ray and where to read it in the face atlas."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

import fisheye

__all__ = ["FACES", "FACE_PX_PER_PIXEL", "Rig", "face_sizes", "rig_for"]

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


#: the faces' resolution when a scene leaves it to the camera (``face_sizes``): face pixels per output pixel along
#: the direction a face samples most coarsely, at the 90th percentile of the output pixels it serves within
#: ``_SIZED_WITHIN_DEG`` off-axis. A face coarser than the camera blurs the pattern beyond the lens and sensor (a
#: 320 px side face gave 0.56 face px per output pixel 75-85 deg off-axis on the default camera)
FACE_PX_PER_PIXEL = 1.5
_SIZED_WITHIN_DEG = 80.0
_FACE_STEP, _FACE_MAX = 64, 2048


def _tangent_plane(rays: np.ndarray, face: np.ndarray) -> np.ndarray:
    loc = rays @ face
    with np.errstate(divide="ignore", invalid="ignore"):
        return loc[:, :2] / loc[:, 2:3]


@lru_cache(maxsize=8)
def face_sizes(camera: fisheye.CameraModel, *, per_pixel: float = FACE_PX_PER_PIXEL) -> tuple[int, int]:
    """The front and side face sizes (px) at which the rig samples a camera at ``per_pixel`` face pixels per
    output pixel or finer.

    A face of side ``S`` has ``S / 2`` pixels per unit of its tangent plane; an output pixel spans ``J`` of that
    plane (the Jacobian of the tangent coordinates of its ray, by central differences of ``camera.unproject``),
    so along its most squeezed direction it covers ``S / 2 * sigma_min(J)`` face pixels. Each face's size is the
    90th percentile of ``2 * per_pixel / sigma_min(J)`` over the output pixels it serves within 80 degrees
    off-axis (beyond that a fisheye's edge would ask for faces of thousands of pixels), rounded up to a multiple
    of 64 and at most 2048; the side faces share the largest of theirs.

    Parameters
    ----------
    camera : fisheye.CameraModel
        The camera the rig renders for.
    per_pixel : float, optional
        Face pixels per output pixel.

    Returns
    -------
    tuple of int
        ``(front_px, side_px)``.
    """
    if not (isinstance(per_pixel, (int, float)) and 0.25 <= per_pixel <= 8):
        raise ValueError(f"per_pixel must be a number in [0.25, 8], got {per_pixel!r}")
    W, H = camera.size
    uu, vv = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    px = np.column_stack([uu.ravel(), vv.ravel()])
    e = 0.5
    r0 = camera.unproject(px)
    probes = [camera.unproject(px + d) for d in ((e, 0.0), (-e, 0.0), (0.0, e), (0.0, -e))]
    ok = np.isfinite(r0).all(axis=1)
    for r in probes:
        ok &= np.isfinite(r).all(axis=1)
    z = np.where(ok, r0[:, 2], 1.0)
    ok &= np.degrees(np.arccos(np.clip(z, -1.0, 1.0))) <= _SIZED_WITHIN_DEG
    names = list(FACES)
    best = np.argmax(np.stack([np.where(ok, np.nan_to_num(r0) @ FACES[n][:, 2], -2.0) for n in names], axis=1), axis=1)
    need = {}
    for i, n in enumerate(names):
        sel = ok & (best == i)
        if not sel.any():
            continue
        t = [_tangent_plane(r[sel], FACES[n]) for r in probes]
        J = np.stack([(t[0] - t[1]) / (2 * e), (t[2] - t[3]) / (2 * e)], axis=2)  # (N, 2, 2): d(tangent) / d(px)
        smin = np.linalg.svd(J, compute_uv=False)[:, -1]
        fine = np.isfinite(smin) & (smin > 0)
        if fine.any():
            need[n] = float(np.quantile(2.0 * per_pixel / smin[fine], 0.9))

    def size(v: float | None) -> int:
        if v is None:
            return _FACE_STEP
        return int(min(_FACE_MAX, max(_FACE_STEP, _FACE_STEP * math.ceil(v / _FACE_STEP))))

    sides = [v for n, v in need.items() if n != "front"]
    return size(need.get("front")), size(max(sides) if sides else None)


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
