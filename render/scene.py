"""pyrender scene of the arena: textured ground to the horizon, lane lines, car with the board, distractors.

Everything is drawn unlit (``RenderFlags.FLAT``): the faces carry albedo
(stored as ``albedo ** (1/2.2)`` for dark precision) in R and a surface class
in G and B, as a corner of the (G, B) square (:data:`CLASS_CODES`). Lighting and shadows are added per sample in :mod:`render.shade`,
where the geometry is known exactly.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .geometry import CAR_SIZE_M, rot_z
from .params import SceneParams
from .textures import BOARD_M, cross_texture, ground_texture, pattern_texture, ring_texture

__all__ = ["CLASS_GROUND", "CLASS_BOARD", "CLASS_CAR", "CLASS_SKY", "CLASS_CODES", "build_scene", "decode_classes", "encode"]

CLASS_GROUND, CLASS_BOARD, CLASS_CAR, CLASS_SKY = 0, 1, 2, 3
#: (G, B) of each class (class = [G high] + 2 [B high]): the corners of a square, so that no mix of two classes' colours (an antialiased edge)
#: is a third class's colour
CLASS_CODES = np.array([[0, 0], [255, 0], [0, 255], [255, 255]], np.int16)
GROUND_TILE_M = 8.0
GROUND_EXTENT_M = 6000.0  #: the ground reaches 3 km in every direction: past the haze, to the horizon
CAR_UNDERSIDE_M = 0.01  #: the car box's bottom face above the ground: no two faces of the scene are coplanar


def encode(albedo: np.ndarray, cls: int) -> np.ndarray:
    """RGBA uint8 texture: R = albedo^(1/2.2), (G, B) = ``CLASS_CODES[cls]``."""
    a = (np.clip(albedo, 0, 1) ** (1 / 2.2) * 255 + 0.5).astype(np.uint8)
    out = np.empty((*a.shape, 4), np.uint8)
    out[..., 0] = a
    out[..., 1:3] = CLASS_CODES[cls]
    out[..., 3] = 255
    return out


def decode_classes(gb: np.ndarray, *, tol: int = 2) -> np.ndarray:
    """Surface classes (int8) from the rendered G and B channels (``(..., 2)`` uint8) of :func:`encode`'s faces.

    A pixel whose samples saw two surfaces holds a mix of their codes (multisampling averages them). Only pixels
    within ``tol`` of a class's code are read directly; every other pixel takes the class of the nearest such
    pixel, so a mixed pixel gets one of the classes around it, never a third one (the codes are the corners of a
    square: no mix of two is a third).

    Examples
    --------
    >>> import numpy as np
    >>> gb = np.zeros((1, 5, 2), np.uint8)
    >>> gb[0, 3:] = CLASS_CODES[CLASS_CAR]
    >>> gb[0, 2] = (CLASS_CODES[CLASS_GROUND] + CLASS_CODES[CLASS_CAR]) // 2  # half ground, half car
    >>> decode_classes(gb).tolist()
    [[0, 0, 0, 2, 2]]
    """
    g, b = np.asarray(gb)[..., 0], np.asarray(gb)[..., 1]
    hi_g, hi_b = g >= 128, b >= 128
    k = (hi_g.astype(np.int8) + 2 * hi_b.astype(np.int8)).astype(np.int8)  # the corner nearest to (g, b)
    pure = (np.where(hi_g, 255 - g, g) <= tol) & (np.where(hi_b, 255 - b, b) <= tol)
    if pure.all() or not pure.any():
        return k
    import cv2

    _, lab = cv2.distanceTransformWithLabels((~pure).astype(np.uint8), cv2.DIST_L2, 3,
                                             labelType=cv2.DIST_LABEL_PIXEL)
    of_label = np.zeros(int(lab.max()) + 1, np.int8)
    of_label[lab[pure]] = k[pure]
    return of_label[lab]


def _pr():
    import pyrender

    return pyrender


def _quad(center, R, w, h, z, tex, *, uv_repeat=(1.0, 1.0), color=None):
    """A horizontal textured rectangle (w along the rotated x axis), as one pyrender primitive."""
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
    return prim


def _box(center, R, size, z0, z1, color):
    """A box between heights ``z0`` and ``z1``, as a list of pyrender primitives."""
    import trimesh

    pyrender = _pr()
    box = trimesh.creation.box(extents=(size[0], size[1], z1 - z0))
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = [center[0], center[1], (z0 + z1) / 2]
    box.apply_transform(T)
    mat = pyrender.MetallicRoughnessMaterial(baseColorFactor=color, doubleSided=True)
    return list(pyrender.Mesh.from_trimesh(box, material=mat, smooth=False).primitives)


def _flat_color(albedo, cls):
    g, b = CLASS_CODES[cls] / 255.0
    return [albedo ** (1 / 2.2), float(g), float(b), 1.0]


@lru_cache(maxsize=64)  # every ground kind x 8 texture seeds: no texture is made twice in a run
def _ground_tex(kind: str, tex_seed: int) -> np.ndarray:
    return encode(ground_texture(kind, np.random.default_rng(tex_seed)), CLASS_GROUND)


@lru_cache(maxsize=8)
def _board_tex(pattern: str, frame: bool, spec, dirt: float = 0.0, dirt_seed: int = 0) -> np.ndarray:
    alb = pattern_texture(1024, pattern=pattern, frame=frame, spec=spec)
    if dirt > 0:  # stains and dust: blotches at a few scales, up to ``dirt`` darker
        from .textures import _noise

        n = _noise(np.random.default_rng([dirt_seed, 17]), 1024, ((128, 1.0), (32, 0.6), (8, 0.3)))
        alb = alb * (1 - dirt * np.clip((n - 0.5) / 2.0, 0, 1))
    return encode(alb, CLASS_BOARD)


def board_sag(x_local: np.ndarray, p: SceneParams) -> np.ndarray:
    """How far a point of the board at ``x_local`` (m, along the board's x axis from its centre) lies under the
    board's centre when the board is bent (``p.board_curvature_m`` at its edges)."""
    half = p.pattern_spec.board_m / 2
    return p.board_curvature_m * (np.asarray(x_local, float) / half) ** 2


def _curved_board(p: SceneParams, R: np.ndarray, tex: np.ndarray, segments: int = 24):
    """The board as a strip of ``segments`` quads bent about its y axis (``board_sag``)."""
    pyrender = _pr()
    half = p.pattern_spec.board_m / 2
    xs = np.linspace(-half, half, segments + 1)
    local = np.concatenate([np.column_stack([xs, np.full_like(xs, -half), -board_sag(xs, p)]),
                            np.column_stack([xs, np.full_like(xs, half), -board_sag(xs, p)])])
    pos = local @ R.T + [p.car_x_m, p.car_y_m, p.board_height_m]
    u = (xs + half) / (2 * half)
    uv = np.concatenate([np.column_stack([u, np.ones_like(u)]), np.column_stack([u, np.zeros_like(u)])])
    n = segments + 1
    idx = np.array([[k, k + 1, n + k + 1] for k in range(segments)] + [[k, n + k + 1, n + k] for k in range(segments)])
    texture = pyrender.Texture(source=tex, source_channels="RGBA", sampler=pyrender.Sampler(wrapS=33071, wrapT=33071))
    mat = pyrender.MetallicRoughnessMaterial(baseColorTexture=texture, doubleSided=True)
    return pyrender.Primitive(positions=pos.astype(np.float32), texcoord_0=uv.astype(np.float32), indices=idx,
                              material=mat)


@lru_cache(maxsize=1)
def _lane_geometry() -> tuple[np.ndarray, np.ndarray]:
    """The lane lines' vertices (float32) and triangles, the same every frame (made once per process)."""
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
            k = base + 2 * np.arange(n)
            faces.append(np.column_stack([k, k + 1, k + 3, k, k + 3, k + 2]).reshape(-1, 3))
    pos, idx = np.vstack(positions).astype(np.float32), np.vstack(faces)
    pos.setflags(write=False)
    idx.setflags(write=False)
    return pos, idx


def _lane_lines():
    """Figure-8 track: two 20 m circles, centres 55 m apart; 0.15 m white lines at both track edges."""
    pyrender = _pr()
    pos, idx = _lane_geometry()
    mat = pyrender.MetallicRoughnessMaterial(baseColorFactor=_flat_color(0.75, CLASS_GROUND), doubleSided=True)
    return pyrender.Primitive(positions=pos, indices=idx, material=mat)


def _distractors(prims: list, p: SceneParams, rng: np.random.Generator) -> list[dict]:
    """Ground-level look-alikes 2.5-7 m from the car, at seeded places, appended to ``prims``; returns their
    positions."""
    placed = []
    for kind in p.distractors:
        r = rng.uniform(2.5, 7.0)
        a = rng.uniform(0, 2 * np.pi)
        x, y = p.car_x_m + r * np.cos(a), p.car_y_m + r * np.sin(a)
        R = rot_z(rng.uniform(0, 2 * np.pi))
        if kind == "ring":
            prims.append(_quad((x, y), R, BOARD_M, BOARD_M, 0.03, encode(ring_texture(512), CLASS_GROUND)))
        elif kind == "cross":
            prims.append(_quad((x, y), R, BOARD_M, BOARD_M, 0.035, encode(cross_texture(512), CLASS_GROUND)))
        elif kind == "board":
            prims.append(_quad((x, y), R, BOARD_M, BOARD_M, 0.04, encode(pattern_texture(512, pattern="none"), CLASS_GROUND)))
        elif kind == "tyre_marks":
            for k in range(3):
                off = rng.uniform(-1.0, 1.0)
                L = rng.uniform(3.0, 8.0)
                prims.append(_quad((x + off, y - off), R @ rot_z(rng.uniform(-0.2, 0.2)), L, 0.22, 0.045 + 0.005 * k, None,
                                color=_flat_color(0.03, CLASS_GROUND)))
        placed.append({"kind": kind, "xy": [float(x), float(y)]})
    return placed


def _mesh(tm, albedo: float, cls: int) -> list:
    """A trimesh as pyrender primitives of one flat colour."""
    pyrender = _pr()
    mat = pyrender.MetallicRoughnessMaterial(baseColorFactor=_flat_color(albedo, cls), doubleSided=True)
    return list(pyrender.Mesh.from_trimesh(tm, material=mat, smooth=False).primitives)


def _placed(tm, x: float, y: float, z: float, yaw: float = 0.0):
    T = np.eye(4)
    T[:3, :3] = rot_z(yaw)
    T[:3, 3] = [x, y, z]
    tm.apply_transform(T)
    return tm


def shadow_box(x: float, y: float, yaw: float, half_x: float, half_y: float, top: float) -> np.ndarray:
    """The box a thing on the ground casts its shadow with: ``(cx, cy, R00, R01, R10, R11, half_x, half_y, top)``
    (``R`` its yaw's rotation in the ground plane; from the ground up to ``top``), as the shading kernel reads it.
    Round things get the square of the same area, a bush the box inside its ellipsoid."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([x, y, c, -s, s, c, half_x, half_y, top], np.float64)


def _clutter(prims: list, p: SceneParams, rng: np.random.Generator, boxes: list | None = None) -> list[dict]:
    """Things standing 3-25 m from the car, 2-5 of each kind of ``p.clutter``, at seeded places (shaded as the car
    is, from the depth buffer). Each but the flat boards casts a shadow: its box in ``boxes`` (``shadow_box``)."""
    import trimesh

    placed = []
    boxes = [] if boxes is None else boxes
    for kind in p.clutter:
        for _ in range(int(rng.integers(2, 6))):
            r, a, yaw = rng.uniform(3.0, 25.0), rng.uniform(0, 2 * np.pi), rng.uniform(0, 2 * np.pi)
            x, y = p.car_x_m + r * np.cos(a), p.car_y_m + r * np.sin(a)
            if kind == "poles":
                h = rng.uniform(3.0, 6.0)
                prims += _mesh(_placed(trimesh.creation.cylinder(0.06, h, sections=12), x, y, h / 2), 0.35, CLASS_CAR)
                boxes.append(shadow_box(x, y, 0.0, 0.053, 0.053, h))  # the square of the disc's area
            elif kind == "cones":
                prims += _mesh(_placed(trimesh.creation.cone(0.18, 0.7, sections=16), x, y, CAR_UNDERSIDE_M),
                               rng.uniform(0.4, 0.6), CLASS_CAR)
                boxes.append(shadow_box(x, y, 0.0, 0.08, 0.08, 0.45))  # the cone's middle third, its mean width
            elif kind == "bushes":
                rad = rng.uniform(0.4, 1.2)
                sy = rng.uniform(0.7, 1.2)
                b = trimesh.creation.icosphere(subdivisions=2, radius=rad)
                b.apply_scale([1.0, sy, 0.7])
                prims += _mesh(_placed(b, x, y, 0.6 * rad), rng.uniform(0.06, 0.15), CLASS_CAR)
                boxes.append(shadow_box(x, y, 0.0, 0.7 * rad, 0.7 * rad * sy, 1.1 * rad))
            elif kind == "people":
                alb = rng.uniform(0.15, 0.5)
                prims += _mesh(_placed(trimesh.creation.cylinder(0.22, 1.45, sections=12), x, y, 0.75), alb, CLASS_CAR)
                prims += _mesh(_placed(trimesh.creation.icosphere(subdivisions=1, radius=0.12), x, y, 1.62), 0.3,
                               CLASS_CAR)
                boxes.append(shadow_box(x, y, 0.0, 0.195, 0.195, 1.74))
            elif kind == "vehicles":
                prims += _mesh(_placed(trimesh.creation.box(extents=(4.4, 1.8, 1.45)), x, y, 0.735, yaw),
                               rng.uniform(0.08, 0.7), CLASS_CAR)
                boxes.append(shadow_box(x, y, yaw, 2.2, 0.9, 1.46))
            elif kind == "boards":
                prims.append(_quad((x, y), rot_z(yaw), 1.5, 1.5, 0.05 + 0.001 * len(placed),
                                   encode(pattern_texture(256, pattern="none"), CLASS_GROUND)))
            placed.append({"kind": kind, "xy": [float(x), float(y)]})
    return placed


def _frame_car(prims: list, p: SceneParams, Rc: np.ndarray) -> None:
    """A utility car: the roof 0.45 m under the board, the board on four posts, a metal rail frame around it just
    under its surface and a wire mesh 0.25 m below it (the MBZIRC vehicles carried the board so)."""
    import trimesh

    cx, cy, top = p.car_x_m, p.car_y_m, p.board_height_m
    prims += _box((cx, cy), Rc, CAR_SIZE_M, CAR_UNDERSIDE_M, top - 0.45, _flat_color(0.25, CLASS_CAR))
    half = p.pattern_spec.board_m / 2
    for sx in (-1, 1):
        for sy in (-1, 1):
            post = trimesh.creation.box(extents=(0.04, 0.04, 0.43))
            off = Rc @ np.array([sx * (half - 0.05), sy * (half - 0.05), 0.0])
            prims += _mesh(_placed(post, cx + off[0], cy + off[1], top - 0.235), 0.55, CLASS_CAR)
    W, H = 2.1, 1.9  # the rail frame, wider than the board
    for (dx, dy, lx, ly) in ((0, H / 2, W, 0.04), (0, -H / 2, W, 0.04), (W / 2, 0, 0.04, H), (-W / 2, 0, 0.04, H)):
        rail = trimesh.creation.box(extents=(lx, ly, 0.04))
        ang = np.arctan2(Rc[1, 0], Rc[0, 0])
        off = Rc @ np.array([dx, dy, 0.0])
        prims += _mesh(_placed(rail, cx + off[0], cy + off[1], top - 0.04, ang), 0.6, CLASS_CAR)
    n = 512
    mesh = np.full((n, n), 0.22, np.float32)
    step = max(2, n // 40)  # 5 cm cells on a 2 m panel
    mesh[::step, :] = mesh[1::step, :] = 0.5
    mesh[:, ::step] = mesh[:, 1::step] = 0.5
    prims.append(_quad((cx, cy), Rc, W - 0.05, H - 0.05, top - 0.25, encode(mesh, CLASS_CAR)))


def build_scene(p: SceneParams, *, shadow_boxes: list | None = None):
    """A pyrender.Scene for ``p`` (without cameras); returns (scene, distractor list). ``shadow_boxes``, when
    given, receives the shadow box (``shadow_box``) of every piece of clutter.

    The whole world is one mesh node whose primitives are drawn in the order they are listed here (pyrender draws
    separate nodes in the order of a set hashed by memory address when their distances tie, which made frames
    differ from run to run), and no two faces are coplanar (the car's underside is ``CAR_UNDERSIDE_M`` above the
    ground, the lane lines 2 cm, the distractors 3 cm and up).
    """
    pyrender = _pr()
    scene = pyrender.Scene(bg_color=_flat_color(0.9, CLASS_SKY), ambient_light=[1.0, 1.0, 1.0])
    rng = np.random.default_rng([p.seed, 7])
    gx, gy = round(p.car_x_m / GROUND_TILE_M) * GROUND_TILE_M, round(p.car_y_m / GROUND_TILE_M) * GROUND_TILE_M
    rep = GROUND_EXTENT_M / GROUND_TILE_M
    prims = [_quad((gx, gy), np.eye(3), GROUND_EXTENT_M, GROUND_EXTENT_M, 0.0, _ground_tex(p.ground, p.seed % 8),
                   uv_repeat=(rep, rep))]
    if p.lane_lines:
        prims.append(_lane_lines())
    Rc = rot_z(np.radians(p.car_heading_deg))
    if p.car_model == "frame":
        _frame_car(prims, p, Rc)
    else:
        prims += _box((p.car_x_m, p.car_y_m), Rc, CAR_SIZE_M, CAR_UNDERSIDE_M, p.board_height_m - 0.05,
                      _flat_color(0.25, CLASS_CAR))
    board = p.pattern_spec.board_m
    tex = _board_tex(p.pattern, p.board_frame, p.pattern_spec, p.board_dirt, p.seed if p.board_dirt else 0)
    if p.board_curvature_m > 0:
        prims.append(_curved_board(p, Rc, tex))
    else:
        prims.append(_quad((p.car_x_m, p.car_y_m), Rc, board, board, p.board_height_m, tex))
    placed = _distractors(prims, p, rng)
    if p.clutter:  # its own seeded stream, so that scenes without clutter are unchanged
        placed += _clutter(prims, p, np.random.default_rng([p.seed, 13]), shadow_boxes)
    scene.add(pyrender.Mesh(prims))
    return scene, placed
