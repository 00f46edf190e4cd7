"""What each search stage and rescue earns: the frames only it finds, and what it costs on frames without the pattern.

For every name in ``SEARCH_STAGES`` and ``RESCUES`` the detector runs with and without that one: the default
detector against ``DetectorParams().without(name)``, or, for the stages off by default, ``including(name)``
against the default. A frame found with it and not without is a frame only that stage (or rescue) finds (for one
off by default: a frame it would add). On the negatives sets the two are timed in one process, frame by frame, in
alternating order, and the table gives the median per-frame ratio and the work units it spends.

Usage::

    python benchmarks/stage_table.py DIR [DIR ...] [--cmu DIR] --negatives DIR [DIR ...] [--only NAME ...]
        [--out FILE.md]

``DIR`` is a generated dataset (``labels.jsonl``); ``--cmu`` a folder of the CMU sequences; ``--only`` measures
those stages and rescues alone (their rows of the table).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import cv2
import numpy as np

import crossdet
import fisheye
from crossdet import evaluate as E
from crossdet.detector.params import RESCUES, SEARCH_STAGES


def _frames(path: Path, fmt: str):
    cam = fisheye.load_camera(path / "camera.yaml") if fmt == "labels" else None
    items = [(cv2.imread(str(p), cv2.IMREAD_GRAYSCALE), t) for p, t in E._load(path, fmt)]
    return cam, items


def _hits(det, items) -> list[bool]:
    out = []
    for img, truth in items:
        hit, _, _ = E._match([d.center for d in det.detect(img)], truth)
        out.append(hit)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sets", nargs="+", type=Path)
    ap.add_argument("--cmu", type=Path)
    ap.add_argument("--negatives", nargs="+", type=Path, required=True)
    ap.add_argument("--only", nargs="+", metavar="NAME", help="these stages and rescues only")
    ap.add_argument("--out", type=Path)
    a = ap.parse_args(argv)
    known = list(SEARCH_STAGES) + list(RESCUES)
    unknown = sorted(set(a.only or ()) - set(known))
    if unknown:
        ap.error(f"--only: unknown stages or rescues {unknown}; known: {known}")
    cv2.setNumThreads(1)
    sets = [(s, "labels") for s in a.sets] + ([(a.cmu, "cmu")] if a.cmu else [])
    names = [n for n in known if not a.only or n in a.only]
    default = crossdet.DetectorParams()
    off = {n for n in names if n not in default.stages and n not in default.rescues}
    # (with it, without it) for each name
    pairs = {n: (default.including(n), default) if n in off else (default, default.without(n)) for n in names}
    found = {n: {} for n in names}
    totals = {}
    for path, fmt in sets:
        cam, items = _frames(path, fmt)
        base = _hits(crossdet.Detector(cam), items)
        label = path.name
        totals[label] = (sum(base), sum(t["positive"] for _, t in items))
        for n in names:
            on_p, off_p = pairs[n]
            with_ = base if on_p is default else _hits(crossdet.Detector(cam, on_p), items)
            red = base if off_p is default else _hits(crossdet.Detector(cam, off_p), items)
            found[n][label] = (sum(b and not r for b, r in zip(with_, red)),
                               sum(r and not b for b, r in zip(with_, red)))
            print(f"{label:24s} {n:14s} only it: {found[n][label][0]:3d}  found without it only: {found[n][label][1]:3d}",
                  file=sys.stderr, flush=True)
    cost = {}
    for path in a.negatives:
        cam, items = _frames(path, "labels")
        imgs = [img for img, t in items if not t["positive"]]
        for n in names:
            full = crossdet.Detector(cam, pairs[n][0])
            full.warmup()
            red = crossdet.Detector(cam, pairs[n][1])
            ratios, saved = [], []
            for k, img in enumerate(imgs):
                pair = (full, red) if k % 2 == 0 else (red, full)
                ms, work = {}, {}
                for d in pair:
                    tm: dict = {}
                    t0 = time.perf_counter()
                    d.detect(img, timings=tm)
                    ms[id(d)] = time.perf_counter() - t0
                    work[id(d)] = tm["budget"]["work"]
                ratios.append(ms[id(full)] / max(ms[id(red)], 1e-9))
                saved.append(work[id(full)] - work[id(red)])
            cost.setdefault(n, []).append((path.name, float(np.median(ratios)), float(np.mean(saved))))
    labels = list(totals)
    lines = ["| stage or rescue | " + " | ".join(f"only it: {s}" for s in labels) +
             " | frames without the pattern: time with / without (median), work units it spends (mean) |",
             "|---|" + "---|" * len(labels) + "---|"]
    for n in names:
        kind = ("stage" if n in SEARCH_STAGES else "rescue") + (", off by default" if n in off else "")
        cells = [f"{found[n][s][0]}" + (f" (+{found[n][s][1]})" if found[n][s][1] else "") for s in labels]
        c = "; ".join(f"{name}: {r:.3f}, {w:.0f}" for name, r, w in cost[n])
        lines.append(f"| `{n}` ({kind}) | " + " | ".join(cells) + f" | {c} |")
    lines.append("| found by the default detector | " + " | ".join(f"{h}/{p}" for h, p in totals.values()) + " | |")
    text = "\n".join(lines) + "\n"
    print(text)
    if a.out:
        a.out.write_text(text)
    print(json.dumps({"found": found, "totals": totals, "cost": cost}), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
