"""The detector with its compiled (Cython) kernels against the numba kernels they replaced, in one run.

The numba kernels are read from git at ``NUMBA_COMMIT`` (the last commit that had them) into a temporary
package, compiled by numba (the ``render`` extra has it), and swapped into the detector's modules the way
``tests/detector/kernel_calls.py`` wraps them; both versions then detect the same frames (drawn patterns, the
adversarial families, real photos), alternately, after a warm-up, and OpenCV's ArUco (AprilTag 36h11) runs on
the same frames as the reference. Prints per-frame medians and the ratios; ``--json`` writes them.

    python -m benchmarks.kernels_vs_numba [--repeat 5] [--json out.json]
"""

from __future__ import annotations

import argparse
import importlib
import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
NUMBA_COMMIT = "f4c595a"
#: old module (path at NUMBA_COMMIT) -> name in the temporary package
OLD = {
    "fisheye/_kernels.py": "fisheye_kernels",
    "crossdet/detector/_candidates_kernels.py": "candidates_kernels",
    "crossdet/detector/_precheck_kernels.py": "precheck_kernels",
    "crossdet/detector/_rectify_kernels.py": "rectify_kernels",
    "crossdet/detector/_refine_kernels.py": "refine_kernels",
    "crossdet/detector/_regions.py": "regions",
    "crossdet/detector/ellipse_fit.py": "ellipse_fit",
    "crossdet/detector/verify/_whole_kernels.py": "whole_kernels",
    "crossdet/detector/verify/_faint_kernels.py": "faint_kernels",
    "crossdet/detector/verify/_levels_kernels.py": "levels_kernels",
    "crossdet/detector/verify/_closing.py": "closing",
    "crossdet/detector/verify/_hough.py": "hough",
    "crossdet/detector/verify/_pattern_fit.py": "pattern_fit",
    "crossdet/detector/verify/guo_hall.py": "guo_hall",
}


def _old_package(where: Path) -> str:
    """The numba kernel modules of NUMBA_COMMIT written as one flat package under ``where``; its name."""
    pkg = where / "numba_kernels"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    for path, name in OLD.items():
        src = subprocess.run(["git", "-C", str(ROOT), "show", f"{NUMBA_COMMIT}:{path}"], capture_output=True,
                             text=True, check=True).stdout
        src = src.replace("from fisheye.kernels import", "from .fisheye_kernels import")
        src = src.replace("from ._rectify_kernels import", "from .rectify_kernels import")
        src = re.sub(r"^from \.\.threshold import threshold\n", "", src, flags=re.M)
        (pkg / f"{name}.py").write_text(src)
    sys.path.insert(0, str(where))
    return pkg.name


def _numba_functions(old_pkg: str) -> dict:
    """Each kernel's full name (``module.name``, as in ``tests.detector.kernel_calls.KERNELS``) -> its numba
    version in the package ``_old_package`` wrote."""
    from tests.detector.kernel_calls import KERNELS

    by_module = {p.replace("/", ".")[:-3]: n for p, n in OLD.items()}
    return {f"{d}.{n}": getattr(importlib.import_module(f"{old_pkg}.{by_module[d]}"), n)
            for d, names in KERNELS.items() for n in names}


def _swap(old_pkg: str):
    """(to_numba, to_compiled): callables that point the detector's modules at one or the other kernel set."""
    from tests.detector.kernel_calls import _detector_modules

    pairs = [(getattr(importlib.import_module(full.rsplit(".", 1)[0]), full.rsplit(".", 1)[1]), fn)
             for full, fn in _numba_functions(old_pkg).items()]
    modules = [*_detector_modules(), *(importlib.import_module(f"fisheye.{m}") for m in ("_kernels", "lut", "kannala_brandt"))]
    sites = [(m, n, new, old) for m in modules for n, v in vars(m).copy().items() for new, old in pairs if v is new]

    def to_numba():
        for m, n, _, old in sites:
            setattr(m, n, old)

    def to_compiled():
        for m, n, new, _ in sites:
            setattr(m, n, new)

    return to_numba, to_compiled


def _frames():
    from tests.detector.kernel_calls import _frames as frames

    return [(name, img, det) for name, img, det in frames()]


def _times(fn, frames) -> list[float]:
    """Seconds per frame of one pass."""
    times = []
    for img, det in frames:
        t = time.perf_counter()
        fn(img, det)
        times.append(time.perf_counter() - t)
    return times


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="passes over the frames, per kernel set (default 5)")
    ap.add_argument("--json", help="write the medians and ratios here")
    a = ap.parse_args(argv)
    if a.repeat < 1:
        ap.error("--repeat must be at least 1")
    sys.path.insert(0, str(ROOT))
    with tempfile.TemporaryDirectory() as tmp:
        to_numba, to_compiled = _swap(_old_package(Path(tmp)))
        frames = [(img, det) for _, img, det in _frames()]
        aruco = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11),
                                        cv2.aruco.DetectorParameters())
        detect = lambda img, det: det.detect(img)  # noqa: E731
        to_numba()
        t0 = time.perf_counter()
        for img, det in frames:  # numba compiles here
            det.detect(img)
        compile_s = time.perf_counter() - t0
        res = {"frames": len(frames), "repeat": a.repeat, "numba_first_pass_s": round(compile_s, 2)}
        cy, nb, ar = [], [], []
        for _ in range(a.repeat):  # alternate, so that a slower stretch of the machine hits both
            to_compiled()
            cy.append(_times(detect, frames))
            to_numba()
            nb.append(_times(detect, frames))
            ar.append(_times(lambda img, det: aruco.detectMarkers(img), frames))
        to_compiled()
    cy, nb, ar = np.array(cy), np.array(nb), np.array(ar)  # (repeat, frames)
    res.update(compiled_ms=round(1e3 * float(np.median(cy)), 3), numba_ms=round(1e3 * float(np.median(nb)), 3),
               aruco_ms=round(1e3 * float(np.median(ar)), 3))
    # per frame, the fastest of the passes: the least disturbed measurement of each
    res["compiled_over_numba_per_frame_median"] = round(float(np.median(cy.min(0) / nb.min(0))), 3)
    res["compiled_over_numba_total"] = round(float(cy.min(0).sum() / nb.min(0).sum()), 3)
    res["compiled_over_numba"] = round(res["compiled_ms"] / res["numba_ms"], 3)
    res["compiled_over_aruco"] = round(res["compiled_ms"] / res["aruco_ms"], 3)
    res["numba_over_aruco"] = round(res["numba_ms"] / res["aruco_ms"], 3)
    print(f"{res['frames']} frames x {a.repeat}: median per frame compiled {res['compiled_ms']} ms, numba "
          f"{res['numba_ms']} ms, ArUco {res['aruco_ms']} ms; compiled / numba = {res['compiled_over_numba']}, "
          f"compiled / ArUco = {res['compiled_over_aruco']}, numba / ArUco = {res['numba_over_aruco']}; per frame "
          f"(fastest pass) compiled / numba: median {res['compiled_over_numba_per_frame_median']}, total "
          f"{res['compiled_over_numba_total']}")
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
