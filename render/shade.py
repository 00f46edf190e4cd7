"""Per-sample lighting: sun (Lambert) + sky ambient, drone and car shadows, in linear light.

The work is done by the compiled kernel :func:`render._kernel.shade_samples`;
:func:`shade_points` calls it for world points on the ground or the board (used by
tests to check it against the numpy references :class:`~render.geometry.DroneShadow`
and :class:`~render.geometry.CarBox`).
"""

from __future__ import annotations

import numpy as np

from ._kernel import shade_samples
from .geometry import SUN_DIAMETER_RAD, CarBox, DroneShadow, T_world_camera, sun_direction
from .params import SceneParams

__all__ = ["SKY_RADIANCE", "SKY_GRADIENT", "HAZE_M", "CAR_DIRECT", "shade_rays", "shade_points"]

SKY_RADIANCE = 0.9  #: horizon sky, relative to a white surface in full sun
SKY_GRADIENT = 0.45  #: the zenith's sky is this much darker than the horizon's
HAZE_M = 1500.0     #: distance over which the ground fades (1 - 1/e) into the horizon's haze
CAR_DIRECT = 0.5    #: the car's sides and roof edges: share of the direct sun they get (approximate normals)


def shade_rays(p: SceneParams, albedo: np.ndarray, cls: np.ndarray, rays_c: np.ndarray, depth: np.ndarray,
               axis_cos: np.ndarray, *, haze: bool = True, boxes=()) -> np.ndarray:
    """Radiance (linear; 1.0 = white in full sun) for samples given as camera rays with class and face depth.

    The car's box shades the ground; ``boxes`` (``scene.shadow_box`` rows: the clutter of the scene) shade the
    ground and the board."""
    T = T_world_camera(p)
    drone, car = DroneShadow(p), CarBox(p)
    car_row = [car.c[0], car.c[1], car.R[0, 0], car.R[0, 1], car.R[1, 0], car.R[1, 1], car.half[0], car.half[1],
               float(car.top)]
    shadow_boxes = np.array([car_row, *boxes], np.float64).reshape(-1, 9)
    n = len(albedo)
    L = np.empty(n)
    shadow = np.empty(n)
    shade_samples(np.ascontiguousarray(albedo, dtype=np.float64), np.ascontiguousarray(cls, dtype=np.int8),
                  np.ascontiguousarray(rays_c, dtype=np.float64), np.ascontiguousarray(depth, dtype=np.float64),
                  np.ascontiguousarray(axis_cos, dtype=np.float64), T[:3, :3].copy(), T[:3, 3].copy(),
                  float(p.board_height_m), sun_direction(p), float(p.ambient), SKY_RADIANCE, CAR_DIRECT,
                  bool(p.drone_shadow), drone.o, drone.R, drone.motors, drone.body_r, drone.arm_r, drone.motor_r,
                  float(np.linalg.norm(drone.motors[0]) + drone.motor_r), SUN_DIAMETER_RAD, shadow_boxes,
                  HAZE_M if haze else 0.0, SKY_GRADIENT, float(p.board_gloss), L, shadow)
    return L


def shade_points(p: SceneParams, P_world: np.ndarray, cls: np.ndarray, *, haze: bool = False, boxes=()) -> np.ndarray:
    """Radiance of white (albedo 1) ground (cls 0) or board (cls 1) points seen from the camera of ``p`` (without
    the distance haze unless ``haze``; ``boxes`` as in :func:`shade_rays`)."""
    T = T_world_camera(p)
    d = np.asarray(P_world, dtype=np.float64) - T[:3, 3]
    rays_c = d @ T[:3, :3]
    rays_c /= np.linalg.norm(rays_c, axis=1, keepdims=True)
    n = len(rays_c)
    return shade_rays(p, np.ones(n), np.asarray(cls), rays_c, np.zeros(n), np.ones(n), haze=haze, boxes=boxes)
