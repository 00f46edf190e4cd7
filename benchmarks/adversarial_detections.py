"""False patterns on the drawn adversarial frames: every detection the detector reports on them.

``crossdet.adversarial`` draws frames that hold parts of the pattern and never the whole one (tiled boards with one
bar, lone rings, bars off the ring's centre, mosaics, noise, checkerboards, dozens of touching rings), so every
detection on them is false. The tests use seeds 0-19; this script runs the seeds it is given (20-199 by default)
with the default lens and without a camera, prints a table per family and each detection (its stage and variant),
and exits 1 when there is any::

    python benchmarks/adversarial_detections.py --seeds 20:200
    python benchmarks/adversarial_detections.py --seeds 40:60 --families checkerboard,many_rings --cameras none
"""

from __future__ import annotations

import argparse
import sys

import cv2
from tqdm import tqdm

import crossdet
import fisheye
from crossdet.adversarial import FAMILIES, adversarial_frame

CAMERAS = ("fisheye", "none")


def _seeds(text: str) -> range:
    """``A:B`` as ``range(A, B)``; ValueError naming the option."""
    try:
        lo, hi = (int(v) for v in text.split(":"))
    except ValueError:
        raise ValueError(f"--seeds: not FIRST:END (two integers), got {text!r}") from None
    if not 0 <= lo < hi:
        raise ValueError(f"--seeds: need 0 <= FIRST < END, got {text!r}")
    return range(lo, hi)


def _names(text: str, known, option: str) -> list[str]:
    names = [v.strip() for v in text.split(",") if v.strip()]
    bad = [v for v in names if v not in known]
    if bad or not names:
        raise ValueError(f"{option}: unknown {bad or text!r} (known: {', '.join(sorted(known))})")
    return names


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="20:200", help="seeds FIRST:END (END excluded; the tests use 0-19)")
    ap.add_argument("--families", default=",".join(sorted(FAMILIES)), help="comma-separated families")
    ap.add_argument("--cameras", default=",".join(CAMERAS),
                    help="fisheye (the default lens), none (Detector(None)), comma-separated")
    a = ap.parse_args(argv)
    try:
        seeds = _seeds(a.seeds)
        families = _names(a.families, FAMILIES, "--families")
        cameras = _names(a.cameras, CAMERAS, "--cameras")
    except ValueError as e:
        print(f"adversarial_detections: {e}", file=sys.stderr)
        return 2
    cv2.setNumThreads(1)
    dets = {c: crossdet.Detector(fisheye.default_camera() if c == "fisheye" else None) for c in cameras}
    found = []
    counts = {f: {c: 0 for c in cameras} for f in families}
    with tqdm(total=len(families) * len(seeds), desc="adversarial", unit="frame") as bar:
        for fam in families:
            for seed in seeds:
                img = adversarial_frame(fam, seed=seed)
                for c, det in dets.items():
                    got = det.detect(img)
                    counts[fam][c] += len(got)
                    found += [(fam, seed, c, d) for d in got]
                bar.update()
    n = len(seeds)
    print(f"seeds {seeds.start}-{seeds.stop - 1}: {n} frames per family and camera\n")
    print("| family | " + " | ".join(f"detections ({c})" for c in cameras) + " |")
    print("|---|" + "---|" * len(cameras))
    for fam in families:
        print(f"| {fam} | " + " | ".join(str(counts[fam][c]) for c in cameras) + " |")
    total = len(found)
    print(f"\n{total} detections on {n * len(families) * len(cameras)} frame runs")
    for fam, seed, c, d in found:
        print(f"  {fam} seed {seed} ({c}): centre ({d.center[0]:.1f}, {d.center[1]:.1f}), stage {d.stage}, "
              f"variant {d.variant}, score {d.score:.2f}")
    return 1 if total else 0


if __name__ == "__main__":
    sys.exit(main())
