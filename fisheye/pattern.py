"""The landing pattern's geometry as data: a ring and an X cross on a square board (MBZIRC's by default).

It sits in :mod:`fisheye` because both the renderer and the detector use it and both depend on this package only.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

__all__ = ["PatternSpec", "MBZIRC", "THIN", "PATTERN_PRESETS", "pattern_spec"]


@dataclass(frozen=True)
class PatternSpec:
    """A ring-and-cross pattern, in metres (albedos in 0..1).

    Parameters
    ----------
    ring_outer_m : float
        Outer diameter of the ring.
    ring_width_m : float
        Width of the ring's stroke (the inner diameter is ``ring_outer_m - 2 ring_width_m``).
    bar_width_m : float
        Width of each of the two bars of the X.
    bar_length_m : float
        Length of each bar, tip to tip (MBZIRC: 0.76 m, inside the ring's inner circle).
    board_m : float
        Side of the square white board.
    frame_m : float
        Width of the dark frame around the board's edge (0 for none).
    ink, white, frame : float
        Albedo of the ring and bars, of the board, of its frame.

    Examples
    --------
    >>> MBZIRC.ring_inner_m, MBZIRC.bar_width_m / MBZIRC.ring_outer_m
    (0.8, 0.1)
    >>> THIN.ring_width_m / THIN.ring_outer_m
    0.025
    """

    ring_outer_m: float = 1.0
    ring_width_m: float = 0.1
    bar_width_m: float = 0.1
    bar_length_m: float = 0.76
    board_m: float = 1.5
    frame_m: float = 0.085
    ink: float = 0.04
    white: float = 0.85
    frame: float = 0.12

    def __post_init__(self) -> None:
        for name, v in asdict(self).items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise TypeError(f"PatternSpec.{name} must be a finite number, got {v!r}")
            object.__setattr__(self, name, float(v))
        if not 0 < self.ring_width_m < self.ring_outer_m / 2:
            raise ValueError(f"PatternSpec.ring_width_m must be in (0, ring_outer_m / 2), got {self.ring_width_m}")
        if not 0 < self.bar_width_m < self.ring_inner_m:
            raise ValueError(f"PatternSpec.bar_width_m must be in (0, the inner diameter), got {self.bar_width_m}")
        if not self.bar_width_m < self.bar_length_m <= self.ring_outer_m:
            raise ValueError(f"PatternSpec.bar_length_m must be in (bar_width_m, ring_outer_m], "
                             f"got {self.bar_length_m}")
        if not self.ring_outer_m < self.board_m - 2 * self.frame_m:
            raise ValueError("PatternSpec: the ring must fit inside the board's frame "
                             f"(ring_outer_m {self.ring_outer_m} >= board_m - 2 frame_m)")
        if self.frame_m < 0:
            raise ValueError(f"PatternSpec.frame_m must be >= 0, got {self.frame_m}")
        for name in ("ink", "white", "frame"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"PatternSpec.{name} is an albedo in [0, 1], got {getattr(self, name)}")
        if not self.white - self.ink > 0.2:
            raise ValueError("PatternSpec: the ink must be darker than the board by more than 0.2 albedo")

    @property
    def ring_inner_m(self) -> float:
        """Inner diameter of the ring."""
        return round(self.ring_outer_m - 2 * self.ring_width_m, 12)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "PatternSpec":
        if not isinstance(data, dict):
            raise TypeError(f"a pattern spec must be a mapping, got {type(data).__name__}")
        unknown = sorted(set(data) - set(cls.__dataclass_fields__))
        if unknown:
            raise ValueError(f"unknown PatternSpec fields {unknown}; known: {sorted(cls.__dataclass_fields__)}")
        return cls(**data)


MBZIRC = PatternSpec()  #: MBZIRC 2017: 1 m ring and 0.1 m strokes on a 1.5 m board
THIN = PatternSpec(ring_width_m=0.025, bar_width_m=0.025)  #: strokes 2.5 % of the ring's diameter, as some printed it
PATTERN_PRESETS = {"mbzirc": MBZIRC, "thin": THIN}


def pattern_spec(value) -> PatternSpec:
    """A :class:`PatternSpec` from itself, a preset name (``"mbzirc"``, ``"thin"``) or a mapping of its fields."""
    if isinstance(value, PatternSpec):
        return value
    if isinstance(value, str):
        if value not in PATTERN_PRESETS:
            raise ValueError(f"unknown pattern preset {value!r}; presets: {sorted(PATTERN_PRESETS)}")
        return PATTERN_PRESETS[value]
    if isinstance(value, dict):
        return PatternSpec.from_dict(value)
    raise TypeError(f"a pattern spec is a PatternSpec, a preset name or a mapping, got {type(value).__name__}")
