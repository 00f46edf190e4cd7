"""Dataset specs (TOML): fixed values, lists (choice), uniform/normal ranges and grid axes per scene parameter."""

from __future__ import annotations

import math
import os
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["Spec", "load_spec", "sample_params", "spec_names", "DERIVED", "DRY_RUN_MAX", "SPECS_DIR"]

SPECS_DIR = Path(__file__).resolve().with_name("specs")  #: the built-in specs, shipped inside the package

DRY_RUN_MAX = 5_000  #: samples drawn and checked when a spec is loaded

TOP_KEYS = {"name", "count", "seed", "held_out_seed", "camera", "negatives", "params", "negatives_params"}
#: spec-only keys turned into drone offsets: the pattern's angle off the camera axis (before tilt), and
#: ``shadow_on_pattern`` (true: the drone stands between the sun and the board, so that its shadow's centre falls
#: ``shadow_jitter_m`` from the board's centre)
#: ``border_view`` (true: the board 63-68 deg off nadir, along the image's short side, the camera tilted 10 deg away
#: from it, so that the default fisheye sees the pattern's centre at its top or bottom border)
DERIVED = {"off_axis_deg", "off_axis_azimuth_deg", "shadow_on_pattern", "shadow_jitter_m", "border_view"}


def _scene_fields() -> dict:
    from dataclasses import fields

    from render.params import SceneParams

    return {f.name: f for f in fields(SceneParams)}


@dataclass(frozen=True)
class Spec:
    name: str
    count: int
    seed: int
    camera: str
    negatives: float
    params: dict = field(default_factory=dict)
    negatives_params: dict = field(default_factory=dict)
    source: str = "<dict>"
    #: the frozen held-out seed: scenes no change is tuned on (``split_seed("held-out")``); None: the spec has none
    held_out_seed: int | None = None

    def to_dict(self) -> dict:
        d = {"name": self.name, "count": self.count, "seed": self.seed, "camera": self.camera,
             "negatives": self.negatives, "params": self.params, "negatives_params": self.negatives_params}
        if self.held_out_seed is not None:
            d["held_out_seed"] = self.held_out_seed
        return d

    def split_seed(self, split: str) -> int:
        """The seed of a split: ``"tuning"`` (``seed``, the scenes changes may be tuned on) or ``"held-out"``
        (``held_out_seed``, frozen: reported beside the tuning seed, never tuned on)."""
        if split == "tuning":
            return self.seed
        if split == "held-out":
            if self.held_out_seed is None:
                raise ValueError(f"{self.source}: spec {self.name!r} has no held_out_seed")
            return self.held_out_seed
        raise ValueError(f"split must be 'tuning' or 'held-out', got {split!r}")


def _check_dist(path: str, v) -> None:
    if isinstance(v, dict):
        if len(v) != 1:
            raise ValueError(f"{path}: a distribution is one of {{uniform = [lo, hi]}}, {{normal = [mean, sd]}}, "
                             f"{{choice = [...]}}; got keys {sorted(v)}")
        (kind, arg), = v.items()
        if kind in ("uniform", "normal"):
            if not (isinstance(arg, list) and len(arg) == 2 and all(isinstance(a, (int, float)) and not isinstance(a, bool) for a in arg)):
                raise ValueError(f"{path}.{kind}: expected two numbers, got {arg!r}")
            if not all(math.isfinite(a) for a in arg):
                raise ValueError(f"{path}.{kind}: expected two finite numbers, got {arg!r}")
            if kind == "uniform" and arg[0] > arg[1]:
                raise ValueError(f"{path}.uniform: lower bound {arg[0]} is above upper bound {arg[1]}")
            if kind == "normal" and arg[1] < 0:
                raise ValueError(f"{path}.normal: standard deviation must be >= 0, got {arg[1]}")
        elif kind in ("choice", "grid"):
            if not isinstance(arg, list) or not arg:
                raise ValueError(f"{path}.{kind}: expected a non-empty list, got {arg!r}")
        else:
            raise ValueError(f"{path}: unknown distribution {kind!r} (uniform, normal, choice, grid)")
    elif isinstance(v, list) and not v:
        raise ValueError(f"{path}: an empty list has nothing to choose from")


