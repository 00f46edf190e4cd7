"""Every call the detector makes into its compiled kernels, as (input digest, output digest) pairs.

The detector runs on a fixed set of frames (drawn patterns of several sizes and proportions, the adversarial
families, a few real photos) under several settings, with each kernel that the detector's modules and
:mod:`fisheye` hold wrapped: the wrapper digests the arguments before the call, and the result with the
arguments after it (kernels write into output arrays). ``tests/detector/data/kernel_calls.json.gz`` holds the
digests recorded with the numba kernels these compiled ones replace; ``test_kernel_parity`` records again and
compares. Regenerate from the numba kernels (when the detector's calls change: new frames, a changed search) with
``python -m tests.detector.kernel_calls --numba``, or from the compiled ones (only when a kernel's behaviour is
meant to change) without ``--numba``.

numpy picks its SIMD loops for ``tan``, ``arctan2``, ``exp`` and the like by the CPU at import, and the AVX-512
loops round differently in the last bit from the AVX2 ones: the lens tables, and through them the inputs of the
lookup-table kernels, then differ. Records are therefore made and checked in a subprocess whose numpy runs at the
x86-64-v3 level (AVX2 and FMA, ``NPY_DISABLE_CPU_FEATURES``), the level most x86 machines of the last ten years
have.
"""

from __future__ import annotations

import gzip
import hashlib
import importlib
import json
import os
import pkgutil
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import cv2
import numpy as np

import crossdet
import fisheye
from crossdet.adversarial import FAMILIES, adversarial_frame
from crossdet.cmu import read_cmu
from crossdet.detector.params import DetectorParams

from tests.detector.drawn import board_pattern, draw_pattern, draw_pattern_on
from tests.helpers import CMU_DATA

GOLDEN = Path(__file__).parent / "data" / "kernel_calls.json.gz"

#: numpy's SIMD level for records: x86-64-v3 (AVX2, FMA), no AVX-512 loops
NUMPY_ENV = {"NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR"}
#: exit code of the recording subprocess when the machine cannot run numpy at that level
NO_LEVEL = 3

#: the kernels called from Python, by the module that defines them
KERNELS = {
    "fisheye._kernels": ["kb_unproject", "lut_undistort", "forward_map_kb"],
    "crossdet.detector._candidates_kernels": ["ellipse_residual", "outer_contours"],
    "crossdet.detector._precheck_kernels": ["ring_contrast", "ellipse_ring_score", "snap_ring"],
    "crossdet.detector._rectify_kernels": ["patch_map_kb", "patch_map_kb_coarse", "radial_edges",
                                          "radial_edges_mapped", "two_circle_line",
                                          "two_circle_back", "virtual_from_lut",
                                          "project_patch_points"],
    "crossdet.detector._refine_kernels": ["bar_crossing", "bar_nodes", "bar_edge_line"],
    "crossdet.detector._regions": ["blob_stats", "region_boxes", "keep_near_bright"],
    "crossdet.detector.ellipse_fit": ["fit_ellipse_kernel"],
    "crossdet.detector.verify._whole_kernels": ["white_away_from_lines"],
    "crossdet.detector.verify._faint_kernels": ["best_fourth_harmonic"],
    "crossdet.detector.verify._levels_kernels": ["annulus_levels"],
    "crossdet.detector.verify._closing": ["closing_areas"],
    "crossdet.detector.verify._hough": ["_hough", "parallel_pairs", "line_support"],
    "crossdet.detector.verify._pattern_fit": ["pattern_search", "pattern_fit"],
    "crossdet.detector.verify.guo_hall": ["_thin"],
}


