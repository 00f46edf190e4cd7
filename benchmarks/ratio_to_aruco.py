"""Per-frame time of the detector against OpenCV's ArUco (AprilTag 36h11) on the same frames, in one process.

Each frame is run by both, in alternating order, after a warm-up; the table gives each set's median time of
both and the median of the per-frame ratios (ours / ArUco's), for the frames with and without the pattern.

Usage::

    python benchmarks/ratio_to_aruco.py DIR [DIR ...] [--rounds 3]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import cv2
import numpy as np

import crossdet
import fisheye
from crossdet import evaluate as E


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sets", nargs="+", type=Path)
    ap.add_argument("--rounds", type=int, default=3, help="times per frame and detector (the minimum is kept)")
    a = ap.parse_args(argv)
    cv2.setNumThreads(1)
    aruco = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11),
                                    cv2.aruco.DetectorParameters())
    print("| set | frames | ours median (ms) | ArUco median (ms) | ratio, median per frame | ours p95 / max (ms) |")
    print("|---|---|---|---|---|---|")
    for path in a.sets:
        cam = fisheye.load_camera(path / "camera.yaml") if (path / "camera.yaml").exists() else None
        det = crossdet.Detector(cam)
        det.warmup()
        rows = {True: [], False: []}
        for k, (p, truth) in enumerate(E._load(path, "labels")):
            img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
            best = {}
            for _ in range(a.rounds):
                for name, f in ((("ours", det.detect), ("aruco", aruco.detectMarkers))[:: 1 if k % 2 == 0 else -1]):
                    t0 = time.perf_counter()
                    f(img)
                    best[name] = min(best.get(name, np.inf), time.perf_counter() - t0)
            rows[truth["positive"]].append((best["ours"] * 1e3, best["aruco"] * 1e3))
        for pos, r in rows.items():
            if not r:
                continue
            o, q = np.array(r).T
            kind = "with the pattern" if pos else "without"
            print(f"| {path.name} ({kind}) | {len(r)} | {np.median(o):.2f} | {np.median(q):.2f} | "
                  f"{np.median(o / q):.2f} | {np.percentile(o, 95):.1f} / {o.max():.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