def _draw(rng: np.random.Generator, v):
    if isinstance(v, dict):
        (kind, arg), = v.items()
        if kind == "uniform":
            return float(rng.uniform(arg[0], arg[1]))
        if kind == "normal":
            return float(rng.normal(arg[0], arg[1]))
        v = arg
    if isinstance(v, list):
        return v[int(rng.integers(len(v)))]
    return v


def _type_ok(value, default) -> bool:
    """Whether a drawn value suits a SceneParams field with this default."""
    if default is None:
        return True
    if isinstance(default, bool):
        return isinstance(value, bool)
    if isinstance(default, (int, float)):
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if isinstance(default, str):
        return isinstance(value, str)
    if isinstance(default, tuple):
        return isinstance(value, (list, tuple))
    if type(default).__name__ == "PatternSpec":
        return isinstance(value, (str, dict))
    return True


def _check_types(spec: "Spec", index: int, seed: int | None = None) -> None:
    from render.params import SceneParams

    defaults = SceneParams()
    s = spec.seed if seed is None else seed
    rng = np.random.default_rng([s, index])
    for section in ("params", "negatives_params"):
        for k, v in sorted(getattr(spec, section).items()):
            draws = v["grid"] if _is_grid(v) else [_draw(rng, v)]
            default = (False if k in ("shadow_on_pattern", "border_view") else 0.0) if k in DERIVED \
                else getattr(defaults, k)
            for value in draws:
                if not _type_ok(value, default):
                    raise ValueError(f"{section}.{k}: expected a value like {default!r}, got {value!r}")


def _is_grid(v) -> bool:
    return isinstance(v, dict) and "grid" in v


def spec_names() -> list[str]:
    """Names of the built-in specs (``load_spec("default")`` works from an installed wheel, without a clone)."""
    return sorted(p.stem for p in SPECS_DIR.glob("*.toml"))


def load_spec(path: str | os.PathLike) -> Spec:
    """Read and validate a spec file, or a built-in spec by name (:func:`spec_names`); every error names the key's
    path."""
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"spec must be a path or a built-in spec name, got {type(path).__name__}")
    p = Path(path)
    if (not p.exists() and isinstance(path, str) and re.fullmatch(r"[A-Za-z0-9_-]+", path)
            and (SPECS_DIR / f"{path}.toml").is_file()):
        p = SPECS_DIR / f"{path}.toml"
    if not p.exists():
        raise FileNotFoundError(f"spec not found: {p} (a spec file, or a built-in spec: {', '.join(spec_names())})")
    if not p.is_file():
        raise ValueError(f"{p}: not a spec file")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{p}: malformed TOML: {exc}") from None
    return spec_from_dict(data, source=str(p))


