"""pyrender scene of the arena: textured ground, lane lines, car with the board, distractors.

Everything is drawn unlit (``RenderFlags.FLAT``): the faces carry albedo
(stored as ``albedo ** (1/2.2)`` for dark precision) in R and G and a surface
class in B. Lighting and shadows are added per sample in :mod:`render.shade`,
where the geometry is known exactly.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .geometry import CAR_SIZE_M, rot_z
from .params import SceneParams
from .textures import BOARD_M, cross_texture, ground_texture, pattern_texture, ring_texture

__all__ = ["CLASS_GROUND", "CLASS_BOARD", "CLASS_CAR", "CLASS_SKY", "CLASS_STEP", "build_scene", "encode"]

CLASS_GROUND, CLASS_BOARD, CLASS_CAR, CLASS_SKY = 0, 1, 2, 3
CLASS_STEP = 60
GROUND_TILE_M = 8.0
GROUND_EXTENT_M = 140.0


def encode(albedo: np.ndarray, cls: int) -> np.ndarray:
    """RGBA uint8 texture: R = G = albedo^(1/2.2), B = class * CLASS_STEP."""
    a = (np.clip(albedo, 0, 1) ** (1 / 2.2) * 255 + 0.5).astype(np.uint8)
    out = np.empty((*a.shape, 4), np.uint8)
    out[..., 0] = a
    out[..., 1] = a
    out[..., 2] = cls * CLASS_STEP
    out[..., 3] = 255
    return out


def _pr():
    import pyrender

    return pyrender


def _quad(center, R, w, h, z, tex, *, uv_repeat=(1.0, 1.0), color=None):
    """A horizontal textured rectangle (w along the rotated x axis)."""
    pyrender = _pr()
    hw, hh = w / 2, h / 2
    local = np.array([[-hw, -hh, 0], [hw, -hh, 0], [hw, hh, 0], [-hw, hh, 0]])
    pos = local @ R.T + [center[0], center[1], z]
    ur, vr = uv_repeat
    uv = np.array([[0, vr], [ur, vr], [ur, 0], [0, 0]], float)  # image row 0 at +y (north-up texture)
    idx = np.array([[0, 1, 2], [0, 2, 3]])
    if tex is not None:
        texture = pyrender.Texture(source=tex, source_channels="RGBA",
                                   sampler=pyrender.Sampler(wrapS=10497, wrapT=10497))
        mat = pyrender.MetallicRoughnessMaterial(baseColorTexture=texture, doubleSided=True)
        prim = pyrender.Primitive(positions=pos.astype(np.float32), texcoord_0=uv.astype(np.float32),
                                  indices=idx, material=mat)
    else:
        mat = pyrender.MetallicRoughnessMaterial(baseColorFactor=color, doubleSided=True)
        prim = pyrender.Primitive(positions=pos.astype(np.float32), indices=idx, material=mat)
    return pyrender.Mesh([prim])


def _box(center, R, size, z0, z1, color):
    import trimesh

    pyrender = _pr()
    box = trimesh.creation.box(extents=(size[0], size[1], z1 - z0))
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = [center[0], center[1], (z0 + z1) / 2]
    box.apply_transform(T)
    mat = pyrender.MetallicRoughnessMaterial(baseColorFactor=color, doubleSided=True)
    return pyrender.Mesh.from_trimesh(box, material=mat, smooth=False)


def _flat_color(albedo, cls):
    return [albedo ** (1 / 2.2), albedo ** (1 / 2.2), cls * CLASS_STEP / 255.0, 1.0]


@lru_cache(maxsize=16)
def _ground_tex(kind: str, tex_seed: int) -> np.ndarray:
    return encode(ground_texture(kind, np.random.default_rng(tex_seed)), CLASS_GROUND)


@lru_cache(maxsize=8)
def _board_tex(pattern: str, frame: bool) -> np.ndarray:
    return encode(pattern_texture(1024, pattern=pattern, frame=frame), CLASS_BOARD)


def _lane_lines(scene) -> None:
    """Figure-8 track: two 20 m circles, centres 55 m apart; 0.15 m white lines at both track edges."""
    pyrender = _pr()
    positions, faces = [], []
    for cx in (-27.5, 27.5):
        for radius in (17.0, 23.0):
            n = 160
            a = np.linspace(0, 2 * np.pi, n + 1)
            inner = np.column_stack([cx + (radius - 0.075) * np.cos(a), (radius - 0.075) * np.sin(a)])
            outer = np.column_stack([cx + (radius + 0.075) * np.cos(a), (radius + 0.075) * np.sin(a)])
            base = sum(len(p) for p in positions)
            pts = np.empty((2 * (n + 1), 3))
            pts[0::2, :2] = inner
            pts[1::2, :2] = outer
            pts[:, 2] = 0.02
            positions.append(pts)
            for k in range(n):
                i = base + 2 * k
                faces.append([i, i + 1, i + 3])
                faces.append([i, i + 3, i + 2])
    mat = pyrender.MetallicRoughnessMaterial(baseColorFactor=_flat_color(0.75, CLASS_GROUND), doubleSided=True)
    prim = pyrender.Primitive(positions=np.vstack(positions).astype(np.float32), indices=np.array(faces),
                              material=mat)
    scene.add(pyrender.Mesh([prim]))


def _distractors(scene, p: SceneParams, rng: np.random.Generator) -> list[dict]:
    """Ground-level look-alikes 2.5-7 m from the car, at seeded places; returns their positions."""
    placed = []
    for kind in p.distractors:
        r = rng.uniform(2.5, 7.0)
        a = rng.uniform(0, 2 * np.pi)
        x, y = p.car_x_m + r * np.cos(a), p.car_y_m + r * np.sin(a)
        R = rot_z(rng.uniform(0, 2 * np.pi))
        if kind == "ring":
            scene.add(_quad((x, y), R, BOARD_M, BOARD_M, 0.03, encode(ring_texture(512), CLASS_GROUND)))
        elif kind == "cross":
            scene.add(_quad((x, y), R, BOARD_M, BOARD_M, 0.035, encode(cross_texture(512), CLASS_GROUND)))
        elif kind == "board":
            scene.add(_quad((x, y), R, BOARD_M, BOARD_M, 0.04, encode(pattern_texture(512, pattern="none"), CLASS_GROUND)))
        elif kind == "tyre_marks":
            for k in range(3):
                off = rng.uniform(-1.0, 1.0)
                L = rng.uniform(3.0, 8.0)
                scene.add(_quad((x + off, y - off), R @ rot_z(rng.uniform(-0.2, 0.2)), L, 0.22, 0.045 + 0.005 * k, None,
                                color=_flat_color(0.03, CLASS_GROUND)))
        placed.append({"kind": kind, "xy": [float(x), float(y)]})
    return placed


def build_scene(p: SceneParams):
    """A pyrender.Scene for ``p`` (without cameras); returns (scene, distractor list)."""
    pyrender = _pr()
    scene = pyrender.Scene(bg_color=_flat_color(0.9, CLASS_SKY), ambient_light=[1.0, 1.0, 1.0])
    rng = np.random.default_rng([p.seed, 7])
    gx, gy = round(p.car_x_m / GROUND_TILE_M) * GROUND_TILE_M, round(p.car_y_m / GROUND_TILE_M) * GROUND_TILE_M
    rep = GROUND_EXTENT_M / GROUND_TILE_M
    scene.add(_quad((gx, gy), np.eye(3), GROUND_EXTENT_M, GROUND_EXTENT_M, 0.0, _ground_tex(p.ground, p.seed % 8),
                    uv_repeat=(rep, rep)))
    if p.lane_lines:
        _lane_lines(scene)
    Rc = rot_z(np.radians(p.car_heading_deg))
    scene.add(_box((p.car_x_m, p.car_y_m), Rc, CAR_SIZE_M, 0.0, p.board_height_m - 0.05, _flat_color(0.25, CLASS_CAR)))
    scene.add(_quad((p.car_x_m, p.car_y_m), Rc, BOARD_M, BOARD_M, p.board_height_m, _board_tex(p.pattern, p.board_frame)))
    placed = _distractors(scene, p, rng)
    return scene, placed