def _digest_into(h, value) -> None:
    if isinstance(value, np.ndarray):
        a = np.ascontiguousarray(value)
        h.update(f"a{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    elif isinstance(value, (tuple, list)):
        h.update(f"t{len(value)}".encode())
        for v in value:
            _digest_into(h, v)
    elif isinstance(value, (bool, int, float, np.bool_, np.integer, np.floating)):
        h.update(float(value).hex().encode())  # 3, 3.0, True and np.float32(3) digest alike
    elif value is None:
        h.update(b"None")
    else:
        raise TypeError(f"cannot digest a {type(value).__name__}")


def digest(*values) -> str:
    """A short digest of numbers, arrays (dtype, shape, bytes) and tuples of them."""
    h = hashlib.blake2b(digest_size=8)
    for v in values:
        _digest_into(h, v)
    return h.hexdigest()


def _frames():
    """(name, image, detector) for every frame of the record."""
    cam = fisheye.default_camera()
    default = crossdet.Detector(cam)
    rng = np.random.default_rng(5)
    for d in (9, 12, 16, 24, 40, 80, 150):
        img = np.clip(rng.normal(100, 6, (480, 752)), 0, 255).astype(np.uint8)
        yield f"drawn-{d}", draw_pattern_on(img, (380.3 + d / 3, 230.7), d), default
    for kw in ({}, {"bars": 1}, {"exposure": 0.5}, {"exposure": 1.6}, {"line": True}):
        yield f"board-{kw}", board_pattern(**kw)[0], default
    thin = fisheye.THIN
    thin_det = crossdet.Detector(cam, pattern=thin)
    for px in (30.0, 70.0, 140.0):
        yield f"thin-{px}", draw_pattern(thin, px, shape=(480, 752)), thin_det
    for family in sorted(FAMILIES):
        yield f"adversarial-{family}", adversarial_frame(family, seed=0), default
    full = crossdet.Detector(cam, DetectorParams(stages=DetectorParams().stages | {"full_frame"}))
    yield "full-frame-drawn", draw_pattern_on(np.full((480, 752), 90, np.uint8), (120.5, 400.2), 30), full
    if CMU_DATA.exists():
        samples = read_cmu(CMU_DATA)
        none = crossdet.Detector(None)
        for s in samples[::47]:
            yield f"cmu-{s.image.name}", cv2.imread(str(s.image), cv2.IMREAD_GRAYSCALE), none


def _wrap(fn, name, calls):
    def wrapper(*args):
        before = digest(*args)
        out = fn(*args)
        calls[name][before] = digest(out, *args)
        return out
    return wrapper


def record(substitutes: dict | None = None) -> dict[str, dict[str, str]]:
    """Run the detector on every frame with the kernels wrapped; the output digest of each input digest, per kernel.

    ``substitutes`` (full kernel name -> function) are the kernels the detector's modules hold instead of the
    compiled ones (the numba kernels, swapped in by :func:`numba_kernels`): those are wrapped and recorded.
    """
    calls: dict[str, dict] = defaultdict(dict)
    originals = {}
    crossdet.Detector(fisheye.default_camera()).warmup()  # compiled kernels that call kernels bind them first
    kernels = {f"{d}.{n}": getattr(importlib.import_module(d), n) for d, names in KERNELS.items() for n in names}
    kernels = {**kernels, **(substitutes or {})}
    wrapped = {full: _wrap(fn, full, calls) for full, fn in kernels.items()}
    for m in [*_detector_modules(), *(importlib.import_module(f"fisheye.{n}") for n in ("_kernels", "lut", "kannala_brandt"))]:
        for full, fn in kernels.items():
            n = full.rsplit(".", 1)[1]
            if getattr(m, n, None) is fn:
                originals[(m, n)] = fn
                setattr(m, n, wrapped[full])
    empty, empty_like = np.empty, np.empty_like
    np.empty, np.empty_like = np.zeros, np.zeros_like  # output buffers are inputs too: no uninitialised bytes
    try:
        _exercise()
    finally:
        np.empty, np.empty_like = empty, empty_like
        for (m, n), fn in originals.items():
            setattr(m, n, fn)
    return dict(calls)


def _exercise() -> None:
    """Every call of the record: the detector on every frame (with and without the altitude, tracking), and the
    lens' own kernels."""
    for name, img, det in _frames():
        det.detect(img)
        det.detect(img, 5.0)
        found = det.detect(img)
        if found:
            det.detect(img, roi=found[0])
    cam = fisheye.default_camera()
    pts = np.random.default_rng(2).uniform([0, 0], [752, 480], (64, 2))
    cam.unproject(pts)
    m = np.array([[0.02, 0.0, -0.1], [0.0, 0.02, -0.1], [0.0, 0.0, 1.0]])  # a 10 px patch near the axis
    for tilt in (0.0, 1.2):
        c, s = np.cos(tilt), np.sin(tilt)
        R = np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])
        importlib.import_module("crossdet.detector._rectify_kernels").patch_map_kb(
            m, R, 1.0, cam.K, cam.D, float(cam.theta_max), 752, 480, *np.zeros((2, 10, 10), np.float32))
    fisheye.LutUndistorter(cam)(pts)
    fisheye.lut.init_undistort_map(cam, np.array([[300.0, 0, 376], [0, 300, 240], [0, 0, 1]]), (160, 100))


