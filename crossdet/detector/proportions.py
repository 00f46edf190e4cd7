"""The pattern's proportions in ring radii, as every stage of the detector reads them.

A :class:`fisheye.PatternSpec` gives the pattern in metres; the stages work in the ring's own frame (its outer
radius is 1). :class:`Proportions` holds that frame's numbers, derived once from the spec, and the bands the
stages sample (the ring's annulus, the inner disk clear of the ring, the bars' width range). MBZIRC's
proportions give exactly the numbers the stages were written with (inner edge 0.8, bars 0.2 wide, tips at 0.76).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

from fisheye import MBZIRC, PatternSpec

__all__ = ["Proportions", "proportions"]


@dataclass(frozen=True)
class Proportions:
    """A ring-and-cross pattern in units of its ring's outer radius.

    Examples
    --------
    >>> p = proportions(MBZIRC)
    >>> p.inner, p.bar_half, p.tip, p.ring_band, p.inner_disk
    (0.8, 0.1, 0.76, (0.84, 0.96), 0.74)
    """

    inner: float      #: the ring's inner edge
    bar_half: float   #: half a bar's width
    tip: float        #: the bars' tips, from the centre
    board_half: float  #: half the board's side
    stroke: float     #: the ring's stroke width, of the ring's outer *diameter* (0.1 on MBZIRC's)
    white_half: float = 1.33  #: half the board's white square inside its dark frame

    @cached_property
    def ring_band(self) -> tuple[float, float]:
        """The annulus sampled as the ring's ink: its middle 60 % (clear of both blurred edges)."""
        w = 1.0 - self.inner
        return round(self.inner + 0.2 * w, 6), round(1.0 - 0.2 * w, 6)

    @cached_property
    def inner_disk(self) -> float:
        """Radius of the disk inside the ring sampled as cross and board: 0.02 inside the bars' tips, or 0.06
        inside the ring's inner edge when that is nearer (0.74 on MBZIRC's pattern)."""
        return round(min(self.tip, self.inner - 0.04) - 0.02, 6)

    @cached_property
    def bar_scale(self) -> float:
        """The bars' width relative to MBZIRC's (the bands tuned on MBZIRC's pattern are scaled by it)."""
        return round(self.bar_half / 0.1, 9)

    @cached_property
    def ring_scale(self) -> float:
        """The ring's stroke relative to MBZIRC's."""
        return round((1.0 - self.inner) / 0.2, 9)

    @cached_property
    def thin_ring(self) -> bool:
        """A ring stroke under 0.75 of MBZIRC's: a pixel or so wide where MBZIRC's is two or three, so it is broken
        in places (its outline may have no hole), and its outline runs along it rather than outside it."""
        return self.ring_scale < 0.75

    @cached_property
    def thin_bars(self) -> bool:
        """Bars under 0.75 of MBZIRC's width: a pixel or two in a patch, missed by a bar angle a degree off."""
        return self.bar_scale < 0.75

    @cached_property
    def ink_share(self) -> float:
        """The share of the ring's disk that is ink: the ring and the two bars (0.54 on MBZIRC's pattern)."""
        bars = 2 * (2 * self.bar_half) * (2 * self.tip) - (2 * self.bar_half) ** 2
        return (1.0 - self.inner ** 2) + bars / math.pi

    @cached_property
    def ink_scale(self) -> float:
        """``ink_share`` relative to MBZIRC's."""
        return round(self.ink_share / _MBZIRC_INK, 9)

    @cached_property
    def ring_board(self) -> float:
        """The ring's outer diameter over the board's side."""
        return 1.0 / self.board_half

    # the bands below are tuned on MBZIRC's pattern (``DetectorParams``); these map them onto this pattern and
    # return them unchanged on MBZIRC's

    def hole_fraction(self, lo: float, hi: float) -> tuple[float, float]:
        """A clean ring's hole area over its ellipse's: the band ``(lo, hi)`` moved by this pattern's hole
        (``inner ** 2``) against MBZIRC's (0.64), at most 0.97."""
        return lo, min(0.97, round(hi + self.inner ** 2 - 0.64, 9))

    def cut_inner_ratio(self, lo: float, hi: float) -> tuple[float, float]:
        """A cut ring's inner arc over its outer arc: the band around MBZIRC's 0.8 moved to ``inner``."""
        return round(lo * self.inner / 0.8, 9), min(0.985, round(hi + self.inner - 0.8, 9))

    def bar_width(self, lo: float, hi: float) -> tuple[float, float]:
        """Bar widths (ring radii) searched: the band around MBZIRC's 0.2 scaled by the bars' width."""
        return lo * self.bar_scale, hi * self.bar_scale

    def board_ring(self, ratio: float) -> float:
        """Ring diameter over the side of a board's bright blob: ``ratio`` as measured on MBZIRC's boards (0.68,
        where the drawing says 0.667 for the whole board) scaled to this board. A pattern with under half
        MBZIRC's ink leaves the board's white square whole in the blob: there the ratio is the ring's diameter
        over that square's side."""
        if self.ink_scale < 0.5:
            return round(1.0 / self.white_half, 9)
        return ratio * (1.5 / self.board_half)


_MBZIRC_INK = (1.0 - 0.8 ** 2) + (2 * 0.2 * 1.52 - 0.04) / math.pi


def proportions(spec: PatternSpec) -> Proportions:
    """The :class:`Proportions` of a :class:`fisheye.PatternSpec`."""
    if not isinstance(spec, PatternSpec):
        raise TypeError(f"pattern must be a fisheye.PatternSpec, got {type(spec).__name__}")
    r = spec.ring_outer_m / 2
    return Proportions(inner=round(spec.ring_inner_m / spec.ring_outer_m, 9),
                       bar_half=round(spec.bar_width_m / 2 / r, 9),
                       tip=round(spec.bar_length_m / 2 / r, 9),
                       board_half=round(spec.board_m / 2 / r, 9),
                       stroke=round(spec.ring_width_m / spec.ring_outer_m, 9),
                       white_half=round((spec.board_m / 2 - spec.frame_m) / r, 9))
