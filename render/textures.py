"""Procedural textures (albedo in 0..1), all seeded."""

from __future__ import annotations

import cv2
import numpy as np

from .params import GROUND_ALBEDO

__all__ = ["pattern_texture", "ground_texture", "ring_texture", "cross_texture"]

BLACK = 0.04
WHITE = 0.85
FRAME = 0.12
BOARD_M = 1.5


def _draw(size_px: int, draw, oversample: int = 4) -> np.ndarray:
    """Draw at ``oversample`` x the size with cv2 (1 = black, 0 = white) and area-average: anti-aliased."""
    big = np.zeros((size_px * oversample, size_px * oversample), np.uint8)
    draw(big, size_px * oversample / BOARD_M)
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


def pattern_texture(size_px: int = 1024, *, pattern: str = "mbzirc", frame: bool = True) -> np.ndarray:
    """The 1.5 m board: ring (1.0 m outer, 0.1 m wide) and X cross (0.1 m bars, 0.76 m tip to tip)."""

    def draw(img, s):
        if pattern == "mbzirc":
            _ring(img, s)
            _cross(img, s)
        elif pattern == "dot":
            c = img.shape[0] // 2
            cv2.circle(img, (c, c), int(round(0.02 * s)), 255, -1)

    ink = _draw(size_px, draw)
    alb = WHITE + (BLACK - WHITE) * ink
    if frame:
        fw = max(1, int(round(0.085 / BOARD_M * size_px)))
        alb[:fw] = alb[-fw:] = FRAME
        alb[:, :fw] = alb[:, -fw:] = FRAME
    return alb


def ring_texture(size_px: int = 512) -> np.ndarray:
    """Distractor: the ring alone on a white board-like background."""
    return WHITE + (BLACK - WHITE) * _draw(size_px, _ring)


def cross_texture(size_px: int = 512) -> np.ndarray:
    """Distractor: the cross alone."""
    return WHITE + (BLACK - WHITE) * _draw(size_px, _cross)


def ground_texture(kind: str, rng: np.random.Generator, size_px: int = 1024) -> np.ndarray:
    """Tileable-looking ground albedo: multi-scale noise around the type's mean albedo."""
    mean = GROUND_ALBEDO[kind]
    img = np.zeros((size_px, size_px), np.float32)
    for scale, amp in ((4, 0.5), (16, 0.3), (64, 0.2), (256, 0.15)):
        n = rng.standard_normal((size_px // scale + 2, size_px // scale + 2)).astype(np.float32)
        up = cv2.resize(n, (size_px + 2 * scale, size_px + 2 * scale), interpolation=cv2.INTER_CUBIC)
        img += amp * up[scale:scale + size_px, scale:scale + size_px]
    img /= img.std() + 1e-6
    contrast = {"asphalt": 0.18, "fresh_asphalt": 0.2, "sand": 0.10, "concrete": 0.08}[kind]
    return np.clip(mean * (1 + contrast * img), 0.01, 0.95).astype(np.float32)
