"""Compiled per-sample shading (numba): hit point, sun, sky, drone and car shadows."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["shade_samples", "GLOSS_EXPONENT"]

GLOSS_EXPONENT = 40.0  #: sharpness of the board's specular lobe (Phong exponent)


@njit(cache=True, nogil=True)
def _drone_inside(qx, qy, motors, body_r, arm_r, motor_r):  # pragma: no cover - compiled
    d = body_r - math.hypot(qx, qy)
    for k in range(motors.shape[0]):
        mx, my = motors[k, 0], motors[k, 1]
        mm = mx * mx + my * my
        t = (qx * mx + qy * my) / mm
        t = min(max(t, 0.0), 1.0)
        d = max(d, arm_r - math.hypot(qx - t * mx, qy - t * my))
        d = max(d, motor_r - math.hypot(qx - mx, qy - my))
    return d


@njit(cache=True, nogil=True)
def shade_samples(albedo, cls, rays_c, depth, axis_cos, Rwc, origin, board_h, sun, ambient, sky, car_direct,
                  drone_on, d_o, d_R, motors, body_r, arm_r, motor_r, reach, sun_diam,
                  boxes, haze_m, sky_gradient, gloss, out_L, out_shadow):  # pragma: no cover
    n = albedo.shape[0]
    cos_i = max(sun[2], 0.0)
    horizon = sky * (cos_i + ambient)  # the sky at the horizon, and the haze that distant ground fades into
    dn0, dn1, dn2 = d_R[0, 2], d_R[1, 2], d_R[2, 2]
    denom = sun[0] * dn0 + sun[1] * dn1 + sun[2] * dn2
    for i in range(n):
        c = cls[i]
        rx = Rwc[0, 0] * rays_c[i, 0] + Rwc[0, 1] * rays_c[i, 1] + Rwc[0, 2] * rays_c[i, 2]
        ry = Rwc[1, 0] * rays_c[i, 0] + Rwc[1, 1] * rays_c[i, 1] + Rwc[1, 2] * rays_c[i, 2]
        rz = Rwc[2, 0] * rays_c[i, 0] + Rwc[2, 1] * rays_c[i, 1] + Rwc[2, 2] * rays_c[i, 2]
        if c == 3:  # brightest at the horizon, darker towards the zenith
            out_L[i] = horizon * (1.0 - sky_gradient * min(max(rz, 0.0), 1.0))
            out_shadow[i] = 0.0
            continue
        t = depth[i] / max(axis_cos[i], 1e-6)
        if c == 0 and rz < -1e-9:
            t = (0.0 - origin[2]) / rz
        elif c == 1 and rz < -1e-9:
            t = (board_h - origin[2]) / rz
        px = origin[0] + t * rx
        py = origin[1] + t * ry
        pz = origin[2] + t * rz
        if c == 2:
            direct = car_direct * cos_i + 0.2
        else:
            direct = cos_i
        frac = 0.0
        if drone_on and c != 2 and abs(denom) > 1e-9:
            tt = ((d_o[0] - px) * dn0 + (d_o[1] - py) * dn1 + (d_o[2] - pz) * dn2) / denom
            if tt > 0:
                qx0 = px + tt * sun[0] - d_o[0]
                qy0 = py + tt * sun[1] - d_o[1]
                qz0 = pz + tt * sun[2] - d_o[2]
                qx = qx0 * d_R[0, 0] + qy0 * d_R[1, 0] + qz0 * d_R[2, 0]
                qy = qx0 * d_R[0, 1] + qy0 * d_R[1, 1] + qz0 * d_R[2, 1]
                w = max(tt * sun_diam, 1e-4)
                if math.hypot(qx, qy) < reach + w:
                    inside = _drone_inside(qx, qy, motors, body_r, arm_r, motor_r)
                    frac = min(max(0.5 + inside / w, 0.0), 1.0)
        blocked = False
        if (c == 0 or c == 1) and sun[2] > 0:
            # slab tests against the shadow boxes, each in its own frame: the car's (row 0) on the ground only,
            # the clutter's on the ground and the board
            for k in range(0 if c == 0 else 1, boxes.shape[0]):
                lx = (px - boxes[k, 0]) * boxes[k, 2] + (py - boxes[k, 1]) * boxes[k, 4]
                ly = (px - boxes[k, 0]) * boxes[k, 3] + (py - boxes[k, 1]) * boxes[k, 5]
                lz = pz
                sx = sun[0] * boxes[k, 2] + sun[1] * boxes[k, 4]
                sy = sun[0] * boxes[k, 3] + sun[1] * boxes[k, 5]
                sz = sun[2]
                tmin, tmax = 1e-4, 1e9
                ok = True
                for (q, d, lo, hi) in ((lx, sx, -boxes[k, 6], boxes[k, 6]), (ly, sy, -boxes[k, 7], boxes[k, 7]),
                                       (lz, sz, 0.0, boxes[k, 8])):
                    if abs(d) < 1e-12:
                        if q < lo or q > hi:
                            ok = False
                    else:
                        a = (lo - q) / d
                        b = (hi - q) / d
                        if a > b:
                            a, b = b, a
                        tmin = max(tmin, a)
                        tmax = min(tmax, b)
                if ok and tmax >= tmin:
                    blocked = True
                    break
        lit = 0.0 if blocked else direct * (1.0 - frac)
        L = albedo[i] * (lit + ambient)
        if c == 1 and gloss > 0.0 and sun[2] > 0 and not blocked:  # no glare where a thing shades the board
            # the board's paint reflects the sun: mirror direction (-sx, -sy, sz) against the view (-ray)
            m = -(-sun[0] * rx - sun[1] * ry + sun[2] * rz)
            if m > 0:
                L += gloss * (1.0 - frac) * m ** GLOSS_EXPONENT
        fade = 1.0 - math.exp(-t / haze_m) if haze_m > 0 else 0.0  # aerial perspective: far ground fades to haze
        out_L[i] = L * (1.0 - fade) + horizon * fade
        out_shadow[i] = frac
