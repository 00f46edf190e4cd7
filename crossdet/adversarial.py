"""Drawn frames that hold parts of the pattern but never the pattern: a detector's worst cases.

Each family draws 752 x 480 gray frames (the default camera's size) from a seed. None of them holds a
whole pattern (a ring with two bars crossing at its centre), so every detection on them is false, and
they are built to make a search try as many hypotheses as it can: many small boards with a ring and one
bar, lone rings, bars that cross off the ring's centre, mosaics, noise and checkerboards. The detector's
work budget (``DetectorParams.budget``) bounds the cost of any of them; ``benchmarks/`` times them and
``tests/`` counts the work.

Examples
--------
>>> frame = adversarial_frame("one_bar_tiles", seed=0)
>>> frame.shape, frame.dtype
((480, 752), dtype('uint8'))
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["FAMILIES", "adversarial_frame"]

_W, _H = 752, 480


def _board(img: np.ndarray, c: tuple[int, int], r: float, white: int = 225) -> None:
    """A white square board 1.5 ring diameters wide around ``c``."""
    s = int(round(1.5 * r))
    cv2.rectangle(img, (c[0] - s, c[1] - s), (c[0] + s, c[1] + s), white, -1)


def _ring(img: np.ndarray, c: tuple[int, int], r: float, width: int, dark: int = 25) -> None:
    cv2.circle(img, c, int(round(r - width / 2)), dark, width, cv2.LINE_AA)


def _bar(img: np.ndarray, c: tuple[float, float], r: float, angle: float, width: int, dark: int = 25) -> None:
    """A bar through ``c`` at ``angle`` (radians), reaching the ring's inner edge (0.8 radii)."""
    d = 0.8 * r * np.array([np.cos(angle), np.sin(angle)])
    p0 = tuple(int(round(v)) for v in np.asarray(c) - d)
    p1 = tuple(int(round(v)) for v in np.asarray(c) + d)
    cv2.line(img, p0, p1, dark, width, cv2.LINE_AA)


