"""Drawn and rendered patterns shared by the detector's tests."""

import math

import cv2
import numpy as np

import crossdet
import fisheye
from crossdet.detector.params import DetectorParams
from tests.helpers import dataset_frame


def draw_pattern_on(img, c, diameter):
    """Board, black ring (outer diameter ``diameter``, width 0.1 of it) and X bars, drawn at 8x and shrunk."""
    S = 8
    big = cv2.resize(img, None, fx=S, fy=S, interpolation=cv2.INTER_NEAREST)
    cx, cy, R = int(c[0] * S), int(c[1] * S), diameter * S / 2
    cv2.rectangle(big, (int(cx - 1.5 * R), int(cy - 1.5 * R)), (int(cx + 1.5 * R), int(cy + 1.5 * R)), 235, -1)
    cv2.circle(big, (cx, cy), int(0.9 * R), 20, int(0.2 * R))
    for a in (45, 135):
        d = 0.76 * R * np.array([np.cos(np.radians(a)), np.sin(np.radians(a))])
        cv2.line(big, (int(cx - d[0]), int(cy - d[1])), (int(cx + d[0]), int(cy + d[1])), 20, int(0.2 * R))
    return cv2.resize(big, (img.shape[1], img.shape[0]), interpolation=cv2.INTER_AREA)


def board_pattern(*, bars: int = 2, exposure: float = 1.0, line: bool = False, seed: int = 0):
    """An 18 px pattern on a 36 px board, drawn at 8x and area-averaged, gray 90 ground; the board's white
    is ``90 + 165 * exposure`` before clipping at 255 (overexposed above 1). Returns image and true centre."""
    S, diam = 8, 18.0
    big = np.full((120 * S, 188 * S), 90, np.uint8)
    cx, cy = 94 * S, 60 * S
    side = int(2 * diam * S)
    cv2.rectangle(big, (cx - side // 2, cy - side // 2), (cx + side // 2, cy + side // 2), 255, -1)
    w = int(0.1 * diam * S)
    cv2.circle(big, (cx, cy), int(diam / 2 * S - w / 2), 0, w)
    d = 0.38 * diam * S / np.sqrt(2)
    for s in (1, -1)[:bars]:
        cv2.line(big, (int(cx - d), int(cy - s * d)), (int(cx + d), int(cy + s * d)), 0, w)
    if line:  # a dark line across the whole board, through the centre, along the drawn bar
        L = 3 * diam * S
        cv2.line(big, (int(cx - L), int(cy + L)), (int(cx + L), int(cy - L)), 0, w)
    small = cv2.resize(big, (188, 120), interpolation=cv2.INTER_AREA).astype(np.float64)
    img = np.full((480, 752), 90.0)
    img[180:300, 282:470] = 90 + (small - 90) * exposure
    img += np.random.default_rng(seed).normal(0, 2.0, img.shape)
    # pixel (i, j) of the 8x drawing covers small pixel (i + 0.5) / 8 - 0.5
    return np.clip(img, 0, 255).astype(np.uint8), (282 + (cx + 0.5) / S - 0.5, 180 + (cy + 0.5) / S - 0.5)


def small_ring_found(spec: str, seed: int, index: int, params: DetectorParams | None = None) -> np.ndarray:
    """Render frame ``index`` of ``spec`` and ``seed``, check that it shows a whole 9-12 px ring, and that the
    detector (default ``params``) finds it (closing variant) within 0.5 px of the labelled centre; returns the image."""
    image, label = dataset_frame(spec, seed, index)
    assert label["in_view"] == "full" and 9 < label["ring_diameter_px"] < 12
    found = crossdet.Detector(fisheye.default_camera(), params).detect(image)
    assert found and found[0].variant == "closing"
    assert np.hypot(*np.subtract(found[0].center, label["center_px"])) < 0.5
    return image


def found_only_with(spec: str, seed: int, index: int, rescue: str, *, variant: str, within_px: float,
                    base: DetectorParams | None = None) -> None:
    """Render frame ``index`` of ``spec`` and ``seed``; the default detector finds one pattern there, of ``variant``,
    within ``within_px`` of the labelled centre, and the detector without ``rescue`` finds nothing (``base``: the
    parameters it is taken from, default ``DetectorParams()``)."""
    image, label = dataset_frame(spec, seed, index)
    cam = fisheye.default_camera()
    found = crossdet.Detector(cam).detect(image)
    assert len(found) == 1 and np.hypot(*np.subtract(found[0].center, label["center_px"])) < within_px
    assert found[0].variant == variant
    assert crossdet.Detector(cam, (base or DetectorParams()).without(rescue)).detect(image) == []


def draw_pattern(spec: fisheye.PatternSpec, ring_px: float, *, shape=(480, 640), center=(331.3, 236.7),
                 angle_deg: float = 17.0, blur: float = 0.7, noise: float = 2.0, seed: int = 0) -> np.ndarray:
    """The pattern drawn from its spec (metres scaled to ``ring_px`` for the ring's outer diameter) on a white board
    with its frame, on grey ground: drawn 8x larger and area-averaged (exact coverage), blurred, with noise."""
    k = 8
    H, W = shape
    img = np.full((H * k, W * k), 110, np.uint8)
    s = ring_px * k / spec.ring_outer_m  # big px per metre
    c = np.array(center) * k + (k - 1) / 2
    t = math.radians(angle_deg)
    R = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])

    def poly(half_w, half_h, rot=R):
        pts = np.array([[-half_w, -half_h], [half_w, -half_h], [half_w, half_h], [-half_w, half_h]]) * s
        return (pts @ rot.T + c).astype(np.int32)

    cv2.fillConvexPoly(img, poly(spec.board_m / 2, spec.board_m / 2), int(255 * spec.frame / spec.white * 0.9))
    inner = spec.board_m / 2 - spec.frame_m
    cv2.fillConvexPoly(img, poly(inner, inner), 240)
    ci = tuple(int(v) for v in c)
    cv2.circle(img, ci, int(spec.ring_outer_m / 2 * s), 12, -1)
    cv2.circle(img, ci, int(spec.ring_inner_m / 2 * s), 240, -1)
    for a in (45.0, 135.0):
        ta = t + math.radians(a)
        Ra = np.array([[math.cos(ta), -math.sin(ta)], [math.sin(ta), math.cos(ta)]])
        cv2.fillConvexPoly(img, poly(spec.bar_length_m / 2, spec.bar_width_m / 2, Ra), 12)
    small = cv2.resize(img, (W, H), interpolation=cv2.INTER_AREA).astype(np.float64)
    if blur:
        small = cv2.GaussianBlur(small, (0, 0), blur)
    small += np.random.default_rng(seed).normal(0, noise, small.shape)
    return np.clip(np.rint(small), 0, 255).astype(np.uint8)


def rings_with_strokes(rng, shape=(480, 752)) -> np.ndarray:
    """Ten dark rings of random sizes on white, each with a diagonal stroke through it (parts of many patterns,
    none of them one), drawn with ``rng``."""
    H, W = shape
    img = np.full((H, W), 230, np.uint8)
    for _ in range(10):
        c = (int(rng.integers(-100, W + 100)), int(rng.integers(-100, H + 100)))
        r = int(rng.integers(3, 300))
        cv2.circle(img, c, r, 20, max(1, r // 10))
        cv2.line(img, (c[0] - r, c[1] - r), (c[0] + r, c[1] + r), 20, max(1, r // 10))
    return img
