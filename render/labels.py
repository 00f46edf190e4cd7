"""Exact labels from geometry (never from the image)."""

from __future__ import annotations

import cv2
import numpy as np

import fisheye

from .geometry import DroneShadow, T_world_body, T_world_camera, board_center, rot_z, sun_direction
from .params import SceneParams

__all__ = ["make_label", "project_world"]



def project_world(camera: fisheye.CameraModel, T_wc: np.ndarray, P: np.ndarray) -> np.ndarray:
    """World points (N, 3) -> pixels (N, 2) (NaN beyond the lens's range)."""
    T_cw = np.linalg.inv(T_wc)
    Pc = P @ T_cw[:3, :3].T + T_cw[:3, 3]
    return camera.project(Pc)


def _ellipse(px: np.ndarray):
    if not np.isfinite(px).all():
        return None
    (cx, cy), (w, h), a = cv2.fitEllipse(px.astype(np.float32))
    return {"center": [float(cx), float(cy)], "axes": [float(w), float(h)], "angle_deg": float(a)}


def _on_board(p: SceneParams, c: np.ndarray, local: np.ndarray, Rc: np.ndarray) -> np.ndarray:
    """World points of board-local points (x, y along the board's axes), lowered where the board is bent."""
    from .scene import board_sag

    pts = local.copy()
    pts[:, 2] = -board_sag(local[:, 0], p)
    return c + pts @ Rc.T


def _glare(p: SceneParams, T: np.ndarray, c: np.ndarray) -> float:
    """The board's specular radiance toward the camera at the pattern's centre (the kernel's term, 0 without
    gloss): above about 0.1 it washes the ring out."""
    from ._kernel import GLOSS_EXPONENT

    s = sun_direction(p)
    if p.board_gloss <= 0 or s[2] <= 0:
        return 0.0
    v = T[:3, 3] - c
    v = v / np.linalg.norm(v)
    m = float(np.dot([-s[0], -s[1], s[2]], v))
    return float(p.board_gloss * max(m, 0.0) ** GLOSS_EXPONENT)


def _disc(c: np.ndarray, radius: float) -> np.ndarray:
    """800 points spread evenly over the disc of ``radius`` around ``c`` (horizontal)."""
    rr, aa = np.meshgrid(np.sqrt(np.linspace(0.0025, 1, 20)) * radius, np.linspace(0, 2 * np.pi, 40, endpoint=False))
    return c + np.column_stack([rr.ravel() * np.cos(aa.ravel()), rr.ravel() * np.sin(aa.ravel()), np.zeros(rr.size)])


def make_label(p: SceneParams, camera: fisheye.CameraModel, *, exposure: float, distractors: list,
               shadow_boxes=()) -> dict:
    """The label of a frame, from the scene geometry and the camera model only (see README: dataset format);
    ``shadow_boxes`` are the clutter's (``scene.shadow_box``), for ``clutter_shadow_on_pattern``."""
    T = T_world_camera(p)
    c = board_center(p)
    Rc = rot_z(np.radians(p.car_heading_deg))
    has = p.pattern == "mbzirc"
    spec = p.pattern_spec
    RING_OUTER_M, RING_INNER_M, BAR_HALF_M = spec.ring_outer_m / 2, spec.ring_inner_m / 2, spec.bar_length_m / 2
    a = np.linspace(0, 2 * np.pi, 180, endpoint=False)
    circle = np.column_stack([np.cos(a), np.sin(a), np.zeros_like(a)])
    outer = project_world(camera, T, _on_board(p, c, RING_OUTER_M * circle, Rc))
    inner = project_world(camera, T, _on_board(p, c, RING_INNER_M * circle, Rc))
    center = project_world(camera, T, c[None])[0]
    in_img_outer = np.isfinite(outer).all(axis=1) & camera.in_image(np.nan_to_num(outer, nan=-1e9))
    center_ok = bool(np.isfinite(center).all() and camera.in_image(center[None])[0])
    if not has:
        in_view = "none"
    elif in_img_outer.all():
        in_view = "full"
    elif in_img_outer.any() or center_ok:
        in_view = "partial"
    else:
        in_view = "none"
    diag = np.array([[1, 1, 0], [-1, -1, 0], [1, -1, 0], [-1, 1, 0]]) / np.sqrt(2) * BAR_HALF_M
    bars = project_world(camera, T, _on_board(p, c, diag, Rc))
    oe = _ellipse(outer) if has and np.isfinite(outer).all() else None
    ie = _ellipse(inner) if has and np.isfinite(inner).all() else None
    # fraction of the pattern disc in the drone's shadow
    shadow = 0.0
    if has and p.drone_shadow:
        disc = _disc(c, RING_OUTER_M)
        shadow = float(DroneShadow(p).fraction(disc, sun_direction(p)).mean())
    clutter_shadow = 0.0  # fraction of the pattern disc in the shadow of a piece of clutter
    if has and len(shadow_boxes) and sun_direction(p)[2] > 0:
        from .shade import shade_points

        disc = _disc(c, RING_OUTER_M)
        board = np.ones(len(disc), np.int8)
        lit = shade_points(p, disc, board)
        clutter_shadow = float((shade_points(p, disc, board, boxes=shadow_boxes) < lit - 1e-9).mean())
    return {
        "center_px": [float(center[0]), float(center[1])] if p.pattern != "none" and center_ok else None,
        "in_view": in_view,
        "ring_outer_ellipse": oe,
        "ring_inner_ellipse": ie,
        "ring_diameter_px": None if oe is None else float(max(oe["axes"])),
        "ring_in_view_fraction": float(in_img_outer.mean()) if has else 0.0,
        "pattern_spec": spec.to_dict(),
        "cross_bars_px": None if not has or not np.isfinite(bars).all() else
        [[bars[0].tolist(), bars[1].tolist()], [bars[2].tolist(), bars[3].tolist()]],
        "camera_height_m": float(p.camera_height_m),
        "height_above_board_m": float(p.height_above_board_m),
        "T_world_camera": T.tolist(),
        "T_world_body": T_world_body(p).tolist(),
        "board_center_world": c.tolist(),
        "has_pattern": has,
        "sun_elevation_deg": float(p.sun_elevation_deg),
        "sun_azimuth_deg": float(p.sun_azimuth_deg),
        "shadow_on_pattern": shadow,
        "clutter_shadow_on_pattern": clutter_shadow,
        "drone_shadow": bool(p.drone_shadow),
        "ground": p.ground,
        "distractors": distractors,
        "clutter": sorted({d["kind"] for d in distractors if d["kind"] in p.clutter}),
        "car_model": p.car_model,
        "glare_on_pattern": _glare(p, T, c) if has else 0.0,
        "off_axis_deg": float(np.degrees(np.arccos(np.clip(
            (np.linalg.inv(T) @ np.append(c, 1))[2] / np.linalg.norm((np.linalg.inv(T) @ np.append(c, 1))[:3]), -1, 1)))),
        "exposure": float(exposure),
        "noise": {"read": float(p.noise), "photons": float(p.photons)},
        "blur_px": float(p.blur_px),
        "seed": int(p.seed),
        "params": p.to_dict(),
    }
