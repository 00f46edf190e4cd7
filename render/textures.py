"""Procedural textures (albedo in 0..1), all seeded."""

from __future__ import annotations

import cv2
import numpy as np

from fisheye.pattern import MBZIRC, PatternSpec

from .params import GROUND_ALBEDO

__all__ = ["pattern_texture", "ground_texture", "ring_texture", "cross_texture"]

BLACK = 0.04
WHITE = 0.85
FRAME = 0.12
BOARD_M = 1.5


def _draw(size_px: int, draw, oversample: int = 4, board_m: float = BOARD_M) -> np.ndarray:
    """Draw at ``oversample`` x the size with cv2 (1 = black, 0 = white) and area-average: anti-aliased."""
    big = np.zeros((size_px * oversample, size_px * oversample), np.uint8)
    draw(big, size_px * oversample / board_m)
    small = cv2.resize(big, (size_px, size_px), interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0
    return small


def _ring(img, s, outer=0.5, width=0.1):
    c = img.shape[0] / 2
    cv2.circle(img, (int(c), int(c)), int(round((outer - width / 2) * s)), 255, int(round(width * s)), lineType=cv2.LINE_8)


def _cross(img, s, half_len=0.38, width=0.1):
    c = img.shape[0] / 2
    d = half_len / np.sqrt(2) * s
    for sx in (1, -1):
        p1 = (int(round(c - d)), int(round(c - sx * d)))
        p2 = (int(round(c + d)), int(round(c + sx * d)))
        # a bar with flat ends: rotated rectangle
        rect = ((c, c), (2 * half_len * s, width * s), 45.0 * sx)
        box = cv2.boxPoints(rect).astype(np.int32)
        cv2.fillConvexPoly(img, box, 255)
        del p1, p2


def pattern_texture(size_px: int = 1024, *, pattern: str = "mbzirc", frame: bool = True,
                    spec: PatternSpec = MBZIRC) -> np.ndarray:
    """The board of ``spec`` (MBZIRC: 1.5 m, a 1.0 m ring 0.1 m wide and an X of 0.1 m bars 0.76 m tip to tip)."""

    def draw(img, s):
        if pattern == "mbzirc":
            _ring(img, s, outer=spec.ring_outer_m / 2, width=spec.ring_width_m)
            _cross(img, s, half_len=spec.bar_length_m / 2, width=spec.bar_width_m)
        elif pattern == "dot":
            c = img.shape[0] // 2
            cv2.circle(img, (c, c), int(round(0.02 * s)), 255, -1)

    ink = _draw(size_px, draw, board_m=spec.board_m)
    alb = spec.white + (spec.ink - spec.white) * ink
    if frame and spec.frame_m > 0:
        fw = max(1, int(round(spec.frame_m / spec.board_m * size_px)))
        alb[:fw] = alb[-fw:] = spec.frame
        alb[:, :fw] = alb[:, -fw:] = spec.frame
    return alb


def ring_texture(size_px: int = 512) -> np.ndarray:
    """Distractor: the ring alone on a white board-like background."""
    return WHITE + (BLACK - WHITE) * _draw(size_px, _ring)


def cross_texture(size_px: int = 512) -> np.ndarray:
    """Distractor: the cross alone."""
    return WHITE + (BLACK - WHITE) * _draw(size_px, _cross)


def _noise(rng: np.random.Generator, size_px: int, octaves) -> np.ndarray:
    """Sum of upsampled Gaussian noise at several scales (px), unit standard deviation."""
    img = np.zeros((size_px, size_px), np.float32)
    for scale, amp in octaves:
        n = rng.standard_normal((size_px // scale + 2, size_px // scale + 2)).astype(np.float32)
        up = cv2.resize(n, (size_px + 2 * scale, size_px + 2 * scale), interpolation=cv2.INTER_CUBIC)
        img += amp * up[scale:scale + size_px, scale:scale + size_px]
    return img / (img.std() + 1e-6)


def _cracks(img: np.ndarray, rng: np.random.Generator, n: int, depth: float) -> None:
    """Thin dark random-walk cracks (asphalt, concrete)."""
    size = img.shape[0]
    for _ in range(n):
        x, y = rng.uniform(0, size, 2)
        a = rng.uniform(0, 2 * np.pi)
        pts = []
        for _ in range(int(rng.integers(20, 80))):
            a += rng.normal(0, 0.35)
            x, y = x + 6 * np.cos(a), y + 6 * np.sin(a)
            pts.append((int(x) % size, int(y) % size))
        for p, q in zip(pts[:-1], pts[1:]):
            if abs(p[0] - q[0]) < 20 and abs(p[1] - q[1]) < 20:  # not across the tile's wrap
                cv2.line(img, p, q, float(depth), 1, cv2.LINE_AA)


def ground_texture(kind: str, rng: np.random.Generator, size_px: int = 1024) -> np.ndarray:
    """Ground albedo for one 8 m tile, with texture at several scales: noise from 4 px to 256 px, and per kind
    asphalt's cracks and patches, sand's ripples, dry grass's blades and bare spots, gravel's stones, concrete's
    slab joints."""
    mean = GROUND_ALBEDO[kind]
    img = _noise(rng, size_px, ((4, 0.5), (16, 0.3), (64, 0.2), (256, 0.15)))
    contrast = {"asphalt": 0.18, "fresh_asphalt": 0.2, "sand": 0.10, "concrete": 0.08, "dry_grass": 0.22,
                "gravel": 0.12}[kind]
    alb = mean * (1 + contrast * img)
    if kind in ("asphalt", "fresh_asphalt"):
        for _ in range(int(rng.integers(1, 4))):  # patches of newer or older asphalt
            x0, y0 = rng.integers(0, size_px - 200, 2)
            w, h = rng.integers(60, 200, 2)
            alb[y0:y0 + h, x0:x0 + w] *= rng.uniform(0.75, 1.3)
        mask = np.zeros_like(alb)
        _cracks(mask, rng, int(rng.integers(3, 8)), 1.0)
        alb *= 1 - 0.5 * mask
    elif kind == "sand":  # wind ripples, about 10 cm apart, slowly turning
        turn = 0.6 * _noise(rng, size_px, ((256, 1.0),))
        yy, xx = np.mgrid[0:size_px, 0:size_px].astype(np.float32)
        phase = (xx * np.cos(0.4) + yy * np.sin(0.4)) * (2 * np.pi / 13.0) + turn
        alb *= 1 + 0.06 * np.sin(phase)
    elif kind == "dry_grass":
        blades = _noise(rng, size_px, ((1, 1.0), (2, 0.6)))
        bare = _noise(rng, size_px, ((128, 1.0), (32, 0.3))) > 1.2  # bare earth between the tufts
        alb = np.where(bare, 0.3, alb * (1 + 0.12 * blades))
    elif kind == "gravel":
        stones = rng.uniform(0, size_px, (3000, 2)).astype(np.int32)
        shade = rng.uniform(0.6, 1.5, 3000)
        for (x, y), s in zip(stones, shade):
            cv2.circle(alb, (int(x), int(y)), int(rng.integers(1, 4)), float(mean * s), -1, cv2.LINE_AA)
    elif kind == "concrete":  # slabs 4 m square (two per tile) with dark joints, slightly different shades
        slab = size_px // 2
        for i in range(2):
            for j in range(2):
                alb[i * slab:(i + 1) * slab, j * slab:(j + 1) * slab] *= rng.uniform(0.92, 1.08)
        for k in range(0, size_px, slab):
            alb[max(k - 1, 0):k + 2, :] *= 0.55
            alb[:, max(k - 1, 0):k + 2] *= 0.55
        mask = np.zeros_like(alb)
        _cracks(mask, rng, int(rng.integers(1, 4)), 1.0)
        alb *= 1 - 0.35 * mask
    return np.clip(alb, 0.01, 0.95).astype(np.float32)