def _detector_modules():
    import crossdet.detector as pkg

    yield pkg
    for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
        yield importlib.import_module(info.name)


def numpy_at_the_record_level() -> bool:
    """Whether this process' numpy dispatches to x86-64-v3 loops and no AVX-512 ones."""
    from numpy._core._multiarray_umath import __cpu_features__ as features

    return bool(features.get("X86_V3")) and not any(features.get(k) for k in ("X86_V4", "AVX512_ICL", "AVX512_SPR"))


def record_at_the_record_level(out: Path) -> bool:
    """:func:`record` in a subprocess with numpy at the record's SIMD level, written to ``out`` (JSON); False when
    the machine has no such level (not an x86-64-v3 CPU, or not x86 at all: numpy knows no x86 features there)."""
    import platform

    if platform.machine().lower() not in ("x86_64", "amd64"):
        return False
    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, **NUMPY_ENV, "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-m", "tests.detector.kernel_calls", "--out", str(out)], cwd=root, env=env,
                          capture_output=True, text=True)
    if proc.returncode == NO_LEVEL:
        return False
    if proc.returncode:
        raise RuntimeError(f"recording the kernel calls failed:\n{proc.stderr[-4000:]}")
    return True


def numba_kernels(where: Path) -> dict:
    """The numba kernels the compiled ones replaced (``benchmarks/kernels_vs_numba.py``: read from git into a
    package under ``where``), swapped into the detector's modules; full kernel name -> numba function. The
    ``render`` extra's numba compiles them on their first calls."""
    from benchmarks.kernels_vs_numba import _numba_functions, _old_package, _swap

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 20000))  # numba's control-flow walk of the large kernels
    pkg = _old_package(where)
    subs = _numba_functions(pkg)
    to_numba, _ = _swap(pkg)
    to_numba()
    _exercise()  # numba compiles here, before ``record`` points np.empty at np.zeros (numba's zeros are its empty)
    return subs


def main() -> None:
    import argparse
    import tempfile

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, help="write the calls as JSON here instead of the gzipped record")
    ap.add_argument("--numba", action="store_true", help="record the numba kernels (the record's reference) "
                                                          "swapped in, instead of the compiled ones")
    args = ap.parse_args()
    if not numpy_at_the_record_level():
        if os.environ.get("NPY_DISABLE_CPU_FEATURES") is None and args.out is None:
            raise SystemExit(f"record with numpy at the record's level: "
                             f"NPY_DISABLE_CPU_FEATURES='{NUMPY_ENV['NPY_DISABLE_CPU_FEATURES']}' python -m "
                             "tests.detector.kernel_calls")
        raise SystemExit(NO_LEVEL)
    if args.numba:
        with tempfile.TemporaryDirectory() as tmp:
            calls = record(numba_kernels(Path(tmp)))
    else:
        calls = record()
    if args.out is not None:
        args.out.write_text(json.dumps(calls, sort_keys=True))
        return
    GOLDEN.parent.mkdir(exist_ok=True)
    with gzip.open(GOLDEN, "wt") as f:
        json.dump(calls, f, sort_keys=True)
    missing = [f"{m}.{n}" for m, ns in KERNELS.items() for n in ns if f"{m}.{n}" not in calls]
    print(f"{sum(map(len, calls.values()))} calls of {len(calls)} kernels written to {GOLDEN}; never called: {missing}")


if __name__ == "__main__":
    main()