def spec_from_dict(data: dict, *, source: str = "<dict>") -> Spec:
    unknown = sorted(set(data) - TOP_KEYS)
    if unknown:
        raise ValueError(f"{source}: unknown keys {unknown}; known: {sorted(TOP_KEYS)}")
    for section in ("params", "negatives_params"):
        if not isinstance(data.get(section, {}), dict):
            raise ValueError(f"{source}: [{section}] must be a table of scene parameters, got {data[section]!r}")
    grid_cells = 1
    for section in ("params",):
        for v in (data.get(section) or {}).values():
            if isinstance(v, dict) and "grid" in v and isinstance(v["grid"], list):
                grid_cells *= max(1, len(v["grid"]))
    count = data.get("count", grid_cells if grid_cells > 1 else 100)
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ValueError(f"{source}: count must be a positive integer, got {count!r}")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"{source}: seed must be a non-negative integer, got {seed!r}")
    held = data.get("held_out_seed")
    if held is not None and (isinstance(held, bool) or not isinstance(held, int) or held < 0 or held == seed):
        raise ValueError(f"{source}: held_out_seed must be a non-negative integer other than seed, got {held!r}")
    neg = data.get("negatives", 0.0)
    if isinstance(neg, bool) or not isinstance(neg, (int, float)) or not 0 <= neg <= 1:
        raise ValueError(f"{source}: negatives must be a fraction in [0, 1], got {neg!r}")
    camera = data.get("camera", "default")
    if not isinstance(camera, str):
        raise ValueError(f"{source}: camera must be 'default' or a camera file path, got {camera!r}")
    names = _scene_fields()
    for section in ("params", "negatives_params"):
        sec = data.get(section, {})
        if not isinstance(sec, dict):
            raise ValueError(f"{source}: [{section}] must be a table")
        for k, v in sec.items():
            if k not in names and k not in DERIVED:
                raise ValueError(f"{source}: unknown key {section}.{k}; scene parameters are {sorted(names)} "
                                 f"plus {sorted(DERIVED)}")
            _check_dist(f"{source}: {section}.{k}", v)
    spec = Spec(str(data.get("name", Path(source).stem)), count, seed, camera, float(neg),
                dict(data.get("params", {})), dict(data.get("negatives_params", {})), source, held)
    # dry run: every sample (up to DRY_RUN_MAX, which covers every grid value) must make a valid SceneParams
    # (ranges, types) before anything renders
    for i in range(min(spec.count, DRY_RUN_MAX)):
        _check_types(spec, i)
        try:
            sample_params(spec, i)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{source}: sample {i} is invalid: {exc}") from None
    return spec


def sample_params(spec: Spec, index: int, *, seed: int | None = None):
    """The scene of sample ``index``: a pure function of (spec, seed, index), so shards and workers agree."""
    from render.params import SceneParams

    s = spec.seed if seed is None else seed
    rng = np.random.default_rng([s, index])
    negative = bool(rng.random() < spec.negatives)
    values = {k: _draw(rng, v) for k, v in sorted(spec.params.items()) if not _is_grid(v)}
    # grid axes: sample i takes cell i mod (number of cells), axes in key order (last varies fastest)
    cell = index
    for k, v in sorted(spec.params.items(), reverse=True):
        if _is_grid(v):
            axis = v["grid"]
            values[k] = axis[cell % len(axis)]
            cell //= len(axis)
    if negative:
        values.update({k: _draw(rng, v) for k, v in sorted(spec.negatives_params.items())})
        values["pattern"] = "none"
    off = float(values.pop("off_axis_deg", 0.0))
    az = math.radians(float(values.pop("off_axis_azimuth_deg", 0.0)))
    if values.pop("border_view", False):
        b = np.random.default_rng([s, index, 3])
        off = float(b.uniform(63.0, 68.0))
        side = int(b.integers(2))
        az = math.radians(90.0 if side else 270.0)
        values["yaw_deg"] = float(b.choice([0.0, 180.0]))
        values["roll_deg"] = (10.0 if side else -10.0) * (1 if values["yaw_deg"] == 0.0 else -1)
        values["pitch_deg"] = float(b.uniform(-5.0, 5.0))
    h = float(values.get("height_above_board_m", 5.0))
    r = h * math.tan(math.radians(min(off, 89.0)))
    values["offset_x_m"] = values.get("offset_x_m", 0.0) + r * math.cos(az)
    values["offset_y_m"] = values.get("offset_y_m", 0.0) + r * math.sin(az)
    on_pattern = values.pop("shadow_on_pattern", False)
    jitter = float(values.pop("shadow_jitter_m", 0.0))
    if on_pattern:
        el = math.radians(float(values.get("sun_elevation_deg", 60.0)))
        saz = math.radians(float(values.get("sun_azimuth_deg", 135.0)))
        ja = float(np.random.default_rng([s, index, 2]).uniform(0, 2 * math.pi))
        reach = h / math.tan(el)
        values["offset_x_m"] = reach * math.sin(saz) + jitter * math.cos(ja)
        values["offset_y_m"] = reach * math.cos(saz) + jitter * math.sin(ja)
    values["seed"] = int(np.random.default_rng([s, index, 1]).integers(2**31))
    for k in ("distractors",):
        if k in values:
            values[k] = tuple(values[k])
    return SceneParams(**values)