def _tiles(rng: np.random.Generator, r_lo: float, r_hi: float, draw) -> np.ndarray:
    """Boards tiled across a gray frame, ``draw(img, centre, radius, rng)`` on each."""
    img = np.full((_H, _W), int(rng.integers(70, 110)), np.uint8)
    r_max = r_hi
    step = int(np.ceil(3.4 * r_max))
    for y in range(step // 2, _H - step // 2, step):
        for x in range(step // 2, _W - step // 2, step):
            r = float(rng.uniform(r_lo, r_hi))
            c = (x + int(rng.integers(-1, 2)), y + int(rng.integers(-1, 2)))
            _board(img, c, r)
            draw(img, c, r, rng)
    return img


def _one_bar_tiles(rng: np.random.Generator) -> np.ndarray:
    """Small boards (rings of radius 5-7 px), each with one diagonal bar."""
    def draw(img, c, r, rng):
        w = max(1, int(round(0.2 * r)))
        _ring(img, c, r, w)
        _bar(img, c, r, np.pi / 4 + rng.uniform(-0.3, 0.3) + (np.pi / 2 if rng.random() < 0.5 else 0), w)
    return _tiles(rng, 5.0, 7.0, draw)


def _lone_rings(rng: np.random.Generator) -> np.ndarray:
    """Boards with a ring and no cross, radii 5-40 px."""
    def draw(img, c, r, rng):
        _ring(img, c, r, max(1, int(round(0.2 * r))))
    img = _tiles(rng, 5.0, 7.0, draw)
    for _ in range(6):  # larger ones too, over the tiles
        r = float(rng.uniform(12, 40))
        c = (int(rng.uniform(1.6 * r, _W - 1.6 * r)), int(rng.uniform(1.6 * r, _H - 1.6 * r)))
        _board(img, c, r)
        draw(img, c, r, rng)
    return img


def _rings_on_boards(rng: np.random.Generator, draw) -> np.ndarray:
    """Eight rings of radius 8-60 px, each on its board, ``draw(img, centre, radius, width, rng)`` inside each."""
    img = np.full((_H, _W), int(rng.integers(70, 110)), np.uint8)
    for _ in range(8):
        r = float(rng.uniform(8, 60))
        c = (int(rng.uniform(1.6 * r, _W - 1.6 * r)), int(rng.uniform(1.6 * r, _H - 1.6 * r)))
        w = max(1, int(round(0.2 * r)))
        _board(img, c, r)
        _ring(img, c, r, w)
        draw(img, c, r, w, rng)
    return img


def _one_bar_rings(rng: np.random.Generator) -> np.ndarray:
    """Rings of radius 8-60 px on boards, each with one bar through its centre."""
    return _rings_on_boards(rng, lambda img, c, r, w, rng: _bar(img, c, r, rng.uniform(0, np.pi), w))


def _off_centre_bars(rng: np.random.Generator) -> np.ndarray:
    """Rings of radius 8-60 px with two bars crossing at right angles half a radius off the ring's centre."""
    def draw(img, c, r, w, rng):
        a = rng.uniform(0, np.pi)
        off = 0.5 * r * np.array([np.cos(a + 0.8), np.sin(a + 0.8)])
        for ang in (a, a + np.pi / 2):
            _bar(img, np.asarray(c) + off, 0.6 * r, ang, w)
        cv2.circle(img, c, int(round(r)) + w, 225, w)  # keep the bars inside the ring's outer edge
        _ring(img, c, r, w)
    return _rings_on_boards(rng, draw)


def _mosaic(rng: np.random.Generator, block: int = 3) -> np.ndarray:
    """Random-gray square blocks of ``block`` px."""
    small = rng.integers(0, 256, (-(-_H // block), -(-_W // block)), dtype=np.uint8)
    return np.ascontiguousarray(np.kron(small, np.ones((block, block), np.uint8))[:_H, :_W])


def _blurred_noise(rng: np.random.Generator) -> np.ndarray:
    """Gaussian noise blurred to blobs a few pixels across (it passes the detector's noise check)."""
    img = rng.normal(128, 60, (_H, _W)).astype(np.float32)
    img = cv2.GaussianBlur(img, (0, 0), float(rng.uniform(1.2, 2.5)))
    img = (img - img.mean()) * (60 / max(float(img.std()), 1e-6)) + 128
    return np.clip(img, 0, 255).astype(np.uint8)


def _checkerboard(rng: np.random.Generator) -> np.ndarray:
    """A checkerboard of 6-24 px squares, slightly rotated."""
    s = int(rng.integers(6, 25))
    yy, xx = np.mgrid[0:_H, 0:_W].astype(np.float32)
    a = rng.uniform(-0.3, 0.3)
    u, v = xx * np.cos(a) + yy * np.sin(a), -xx * np.sin(a) + yy * np.cos(a)
    img = np.where((np.floor(u / s) + np.floor(v / s)) % 2 == 0, 210, 40).astype(np.uint8)
    return cv2.GaussianBlur(img, (3, 3), 0)


def _many_rings(rng: np.random.Generator) -> np.ndarray:
    """Dozens of dark rings of radius 4-30 px, some touching, on a bright ground (no bars)."""
    img = np.full((_H, _W), int(rng.integers(170, 230)), np.uint8)
    for _ in range(60):
        r = float(rng.uniform(4, 30))
        c = (int(rng.uniform(0, _W)), int(rng.uniform(0, _H)))
        _ring(img, c, r, max(1, int(round(0.2 * r))), dark=int(rng.integers(10, 60)))
    return img


#: family name -> how it draws a frame from a ``numpy.random.Generator``
FAMILIES = {
    "one_bar_tiles": _one_bar_tiles,
    "lone_rings": _lone_rings,
    "one_bar_rings": _one_bar_rings,
    "off_centre_bars": _off_centre_bars,
    "mosaic": _mosaic,
    "blurred_noise": _blurred_noise,
    "checkerboard": _checkerboard,
    "many_rings": _many_rings,
}


def adversarial_frame(family: str, *, seed: int = 0) -> np.ndarray:
    """One 752 x 480 uint8 frame of an adversarial family.

    Parameters
    ----------
    family : str
        A key of ``FAMILIES``.
    seed : int, optional
        The same family and seed give the same frame.

    Returns
    -------
    ndarray
        (480, 752) uint8.

    Raises
    ------
    ValueError
        An unknown family.
    TypeError
        A seed that is not an integer.
    """
    if family not in FAMILIES:
        raise ValueError(f"family must be one of {sorted(FAMILIES)}, got {family!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed must be an integer, got {type(seed).__name__}")
    return FAMILIES[family](np.random.default_rng([int(seed), sorted(FAMILIES).index(family)]))
