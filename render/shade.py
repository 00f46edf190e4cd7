"""Per-sample lighting: sun (Lambert) + sky ambient, drone and car shadows, in linear light."""

from __future__ import annotations

import numpy as np

from .geometry import CarBox, DroneShadow, sun_direction
from .params import SceneParams
from .scene import CLASS_BOARD, CLASS_CAR, CLASS_GROUND, CLASS_SKY

__all__ = ["shade", "SKY_RADIANCE"]

SKY_RADIANCE = 0.9  #: horizon sky, relative to a white surface in full sun


def world_points(rays_w: np.ndarray, origin: np.ndarray, cls: np.ndarray, p: SceneParams, depth_pts: np.ndarray):
    """Exact hit points: ground (z = 0) and board (z = board height) planes; car body from depth."""
    P = depth_pts.copy()
    for c, z in ((CLASS_GROUND, 0.0), (CLASS_BOARD, p.board_height_m)):
        sel = cls == c
        dz = rays_w[sel, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (z - origin[2]) / dz
        ok = t > 0
        pts = origin + t[:, None] * rays_w[sel]
        P[sel] = np.where(ok[:, None], pts, P[sel])
    return P


def shade(albedo: np.ndarray, cls: np.ndarray, P: np.ndarray, p: SceneParams) -> tuple[np.ndarray, np.ndarray]:
    """Radiance per sample (linear, 1.0 = white in full sun) and the drone-shadow fraction."""
    s = sun_direction(p)
    cos_i = max(s[2], 0.0)  # horizontal receivers
    direct = np.full(len(albedo), cos_i)
    direct[cls == CLASS_CAR] = 0.5 * cos_i + 0.2
    drone = np.zeros(len(albedo))
    if p.drone_shadow:
        recv = (cls == CLASS_GROUND) | (cls == CLASS_BOARD)
        drone[recv] = DroneShadow(p).fraction(P[recv], s)
    car = np.zeros(len(albedo), bool)
    g = cls == CLASS_GROUND
    if g.any():
        car[g] = CarBox(p).blocks(P[g], s)
    lit = direct * (1.0 - drone) * (~car)
    E = lit + p.ambient
    L = albedo * E
    L[cls == CLASS_SKY] = SKY_RADIANCE * (cos_i + p.ambient)
    return L, drone
