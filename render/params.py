"""Every parameter of a rendered scene, in one frozen dataclass."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, fields

from fisheye.pattern import MBZIRC, PatternSpec, pattern_spec

__all__ = ["SceneParams", "GROUND_TYPES", "DISTRACTORS", "GROUND_ALBEDO", "CLUTTER", "CAR_MODELS"]

#: mean ground albedo per type (PATTERN.md)
GROUND_ALBEDO = {"asphalt": 0.11, "fresh_asphalt": 0.05, "sand": 0.40, "concrete": 0.45, "dry_grass": 0.22,
                 "gravel": 0.30}
GROUND_TYPES = tuple(GROUND_ALBEDO)
DISTRACTORS = ("ring", "cross", "tyre_marks", "board")
CLUTTER = ("bushes", "poles", "cones", "people", "vehicles", "boards")  #: things standing in the arena
CAR_MODELS = ("box", "frame")  #: a plain box, or a utility car with a metal frame and mesh around a raised board


@dataclass(frozen=True)
class SceneParams:
    """A scene: drone pose, car, sun, ground, camera effects and seed.

    ``SceneParams()`` is a nadir view from 5 m above the board. World frame:
    x east, y north, z up, metres; the board centre is at ``(car_x, car_y, board_height_m)``.
    """

    # drone / camera
    height_above_board_m: float = 5.0
    offset_x_m: float = 0.0        #: drone position east of the board centre
    offset_y_m: float = 0.0        #: drone position north of the board centre
    yaw_deg: float = 0.0
    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    mount_roll_deg: float = 0.0    #: camera mount error about the body x axis (camera looks down when 0)
    mount_pitch_deg: float = 0.0   #: ... about the body y axis
    mount_yaw_deg: float = 0.0     #: ... about the body z axis
    drone_shadow: bool = True      #: the drone (body and arms) casts a shadow
    drone_span_m: float = 0.55     #: motor-to-motor span of the hexacopter
    # car and board
    car_x_m: float = 0.0
    car_y_m: float = 0.0
    car_heading_deg: float = 0.0
    board_height_m: float = 1.5
    pattern: str = "mbzirc"        #: "mbzirc", "none" (negatives) or "dot" (geometry check)
    board_frame: bool = True       #: dark frame around the board (real boards have one)
    pattern_spec: PatternSpec = field(default=MBZIRC)  #: the pattern's geometry (a PatternSpec, preset name or
    #: mapping of its fields; MBZIRC's by default, "thin" for 2.5 % strokes)
    # environment
    ground: str = "asphalt"
    lane_lines: bool = True
    distractors: tuple[str, ...] = ()
    clutter: tuple[str, ...] = ()  #: kinds of things standing 3-25 m from the car (``CLUTTER``), 2-5 of each
    car_model: str = "box"          #: ``CAR_MODELS``
    board_gloss: float = 0.0        #: the board paint's specular share: with the sun high behind the camera, glare
    board_dirt: float = 0.0         #: 0-1: stains and dust on the board (up to that share darker in blotches)
    board_curvature_m: float = 0.0  #: the board bent about its long axis: its two edges this much lower (0-0.05 m)
    sun_elevation_deg: float = 60.0
    sun_azimuth_deg: float = 135.0  #: clockwise from north
    ambient: float = 0.25           #: sky irradiance as a fraction of the direct sun (shade/sun ~ 0.1-0.3)
    # camera effects
    exposure: float | None = None   #: linear gain; None = auto exposure
    vignetting: float = 0.3         #: relative fall-off at 90 deg off-axis
    noise: float = 0.01             #: Gaussian read noise (fraction of full scale)
    photons: float = 2000.0         #: full-well photons (Poisson shot noise); 0 disables
    blur_px: float = 0.0            #: motion blur length in pixels (fixed); see exposure_time_s
    blur_angle_deg: float = 0.0
    exposure_time_s: float = 0.0    #: with blur_px = 0: blur along the board's image motion during the exposure
    drone_velocity_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)  #: world frame
    car_velocity_mps: tuple[float, float] = (0.0, 0.0)
    jpeg_quality: int | None = None
    color: bool = False             #: BGR output instead of gray
    # rendering quality
    face_px: int | None = None      #: front cube face size (px); None: from the camera (``render.rig.face_sizes``)
    side_face_px: int | None = None  #: side faces (px); None: from the camera
    supersample: int = 2            #: samples per pixel per axis
    seed: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "pattern_spec", pattern_spec(self.pattern_spec))
        object.__setattr__(self, "distractors", tuple(self.distractors))
        object.__setattr__(self, "clutter", tuple(self.clutter))
        object.__setattr__(self, "drone_velocity_mps", tuple(float(v) for v in self.drone_velocity_mps))
        object.__setattr__(self, "car_velocity_mps", tuple(float(v) for v in self.car_velocity_mps))
        if len(self.drone_velocity_mps) != 3 or len(self.car_velocity_mps) != 2 or not all(
                math.isfinite(v) and abs(v) < 100 for v in self.drone_velocity_mps + self.car_velocity_mps):
            raise ValueError("drone_velocity_mps must be 3 and car_velocity_mps 2 finite numbers below 100 m/s")
        _range(self, "exposure_time_s", 0.0, 0.1)
        _range(self, "height_above_board_m", 0.05, 100.0)
        _range(self, "board_height_m", 0.0, 5.0)
        _range(self, "sun_elevation_deg", 1.0, 90.0)
        _range(self, "sun_azimuth_deg", -360.0, 360.0)
        _range(self, "roll_deg", -60.0, 60.0)
        _range(self, "pitch_deg", -60.0, 60.0)
        _range(self, "ambient", 0.0, 2.0)
        for name in ("mount_roll_deg", "mount_pitch_deg", "mount_yaw_deg"):
            _range(self, name, -30.0, 30.0)
        _range(self, "vignetting", 0.0, 1.0)
        _range(self, "noise", 0.0, 0.5)
        _range(self, "photons", 0.0, 1e7)
        _range(self, "blur_px", 0.0, 50.0)
        _range(self, "drone_span_m", 0.05, 3.0)
        if self.ground not in GROUND_ALBEDO:
            raise ValueError(f"ground must be one of {GROUND_TYPES}, got {self.ground!r}")
        if self.pattern not in ("mbzirc", "none", "dot"):
            raise ValueError(f"pattern must be 'mbzirc', 'none' or 'dot', got {self.pattern!r}")
        bad_c = [c for c in self.clutter if c not in CLUTTER]
        if bad_c:
            raise ValueError(f"clutter must be taken from {CLUTTER}, got {bad_c}")
        if self.car_model not in CAR_MODELS:
            raise ValueError(f"car_model must be one of {CAR_MODELS}, got {self.car_model!r}")
        _range(self, "board_gloss", 0.0, 1.0)
        _range(self, "board_dirt", 0.0, 1.0)
        _range(self, "board_curvature_m", 0.0, 0.05)
        bad = [d for d in self.distractors if d not in DISTRACTORS]
        if bad:
            raise ValueError(f"distractors must be taken from {DISTRACTORS}, got {bad}")
        if self.exposure is not None and not (math.isfinite(self.exposure) and self.exposure > 0):
            raise ValueError(f"exposure must be a positive gain or None (auto), got {self.exposure}")
        if self.jpeg_quality is not None and not 1 <= self.jpeg_quality <= 100:
            raise ValueError(f"jpeg_quality must be in 1..100 or None, got {self.jpeg_quality}")
        for name, lo, hi, auto in (("face_px", 64, 4096, True), ("side_face_px", 32, 4096, True),
                                   ("supersample", 1, 4, False)):
            v = getattr(self, name)
            if v is None and auto:
                continue  # from the camera (``render.rig.face_sizes``)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or int(v) != v or not lo <= v <= hi:
                raise ValueError(f"{name} must be an integer in [{lo}, {hi}]{' or None' if auto else ''}, got {v!r}")
        if int(self.seed) != self.seed or self.seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {self.seed!r}")

    @property
    def camera_height_m(self) -> float:
        return self.board_height_m + self.height_above_board_m

    def replace(self, **changes) -> "SceneParams":
        d = asdict(self)
        d.update(changes)
        return SceneParams(**d)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["distractors"] = list(self.distractors)
        d["clutter"] = list(self.clutter)
        d["drone_velocity_mps"] = list(self.drone_velocity_mps)
        d["car_velocity_mps"] = list(self.car_velocity_mps)
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True)

    @classmethod
    def from_dict(cls, data: dict) -> "SceneParams":
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"unknown scene parameters: {unknown}; known: {sorted(names)}")
        d = dict(data)
        for k in ("distractors", "clutter", "drone_velocity_mps", "car_velocity_mps"):
            if k in d:
                d[k] = tuple(d[k])
        return cls(**d)

    @classmethod
    def from_json(cls, text: str) -> "SceneParams":
        return cls.from_dict(json.loads(text))


def _range(p: SceneParams, name: str, lo: float, hi: float) -> None:
    v = getattr(p, name)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
        raise ValueError(f"{name} must be a number in [{lo}, {hi}], got {v!r}")
