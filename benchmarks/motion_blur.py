"""Recall against extra motion blur: labelled frames smeared along a line, as the renderer draws its motion blur.

Each frame of the labelled sets whose ring is whole and ``--min-px`` to ``--max-px`` across is smeared by a line
``L`` px long for each ``--lengths`` (a random direction per frame, the same for every length; seed 0) and run
through the detector, with the motion blurs of the model test (``DetectorParams.model_motion_px``) and without
them; the frames without the pattern are smeared too and every detection on them is counted. Prints a Markdown
table and, with ``--figure``, plots recall against the blur's length::

    python benchmarks/motion_blur.py /tmp/gen-sets/default-held-out /tmp/gen-sets/clutter-held-out \\
        --figure benchmarks/figures/motion_blur.png

The sets' own blur (the renderer's ``blur_px``, up to 2 px on the far and default specs) comes first: a length of
``L`` is added to it.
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


def motion_kernel(length: float, angle: float) -> np.ndarray:
    """A line ``length`` px long at ``angle`` (radians), as ``render.effects`` draws motion blur: ``4 n`` samples
    along it, each rounded to the nearest pixel of an ``n x n`` kernel (``n`` odd), normalised."""
    n = int(np.ceil(length)) | 1
    k = np.zeros((n, n), np.float32)
    c = (n - 1) / 2
    for t in np.linspace(-length / 2, length / 2, 4 * n):
        k[int(round(c + t * np.sin(angle))), int(round(c + t * np.cos(angle)))] += 1
    return k / k.sum()


def _frames(sets: list[Path], lo: float, hi: float):
    pos, neg = [], []
    for d in sets:
        for r in read_label_lines(d / "labels.jsonl"):
            if not r["has_pattern"] or r.get("center_px") is None:
                if not r["has_pattern"]:
                    neg.append((d, r))
            elif r.get("in_view") == "full" and lo <= r["ring_diameter_px"] <= hi:
                pos.append((d, r))
    return pos, neg


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sets", nargs="+", type=Path, help="labelled dataset folders (crossdet dataset generate)")
    ap.add_argument("--lengths", default="0,1,2,3,4,5", help="the extra blurs' lengths, px, comma-separated")
    ap.add_argument("--min-px", type=float, default=12.0, help="the smallest ring (outer diameter, px)")
    ap.add_argument("--max-px", type=float, default=18.0, help="the largest ring")
    ap.add_argument("--figure", type=Path, default=None, help="a PNG of recall against the blur's length")
    a = ap.parse_args(argv)
    try:
        lengths = [float(v) for v in a.lengths.split(",")]
    except ValueError:
        print(f"motion_blur: --lengths: not a comma-separated list of numbers: {a.lengths!r}", file=sys.stderr)
        return 2
    for d in a.sets:
        if not (d / "labels.jsonl").is_file() or not (d / "camera.yaml").is_file():
            print(f"motion_blur: {d}: no labels.jsonl and camera.yaml (a dataset folder?)", file=sys.stderr)
            return 2
    pos, neg = _frames(a.sets, a.min_px, a.max_px)
    if not pos:
        print(f"motion_blur: no whole ring {a.min_px:g}-{a.max_px:g} px in {[str(d) for d in a.sets]}", file=sys.stderr)
        return 2
    cv2.setNumThreads(1)
    cams = {d: fisheye.load_camera(d / "camera.yaml") for d in a.sets}
    modes = {"with motion fits": crossdet.DetectorParams(),
             "without (model_motion_px=())": crossdet.DetectorParams(model_motion_px=())}
    dets = {(m, d): crossdet.Detector(cams[d], p) for m, p in modes.items() for d in a.sets}
    angles = np.random.default_rng(0).uniform(0, np.pi, len(pos) + len(neg))
    hits = {m: [] for m in modes}
    false = {m: [] for m in modes}
    with tqdm(total=len(lengths) * (len(pos) + len(neg)), desc="motion blur", unit="frame") as bar:
        for L in lengths:
            h = {m: 0 for m in modes}
            f = {m: 0 for m in modes}
            for k, (d, r) in enumerate(pos + neg):
                img = cv2.imread(str(d / r["image"]), cv2.IMREAD_GRAYSCALE)
                if L > 0:
                    img = cv2.filter2D(img, -1, motion_kernel(L, angles[k]), borderType=cv2.BORDER_REFLECT)
                for m in modes:
                    found = dets[(m, d)].detect(img)
                    if k < len(pos):
                        c, dm = np.array(r["center_px"]), r["ring_diameter_px"]
                        hit = any(np.hypot(*(np.array(x.center) - c)) < max(3.0, 0.15 * dm) for x in found)
                        h[m] += hit
                        f[m] += len(found) - hit
                    else:
                        f[m] += len(found)
                bar.update()
            for m in modes:
                hits[m].append(h[m])
                false[m].append(f[m])
    print(f"{len(pos)} whole rings {a.min_px:g}-{a.max_px:g} px, {len(neg)} frames without the pattern "
          f"({', '.join(d.name for d in a.sets)})\n")
    print("| extra blur (px) | " + " | ".join(f"recall {m}" for m in modes) + " | detections off a label |")
    print("|---|" + "---|" * (len(modes) + 1))
    for i, L in enumerate(lengths):
        cells = [f"{100 * hits[m][i] / len(pos):.1f}% ({hits[m][i]}/{len(pos)})" for m in modes]
        print(f"| {L:g} | " + " | ".join(cells) + " | " + ", ".join(str(false[m][i]) for m in modes) + " |")
    if a.figure is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 3.6), dpi=120)
        for m, style in zip(modes, ("o-", "s--")):
            ax.plot(lengths, [100 * v / len(pos) for v in hits[m]], style, label=m)
        ax.set_xlabel("extra motion blur (px, a line's length)")
        ax.set_ylabel(f"recall, whole rings {a.min_px:g}-{a.max_px:g} px (%)")
        ax.set_ylim(0, 101)
        ax.grid(alpha=0.3)
        ax.legend(loc="lower left")
        ax.set_title(", ".join(d.name for d in a.sets), fontsize=8)
        fig.tight_layout()
        a.figure.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(a.figure)
        print(f"\nfigure: {a.figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
