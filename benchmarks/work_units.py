"""What a work unit costs: the detector's time per frame over the work it was charged, per set, and each step's
mean time beside the units it is charged (``crossdet.detector.budget.COST``).

The work budget bounds a frame's time only as well as the units follow the time: this script is how ``COST`` was
measured, and how to check it on another machine. Each frame is run three times (the fastest kept) and once more
with the steps timed::

    python benchmarks/work_units.py DIR [DIR ...] [--adversarial 4]

``--adversarial N`` adds N seeds of every drawn adversarial family (``crossdet.adversarial``).
"""

from __future__ import annotations

import argparse
import functools
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

import cv2
import numpy as np

import crossdet
import fisheye
from crossdet.adversarial import FAMILIES, adversarial_frame
from crossdet.detector import budget, candidates, chain, search

#: the timed steps: (module, function, the step's name in ``COST``); a patch and its cross test
#: (``Verifier.verify_view``) is timed by its kind (``Verifier.patch_step``)
STEPS = ((chain.Verifier, "verify_view", None), (chain, "view_precheck", "view_precheck"), (chain, "verify_faint", "faint"),
         (chain, "verify_model", "model"), (chain.Verifier, "nested", "nested"), (chain, "snap_ring", "snap"),
         (candidates, "_hollow_ring", "fit"), (candidates, "_partial_ring", "cut_fit"),
         (search, "board_hull_candidates", "hull"), (search, "board_hole_candidates", "hole"),
         (search, "board_blob_candidates", "blob"))


class _Timer:
    """Wraps the steps' functions; while on, counts their calls and adds up their time."""

    def __init__(self) -> None:
        self.on = False
        self.calls: Counter = Counter()
        self.seconds: Counter = Counter()
        self._saved = []
        for owner, name, step in STEPS:
            f = getattr(owner, name)
            self._saved.append((owner, name, f))
            setattr(owner, name, self._wrap(f, step))

    def _wrap(self, f, step):
        depth = [0]

        @functools.wraps(f)
        def timed(*a, **k):
            if not self.on or depth[0]:
                return f(*a, **k)  # a patch verified again inside one (``recentre``) counts as part of it
            depth[0] += 1
            t0 = time.perf_counter()
            try:
                return f(*a, **k)
            finally:
                depth[0] -= 1
                # verify_view(self, gray, view, ell_v, variant, residual, ellipse_px, major_px, ...)
                name = step or a[0].patch_step(a[4], a[7])
                self.seconds[name] += time.perf_counter() - t0
                self.calls[name] += 1
        return timed


def _frames(dirs, n_adv: int):
    for f in sorted(FAMILIES):
        for s in range(n_adv):
            yield f"adversarial {f}", None, adversarial_frame(f, seed=s)
    for d in dirs:
        cam = fisheye.load_camera(d / "camera.yaml") if (d / "camera.yaml").exists() else None
        for p in sorted((d / "images").glob("*.png")):
            yield d.name, cam, cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sets", nargs="*", type=Path)
    ap.add_argument("--adversarial", type=int, default=4, help="seeds of each adversarial family (0: none)")
    a = ap.parse_args(argv)
    for d in a.sets:
        if not (d / "images").is_dir():
            print(f"error: {d}: no images/ folder (a dataset written by crossdet dataset generate)", file=sys.stderr)
            return 2
    cv2.setNumThreads(1)
    timer = _Timer()
    dets: dict = {}
    per_set = defaultdict(list)
    for name, cam, img in _frames(a.sets, a.adversarial):
        cam = cam or fisheye.default_camera()
        det = dets.get(id(cam))
        if det is None:
            det = dets[id(cam)] = crossdet.Detector(cam)
            det.warmup()
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            det.detect(img)
            best = min(best, time.perf_counter() - t0)
        tm: dict = {}
        timer.on = True
        det.detect(img, timings=tm)
        timer.on = False
        per_set[name].append((best * 1e6, tm["budget"]["work"]))
    print("| set | frames | median time (ms) | median work (units) | us per unit, median | us per unit, worst frame |")
    print("|---|---|---|---|---|---|")
    for name, rows in per_set.items():
        t, w = np.array(rows).T
        rate = t / np.maximum(w, 1)
        worst = int(np.argmax(t))
        print(f"| {name} | {len(rows)} | {np.median(t) / 1e3:.2f} | {np.median(w):.0f} | {np.median(rate):.1f} | "
              f"{t[worst] / max(w[worst], 1):.1f} |")
    print()
    print("| step | calls | mean time (us) | charged (units) |")
    print("|---|---|---|---|")
    for step in ["patch", "patch_ring", "patch_large"] + [s for _, _, s in STEPS if s]:
        n = timer.calls[step]
        if n:
            print(f"| {step} | {n} | {timer.seconds[step] / n * 1e6:.0f} | {budget.COST[step]} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
