"""The fisheye renderer: five cube faces with pyrender, resampled through the camera model."""

from __future__ import annotations

import os

import cv2
import numpy as np

import fisheye

from .effects import apply_camera
from .labels import make_label
from .params import SceneParams
from .rig import FACES, face_sizes, rig_for
from .scene import build_scene, decode_classes
from .geometry import T_world_camera
from .shade import shade_rays

__all__ = ["Renderer", "render", "RenderUnavailable", "check_rendering"]

_GL_HINT = ("rendering needs OpenGL through EGL: install the Debian packages libegl1 libgl1 libgl1-mesa-dri "
            "(apt-get install -y libegl1 libgl1-mesa-dri) and set PYOPENGL_PLATFORM=egl; "
            "and the Python extra: pip install 'crossdet[render]'")


class RenderUnavailable(RuntimeError):
    """OpenGL/EGL (or pyrender) is missing; the message says what to install."""


_FLIP = np.diag([1.0, -1.0, -1.0, 1.0])  # OpenCV camera axes -> OpenGL camera axes


class Renderer:
    """One offscreen OpenGL context (keep one per process) and the render loop."""

    def __init__(self) -> None:
        os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
        try:
            import pyrender
        except Exception as exc:  # ImportError, or OpenGL failing at import
            raise RenderUnavailable(f"{_GL_HINT} ({type(exc).__name__}: {exc})") from None
        self._pyrender = pyrender
        try:
            self._r = pyrender.OffscreenRenderer(256, 256)
        except Exception as exc:
            raise RenderUnavailable(f"{_GL_HINT} ({type(exc).__name__}: {exc})") from None

    def close(self) -> None:
        self._r.delete()

    def _faces(self, scene, T_wc: np.ndarray, rig) -> tuple[np.ndarray, np.ndarray]:
        """Render the used faces into one atlas (RGB, depth)."""
        pr = self._pyrender
        rows, cols = rig.atlas_shape
        color = np.zeros((rows, cols, 3), np.uint8)
        depth = np.zeros((rows, cols), np.float32)
        cam = pr.PerspectiveCamera(yfov=np.pi / 2, aspectRatio=1.0, znear=0.1, zfar=8000.0)
        node = scene.add(cam, pose=np.eye(4))
        for name in rig.faces_used:
            S = rig.sizes[name]
            pose = np.eye(4)
            pose[:3, :3] = T_wc[:3, :3] @ FACES[name]
            pose[:3, 3] = T_wc[:3, 3]
            scene.set_pose(node, pose @ _FLIP)
            self._r.viewport_width = S
            self._r.viewport_height = S
            c, d = self._r.render(scene, flags=pr.RenderFlags.FLAT)
            o = rig.offsets[name]
            color[o:o + S, :S] = c
            depth[o:o + S, :S] = d
        scene.remove_node(node)
        return color, depth

    def render(self, params: SceneParams | None = None, camera: fisheye.CameraModel | None = None):
        """Render one frame; returns ``(image, label)`` (see :func:`render.render`)."""
        p = params or SceneParams()
        if not isinstance(p, SceneParams):
            raise TypeError(f"params must be a render.SceneParams, got {type(p).__name__}")
        cam = camera or fisheye.default_camera()
        if not isinstance(cam, fisheye.CameraModel):
            raise TypeError(f"camera must be a fisheye camera model, got {type(cam).__name__}")
        front, side = face_sizes(cam)
        rig = rig_for(cam, p.supersample, int(p.face_px or front), int(p.side_face_px or side))
        boxes: list = []
        scene, placed = build_scene(p, shadow_boxes=boxes)
        T = T_world_camera(p)
        color, depth = self._faces(scene, T, rig)
        # the lens warp of the atlas: OpenCV 5's bilinear arithmetic on any OpenCV (``fisheye.remap_linear``), so that
        # a spec and seed give the same bytes whichever is installed
        albedo = fisheye.remap_linear(color[..., 0], rig.map_x, rig.map_y, border="constant").astype(np.float32) / 255.0
        albedo = albedo ** 2.2
        cls = cv2.remap(decode_classes(color[..., 1:3]), rig.map_x, rig.map_y, cv2.INTER_NEAREST)
        zf = cv2.remap(depth, rig.map_x, rig.map_y, cv2.INTER_NEAREST)
        Hs, Ws = albedo.shape
        L = shade_rays(p, albedo.ravel(), cls.ravel(), rig.rays.reshape(-1, 3), zf.ravel(), rig.axis_cos,
                       boxes=boxes)
        L = L.reshape(Hs, Ws)
        ss = p.supersample
        L = (L * rig.valid_weights).reshape(Hs // ss, ss, Ws // ss, ss).mean(axis=(1, 3))
        valid, theta = rig.pixel_valid, rig.pixel_theta  # the rig's own: the same every frame (cached)
        rng = np.random.default_rng([p.seed, 11])
        blur = motion_blur(p, cam)
        img, gain = apply_camera(L, valid, theta, p, rng, blur=blur)
        if p.color:
            tint = {"sand": (0.85, 0.97, 1.08), "concrete": (1.0, 1.0, 1.0), "dry_grass": (0.8, 1.02, 1.08),
                    "gravel": (0.98, 1.0, 1.02)}.get(p.ground, (1.02, 1.0, 0.98))
            img = np.clip(img[..., None] * np.array(tint)[None, None, :], 0, 255).astype(np.uint8)
        label = make_label(p, cam, exposure=gain, distractors=placed, shadow_boxes=boxes)
        label["blur_px"], label["blur_angle_deg"] = float(blur[0]), float(blur[1])
        return img, label


def motion_blur(p: SceneParams, camera) -> tuple[float, float]:
    """(length px, angle deg) of the blur: fixed ``blur_px``, or the board centre's image motion while the
    shutter is open (``exposure_time_s``) given the drone's and the car's velocities."""
    if p.blur_px > 0 or p.exposure_time_s <= 0:
        return float(p.blur_px), float(p.blur_angle_deg)
    from .labels import project_world

    T = T_world_camera(p)
    c = np.array([p.car_x_m, p.car_y_m, p.board_height_m])
    rel = np.array([p.car_velocity_mps[0], p.car_velocity_mps[1], 0.0]) - np.array(p.drone_velocity_mps)
    half = rel * p.exposure_time_s / 2
    a, b = project_world(camera, T, np.array([c - half, c + half]))
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        return 0.0, 0.0
    d = b - a
    return float(np.hypot(*d)), float(np.degrees(np.arctan2(d[1], d[0])))


_RENDERER: Renderer | None = None


def check_rendering() -> None:
    """Open this process's shared OpenGL context now (the one :func:`render` uses), so that a missing OpenGL/EGL
    is reported before any work.

    Raises
    ------
    RenderUnavailable
        No OpenGL/EGL; the message names the Debian packages to install.
    """
    global _RENDERER
    if _RENDERER is None:
        _RENDERER = Renderer()


def render(params: SceneParams | None = None, camera: fisheye.CameraModel | None = None):
    """Render a labelled frame.

    Parameters
    ----------
    params : SceneParams, optional
        The scene; default ``SceneParams()`` (nadir, 5 m above the board).
    camera : fisheye.CameraModel, optional
        Default :func:`fisheye.default_camera`.

    Returns
    -------
    image : ndarray
        HxW uint8 gray (or HxWx3 BGR with ``params.color``).
    label : dict
        Exact labels from the geometry (``center_px``, ``in_view``, ellipses, poses, ...).

    Raises
    ------
    RenderUnavailable
        No OpenGL/EGL; the message names the Debian packages to install.
    """
    check_rendering()
    return _RENDERER.render(params, camera)
