"""How many patterns the search looks for."""

import subprocess
import sys
from dataclasses import replace

import cv2
import numpy as np
import pytest

import crossdet
import fisheye
from crossdet.detector.candidates import ring_candidates
from crossdet.detector.params import DetectorParams
from crossdet.detector.rectify import concentric_rectification, conic, ellipse_affine


def _draw_pattern(img, c, diameter):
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


def test_max_detections_limits_the_search_but_zero_finds_every_pattern():
    import crossdet

    img = np.full((300, 500), 90, np.uint8)
    img = _draw_pattern(img, (130, 150), 80)
    img = _draw_pattern(img, (370, 150), 60)
    truth = [(130, 150), (370, 150)]
    one = crossdet.Detector(None).detect(img)
    every = crossdet.Detector(None, DetectorParams(max_detections=0)).detect(img)
    assert len(one) == 1 and len(every) == 2
    for d in every:
        assert min(np.hypot(d.center[0] - x, d.center[1] - y) for x, y in truth) < 1.0
    with pytest.raises(ValueError, match="max_detections"):
        DetectorParams(max_detections=-1)
