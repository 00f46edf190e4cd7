"""Recall under a drawn drone's shadow: a hexacopter's silhouette laid over the pattern of labelled frames.

Each frame of the labelled sets whose ring is whole and ``--min-px`` to ``--max-px`` across gets a hexacopter's
shadow (a body, six arms and six rotor disks, edges softened) ``size`` ring diameters across, centred within 0.3 ring
radii of the pattern's centre and turned at random (seed 0), multiplying the light by ``1 - depth``; the frames
without the pattern get the same shadow at a random place. Prints recall per depth and size and the detections on
the frames without the pattern::

    python benchmarks/drone_shadow.py /tmp/gen-sets/descent-held-out /tmp/gen-sets/default-held-out

A drone as wide as the ring (MBZIRC's hexacopters: about 1 m across, the ring 1 m) seen from 1-3 m throws a shadow
about one ring diameter across; the renderer's own shadows are the drone's silhouette in the sun, lighter (the
sky's light fills them) and mostly beside the ring in the specs' frames.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

import crossdet
import fisheye
from crossdet.evaluate import read_label_lines


def drone_shadow(shape: tuple[int, int], center, size: float, turn: float) -> np.ndarray:
    """A hexacopter's silhouette ``size`` px across (rotor tip to rotor tip: arms 0.45 of it, rotor disks 0.2,
    body 0.24, arms 0.04 wide), centred at ``center`` (x, y) and turned by ``turn`` radians, as coverage 0-1
    (antialiased, blurred by 1 % of its size)."""
    m = np.zeros(shape, np.float32)
    cx, cy = float(center[0]), float(center[1])
    cv2.circle(m, (int(round(cx)), int(round(cy))), max(int(0.12 * size), 2), 1.0, -1, cv2.LINE_AA)
    for k in range(6):
        a = turn + k * np.pi / 3
        ex, ey = cx + 0.45 * size * np.cos(a), cy + 0.45 * size * np.sin(a)
        cv2.line(m, (int(round(cx)), int(round(cy))), (int(round(ex)), int(round(ey))), 1.0,
                 max(1, int(0.04 * size)), cv2.LINE_AA)
        cv2.circle(m, (int(round(ex)), int(round(ey))), max(1, int(0.1 * size)), 1.0, -1, cv2.LINE_AA)
    return cv2.GaussianBlur(m, (0, 0), max(0.5, 0.01 * size))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sets", nargs="+", type=Path, help="labelled dataset folders (crossdet dataset generate)")
    ap.add_argument("--depths", default="0.4,0.6,0.75", help="the shadow's darkness (share of the light taken)")
    ap.add_argument("--sizes", default="0.6,1.0", help="the shadow's size, ring diameters")
    ap.add_argument("--min-px", type=float, default=60.0, help="the smallest ring (outer diameter, px)")
    ap.add_argument("--max-px", type=float, default=260.0, help="the largest ring")
    a = ap.parse_args(argv)
    try:
        depths = [float(v) for v in a.depths.split(",")]
        sizes = [float(v) for v in a.sizes.split(",")]
    except ValueError:
        print(f"drone_shadow: --depths / --sizes: not comma-separated numbers: {a.depths!r}, {a.sizes!r}",
              file=sys.stderr)
        return 2
    if not all(0 <= d < 1 for d in depths) or not all(s > 0 for s in sizes):
        print("drone_shadow: --depths must be in [0, 1) and --sizes positive", file=sys.stderr)
        return 2
    for d in a.sets:
        if not (d / "labels.jsonl").is_file() or not (d / "camera.yaml").is_file():
            print(f"drone_shadow: {d}: no labels.jsonl and camera.yaml (a dataset folder?)", file=sys.stderr)
            return 2
    pos, neg = [], []
    for d in a.sets:
        for r in read_label_lines(d / "labels.jsonl"):
            if not r["has_pattern"]:
                neg.append((d, r))
            elif r.get("center_px") is not None and r.get("in_view") == "full" \
                    and a.min_px <= r["ring_diameter_px"] <= a.max_px:
                pos.append((d, r))
    if not pos:
        print(f"drone_shadow: no whole ring {a.min_px:g}-{a.max_px:g} px in {[str(d) for d in a.sets]}",
              file=sys.stderr)
        return 2
    cv2.setNumThreads(1)
    dets = {d: crossdet.Detector(fisheye.load_camera(d / "camera.yaml")) for d in a.sets}
    rng = np.random.default_rng(0)
    rows = []
    cases = [(0.0, sizes[0])] + [(dp, s) for dp in depths if dp > 0 for s in sizes]
    with tqdm(total=len(cases) * (len(pos) + len(neg)), desc="drone shadow", unit="frame") as bar:
        for depth, size in cases:
            hits = false = 0
            for k, (d, r) in enumerate(pos + neg):
                img = cv2.imread(str(d / r["image"]), cv2.IMREAD_GRAYSCALE).astype(np.float32)
                H, W = img.shape
                if k < len(pos):
                    D = r["ring_diameter_px"]
                    c = np.array(r["center_px"]) + rng.uniform(-0.3, 0.3, 2) * D / 2
                else:
                    D = float(rng.uniform(a.min_px, a.max_px))
                    c = rng.uniform((0, 0), (W, H))
                m = drone_shadow((H, W), c, size * D, float(rng.uniform(0, np.pi)))
                shaded = np.clip(img * (1 - depth * m), 0, 255).astype(np.uint8)
                found = dets[d].detect(shaded)
                if k < len(pos):
                    t = np.array(r["center_px"])
                    hit = any(np.hypot(*(np.array(x.center) - t)) < max(3.0, 0.15 * D) for x in found)
                    hits += hit
                    false += len(found) - hit
                else:
                    false += len(found)
                bar.update()
            rows.append((depth, size, hits, false))
    print(f"{len(pos)} whole rings {a.min_px:g}-{a.max_px:g} px, {len(neg)} frames without the pattern "
          f"({', '.join(d.name for d in a.sets)})\n")
    print("| shadow depth | size (ring diameters) | recall | detections off a label |")
    print("|---|---|---|---|")
    for depth, size, hits, false in rows:
        label = "none" if depth == 0 else f"{depth:g}"
        print(f"| {label} | {'-' if depth == 0 else f'{size:g}'} | {100 * hits / len(pos):.1f}% ({hits}/{len(pos)}) "
              f"| {false} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
