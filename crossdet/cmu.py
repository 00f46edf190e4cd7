"""Reader for the CMU MBZIRC target dataset folders (``ground_truth.txt`` per sequence)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

__all__ = ["CmuSample", "read_cmu", "cmu_correct"]


@dataclass(frozen=True)
class CmuSample:
    image: Path
    has_target: bool
    center: tuple[float, float] | None
    size: tuple[float, float] | None  #: fitted ellipse (width, height), px
    angle_deg: float | None


def read_cmu(root: str | os.PathLike) -> list[CmuSample]:
    """All labelled rows under ``root`` (a sequence folder or a folder of them); unlabelled (-1) rows skipped."""
    root = Path(root)
    if not root.exists():
        raise FileNotFoundError(f"CMU dataset folder not found: {root}")
    files = [root / "ground_truth.txt"] if (root / "ground_truth.txt").exists() else sorted(root.glob("*/ground_truth.txt"))
    if not files:
        raise ValueError(f"{root}: no ground_truth.txt here or in its subfolders")
    out: list[CmuSample] = []
    for gt in files:
        lines = gt.read_text().splitlines()
        if not lines or not lines[0].startswith("Filename"):
            raise ValueError(f"{gt}: expected a tab-separated header starting with 'Filename'")
        for n, line in enumerate(lines[1:], start=2):
            if not line.strip():
                continue
            parts = line.split("\t")
            if len(parts) != 7:
                raise ValueError(f"{gt}:{n}: expected 7 tab-separated fields, got {len(parts)}")
            name, has, cx, cy, w, h, a = parts
            has_i = int(float(has))
            if has_i < 0 or (has_i == 1 and float(cx) < 0):
                continue
            if has_i == 1:
                out.append(CmuSample(gt.parent / name, True, (float(cx), float(cy)), (float(w), float(h)), float(a)))
            else:
                out.append(CmuSample(gt.parent / name, False, None, None, None))
    return out


def cmu_correct(center, sample: CmuSample) -> bool:
    """The dataset's rule: within max(5 px, 0.2 x min(width, height)) of the labelled centre."""
    if not sample.has_target:
        return False
    tol = max(5.0, 0.2 * min(sample.size))
    return ((center[0] - sample.center[0]) ** 2 + (center[1] - sample.center[1]) ** 2) ** 0.5 <= tol
